//! Plumbing shared by the vibration charts (Bode, polar, orbit, cascade and
//! full spectrum): a coordinate with arbitrary tick positions and labels
//! (degrees in steps of 90, decades, or an [`Axis`]'s own), a framed panel
//! that can sit above another one sharing its x axis (tick labels hidden,
//! y label areas of equal width so the plot areas line up), the float pixel
//! map of a panel, clipping of polylines to the plot area, and a full
//! strength viridis colour map for colour-coded amplitudes.

use std::ops::Range;

use plotters::coord::Shift;
use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, VPos};

use super::style::{
    self, AXIS_PX, Axis, Canvas, DrawResult, Format, Rect, TICK_PX, TITLE_PX, font, u, ui,
};

const GRID_MAJOR: RGBColor = RGBColor(222, 222, 222);
const GRID_MINOR: RGBColor = RGBColor(240, 240, 240);

/// Tick positions in plotted units with their labels.
#[derive(Clone, Debug)]
pub(crate) struct Ticks {
    pub lo: f64,
    pub hi: f64,
    pub major: Vec<f64>,
    pub minor: Vec<f64>,
    labels: Vec<String>,
    /// Whether plotted values are log10 of the data.
    pub log: bool,
}

impl Ticks {
    /// The ticks and labels of an [`Axis`].
    pub(crate) fn of(axis: &Axis) -> Ticks {
        Ticks {
            lo: axis.lo,
            hi: axis.hi,
            labels: axis.major.iter().map(|&v| axis.label(v)).collect(),
            major: axis.major.clone(),
            minor: axis.minor.clone(),
            log: axis.log,
        }
    }

    /// An angle axis over `lo..hi` degrees, labelled every 90 degrees with
    /// minor ticks every 30.
    pub(crate) fn degrees(lo: f64, hi: f64) -> Ticks {
        let major: Vec<f64> = multiples(lo, hi, 90.0);
        let minor = multiples(lo, hi, 30.0)
            .into_iter()
            .filter(|v| major.iter().all(|m| (m - v).abs() > 1e-6))
            .collect();
        Ticks {
            lo,
            hi,
            labels: major.iter().map(|v| style::format_fixed(*v, 0)).collect(),
            major,
            minor,
            log: false,
        }
    }

    pub(crate) fn label(&self, v: f64) -> String {
        let tol = 1e-6 * (self.hi - self.lo).abs();
        self.major
            .iter()
            .position(|m| (m - v).abs() <= tol)
            .map(|i| self.labels[i].clone())
            .unwrap_or_default()
    }

    /// Data value to plotted units; `None` if the axis cannot show it.
    pub(crate) fn to_plot(&self, v: f64) -> Option<f64> {
        if !v.is_finite() {
            None
        } else if self.log {
            (v > 0.0).then(|| v.log10())
        } else {
            Some(v)
        }
    }

    pub(crate) fn max_label_width<DB: DrawingBackend>(&self, canvas: &Canvas<'_, DB>) -> f64 {
        self.labels
            .iter()
            .map(|l| canvas.text_size(l, TICK_PX).0)
            .fold(0.0, f64::max)
    }
}

fn multiples(lo: f64, hi: f64, step: f64) -> Vec<f64> {
    let first = (lo / step - 1e-9).ceil() as i64;
    let last = (hi / step + 1e-9).floor() as i64;
    (first..=last).map(|k| k as f64 * step).collect()
}

impl Ranged for Ticks {
    type FormatOption = DefaultFormatting;
    type ValueType = f64;

    fn map(&self, v: &f64, limit: (i32, i32)) -> i32 {
        let t = (v - self.lo) / (self.hi - self.lo);
        let px = limit.0 as f64 + t * (limit.1 - limit.0) as f64;
        px.clamp(-1e6, 1e6).round() as i32
    }

    fn key_points<H: KeyPointHint>(&self, hint: H) -> Vec<f64> {
        if hint.weight().allow_light_points() {
            self.minor.clone()
        } else {
            self.major.clone()
        }
    }

