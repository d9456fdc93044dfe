//! One panel of a run's plot: lines over t with their legend, dashed bound
//! lines and the switching instants.

use std::ops::Range;

use dswmpc_codegen::emit::plot::{text_font, title_font};
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::{Area, SWITCH_GREY};

/// One polyline of a panel.
pub(super) struct Line {
    pub(super) label: String,
    pub(super) colour: RGBColor,
    pub(super) pts: Vec<(f64, f64)>,
    /// 0: none, 1: circle, 2: triangle, 3: cross (cycled).
    pub(super) marker: usize,
}

/// One dashed horizontal bound line.
pub(super) struct HLine {
    pub(super) y: f64,
    pub(super) colour: RGBColor,
}

fn y_range(lines: &[Line], hlines: &[HLine]) -> Range<f64> {
    let ys = lines
        .iter()
        .flat_map(|l| l.pts.iter().map(|p| p.1))
        .chain(hlines.iter().map(|h| h.y))
        .filter(|y| y.is_finite());
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for y in ys {
        lo = lo.min(y);
        hi = hi.max(y);
    }
    if !lo.is_finite() {
        return -1.0..1.0;
    }
    let span = hi - lo;
    let pad = if span > 0.0 {
        0.05 * span
    } else {
        0.5 * lo.abs().max(1.0)
    };
    (lo - pad)..(hi + pad)
}

pub(super) fn draw_panel(
    area: &Area<'_>,
    title: &str,
    y_label: &str,
    x_range: &Range<f64>,
    lines: &[Line],
    hlines: &[HLine],
    switches: &[(f64, String)],
) -> Result<(), String> {
    let e2s = |e: DrawingAreaErrorKind<_>| e.to_string();
    let yr = y_range(lines, hlines);
    let mut chart = ChartBuilder::on(area)
        .caption(title, title_font(20))
        .margin_top(6)
        .margin_left(14)
        .margin_right(28)
        .margin_bottom(6)
        .x_label_area_size(50)
        .y_label_area_size(80)
        .build_cartesian_2d(x_range.clone(), yr.clone())
        .map_err(e2s)?;
    chart
        .configure_mesh()
        .label_style(text_font(15))
        .axis_desc_style(text_font(18))
        .bold_line_style(RGBColor(214, 214, 214))
        .light_line_style(RGBColor(242, 242, 242))
        .max_light_lines(1)
        .axis_style(RGBColor(90, 90, 90))
        .x_labels(11)
        .y_labels(9)
        .x_desc("t")
        .y_desc(y_label)
        .x_label_formatter(&|v: &f64| format_tick(*v, x_range.end - x_range.start))
        .y_label_formatter(&|v: &f64| format_tick(*v, yr.end - yr.start))
        .draw()
        .map_err(e2s)?;

    draw_switches(&mut chart, switches, &yr)?;
    for h in hlines {
        chart
            .draw_series(DashedLineSeries::new(
                vec![(x_range.start, h.y), (x_range.end, h.y)],
                8,
                6,
                h.colour.mix(0.8).stroke_width(2),
            ))
            .map_err(e2s)?;
    }
    for l in lines {
        draw_line(&mut chart, l)?;
    }
    if !lines.is_empty() {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(170, 170, 170))
            .label_font(text_font(15))
            .draw()
            .map_err(e2s)?;
    }
    Ok(())
}

/// A panel's chart: t and a value, in f64.
type Chart<'a, 'b> =
    ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// The switching instants (behind the data) as grey vertical lines over
/// `yr`, each labelled with the topology that starts there; the first entry
/// is the initial topology, labelled without a line.
fn draw_switches(
    chart: &mut Chart<'_, '_>,
    switches: &[(f64, String)],
    yr: &Range<f64>,
) -> Result<(), String> {
    let e2s = |e: DrawingAreaErrorKind<_>| e.to_string();
    let label_style = text_font(14)
        .color(&RGBColor(80, 80, 80))
        .pos(Pos::new(HPos::Left, VPos::Top));
    for (j, (t, name)) in switches.iter().enumerate() {
        if j > 0 {
            chart
                .draw_series(std::iter::once(PathElement::new(
                    vec![(*t, yr.start), (*t, yr.end)],
                    SWITCH_GREY.stroke_width(2),
                )))
                .map_err(e2s)?;
        }
        chart
            .draw_series(std::iter::once(
                EmptyElement::at((*t, yr.end))
                    + Text::new(name.clone(), (4, 4), label_style.clone()),
            ))
            .map_err(e2s)?;
    }
    Ok(())
}

/// One polyline with its legend entry and, for a marker, at most ~25
/// markers along it.
fn draw_line<'a, 'b: 'a>(chart: &mut Chart<'a, 'b>, l: &Line) -> Result<(), String> {
    let e2s = |e: DrawingAreaErrorKind<_>| e.to_string();
    let c = l.colour;
    let s = chart
        .draw_series(LineSeries::new(l.pts.iter().copied(), c.stroke_width(2)))
        .map_err(e2s)?
        .label(l.label.clone());
    match l.marker % 4 {
        0 => {
            s.legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], c.stroke_width(2)));
        }
        1 => {
            s.legend(move |(x, y)| {
                EmptyElement::at((x, y))
                    + PathElement::new(vec![(0, 0), (24, 0)], c.stroke_width(2))
                    + Circle::new((12, 0), 4, c.stroke_width(2))
            });
        }
        2 => {
            s.legend(move |(x, y)| {
                EmptyElement::at((x, y))
                    + PathElement::new(vec![(0, 0), (24, 0)], c.stroke_width(2))
                    + TriangleMarker::new((12, 0), 5, c.filled())
            });
        }
        _ => {
            s.legend(move |(x, y)| {
                EmptyElement::at((x, y))
                    + PathElement::new(vec![(0, 0), (24, 0)], c.stroke_width(2))
                    + Cross::new((12, 0), 4, c.stroke_width(2))
            });
        }
    }
    if !l.marker.is_multiple_of(4) {
        // At most ~25 markers per line.
        let every = l.pts.len().div_ceil(25).max(1);
        let pts = l.pts.iter().copied().step_by(every);
        match l.marker % 4 {
            1 => chart.draw_series(pts.map(|p| Circle::new(p, 4, c.stroke_width(2)))),
            2 => chart.draw_series(pts.map(|p| TriangleMarker::new(p, 5, c.filled()))),
            _ => chart.draw_series(pts.map(|p| Cross::new(p, 4, c.stroke_width(2)))),
        }
        .map_err(e2s)?;
    }
    Ok(())
}

/// Tick label: integers without decimals, others with up to 3 significant
/// decimals (trailing zeros trimmed), tiny values in scientific notation.
/// `span` is the axis span: values below 1e-9 of it are rounding noise and shown as 0.
pub(super) fn format_tick(v: f64, span: f64) -> String {
    if v.abs() <= 1e-9 * span.abs() {
        return "0".into();
    }
    if v == 0.0 || (v.fract() == 0.0 && v.abs() < 1e9) {
        return format!("{v:.0}");
    }
    let a = v.abs();
    if !(1e-3..1e6).contains(&a) {
        return format!("{v:.2e}");
    }
    let s = format!("{v:.3}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".into()
    } else {
        s.into()
    }
}
