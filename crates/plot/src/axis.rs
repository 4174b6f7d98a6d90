//! Axes: tick positions computed here rather than by plotters, so that labels
//! are formatted alike on every chart (scientific for tiny or huge
//! magnitudes, decades on log axes, degrees in steps of 90), and the axis
//! itself as the plotters coordinate that draws those ticks.

use std::ops::Range;

use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint};
use plotters::prelude::*;

use crate::canvas::Canvas;
use crate::theme::TICK_PX;

fn superscript(n: i32) -> String {
    n.to_string()
        .chars()
        .map(|c| match c {
            '-' => '⁻',
            '0' => '⁰',
            '1' => '¹',
            '2' => '²',
            '3' => '³',
            '4' => '⁴',
            '5' => '⁵',
            '6' => '⁶',
            '7' => '⁷',
            '8' => '⁸',
            _ => '⁹',
        })
        .collect()
}

// Typographic minus: a hyphen looks too short next to digits.
fn signed(s: String) -> String {
    match s.strip_prefix('-') {
        Some(rest) => format!("\u{2212}{rest}"),
        None => s,
    }
}

/// `m×10ⁿ` with `decimals` digits in the mantissa.
pub(crate) fn format_sci(v: f64, decimals: usize) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let mut exp = v.abs().log10().floor() as i32;
    // Rounding can carry the mantissa to 10 (9.96 -> "10.0"); renormalise.
    let rounded: f64 = format!("{:.decimals$}", v / 10f64.powi(exp))
        .parse()
        .unwrap_or(0.0);
    if rounded.abs() >= 10.0 {
        exp += 1;
    }
    format_sci_exp(v, exp, decimals)
}

// A shared exponent keeps the mantissas of one axis comparable (2, 4, 6 ×10⁻⁴).
fn format_sci_exp(v: f64, exp: i32, decimals: usize) -> String {
    let mant = v / 10f64.powi(exp);
    if exp == 0 {
        return signed(format!("{mant:.decimals$}"));
    }
    signed(format!("{mant:.decimals$}×10{}", superscript(exp)))
}

pub(crate) fn format_fixed(v: f64, decimals: usize) -> String {
    let s = format!("{v:.decimals$}");
    // "-0.0" is noise left by rounding a tiny negative value.
    if s.trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        return s.trim_start_matches('-').to_string();
    }
    signed(s)
}

/// The 1, 2 or 5 times a power of ten nearest (geometrically) to `span / target`.
pub(crate) fn nice_step(span: f64, target: usize) -> f64 {
    let raw = span / target.max(1) as f64;
    let mag = 10f64.powf(raw.log10().floor());
    let norm = raw / mag;
    let m = if norm < 2f64.sqrt() {
        1.0
    } else if norm < 10f64.sqrt() {
        2.0
    } else if norm < 50f64.sqrt() {
        5.0
    } else {
        10.0
    };
    m * mag
}

fn minor_step(step: f64) -> f64 {
    let mant = step / 10f64.powf(step.log10().floor());
    if (mant - 2.0).abs() < 1e-6 {
        step / 4.0
    } else {
        step / 5.0
    }
}

/// The multiples of `step` in `lo..=hi`, with a little tolerance at both
/// ends; zero comes out as exactly 0, never as -0 or a rounding residue, so
/// that its label carries no sign.
pub(crate) fn multiples(lo: f64, hi: f64, step: f64) -> Vec<f64> {
    let first = (lo / step - 1e-9).ceil() as i64;
    let last = (hi / step + 1e-9).floor() as i64;
    (first..=last)
        .map(|k| {
            let v = k as f64 * step;
            if v.abs() < step * 1e-9 { 0.0 } else { v }
        })
        .collect()
}

/// One axis: its limits, its tick positions and their labels. Log axes are
/// drawn as linear axes over log10 values. It is also the plotters
/// coordinate of the axis (plotters' `WithKeyPoints` over f64 cannot take a
/// label formatter).
#[derive(Clone, Debug)]
pub(crate) struct Axis {
    /// Axis limits in plotted units (log10 of the data on a log axis).
    pub lo: f64,
    pub hi: f64,
    pub log: bool,
    pub major: Vec<f64>,
    pub minor: Vec<f64>,
    step: f64,
    sci: bool,
}

