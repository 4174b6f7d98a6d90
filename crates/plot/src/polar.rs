//! Polar plot of a vector against speed (the 2X vector of a run-up): the
//! curve traced by amplitude and phase lag, rings of constant amplitude,
//! spokes every 30 degrees of phase lag, chosen points labelled with their
//! speed, and the peak marked. Phase lag is drawn clockwise from 0 degrees
//! at the right: a vector `A e^{-i lag}` sits at (Re, Im) of the complex
//! plane, so for a shaft turning counter-clockwise (the forward direction)
//! lag grows against the rotation, as on a machinery polar plot.

use std::path::Path;

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, VPos};

use crate::PlotError;
use crate::axis::{format_fixed, nice_step};
use crate::canvas::{Canvas, DrawResult, Figure, write};
use crate::legend::{Glyph, LegendEntry, Shape};
use crate::panel::{polyline, title, title_height};
use crate::place::{Occupancy, Rect, cheapest};
use crate::theme::{GREY, LINE_W, NOTE_PX, TICK_PX, series_colour, stroke, u};

#[derive(Clone, Debug, Default, PartialEq)]
pub struct PolarChart {
    pub title: String,
    /// Lines under the legend (conventions, data source); may be empty.
    pub notes: Vec<String>,
    /// Unit of the amplitudes, shown on the rings ("µrad").
    pub unit: String,
    /// (speed [Hz], amplitude [unit], phase lag [deg]) in speed order.
    pub points: Vec<(f64, f64, f64)>,
    /// Legend label of the curve.
    pub label: String,
    /// Points to label with their speed, most important first; those that
    /// would cover other labels are left out.
    pub labelled: Vec<usize>,
    /// The point to mark as the peak, and its legend label.
    pub peak: Option<usize>,
    pub peak_label: String,
}

/// Draw `chart` to `path` (`.png` or `.svg`).
pub fn polar_chart(path: &Path, chart: &PolarChart) -> Result<(), PlotError> {
    write(path, || Prepared::new(chart))
}

struct Prepared<'c> {
    chart: &'c PolarChart,
    /// Ring spacing and outer ring [unit].
    step: f64,
    outer: f64,
}

impl<'c> Prepared<'c> {
    fn new(chart: &'c PolarChart) -> Result<Self, PlotError> {
        let max = chart
            .points
            .iter()
            .filter(|p| p.1.is_finite() && p.2.is_finite())
            .map(|p| p.1.abs())
            .fold(f64::NAN, f64::max);
        if !max.is_finite() {
            return Err(PlotError::Empty(
                "no polar point has a finite amplitude and phase".into(),
            ));
        }
        let max = if max > 0.0 { max } else { 1.0 };
        let step = nice_step(max, 4);
        let outer = (max / step - 1e-9).ceil().max(1.0) * step;
        Ok(Prepared { chart, step, outer })
    }
}

