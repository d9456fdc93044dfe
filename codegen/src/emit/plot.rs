//! PNG plots of 2-D sets (polygons, segments, points) with `plotters`.
//!
//! Text is rendered with `ab_glyph` from a TrueType file found on disk at run
//! time (see [`FONT_CANDIDATES`]), so no fontconfig/freetype is needed. The
//! output depends only on the input and the font file: the same call gives
//! byte-identical PNGs.

use std::ops::Range;
use std::path::Path;
use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::{register_font, FontFamily};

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

/// Environment variable that, when set, names the TrueType font to use first.
pub const FONT_ENV: &str = "DSWMPC_PLOT_FONT";
/// Font files tried in order (after [`FONT_ENV`]).
pub const FONT_CANDIDATES: &[&str] = &[
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf", // Debian/Ubuntu: fonts-dejavu-core
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",          // Fedora (older), Alpine
    "/usr/share/fonts/dejavu-sans-fonts/DejaVuSans.ttf", // Fedora
    "/usr/share/fonts/TTF/DejaVuSans.ttf",             // Arch
    "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
];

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

const SANS: FontFamily<'static> = FontFamily::SansSerif;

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
    draw_panel(&root, title, x_label, y_label, layers, &colours).map_err(|e| draw_err(path, e))?;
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
        draw_panel(cell, name, "", "", layers, colours).map_err(|e| draw_err(path, e))?;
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

/// Find a TrueType font and register it (once per process) as "sans-serif"
/// (also used by the simulator's plots).
pub fn ensure_font() -> Result<(), String> {
    static FONT: OnceLock<Result<(), String>> = OnceLock::new();
    FONT.get_or_init(load_font).clone()
}

fn load_font() -> Result<(), String> {
    let mut tried: Vec<String> = Vec::new();
    if let Some(p) = std::env::var_os(FONT_ENV).filter(|p| !p.is_empty()) {
        tried.push(p.to_string_lossy().into_owned());
    }
    tried.extend(FONT_CANDIDATES.iter().map(|s| s.to_string()));
    load_font_from(&tried)
}

/// Font files read for the plots, kept for the life of the process in
/// statics: plotters keeps `&'static` font data. One slot per file read (the
/// candidates tried, then a bold face); the fonts are loaded once per process.
const FONT_SLOTS: usize = 16;
static FONT_DATA: [OnceLock<Vec<u8>>; FONT_SLOTS] = [const { OnceLock::new() }; FONT_SLOTS];

/// The bytes of `path` in the next free slot of [`FONT_DATA`]; None if it
/// cannot be read or every slot is taken.
fn keep_font_file(path: &str) -> Option<&'static [u8]> {
    let bytes = std::fs::read(path).ok()?;
    let slot = FONT_DATA.iter().find(|s| s.get().is_none())?;
    Some(slot.get_or_init(|| bytes).as_slice())
}

/// Register the first readable, parseable font of `tried`.
fn load_font_from(tried: &[String]) -> Result<(), String> {
    for candidate in tried {
        let Some(bytes) = keep_font_file(candidate) else {
            continue;
        };
        if register_font(SANS.as_str(), FontStyle::Normal, bytes).is_err() {
            continue;
        }
        // Bold for titles if a sibling "-Bold" file exists; otherwise the
        // regular face is used for bold too (plotters falls back to Normal).
        if let Some(b) = bold_sibling(candidate).and_then(|p| keep_font_file(&p)) {
            let _ = register_font(SANS.as_str(), FontStyle::Bold, b);
        }
        return Ok(());
    }
    Err(format!(
        "no usable TrueType font for plots; tried: {} \
         (install the Debian package fonts-dejavu-core, or set {FONT_ENV} to a .ttf file)",
        tried.join(", ")
    ))
}

fn bold_sibling(path: &str) -> Option<String> {
    if let Some(stem) = path.strip_suffix("-Regular.ttf") {
        Some(format!("{stem}-Bold.ttf"))
    } else {
        path.strip_suffix(".ttf")
            .map(|stem| format!("{stem}-Bold.ttf"))
    }
}

/// Bold sans-serif text (after [`ensure_font`]).
pub fn title_font(size: u32) -> TextStyle<'static> {
    (SANS, size, FontStyle::Bold).into_font().color(&BLACK)
}

