//! PNG plots of 2-D sets (polygons, segments, points) with `plotters`.
//!
//! Text is rendered with `ab_glyph` from a TrueType file found on disk at run
//! time (see [`FONT_CANDIDATES`]), so no fontconfig/freetype is needed. The
//! output depends only on the input and the font file: the same call gives
//! byte-identical PNGs.

use std::ops::Range;
use std::path::Path;

use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

mod font;
mod legend;

pub use font::{ensure_font, text_font, title_font, FONT_CANDIDATES, FONT_ENV};
use legend::{
    draw_legend, legend_layout, legend_text, LegendRows, LEGEND_FONT, LEGEND_PAD, LEGEND_ROW_H,
};

/// One polygon to draw: its vertices in counter-clockwise order (closed implicitly).
#[derive(Debug, Clone, PartialEq)]
pub struct Layer {
    pub label: String,
    pub vertices: Vec<[f64; 2]>,
    pub filled: bool,
}

/// Pixel size of one panel.
const PANEL_W: u32 = 800;
const PANEL_H: u32 = 700;
/// Height of the figure title band in [`plot_panels`].
const FIGURE_TITLE_H: u32 = 56;

/// Fill opacity of filled polygons.
const FILL_ALPHA: f64 = 0.22;

/// Fixed palette (Tableau 10), cycled by layer index.
pub const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// Draw the layers (first = back) into a PNG at `path`, with title, axis labels
/// `x_label`/`y_label`, a legend with each label, and axis ranges covering all layers
/// with a 5% margin. Distinct colours per layer from a fixed palette (deterministic).
/// A layer with 1 vertex is a point, 2 vertices a segment, 0 vertices is listed in the
/// legend as "<label> (empty)" and not drawn.
pub fn plot_sets(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    layers: &[Layer],
) -> Result<(), String> {
    check_png_path(path)?;
    check_layers(layers)?;
    ensure_font()?;
    let root = BitMapBackend::new(path, (PANEL_W, PANEL_H)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| draw_err(path, e))?;
    let colours: Vec<RGBColor> = (0..layers.len()).map(layer_colour).collect();
    let text = PanelText {
        title,
        x_label,
        y_label,
    };
    draw_panel(&root, &text, layers, &colours).map_err(|e| draw_err(path, e))?;
    root.present().map_err(|e| draw_err(path, e))
}

/// Several panels in one PNG (grid with `cols` columns), each panel a (title, layers).
///
/// Each panel is drawn as by [`plot_sets`] without axis labels; `title` is the
/// figure title above the grid. `cols` larger than the number of panels is
/// reduced to it. Errors if `cols == 0` or `panels` is empty.
pub fn plot_panels(
    path: &Path,
    title: &str,
    cols: usize,
    panels: &[(String, Vec<Layer>)],
) -> Result<(), String> {
    check_png_path(path)?;
    if cols == 0 {
        return Err("plot_panels: cols must be at least 1".into());
    }
    if panels.is_empty() {
        return Err(format!(
            "plot_panels: no panels to draw into {}",
            path.display()
        ));
    }
    for (name, layers) in panels {
        check_layers(layers).map_err(|e| format!("panel {name:?}: {e}"))?;
    }
    ensure_font()?;
    let cols = cols.min(panels.len());
    let rows = panels.len().div_ceil(cols);
    let to_u32 = |n: usize| u32::try_from(n).map_err(|_| "plot_panels: grid too large".to_string());
    let width = PANEL_W
        .checked_mul(to_u32(cols)?)
        .ok_or("plot_panels: grid too large")?;
    let height = PANEL_H
        .checked_mul(to_u32(rows)?)
        .and_then(|h| h.checked_add(FIGURE_TITLE_H))
        .ok_or("plot_panels: grid too large")?;

    let root = BitMapBackend::new(path, (width, height)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| draw_err(path, e))?;
    let (head, body) = root.split_vertically(FIGURE_TITLE_H);
    head.draw(&Text::new(
        title.to_string(),
        ((width / 2) as i32, (FIGURE_TITLE_H / 2) as i32),
        title_font(30).pos(Pos::new(HPos::Center, VPos::Center)),
    ))
    .map_err(|e| draw_err(path, e))?;
    let cells = body.split_evenly((rows, cols));
    let colours = panel_colours(panels);
    for (((name, layers), cell), colours) in panels.iter().zip(cells.iter()).zip(&colours) {
        let text = PanelText {
            title: name,
            x_label: "",
            y_label: "",
        };
        draw_panel(cell, &text, layers, colours).map_err(|e| draw_err(path, e))?;
    }
    root.present().map_err(|e| draw_err(path, e))
}