    fn range(&self) -> Range<f64> {
        self.lo..self.hi
    }
}

pub(crate) type PanelCoord = Cartesian2d<Ticks, Ticks>;

/// Canvas width of the y label area for ticks `y`: the widest tick label,
/// the axis description and gaps.
pub(crate) fn y_area<DB: DrawingBackend>(canvas: &Canvas<'_, DB>, y: &Ticks) -> f64 {
    y.max_label_width(canvas) + u(14.0 + AXIS_PX + 16.0)
}

/// Canvas height of the title line (nothing if there is no title).
pub(crate) fn title_height<DB: DrawingBackend>(canvas: &Canvas<'_, DB>, title: &str) -> f64 {
    if title.is_empty() {
        0.0
    } else {
        canvas.text_size(title, TITLE_PX).1 + u(16.0)
    }
}

/// One framed chart in a drawing area.
pub(crate) struct Panel<'t> {
    pub x_desc: &'t str,
    pub y_desc: &'t str,
    pub x: &'t Ticks,
    pub y: &'t Ticks,
    /// Tick labels (and the description) under the x axis.
    pub x_labels: bool,
    /// Width of the y label area [canvas px].
    pub y_area: f64,
    /// Extra canvas pixels kept free around the plot area.
    pub margin_top: f64,
    pub margin_right: f64,
    pub margin_bottom: f64,
}

impl Panel<'_> {
    pub(crate) fn build<'a, DB: DrawingBackend>(
        &self,
        area: &'a DrawingArea<DB, Shift>,
    ) -> Result<ChartContext<'a, DB, PanelCoord>, DrawingAreaErrorKind<DB::ErrorType>> {
        let x_area = if self.x_labels {
            ui(TICK_PX + AXIS_PX + 26.0)
        } else {
            ui(4.0)
        };
        ChartBuilder::on(area)
            .margin_left(ui(12.0))
            .margin_right((u(28.0).max(self.margin_right)).round() as i32)
            .margin_bottom((u(8.0) + self.margin_bottom).round() as i32)
            .margin_top((u(8.0) + self.margin_top).round() as i32)
            .x_label_area_size(x_area)
            .y_label_area_size(self.y_area.ceil() as i32)
            .build_cartesian_2d(self.x.clone(), self.y.clone())
    }

    /// Axes, tick labels and grid.
    pub(crate) fn decorate<DB: DrawingBackend>(
        &self,
        chart: &mut ChartContext<'_, DB, PanelCoord>,
        grid: bool,
    ) -> DrawResult<DB> {
        let xf = |v: &f64| {
            if self.x_labels {
                self.x.label(*v)
            } else {
                String::new()
            }
        };
        let yf = |v: &f64| self.y.label(*v);
        let mut mesh = chart.configure_mesh();
        mesh.y_desc(self.y_desc)
            .axis_desc_style(font(AXIS_PX))
            .label_style(font(TICK_PX))
            .x_label_formatter(&xf)
            .y_label_formatter(&yf)
            .bold_line_style(GRID_MAJOR.stroke_width(style::stroke(1.0)))
            .light_line_style(GRID_MINOR.stroke_width(style::stroke(0.5)))
            .axis_style(BLACK.stroke_width(style::stroke(1.0)))
            .set_all_tick_mark_size(ui(6.0));
        if self.x_labels {
            mesh.x_desc(self.x_desc);
        }
        if !grid {
            mesh.disable_mesh();
        }
        mesh.draw()
    }
}

/// A title centred over `area` [canvas px], at `top`.
pub(crate) fn title<DB: DrawingBackend>(
    canvas: &Canvas<'_, DB>,
    text: &str,
    area: &Rect,
    top: f64,
) -> DrawResult<DB> {
    if text.is_empty() {
        return Ok(());
    }
    let cx = (area.x0 + area.x1) / 2.0;
    canvas.label(text, (cx, top + u(10.0)), TITLE_PX, HPos::Center, VPos::Top)
}