/// Regular sans-serif text (after [`ensure_font`]).
pub fn text_font(size: u32) -> TextStyle<'static> {
    (SANS, size).into_font().color(&BLACK)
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

fn legend_text(layer: &Layer) -> String {
    if layer.vertices.is_empty() {
        format!("{} (empty)", layer.label)
    } else {
        layer.label.clone()
    }
}

const LEGEND_FONT: u32 = 17;
const LEGEND_ROW_H: i32 = 26;
const LEGEND_PAD: i32 = 12;
const LEGEND_GLYPH_W: i32 = 28;
const LEGEND_GLYPH_GAP: i32 = 8;
const LEGEND_ENTRY_GAP: i32 = 28;

/// Positions (x, row) of each legend entry, flowing left to right and wrapping.
fn legend_layout(widths: &[i32], avail: i32) -> (Vec<(i32, i32)>, i32) {
    let mut out = Vec::with_capacity(widths.len());
    let (mut x, mut row) = (0, 0);
    for &w in widths {
        let full = LEGEND_GLYPH_W + LEGEND_GLYPH_GAP + w;
        if x > 0 && x + full > avail {
            x = 0;
            row += 1;
        }
        out.push((x, row));
        x += full + LEGEND_ENTRY_GAP;
    }
    let rows = if widths.is_empty() { 0 } else { row + 1 };
    (out, rows)
}

type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;