/// The error text of a failed drawing into `path`.
pub fn draw_err(path: &Path, e: impl std::fmt::Display) -> String {
    format!("drawing {}: {e}", path.display())
}

fn check_png_path(path: &Path) -> Result<(), String> {
    match path.extension().and_then(|e| e.to_str()) {
        Some(ext) if ext.eq_ignore_ascii_case("png") => Ok(()),
        _ => Err(format!(
            "plot output {} must have a .png extension",
            path.display()
        )),
    }
}

fn check_layers(layers: &[Layer]) -> Result<(), String> {
    for layer in layers {
        if let Some(v) = layer
            .vertices
            .iter()
            .find(|v| !v[0].is_finite() || !v[1].is_finite())
        {
            return Err(format!(
                "layer {:?} has a non-finite vertex ({}, {})",
                layer.label, v[0], v[1]
            ));
        }
    }
    Ok(())
}

fn layer_colour(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

/// Colours for each panel's layers: the same label gets the same colour in
/// every panel (palette index by first appearance) when the distinct labels
/// fit in the palette; otherwise each panel is coloured by layer index.
fn panel_colours(panels: &[(String, Vec<Layer>)]) -> Vec<Vec<RGBColor>> {
    let mut labels: Vec<&str> = Vec::new();
    for layer in panels.iter().flat_map(|(_, ls)| ls.iter()) {
        if !labels.contains(&layer.label.as_str()) {
            labels.push(&layer.label);
        }
    }
    let by_label = labels.len() <= PALETTE.len();
    panels
        .iter()
        .map(|(_, ls)| {
            ls.iter()
                .enumerate()
                .map(|(i, l)| {
                    if by_label {
                        let k = labels.iter().position(|s| *s == l.label).unwrap_or(i);
                        layer_colour(k)
                    } else {
                        layer_colour(i)
                    }
                })
                .collect()
        })
        .collect()
}

/// `[lo, hi]` widened by 5% of its span on each side; a degenerate (zero-width)
/// interval gets a width from the other axis or its own magnitude.
fn padded(lo: f64, hi: f64, other_span: f64) -> Range<f64> {
    let span = hi - lo;
    let scale = lo.abs().max(hi.abs());
    if span > 1e-9 * scale && span > 0.0 {
        let m = 0.05 * span;
        return (lo - m)..(hi + m);
    }
    let c = 0.5 * (lo + hi);
    let half = if other_span > 1e-9 * scale && other_span > 0.0 {
        0.5 * other_span * 1.1
    } else if scale > 0.0 {
        0.1 * scale
    } else {
        1.0
    };
    (c - half)..(c + half)
}

/// Formats tick values of an axis spanning `r` with just enough digits to tell
/// neighbouring ticks apart (plotters' default repeats labels on narrow
/// ranges); scientific notation for magnitudes >= 1e6 or < 1e-4.
#[derive(Clone, Copy)]
struct TickFormat {
    sci: bool,
    digits: usize,
    /// Values below this (tick-arithmetic noise around zero) print as "0".
    zero_tol: f64,
}

impl TickFormat {
    fn for_range(r: &Range<f64>) -> Self {
        let span = (r.end - r.start).abs();
        let scale = r.start.abs().max(r.end.abs());
        // Exponent of a tick step no smaller than span/10 (one spare digit
        // covers steps like 2.5 * 10^k).
        let step_exp = if span > 0.0 {
            (span / 10.0).log10().floor() as i32
        } else {
            0
        };
        let sci = scale >= 1e6 || (scale > 0.0 && scale < 1e-4);
        let digits = if sci {
            let lead_exp = scale.log10().floor() as i32;
            lead_exp - step_exp + 1
        } else {
            1 - step_exp
        };
        TickFormat {
            sci,
            digits: digits.clamp(0, 12) as usize,
            zero_tol: 10f64.powi(step_exp) * 1e-6,
        }
    }

    fn format(&self, v: f64) -> String {
        if v.abs() < self.zero_tol {
            return "0".to_string();
        }
        let trim = |m: &str| -> String {
            if m.contains('.') {
                m.trim_end_matches('0').trim_end_matches('.').to_string()
            } else {
                m.to_string()
            }
        };
        let out = if self.sci {
            let s = format!("{:.*e}", self.digits, v);
            match s.split_once('e') {
                Some((m, e)) => format!("{}e{e}", trim(m)),
                None => s,
            }
        } else {
            trim(&format!("{:.*}", self.digits, v))
        };
        // "-0", "0.000" etc. (== also holds for -0.0).
        if out.parse::<f64>() == Ok(0.0) {
            "0".to_string()
        } else {
            out
        }
    }
}

fn axis_ranges(layers: &[Layer]) -> (Range<f64>, Range<f64>) {
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    for v in layers.iter().flat_map(|l| l.vertices.iter()) {
        for k in 0..2 {
            lo[k] = lo[k].min(v[k]);
            hi[k] = hi[k].max(v[k]);
        }
    }
    if lo[0] > hi[0] {
        return (-1.0..1.0, -1.0..1.0);
    }
    let (sx, sy) = (hi[0] - lo[0], hi[1] - lo[1]);
    (padded(lo[0], hi[0], sy), padded(lo[1], hi[1], sx))
}

/// What a legend entry shows next to its label.
#[derive(Clone, Copy)]
enum Glyph {
    Empty,
    Point,
    Segment,
    Outline,
    Filled,
}

fn glyph_of(layer: &Layer) -> Glyph {
    match layer.vertices.len() {
        0 => Glyph::Empty,
        1 => Glyph::Point,
        2 => Glyph::Segment,
        _ if layer.filled => Glyph::Filled,
        _ => Glyph::Outline,
    }
}

type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;

/// A panel's chart: x and y in f64.
type Chart<'a, 'b> =
    ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// A panel's title and axis labels (empty: none).
struct PanelText<'a> {
    title: &'a str,
    x_label: &'a str,
    y_label: &'a str,
}