/// Float mapping between plotted units and canvas pixels of one panel.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Map {
    x0: f64,
    y0: f64,
    sx: f64,
    sy: f64,
    lox: f64,
    loy: f64,
    pub area: Rect,
}

impl Map {
    pub(crate) fn of<DB: DrawingBackend>(
        chart: &ChartContext<'_, DB, PanelCoord>,
        x: &Ticks,
        y: &Ticks,
    ) -> Self {
        let (a, b) = (
            chart.backend_coord(&(x.lo, y.lo)),
            chart.backend_coord(&(x.hi, y.hi)),
        );
        let (xr, yr): (Range<i32>, Range<i32>) = chart.plotting_area().get_pixel_range();
        Map {
            x0: a.0 as f64,
            y0: a.1 as f64,
            sx: (b.0 - a.0) as f64 / (x.hi - x.lo),
            sy: (b.1 - a.1) as f64 / (y.hi - y.lo),
            lox: x.lo,
            loy: y.lo,
            area: Rect {
                x0: xr.start as f64,
                y0: yr.start as f64,
                x1: xr.end as f64,
                y1: yr.end as f64,
            },
        }
    }

    pub(crate) fn px(&self, p: (f64, f64)) -> (f64, f64) {
        (
            self.x0 + (p.0 - self.lox) * self.sx,
            self.y0 + (p.1 - self.loy) * self.sy,
        )
    }
}

/// The parts of a polyline (canvas px) inside `area`.
pub(crate) fn clip(pts: &[(f64, f64)], area: &Rect) -> Vec<Vec<(f64, f64)>> {
    let mut out: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut cur: Vec<(f64, f64)> = Vec::new();
    if let [p] = pts {
        if area.contains(*p) {
            out.push(vec![*p]);
        }
        return out;
    }
    for w in pts.windows(2) {
        let (a, b) = (w[0], w[1]);
        match area.clip(a, b) {
            Some((t0, t1)) => {
                let at = |t: f64| (a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1));
                if t0 > 0.0 || cur.is_empty() {
                    if cur.len() > 1 {
                        out.push(std::mem::take(&mut cur));
                    }
                    cur.clear();
                    cur.push(at(t0));
                }
                cur.push(at(t1));
                if t1 < 1.0 {
                    out.push(std::mem::take(&mut cur));
                }
            }
            None => {
                if cur.len() > 1 {
                    out.push(std::mem::take(&mut cur));
                }
                cur.clear();
            }
        }
    }
    if cur.len() > 1 {
        out.push(cur);
    }
    out
}

/// Draws a polyline (canvas px) clipped to `area`, solid or dashed.
///
/// The raster backend fills a thick polyline as one polygon with mitred
/// joins: where a line crosses itself (an orbit traced several times) the
/// crossings cancel into holes, and at the sharp turns of a noisy trace the
/// mitres shoot far out, even out of the plot area. So in a PNG each
/// segment is drawn on its own and the joins are rounded with a dot; an SVG
/// keeps one element per piece (its renderers limit mitres themselves).
pub(crate) fn polyline<DB: DrawingBackend>(
    canvas: &Canvas<'_, DB>,
    pts: &[(f64, f64)],
    area: &Rect,
    colour: RGBColor,
    width: f64,
    dashed: bool,
) -> DrawResult<DB> {
    let st = colour.stroke_width(style::stroke(width));
    for piece in clip(pts, area) {
        if dashed {
            canvas.dashed(&piece, style::DASH, st)?;
        } else if canvas.format == Format::Svg || style::stroke(width) <= 1 {
            canvas.path(&piece, st)?;
        } else {
            let ip: Vec<(i32, i32)> = piece
                .iter()
                .map(|p| (p.0.round() as i32, p.1.round() as i32))
                .collect();
            let r = (style::stroke(width) as f64 / 2.0 - 0.25).max(0.5);
            for (k, w) in ip.windows(2).enumerate() {
                canvas.root.draw(&PathElement::new(vec![w[0], w[1]], st))?;
                if k > 0 {
                    canvas
                        .root
                        .draw(&Circle::new(w[0], r.round() as i32, colour.filled()))?;
                }
            }
        }
    }
    Ok(())
}