impl Axis {
    /// Linear axis over exactly `lo..hi` (grids).
    pub(crate) fn exact(lo: f64, hi: f64, target: usize) -> Axis {
        let (lo, hi) = widen(lo, hi);
        let step = nice_step(hi - lo, target);
        Self::linear_with(lo, hi, step)
    }

    /// Linear axis just enclosing `min..max`, rounded out to the minor tick
    /// (independent variables: speeds, depths, angles).
    pub(crate) fn tight(min: f64, max: f64, target: usize) -> Axis {
        let (min, max) = widen(min, max);
        let step = nice_step(max - min, target);
        let minor = minor_step(step);
        let lo = (min / minor + 1e-9).floor() * minor;
        let hi = (max / minor - 1e-9).ceil() * minor;
        Self::linear_with(lo, hi, step)
    }

    /// Linear axis around `min..max` with a little air, so that curves do not
    /// run along the frame (dependent variables).
    pub(crate) fn padded(min: f64, max: f64, target: usize) -> Axis {
        let (min, max) = widen(min, max);
        let pad = 0.04 * (max - min);
        let mut lo = min - pad;
        let mut hi = max + pad;
        // A non-negative quantity (frequency, amplitude) starts at zero, not below.
        if min >= 0.0 && lo < 0.0 {
            lo = 0.0;
        }
        if max <= 0.0 && hi > 0.0 {
            hi = 0.0;
        }
        Self::tight(lo, hi, target)
    }

    fn linear_with(lo: f64, hi: f64, step: f64) -> Axis {
        let mag = lo.abs().max(hi.abs());
        let sci = !(1e-2..1e5).contains(&mag) || step < 1e-3;
        Self::linear_ticks(lo, hi, step, minor_step(step), sci)
    }

    /// An angle axis over `lo..hi` degrees, labelled every 90 degrees with
    /// minor ticks every 30.
    pub(crate) fn degrees(lo: f64, hi: f64) -> Axis {
        Self::linear_ticks(lo, hi, 90.0, 30.0, false)
    }

    /// Major ticks every `step`, minor ones every `minor` where there is no
    /// major tick.
    fn linear_ticks(lo: f64, hi: f64, step: f64, minor: f64, sci: bool) -> Axis {
        let major = multiples(lo, hi, step);
        let minor = multiples(lo, hi, minor)
            .into_iter()
            .filter(|v| major.iter().all(|m| (m - v).abs() > step * 1e-6))
            .collect();
        Axis {
            lo,
            hi,
            log: false,
            major,
            minor,
            step,
            sci,
        }
    }