fn draw_panel(
    area: &Area<'_>,
    text: &PanelText<'_>,
    layers: &[Layer],
    colours: &[RGBColor],
) -> Result<(), String> {
    let e2s = |e: DrawingAreaErrorKind<_>| e.to_string();
    let (w, h) = area.dim_in_pixel();
    let (w, h) = (w as i32, h as i32);

    // Legend below the plot, so it never hides a set.
    let legend_style = text_font(LEGEND_FONT);
    let texts: Vec<String> = layers.iter().map(legend_text).collect();
    let mut widths = Vec::with_capacity(texts.len());
    for t in &texts {
        widths.push(area.estimate_text_size(t, &legend_style).map_err(e2s)?.0 as i32);
    }
    let avail = w - 2 * LEGEND_PAD - 20;
    let (places, rows) = legend_layout(&widths, avail);
    let legend_h = if rows == 0 {
        0
    } else {
        rows * LEGEND_ROW_H + 2 * LEGEND_PAD
    };
    let (plot_area, legend_area) = area.split_vertically(h - legend_h);

    let mut chart = chart(area, &plot_area, text, layers)?;
    draw_layers(&mut chart, layers, colours)?;

    if rows > 0 {
        let legend = LegendRows {
            texts: &texts,
            widths: &widths,
            places: &places,
            rows,
        };
        draw_legend(&legend_area, layers, colours, &legend, w)?;
    }
    Ok(())
}