/// A polyline (canvas px, x ascending) of many points thinned to the first,
/// lowest, highest and last point of each canvas pixel column, which draws
/// the same; short ones are kept as they are.
pub(crate) fn thin(pts: &[(f64, f64)]) -> Vec<(f64, f64)> {
    if pts.len() < 4000 {
        return pts.to_vec();
    }
    // Per canvas column keep first, min, max and last, in order.
    let mut out = Vec::with_capacity(4 * 2000);
    let mut i = 0;
    while i < pts.len() {
        let col = pts[i].0.floor();
        let mut j = i;
        let (mut lo, mut hi) = (i, i);
        while j < pts.len() && pts[j].0.floor() == col {
            if pts[j].1 < pts[lo].1 {
                lo = j;
            }
            if pts[j].1 > pts[hi].1 {
                hi = j;
            }
            j += 1;
        }
        let mut keep = [i, lo, hi, j - 1];
        keep.sort_unstable();
        let mut last = usize::MAX;
        for k in keep {
            if k != last {
                out.push(pts[k]);
                last = k;
            }
        }
        i = j;
    }
    out
}

// Viridis sampled at nine points, full strength (for colour-coded data
// without lines drawn on top).
const VIRIDIS: [(u8, u8, u8); 9] = [
    (68, 1, 84),
    (72, 40, 120),
    (62, 73, 137),
    (49, 104, 142),
    (38, 130, 142),
    (31, 158, 137),
    (53, 183, 121),
    (110, 206, 88),
    (253, 231, 37),
];

/// Viridis colour for `t` in 0..=1.
pub(crate) fn viridis(t: f64) -> RGBColor {
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let f = t * (VIRIDIS.len() - 1) as f64;
    let i = (f.floor() as usize).min(VIRIDIS.len() - 2);
    let w = f - i as f64;
    let (a, b) = (VIRIDIS[i], VIRIDIS[i + 1]);
    let lerp = |p: u8, q: u8| (p as f64 + (q as f64 - p as f64) * w).round() as u8;
    RGBColor(lerp(a.0, b.0), lerp(a.1, b.1), lerp(a.2, b.2))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn degree_ticks_and_labels() {
        let t = Ticks::degrees(0.0, 360.0);
        assert_eq!(t.major, vec![0.0, 90.0, 180.0, 270.0, 360.0]);
        assert_eq!(t.minor.len(), 8);
        assert_eq!(t.label(270.0), "270");
        assert_eq!(t.label(30.0), "");
    }

    #[test]
    fn clipping_keeps_inside_pieces() {
        let r = Rect::at(0.0, 0.0, 10.0, 10.0);
        let pieces = clip(
            &[
                (-5.0, 5.0),
                (5.0, 5.0),
                (5.0, 20.0),
                (6.0, 20.0),
                (6.0, 5.0),
                (8.0, 5.0),
            ],
            &r,
        );
        assert_eq!(pieces.len(), 2, "{pieces:?}");
        assert_eq!(pieces[0], vec![(0.0, 5.0), (5.0, 5.0), (5.0, 10.0)]);
        assert_eq!(pieces[1], vec![(6.0, 10.0), (6.0, 5.0), (8.0, 5.0)]);
        assert!(clip(&[(20.0, 20.0), (30.0, 30.0)], &r).is_empty());
    }

    #[test]
    fn thinning_keeps_extremes() {
        let pts: Vec<(f64, f64)> = (0..10_000)
            .map(|k| (k as f64 / 100.0, (k as f64).sin()))
            .collect();
        let t = thin(&pts);
        assert!(t.len() <= 400, "{}", t.len());
        let max = |v: &[(f64, f64)]| v.iter().map(|p| p.1).fold(f64::MIN, f64::max);
        assert_eq!(max(&t), max(&pts));
        assert_eq!(t.first(), pts.first());
        assert_eq!(t.last(), pts.last());
    }
}