    /// Logarithmic axis around positive data in `min..max`.
    pub(crate) fn log(min: f64, max: f64) -> Axis {
        let (mut la, mut lb) = (min.log10(), max.log10());
        if lb - la < 1e-9 {
            la -= 0.5;
            lb += 0.5;
        }
        // Air above and below, as on linear axes; a reference line at the
        // data's extreme would otherwise vanish into the frame.
        let pad = (0.03 * (lb - la)).max(0.02);
        la -= pad;
        lb += pad;
        // Round out to the enclosing 1..9 multiples of the decade.
        let snap = |l: f64, up: bool| {
            let e = l.floor();
            let m = 10f64.powf(l - e);
            let m = if up {
                (m - 1e-9).ceil()
            } else {
                (m + 1e-9).floor()
            };
            (m.max(1.0) * 10f64.powf(e)).log10()
        };
        let lo = snap(la, false);
        let hi = snap(lb, true);
        let inside = |l: f64| l >= lo - 1e-9 && l <= hi + 1e-9;
        let decades = (lo.floor() as i32)..=(hi.ceil() as i32);
        let n_decades = decades.clone().filter(|&e| inside(e as f64)).count();
        // Label every decade, or every other one if there are very many.
        let every = if n_decades > 10 { 2 } else { 1 };
        let (mut major, mut minor) = (Vec::new(), Vec::new());
        for e in decades {
            for m in 1..=9 {
                let l = (m as f64 * 10f64.powi(e)).log10();
                if !inside(l) {
                    continue;
                }
                // Short ranges need more labels than the decades to be readable.
                let is_major = match n_decades {
                    0 => true,
                    1 | 2 => m == 1 || m == 2 || m == 5,
                    _ => m == 1 && e.rem_euclid(every) == 0,
                };
                if is_major {
                    major.push(l);
                } else if n_decades <= 6 || m == 1 {
                    minor.push(l);
                }
            }
        }
        Axis {
            lo,
            hi,
            log: true,
            major,
            minor,
            step: 1.0,
            sci: false,
        }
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

    pub(crate) fn contains(&self, plotted: f64) -> bool {
        let tol = 1e-9 * (self.hi - self.lo);
        plotted >= self.lo - tol && plotted <= self.hi + tol
    }

    /// Tick label for a plotted value.
    pub(crate) fn label(&self, plotted: f64) -> String {
        if self.log {
            let v = 10f64.powf(plotted);
            let e = plotted.round();
            let decade = (plotted - e).abs() < 1e-6;
            let e = if decade {
                e as i32
            } else {
                plotted.floor() as i32
            };
            // Plain numbers read faster than powers over the common decades.
            if (-2..=3).contains(&e) {
                return format_fixed(v, (-e).max(0) as usize);
            }
            return if decade {
                format!("10{}", superscript(e))
            } else {
                format_sci(v, 0)
            };
        }
        if plotted.abs() < self.step * 1e-6 {
            return "0".into();
        }
        if self.sci {
            let mag = self.lo.abs().max(self.hi.abs());
            let exp = mag.log10().floor();
            let decimals = (-(self.step / 10f64.powf(exp)).log10().floor()).max(0.0) as usize;
            return format_sci_exp(plotted, exp as i32, decimals);
        }
        let decimals = (-self.step.log10().floor()).max(0.0) as usize;
        format_fixed(plotted, decimals)
    }

    pub(crate) fn max_label_width<DB: DrawingBackend>(&self, canvas: &Canvas<'_, DB>) -> f64 {
        self.major
            .iter()
            .map(|&v| canvas.text_size(&self.label(v), TICK_PX).0)
            .fold(0.0, f64::max)
    }
}

fn widen(lo: f64, hi: f64) -> (f64, f64) {
    if hi > lo && hi - lo > 1e-12 * lo.abs().max(hi.abs()) {
        (lo, hi)
    } else if lo == 0.0 {
        (-1.0, 1.0)
    } else {
        let d = 0.1 * lo.abs();
        (lo - d, hi + d)
    }
}

/// Min and max of the finite values, if any.
pub(crate) fn extent(values: impl IntoIterator<Item = f64>) -> Option<(f64, f64)> {
    values
        .into_iter()
        .filter(|v| v.is_finite())
        .fold(None, |acc, v| match acc {
            None => Some((v, v)),
            Some((a, b)) => Some((a.min(v), b.max(v))),
        })
}

impl Ranged for Axis {
    type FormatOption = DefaultFormatting;
    type ValueType = f64;