/// The axes of `plot_area` covering the layers, their ticks spaced by the
/// widest tick label (measured on `area`), the grid drawn.
fn chart<'a, 'b>(
    area: &Area<'b>,
    plot_area: &'a Area<'b>,
    text: &PanelText<'_>,
    layers: &[Layer],
) -> Result<Chart<'a, 'b>, String> {
    let e2s = |e: DrawingAreaErrorKind<_>| e.to_string();
    let w = area.dim_in_pixel().0 as i32;
    let (xr, yr) = axis_ranges(layers);
    let (xf, yf) = (TickFormat::for_range(&xr), TickFormat::for_range(&yr));
    // Widest tick label of each axis (an unrounded value has the most digits).
    let tick_style = text_font(15);
    let widest = |f: TickFormat, r: &Range<f64>| -> Result<i32, String> {
        let mut m = 0;
        for v in [
            r.start,
            r.end,
            0.5 * (r.start + r.end),
            r.start + 0.37 * (r.end - r.start),
        ] {
            m = m.max(
                area.estimate_text_size(&f.format(v), &tick_style)
                    .map_err(e2s)?
                    .0 as i32,
            );
        }
        Ok(m)
    };
    let (xw, yw) = (widest(xf, &xr)?, widest(xf, &yr)?);
    let yw = yw.max(widest(yf, &yr)?);
    let y_area = yw.max(24) + 18 + if text.y_label.is_empty() { 0 } else { 30 };
    let x_ticks = ((w - y_area - 60) / (xw + 36)).clamp(3, 9) as usize;
    let mut builder = ChartBuilder::on(plot_area);
    builder
        .margin_top(10)
        .margin_left(14)
        .margin_right(28)
        .margin_bottom(4)
        .x_label_area_size(if text.x_label.is_empty() { 34 } else { 56 })
        .y_label_area_size(y_area as u32);
    if !text.title.is_empty() {
        builder.caption(text.title, title_font(24));
    }
    let mut chart = builder.build_cartesian_2d(xr, yr).map_err(e2s)?;

    let fmt_x = move |v: &f64| xf.format(*v);
    let fmt_y = move |v: &f64| yf.format(*v);
    let mut mesh = chart.configure_mesh();
    mesh.label_style(text_font(15))
        .axis_desc_style(text_font(20))
        .bold_line_style(RGBColor(214, 214, 214))
        .light_line_style(RGBColor(242, 242, 242))
        .max_light_lines(1)
        .axis_style(RGBColor(90, 90, 90))
        .x_labels(x_ticks)
        .y_labels(9)
        .x_label_formatter(&fmt_x)
        .y_label_formatter(&fmt_y);
    if !text.x_label.is_empty() {
        mesh.x_desc(text.x_label);
    }
    if !text.y_label.is_empty() {
        mesh.y_desc(text.y_label);
    }
    mesh.draw().map_err(e2s)?;
    Ok(chart)
}

/// Each layer as its glyph (point, segment, outline or filled polygon), the
/// first at the back.
fn draw_layers(
    chart: &mut Chart<'_, '_>,
    layers: &[Layer],
    colours: &[RGBColor],
) -> Result<(), String> {
    let e2s = |e: DrawingAreaErrorKind<_>| e.to_string();
    for (layer, &c) in layers.iter().zip(colours) {
        let pts: Vec<(f64, f64)> = layer.vertices.iter().map(|v| (v[0], v[1])).collect();
        match glyph_of(layer) {
            Glyph::Empty => {}
            Glyph::Point => {
                chart
                    .draw_series([
                        Circle::new(pts[0], 6, c.filled()),
                        Circle::new(pts[0], 6, BLACK.stroke_width(1)),
                    ])
                    .map_err(e2s)?;
            }
            Glyph::Segment => {
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        pts.clone(),
                        c.stroke_width(3),
                    )))
                    .map_err(e2s)?;
                chart
                    .draw_series(pts.iter().map(|&p| Circle::new(p, 4, c.filled())))
                    .map_err(e2s)?;
            }
            g @ (Glyph::Outline | Glyph::Filled) => {
                if matches!(g, Glyph::Filled) {
                    chart
                        .draw_series(std::iter::once(Polygon::new(
                            pts.clone(),
                            c.mix(FILL_ALPHA).filled(),
                        )))
                        .map_err(e2s)?;
                }
                let mut ring = pts.clone();
                ring.push(pts[0]);
                chart
                    .draw_series(std::iter::once(PathElement::new(ring, c.stroke_width(2))))
                    .map_err(e2s)?;
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests;
