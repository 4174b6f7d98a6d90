//! The colour bar beside a colour-coded chart (the cascade's amplitude
//! steps, the contour map's washed-out levels): the bar filled bottom up,
//! its frame, its ticks and labels, and the rotated description of what the
//! colour stands for. plotters has colour maps but no colour bar.

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, VPos};

use crate::canvas::{Canvas, DrawResult};
use crate::place::Rect;
use crate::theme::{AXIS_PX, TICK_PX, stroke, u, ui};

/// Width of the bar, in figure pixels.
const BAR_W: f64 = 22.0;

/// How the bar is filled, from its bottom (t = 0) to its top (t = 1).
pub(crate) enum Fill<'f> {
    /// `n` equal steps, step `k` (from the bottom) in `colour(k)`.
    Steps(usize, &'f dyn Fn(usize) -> RGBColor),
    /// One colour per canvas pixel row, for `t` of the row.
    Continuous(&'f dyn Fn(f64) -> RGBColor),
}

/// A colour bar right of a plot area.
pub(crate) struct ColourBar<'b> {
    /// Space between the plot area and the bar, in figure pixels.
    pub gap: f64,
    pub fill: Fill<'b>,
    /// Ticks as `t` in 0..=1 (bottom to top) and their labels.
    pub ticks: &'b [(f64, String)],
    /// Ticks are isoline levels: each is a line across the bar, and where
    /// they crowd only those with room are labelled, from the bottom up.
    /// Otherwise every tick is labelled.
    pub levels: bool,
    /// What the colour stands for, written upright beside the labels.
    pub label: &'b str,
    /// Canvas width of the widest tick label, which places `label`.
    pub text_w: f64,
}

impl ColourBar<'_> {
    /// Canvas pixels the bar, its labels and its description need right of
    /// the plot area.
    pub(crate) fn margin<DB: DrawingBackend>(
        canvas: &Canvas<'_, DB>,
        gap: f64,
        text_w: f64,
        label: &str,
    ) -> f64 {
        let label_h = if label.is_empty() {
            0.0
        } else {
            canvas.text_size(label, AXIS_PX).1
        };
        u(gap + BAR_W + 8.0 + 14.0 + 12.0) + text_w + label_h
    }

    pub(crate) fn draw<DB: DrawingBackend>(
        &self,
        canvas: &Canvas<'_, DB>,
        area: &Rect,
    ) -> DrawResult<DB> {
        let x0 = (area.x1 + u(self.gap)).round() as i32;
        let x1 = x0 + ui(BAR_W);
        let (top, bottom) = (area.y0.round() as i32, area.y1.round() as i32 - 1);
        let height = (bottom - top).max(1) as f64;
        match self.fill {
            Fill::Steps(n, colour) => {
                for k in 0..n {
                    let ya = bottom as f64 - (k + 1) as f64 / n as f64 * height;
                    let yb = bottom as f64 - k as f64 / n as f64 * height;
                    canvas.root.draw(&Rectangle::new(
                        [(x0, ya.round() as i32), (x1, yb.round() as i32 + 1)],
                        colour(k).filled(),
                    ))?;
                }
            }
            Fill::Continuous(colour) => {
                for py in top..=bottom {
                    let c = colour((bottom - py) as f64 / height);
                    canvas
                        .root
                        .draw(&Rectangle::new([(x0, py), (x1, py + 1)], c.filled()))?;
                }
            }
        }
        let thin = BLACK.stroke_width(stroke(1.0));
        let (fx0, fx1) = (x0 as f64, x1 as f64);
        let (ftop, fbottom) = (top as f64, bottom as f64);
        canvas.path(
            &[
                (fx0, ftop),
                (fx1, ftop),
                (fx1, fbottom),
                (fx0, fbottom),
                (fx0, ftop),
            ],
            thin,
        )?;
        let text_h = canvas.text_size("0", TICK_PX).1;
        let mut last_y = f64::INFINITY;
        for (t, text) in self.ticks {
            let y = fbottom - t * height;
            if self.levels {
                canvas.path(&[(fx0, y), (fx1, y)], thin)?;
                if last_y - y < text_h + u(3.0) {
                    continue;
                }
                last_y = y;
            }
            canvas.path(&[(fx1, y), (fx1 + u(5.0), y)], thin)?;
            canvas.label(text, (fx1 + u(8.0), y), TICK_PX, HPos::Left, VPos::Center)?;
        }
        if !self.label.is_empty() {
            let h = canvas.text_size(self.label, AXIS_PX).1;
            let cx = fx1 + u(8.0) + self.text_w + u(14.0) + h / 2.0;
            canvas.text(
                self.label,
                (cx, (top + bottom) as f64 / 2.0),
                canvas
                    .text_style(AXIS_PX, HPos::Center, VPos::Center)
                    .transform(FontTransform::Rotate270),
            )?;
        }
        Ok(())
    }
}
