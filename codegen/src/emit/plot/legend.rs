//! The legend below a panel: entries flowing left to right and wrapping, each
//! a glyph of its layer and its label.

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::font::text_font;
use super::{glyph_of, Area, Glyph, Layer, FILL_ALPHA};

pub(super) fn legend_text(layer: &Layer) -> String {
    if layer.vertices.is_empty() {
        format!("{} (empty)", layer.label)
    } else {
        layer.label.clone()
    }
}

pub(super) const LEGEND_FONT: u32 = 17;
pub(super) const LEGEND_ROW_H: i32 = 26;
pub(super) const LEGEND_PAD: i32 = 12;
const LEGEND_GLYPH_W: i32 = 28;
const LEGEND_GLYPH_GAP: i32 = 8;
const LEGEND_ENTRY_GAP: i32 = 28;

/// Positions (x, row) of each legend entry, flowing left to right and wrapping.
pub(super) fn legend_layout(widths: &[i32], avail: i32) -> (Vec<(i32, i32)>, i32) {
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

/// A laid-out legend: entry texts, their pixel widths and (x, row) places.
pub(super) struct LegendRows<'a> {
    pub(super) texts: &'a [String],
    pub(super) widths: &'a [i32],
    pub(super) places: &'a [(i32, i32)],
    pub(super) rows: i32,
}

pub(super) fn draw_legend(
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