fn draw_panel(
    area: &Area<'_>,
    title: &str,
    x_label: &str,
    y_label: &str,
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
    let y_area = yw.max(24) + 18 + if y_label.is_empty() { 0 } else { 30 };
    let x_ticks = ((w - y_area - 60) / (xw + 36)).clamp(3, 9) as usize;
    let mut builder = ChartBuilder::on(&plot_area);
    builder
        .margin_top(10)
        .margin_left(14)
        .margin_right(28)
        .margin_bottom(4)
        .x_label_area_size(if x_label.is_empty() { 34 } else { 56 })
        .y_label_area_size(y_area as u32);
    if !title.is_empty() {
        builder.caption(title, title_font(24));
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
    if !x_label.is_empty() {
        mesh.x_desc(x_label);
    }
    if !y_label.is_empty() {
        mesh.y_desc(y_label);
    }
    mesh.draw().map_err(e2s)?;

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

/// A laid-out legend: entry texts, their pixel widths and (x, row) places.
struct LegendRows<'a> {
    texts: &'a [String],
    widths: &'a [i32],
    places: &'a [(i32, i32)],
    rows: i32,
}

fn draw_legend(
    area: &Area<'_>,
    layers: &[Layer],
    colours: &[RGBColor],
    legend: &LegendRows<'_>,
    w: i32,
) -> Result<(), String> {
    let e2s = |e: DrawingAreaErrorKind<_>| e.to_string();
    let LegendRows {
        texts,
        widths,
        places,
        rows,
    } = *legend;
    // Centre each row horizontally.
    let mut row_w = vec![0i32; rows as usize];
    for (&(x, row), &tw) in places.iter().zip(widths) {
        row_w[row as usize] = x + LEGEND_GLYPH_W + LEGEND_GLYPH_GAP + tw;
    }
    let box_w = row_w.iter().copied().max().unwrap_or(0) + 2 * LEGEND_PAD;
    let box_x0 = ((w - box_w) / 2).max(2);
    let box_y0 = 4;
    let box_h = rows * LEGEND_ROW_H + 2 * LEGEND_PAD - 10;
    area.draw(&Rectangle::new(
        [(box_x0, box_y0), (box_x0 + box_w, box_y0 + box_h)],
        RGBColor(170, 170, 170).stroke_width(1),
    ))
    .map_err(e2s)?;

    let style = text_font(LEGEND_FONT).pos(Pos::new(HPos::Left, VPos::Center));
    for (((layer, text), &(x, row)), &c) in layers.iter().zip(texts).zip(places).zip(colours) {
        let row_x0 = (w - row_w[row as usize]) / 2;
        let gx = row_x0 + x;
        let cy = box_y0 + LEGEND_PAD - 5 + row * LEGEND_ROW_H + LEGEND_ROW_H / 2;
        let (gx0, gx1) = (gx, gx + LEGEND_GLYPH_W);
        let (gy0, gy1) = (cy - 7, cy + 7);
        match glyph_of(layer) {
            Glyph::Empty => {
                // A dashed hollow box: listed, but nothing drawn in the plot.
                let dashes = (0..4).flat_map(|k| {
                    let x = gx0 + k * 8;
                    [
                        PathElement::new(vec![(x, gy0), (x + 4, gy0)], c.stroke_width(1)),
                        PathElement::new(vec![(x, gy1), (x + 4, gy1)], c.stroke_width(1)),
                    ]
                });
                for d in dashes {
                    area.draw(&d).map_err(e2s)?;
                }
                for x in [gx0, gx1] {
                    for y in [gy0, gy0 + 8] {
                        area.draw(&PathElement::new(
                            vec![(x, y), (x, y + 6)],
                            c.stroke_width(1),
                        ))
                        .map_err(e2s)?;
                    }
                }
            }
            Glyph::Point => {
                area.draw(&Circle::new(((gx0 + gx1) / 2, cy), 6, c.filled()))
                    .map_err(e2s)?;
                area.draw(&Circle::new(
                    ((gx0 + gx1) / 2, cy),
                    6,
                    BLACK.stroke_width(1),
                ))
                .map_err(e2s)?;
            }
            Glyph::Segment => {
                area.draw(&PathElement::new(
                    vec![(gx0, cy), (gx1, cy)],
                    c.stroke_width(3),
                ))
                .map_err(e2s)?;
            }
            Glyph::Outline => {
                area.draw(&Rectangle::new([(gx0, gy0), (gx1, gy1)], c.stroke_width(2)))
                    .map_err(e2s)?;
            }
            Glyph::Filled => {
                area.draw(&Rectangle::new(
                    [(gx0, gy0), (gx1, gy1)],
                    c.mix(FILL_ALPHA).filled(),
                ))
                .map_err(e2s)?;
                area.draw(&Rectangle::new([(gx0, gy0), (gx1, gy1)], c.stroke_width(2)))
                    .map_err(e2s)?;
            }
        }
        area.draw(&Text::new(
            text.clone(),
            (gx1 + LEGEND_GLYPH_GAP, cy),
            style.clone(),
        ))
        .map_err(e2s)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    fn tmp(name: &str) -> PathBuf {
        std::env::temp_dir().join(format!("dswmpc_plot_{}_{name}.png", std::process::id()))
    }

    fn sample_layers() -> Vec<Layer> {
        vec![
            Layer {
                label: "box X".into(),
                vertices: vec![[-2.0, -1.0], [2.0, -1.0], [2.0, 1.0], [-2.0, 1.0]],
                filled: true,
            },
            Layer {
                label: "triangle".into(),
                vertices: vec![[-1.0, -0.5], [1.5, -0.2], [0.0, 0.9]],
                filled: true,
            },
            Layer {
                label: "outline".into(),
                vertices: vec![[-1.5, -0.8], [-0.5, -0.8], [-0.5, 0.2], [-1.5, 0.2]],
                filled: false,
            },
            Layer {
                label: "segment".into(),
                vertices: vec![[-1.8, 0.6], [1.2, -0.9]],
                filled: false,
            },
            Layer {
                label: "x0".into(),
                vertices: vec![[1.6, 0.7]],
                filled: false,
            },
            Layer {
                label: "terminal set".into(),
                vertices: vec![],
                filled: true,
            },
        ]
    }

    fn png_ok(path: &Path) -> Vec<u8> {
        let bytes = std::fs::read(path).expect("png written");
        assert!(bytes.len() > 5_000, "png too small: {} bytes", bytes.len());
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
        bytes
    }

    #[test]
    fn plot_sets_writes_deterministic_png() {
        let layers = sample_layers();
        let (a, b) = (tmp("sets_a"), tmp("sets_b"));
        plot_sets(&a, "Sets", "x1", "x2", &layers).unwrap();
        plot_sets(&b, "Sets", "x1", "x2", &layers).unwrap();
        let (ba, bb) = (png_ok(&a), png_ok(&b));
        assert!(ba == bb, "same input gave different bytes");
        assert_eq!(png_size(&ba), (PANEL_W, PANEL_H));
        // A different input gives a different picture.
        plot_sets(&b, "Sets", "x1", "x2", &layers[..2]).unwrap();
        assert!(png_ok(&b) != ba);
        let _ = std::fs::remove_file(&a);
        let _ = std::fs::remove_file(&b);
    }

    /// Width and height from the PNG header.
    fn png_size(bytes: &[u8]) -> (u32, u32) {
        let be =
            |i: usize| u32::from_be_bytes([bytes[i], bytes[i + 1], bytes[i + 2], bytes[i + 3]]);
        (be(16), be(20))
    }

    #[test]
    fn plot_panels_writes_deterministic_png() {
        let layers = sample_layers();
        let panels = vec![
            ("all".to_string(), layers.clone()),
            ("only an empty layer".to_string(), layers[5..].to_vec()),
        ];
        let (a, b) = (tmp("panels_a"), tmp("panels_b"));
        // cols larger than the number of panels is reduced to it.
        plot_panels(&a, "Panels", 5, &panels).unwrap();
        plot_panels(&b, "Panels", 5, &panels).unwrap();
        let (ba, bb) = (png_ok(&a), png_ok(&b));
        assert!(ba == bb, "same input gave different bytes");
        assert_eq!(png_size(&ba), (2 * PANEL_W, PANEL_H + FIGURE_TITLE_H));
        let _ = std::fs::remove_file(&a);
        let _ = std::fs::remove_file(&b);
    }

    #[test]
    fn bad_inputs_are_errors() {
        let p = tmp("bad");
        assert!(plot_panels(&p, "t", 0, &[("a".into(), vec![])]).is_err());
        assert!(plot_panels(&p, "t", 2, &[]).is_err());
        let nan = [Layer {
            label: "nan".into(),
            vertices: vec![[f64::NAN, 0.0]],
            filled: true,
        }];
        assert!(plot_sets(&p, "t", "x", "y", &nan).is_err());
        let svg = std::env::temp_dir().join("dswmpc_plot_bad.svg");
        assert!(plot_sets(&svg, "t", "x", "y", &[]).is_err());
        assert!(!p.exists());
    }

    #[test]
    fn missing_font_error_names_paths_and_package() {
        let tried = vec![
            "/nonexistent/a.ttf".to_string(),
            "/nonexistent/b.ttf".to_string(),
        ];
        let e = load_font_from(&tried).unwrap_err();
        assert!(e.contains("/nonexistent/a.ttf, /nonexistent/b.ttf"), "{e}");
        assert!(e.contains("fonts-dejavu-core"), "{e}");
    }

    #[test]
    fn ranges_cover_with_margin() {
        let (x, y) = axis_ranges(&sample_layers());
        assert!((x.start + 2.2).abs() < 1e-12 && (x.end - 2.2).abs() < 1e-12);
        assert!((y.start + 1.1).abs() < 1e-12 && (y.end - 1.1).abs() < 1e-12);
        // A single point away from the origin gets a finite, non-empty range.
        let (x, y) = axis_ranges(&[Layer {
            label: "p".into(),
            vertices: vec![[3.0, 0.0]],
            filled: false,
        }]);
        assert!(x.start < 3.0 && x.end > 3.0 && y.start < 0.0 && y.end > 0.0);
        assert_eq!(axis_ranges(&[]), (-1.0..1.0, -1.0..1.0));
    }

    #[test]
    fn tick_labels_distinguish_ticks() {
        let f = TickFormat::for_range(&(-4.4..4.4));
        assert_eq!(
            (f.format(-4.0), f.format(2.5), f.format(0.0)),
            ("-4".into(), "2.5".into(), "0".into())
        );
        let f = TickFormat::for_range(&(-0.0012..0.0021));
        assert_eq!(
            (f.format(0.0015), f.format(-0.0005)),
            ("0.0015".into(), "-0.0005".into())
        );
        let f = TickFormat::for_range(&(4.9999987..5.0000013));
        assert_ne!(f.format(5.0000005), f.format(5.000001));
        let f = TickFormat::for_range(&(-1.2e-6..2.2e-6));
        assert_eq!(
            (f.format(1.5e-6), f.format(-1e-6)),
            ("1.5e-6".into(), "-1e-6".into())
        );
        assert_eq!(f.format(-1e-22), "0");
        let f = TickFormat::for_range(&(1.1e7..3.4e7));
        assert_eq!(f.format(2.5e7), "2.5e7");
    }

    #[test]
    fn legend_wraps() {
        let (places, rows) = legend_layout(&[300, 300, 300], 800);
        assert_eq!(rows, 2);
        assert_eq!(places[0], (0, 0));
        assert_eq!(places[2], (0, 1));
    }
}