    fn map(&self, v: &f64, limit: (i32, i32)) -> i32 {
        let t = (v - self.lo) / (self.hi - self.lo);
        let px = limit.0 as f64 + t * (limit.1 - limit.0) as f64;
        // Far off-chart values must not overflow the pixel type.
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

/// The plotters coordinates of a chart: two of our axes.
pub(crate) type Coord = Cartesian2d<Axis, Axis>;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn formats() {
        assert_eq!(format_sci(2.0e-4, 0), "2×10⁻⁴");
        assert_eq!(format_sci(-1.5e-5, 1), "\u{2212}1.5×10⁻⁵");
        assert_eq!(format_sci(9.96e-3, 1), "1.0×10⁻²");
        assert_eq!(format_fixed(-0.0001, 2), "0.00");
        let a = Axis::padded(0.0, 3.2e-4, 6);
        assert!(a.sci);
        assert!(a.major.iter().any(|&v| a.label(v) == "1.5×10⁻⁴"), "{a:?}");
        let l = Axis::log(1e-5, 4e-3);
        assert_eq!(l.label(-4.0), "10⁻⁴");
        assert_eq!(l.label(-2.0), "0.01");
        assert_eq!(Axis::exact(0.0, 100.0, 8).label(40.0), "40");
        let t = Axis::tight(0.5, 200.0, 8);
        assert_eq!((t.lo, t.hi), (0.0, 200.0));
    }

    #[test]
    fn degree_ticks_and_labels() {
        let t = Axis::degrees(0.0, 360.0);
        assert_eq!(t.major, vec![0.0, 90.0, 180.0, 270.0, 360.0]);
        assert_eq!(t.minor.len(), 8);
        assert_eq!(t.label(270.0), "270");
        let labels: Vec<String> = t.major.iter().map(|&v| t.label(v)).collect();
        assert_eq!(labels, ["0", "90", "180", "270", "360"]);
    }

    #[test]
    fn multiples_of_known_ranges() {
        assert_eq!(multiples(0.0, 1.0, 0.25), [0.0, 0.25, 0.5, 0.75, 1.0]);
        // Ends a rounding error inside the range still count.
        let m = multiples(0.1 + 0.2, 0.9, 0.3);
        assert_eq!(m.len(), 3, "{m:?}");
        assert!((m[2] - 0.9).abs() < 1e-12);
        assert_eq!(
            multiples(-180.0, 180.0, 90.0),
            [-180.0, -90.0, 0.0, 90.0, 180.0]
        );
        assert!(multiples(0.1, 0.2, 1.0).is_empty());
        // Zero is +0, so its label carries no sign.
        for v in multiples(-1.0, 1.0, 0.5) {
            if v == 0.0 {
                assert!(v.is_sign_positive());
            }
        }
        let z = multiples(-1e-12, 1e-12, 1e-12);
        assert_eq!(z.len(), 3);
        assert!(z[1] == 0.0 && z[1].is_sign_positive());
        // Tiny and huge spans keep their magnitude.
        let tiny = multiples(0.0, 3e-9, 1e-9);
        assert_eq!(tiny.len(), 4, "{tiny:?}");
        assert!((tiny[3] - 3e-9).abs() < 1e-20);
        assert_eq!(multiples(1e12, 3e12, 1e12), [1e12, 2e12, 3e12]);
    }

    #[test]
    fn ticks_of_tiny_and_huge_spans() {
        let tiny = Axis::exact(0.0, 4e-6, 4);
        assert_eq!(tiny.major.len(), 5, "{tiny:?}");
        assert!(tiny.sci);
        assert_eq!(tiny.label(tiny.major[2]), "2×10⁻⁶");
        let huge = Axis::exact(0.0, 3e6, 3);
        assert!(huge.sci);
        assert_eq!(huge.label(2e6), "2×10⁶");
        assert_eq!(huge.label(0.0), "0");
        // A span of nothing is widened rather than divided by.
        let flat = Axis::exact(5.0, 5.0, 4);
        assert!(flat.lo < 5.0 && flat.hi > 5.0);
        let zero = Axis::padded(0.0, 0.0, 4);
        assert!(zero.lo < 0.0 && zero.hi > 0.0);
        // Negative ticks carry a typographic minus.
        let neg = Axis::exact(-2.0, 2.0, 4);
        assert_eq!(neg.label(-1.0), "\u{2212}1");
        assert_eq!(neg.label(0.0), "0");
    }

    #[test]
    fn nice_steps() {
        assert_eq!(nice_step(100.0, 10), 10.0);
        assert_eq!(nice_step(100.0, 4), 20.0);
        assert_eq!(nice_step(1.0, 3), 0.5);
        assert_eq!(nice_step(7e-5, 7), 1e-5);
    }

    #[test]
    fn the_axis_maps_its_range_onto_the_pixels() {
        let a = Axis::exact(0.0, 10.0, 5);
        assert_eq!(a.range(), 0.0..10.0);
        assert_eq!(a.map(&0.0, (100, 300)), 100);
        assert_eq!(a.map(&5.0, (100, 300)), 200);
        assert_eq!(a.map(&10.0, (100, 300)), 300);
        // Far off-chart values are held to a finite pixel.
        assert_eq!(a.map(&1e300, (100, 300)), 1_000_000);
    }
}