impl Figure for Prepared<'_> {
    fn draw<DB: DrawingBackend>(&self, canvas: &Canvas<'_, DB>) -> DrawResult<DB> {
        let (w, h) = canvas.root.dim_in_pixel();
        let (w, h) = (w as f64, h as f64);
        let title_h = title_height(canvas, &self.chart.title);
        let spoke_text = canvas.text_size("330°", TICK_PX);
        let pad = spoke_text.0 + u(16.0);
        let radius = (0.5 * (h - title_h - u(20.0)) - pad).min(0.5 * (0.68 * w) - pad);
        let (cx, cy) = (u(30.0) + pad + radius, title_h + u(10.0) + pad + radius);
        let s = radius / self.outer;
        let at = |amp: f64, lag: f64| {
            let a = lag.to_radians();
            (cx + amp * s * a.cos(), cy + amp * s * a.sin())
        };
        let plot_box = Rect::centred(cx, cy, 2.0 * radius, 2.0 * radius);
        title(canvas, &self.chart.title, &Rect::at(0.0, 0.0, w, h), 0.0)?;

        // Rings and spokes.
        let grid = RGBColor(215, 215, 215);
        let mut r = self.step;
        while r <= self.outer * (1.0 + 1e-9) {
            let ring: Vec<(f64, f64)> = (0..=360).map(|d| at(r, d as f64)).collect();
            let colour = if (r - self.outer).abs() < 1e-9 * self.outer {
                BLACK
            } else {
                grid
            };
            canvas.path(&ring, colour.stroke_width(stroke(1.0)))?;
            r += self.step;
        }
        for k in 0..12 {
            let lag = 30.0 * k as f64;
            canvas.path(
                &[at(0.0, lag), at(self.outer, lag)],
                grid.stroke_width(stroke(1.0)),
            )?;
            let (tx, ty) = at(self.outer, lag);
            let d = u(8.0) + 0.5 * spoke_text.0;
            let a = lag.to_radians();
            canvas.label(
                &format!("{}°", lag as i32),
                (tx + d * a.cos(), ty + d * a.sin()),
                TICK_PX,
                HPos::Center,
                VPos::Center,
            )?;
        }

        // The curve, with occupancy for the labels.
        let colour = series_colour(1);
        let pts: Vec<(f64, f64)> = self
            .chart
            .points
            .iter()
            .map(|p| {
                if p.1.is_finite() && p.2.is_finite() {
                    at(p.1, p.2)
                } else {
                    (f64::NAN, f64::NAN)
                }
            })
            .collect();
        let mut occ = Occupancy::default();
        for run in pts.split(|p| !p.0.is_finite()) {
            if run.is_empty() {
                continue;
            }
            polyline(
                canvas,
                run,
                &plot_box.inflate(u(4.0)),
                colour,
                LINE_W,
                false,
            )?;
            occ.add_path(run, 1.0);
            if run.len() == 1 {
                canvas.marker(run[0], Shape::Circle, colour, 3.0)?;
            }
        }

        // Ring labels along the spoke (of eight) that crosses least data.
        let ring_dir = (0..8)
            .map(|k| 22.5 + 45.0 * k as f64)
            .min_by(|a, b| {
                let cost = |lag: f64| {
                    let p = at(0.75 * self.outer, lag);
                    occ.cost(&Rect::centred(p.0, p.1, 0.5 * radius, 0.5 * radius))
                };
                cost(*a).total_cmp(&cost(*b))
            })
            .unwrap_or(22.5);
        let mut r = self.step;
        while r <= self.outer * (1.0 + 1e-9) {
            let text = ring_label(r, self.step);
            let p = at(r, ring_dir);
            let (tw, th) = canvas.text_size(&text, TICK_PX);
            let bx = Rect::centred(p.0, p.1, tw + u(6.0), th + u(2.0));
            canvas.root.draw(&Rectangle::new(
                [(bx.x0 as i32, bx.y0 as i32), (bx.x1 as i32, bx.y1 as i32)],
                WHITE.mix(0.85).filled(),
            ))?;
            canvas.text(
                &text,
                p,
                canvas
                    .text_style(TICK_PX, HPos::Center, VPos::Center)
                    .color(&GREY),
            )?;
            occ.add_box(bx);
            r += self.step;
        }

        // The peak, then the speed labels around their points.
        let mut taken = Occupancy::default();
        let peak = self
            .chart
            .peak
            .and_then(|i| pts.get(i).copied())
            .filter(|p| p.0.is_finite());
        if let Some(p) = peak {
            taken.add_box(Rect::centred(p.0, p.1, u(20.0), u(20.0)));
        }
        let mut marked = Vec::new();
        for &i in &self.chart.labelled {
            let (Some(&p), Some(&(speed, _, _))) = (pts.get(i), self.chart.points.get(i)) else {
                continue;
            };
            if !p.0.is_finite() {
                continue;
            }
            let text = format!("{speed:.2} Hz");
            let (tw, th) = canvas.text_size(&text, NOTE_PX);
            let d = u(9.0);
            let cands = [
                Rect::at(p.0 + d, p.1 - th - d * 0.5, tw, th),
                Rect::at(p.0 - d - tw, p.1 - th - d * 0.5, tw, th),
                Rect::at(p.0 + d, p.1 + d * 0.5, tw, th),
                Rect::at(p.0 - d - tw, p.1 + d * 0.5, tw, th),
                Rect::at(p.0 + d, p.1 - th / 2.0, tw, th),
                Rect::at(p.0 - d - tw, p.1 - th / 2.0, tw, th),
            ];
            let dot = Rect::centred(p.0, p.1, u(10.0), u(10.0));
            if taken.cost(&dot) > 0.0 {
                continue;
            }
            let best = cheapest(&cands, &plot_box.inflate(pad), |r| {
                taken.cost(&r.inflate(u(3.0))) + occ.cost(&r.inflate(u(1.0)))
            });
            if let Some((i, c)) = best
                && c < 1000.0
            {
                taken.add_box(cands[i]);
                taken.add_box(dot);
                marked.push((p, text, cands[i]));
            }
        }
        for (p, text, r) in &marked {
            canvas.marker(*p, Shape::Circle, BLACK, 3.0)?;
            canvas.note(text, r, &BLACK)?;
        }
        if let Some(p) = peak {
            canvas.marker(p, Shape::Diamond, RGBColor(214, 39, 40), 6.0)?;
        }

        // Legend and notes to the right of the circle.
        let mut entries = vec![LegendEntry {
            label: self.chart.label.clone(),
            glyph: Glyph::Line {
                colour,
                dashed: false,
            },
        }];
        if !marked.is_empty() {
            entries.push(LegendEntry {
                label: "shaft speed at the point".into(),
                glyph: Glyph::Marker {
                    shape: Shape::Circle,
                    colour: BLACK,
                    size: 3.0,
                },
            });
        }
        if peak.is_some() {
            entries.push(LegendEntry {
                label: self.chart.peak_label.clone(),
                glyph: Glyph::Marker {
                    shape: Shape::Diamond,
                    colour: RGBColor(214, 39, 40),
                    size: 6.0,
                },
            });
        }
        let (lw, lh) = canvas.legend_size(&entries);
        let x0 = (cx + radius + pad + u(10.0)).min(w - lw - u(10.0));
        let legend = Rect::at(x0, title_h + u(20.0), lw, lh);
        canvas.legend(&entries, &legend)?;
        let mut y = legend.y1 + u(18.0);
        let amp_text = format!("rings: amplitude [{}]", self.chart.unit);
        for line in
            std::iter::once(amp_text.as_str()).chain(self.chart.notes.iter().map(String::as_str))
        {
            canvas.text(
                line,
                (x0, y),
                canvas
                    .text_style(NOTE_PX, HPos::Left, VPos::Top)
                    .color(&GREY),
            )?;
            y += canvas.text_size(line, NOTE_PX).1 + u(6.0);
        }
        Ok(())
    }
}

/// A ring's amplitude with as many decimals as the ring step needs.
fn ring_label(v: f64, step: f64) -> String {
    let decimals = (0..6)
        .find(|&d| {
            let m = step * 10f64.powi(d);
            (m - m.round()).abs() < 1e-6 * m
        })
        .unwrap_or(6) as usize;
    format_fixed(v, decimals)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testutil::{assert_writes, temp_dir};

    fn chart() -> PolarChart {
        // A single-mode resonance: a circle through the origin.
        let points: Vec<(f64, f64, f64)> = (0..=400)
            .map(|k| {
                let f = 50.0 + 0.02 * k as f64;
                let r = f / 54.0;
                let h = num_complex::Complex::new(1.0 - r * r, 0.02 * r).inv() * 60.0;
                (f, h.norm(), (-h.arg().to_degrees()).rem_euclid(360.0))
            })
            .collect();
        let peak = (0..points.len()).max_by(|&a, &b| points[a].1.total_cmp(&points[b].1));
        PolarChart {
            title: "2X polar plot: test.mcap".into(),
            notes: vec![
                "phase lag clockwise from 0° at the right".into(),
                "forward whirl part".into(),
            ],
            unit: "µrad".into(),
            label: "2X, forward whirl".into(),
            labelled: (0..points.len()).step_by(25).collect(),
            points,
            peak,
            peak_label: "2X peak 54.00 Hz".into(),
        }
    }

    #[test]
    fn renders_png_and_svg() {
        let dir = temp_dir("polar");
        assert_writes(dir.path(), "polar", |p| polar_chart(p, &chart()));
        assert!(matches!(
            polar_chart(&dir.path().join("e.png"), &PolarChart::default()),
            Err(PlotError::Empty(_))
        ));
        assert_eq!(ring_label(1500.0, 500.0), "1500");
        assert_eq!(ring_label(0.5, 0.25), "0.50");
        assert_eq!(ring_label(20.0, 20.0), "20");
    }
}
