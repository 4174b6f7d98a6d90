//! The vibration plots of one recording (`crackdiag report`, and the same
//! set from `crackdiag diagnose --plot-dir`): what a vibration engineer looks at
//! first, all from the probe signals (never the truth).
//!
//! - `bode.EXT`: 1X and 2X against shaft speed, amplitude [rad, log axis]
//!   and phase lag [deg]. One point per revolution on a ramp, one per
//!   settled plateau on a dwell or constant-speed run (the points of
//!   [`crate::analysis::Bode`]).
//! - `polar-2x.EXT`: the 2X vector [µrad] against speed, speeds labelled
//!   and the 2X peak marked.
//! - `orbit.EXT`: a few revolutions of the tilt orbit [µrad] at a chosen
//!   speed (default the 2X peak), equal axis scales, static sag removed,
//!   keyphasor marked, with the orbit of the tracked 1X + 2X beside it.
//! - `cascade.EXT`: order spectra of the whole run stacked against speed
//!   (a waterfall against time for a constant speed), amplitude [rad] as
//!   colour; orders > 0 forward whirl, < 0 backward.
//! - `full-spectrum.EXT`: the FFT of `gamma_xi + i gamma_eta` at the chosen
//!   speed [rad], forward whirl at positive and backward at negative
//!   frequencies, 1X and 2X marked with their amplitudes.
//!
//! Conventions, the same on every chart: a harmonic `k` of the orbit is
//! `F e^{+ik theta} + B e^{-ik theta}` in `gamma_xi + i gamma_eta`
//! ([`Harmonic::forward`], [`Harmonic::backward`]); amplitudes are the
//! forward part |F| (the radius of a forward circular whirl, which a
//! crack's 2X is) unless a label says backward; the phase is the lag of the
//! forward part behind the keyphasor, `arg F = -lag`, so that a forward
//! circle is `gamma_xi = |F| cos(k theta - lag)`. Log axes are in rad,
//! linear ones in µrad.
//!
//! The orbit, cascade and full spectrum need the tilt series
//! ([`crate::analysis::ReadOptions::keep_tilts`]); without it only the Bode
//! and polar plots are written.

use std::path::{Path, PathBuf};

use nalgebra::Complex;

use crate::analysis::spectrum::{self, FullSpectrum, SpectrumWindow};
use crate::analysis::{Analysis, ProfileKind, TiltSeries, bode};
use crate::daq::RevolutionSummary;
use crate::diagnose::Diagnosis;
use crate::dynamics::harmonic::Harmonic;
use crate::error::{Error, Result};
use crate::plot::{
    self, BodeChart, BodeSeries, CascadeChart, OrbitChart, PolarChart, SeriesStyle, SpectrumChart,
    SpectrumMark,
};

use super::{Format, chart_path, draw, recording_name};

/// Revolutions shown in the orbit.
pub const ORBIT_REVOLUTIONS: usize = 4;
/// Highest order of the cascade and (times the speed) of the full spectrum.
pub const MAX_ORDER: f64 = 5.0;
/// Column width of the cascade [orders].
pub const CASCADE_STEP: f64 = 0.02;
/// A spectral line within this factor of the spectrum's median level is
/// labelled as noise.
pub const NOISE_LINE_FACTOR: f64 = 5.0;
/// Phase is drawn only where the forward amplitude exceeds this many
/// standard deviations of its noise.
pub const PHASE_MIN_SNR: f64 = 3.0;

/// Phase lag of the forward part behind the keyphasor [deg, 0..360).
pub fn forward_lag_deg(h: &Harmonic) -> f64 {
    lag_deg(h.forward())
}

/// Phase lag of a forward phasor `z` behind the keyphasor, `-arg z`
/// [deg, 0..360).
pub(super) fn lag_deg(z: Complex<f64>) -> f64 {
    (-z.arg().to_degrees()).rem_euclid(360.0)
}

/// `m×10ⁿ` with `decimals` digits, for labels.
fn sci(v: f64, decimals: usize) -> String {
    if !v.is_finite() || v == 0.0 {
        return format!("{v}");
    }
    let s = format!("{:.*e}", decimals, v);
    let (mant, exp) = s.split_once('e').unwrap_or((&s, "0"));
    let exp: i32 = exp.parse().unwrap_or(0);
    let sup: String = exp
        .to_string()
        .chars()
        .map(|c| match c {
            '-' => '⁻',
            d => ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹']
                [d.to_digit(10).unwrap_or(0) as usize],
        })
        .collect();
    format!("{mant}×10{sup}")
}

/// One point of the vibration Bode: speed, the 1X and 2X phasors and the
/// variance of each phasor component's noise.
#[derive(Debug, Clone, Copy)]
struct Point {
    speed_hz: f64,
    x1: Harmonic,
    x2: Harmonic,
    variance: f64,
}

fn points(a: &Analysis) -> (Vec<Point>, &'static str) {
    if a.profile.kind.is_ramp() {
        let pts = a
            .signals
            .revolutions
            .iter()
            .map(|r| Point {
                speed_hz: r.speed_hz,
                x1: r.x1,
                x2: r.x2,
                variance: a.floor.phasor_variance(r.speed_hz, 1),
            })
            .collect();
        (pts, "one point per revolution")
    } else {
        let pts = a
            .bode
            .points
            .iter()
            .map(|p| Point {
                speed_hz: p.speed_hz,
                x1: p.x1,
                x2: p.x2,
                variance: p.variance,
            })
            .collect();
        (pts, "one point per settled speed plateau")
    }
}

/// The apparent 2X peak, if a 2X was detected and the speed varied.
fn detected_peak(a: &Analysis) -> Option<f64> {
    a.peak
        .filter(|_| a.detection.detected && a.profile.kind != ProfileKind::Constant)
        .map(|p| p.speed_hz)
}

/// Why the orbit and spectrum are taken at their speed.
fn speed_reason(a: &Analysis, chosen: bool, peak: Option<f64>) -> &'static str {
    if chosen {
        "chosen speed"
    } else if peak.is_some() {
        "2X peak"
    } else if a.profile.kind == ProfileKind::Constant {
        "constant speed"
    } else {
        "middle of the run, no 2X detected"
    }
}

/// A number with a typographic minus.
fn signed(v: f64, decimals: usize) -> String {
    let s = format!("{v:.decimals$}");
    match s.strip_prefix('-') {
        Some(rest) if rest.chars().any(|c| c.is_ascii_digit() && c != '0') => {
            format!("\u{2212}{rest}")
        }
        Some(rest) => rest.to_string(),
        None => s,
    }
}

/// The stems of the files [`write`] writes.
const STEMS: [&str; 5] = ["bode", "polar-2x", "orbit", "cascade", "full-spectrum"];

/// Every file [`write`] may write into `dir` (the orbit, cascade and full
/// spectrum only with the tilt series): what a command checks before it
/// starts work ([`crate::output::check_outputs`]).
pub fn paths(dir: &Path, format: Format) -> Vec<PathBuf> {
    STEMS
        .iter()
        .map(|stem| chart_path(dir, stem, format))
        .collect()
}

/// Writes the vibration plots of `a` into `dir` and returns their paths.
/// The orbit and spectra are taken at `orbit_speed_hz`, by default at the
/// apparent 2X peak (or, with no 2X detected, the middle of the run).
pub fn write(
    d: &Diagnosis,
    a: &Analysis,
    dir: &Path,
    format: Format,
    orbit_speed_hz: Option<f64>,
) -> Result<Vec<PathBuf>> {
    if a.signals.revolutions.is_empty() {
        return Err(Error::Unsuitable {
            path: d.file.clone(),
            problem: "no complete revolution between keyphasor pulses, nothing to plot".into(),
        });
    }
    if let Some(s) = orbit_speed_hz
        && !(s.is_finite() && s > 0.0)
    {
        return Err(Error::range(
            "orbit_speed_hz",
            s,
            "a positive shaft speed in Hz",
        ));
    }
    let name = recording_name(&d.file);
    let (pts, source) = points(a);
    let peak = detected_peak(a);
    let speed = orbit_speed_hz
        .or(peak)
        .unwrap_or(0.5 * (a.profile.min_hz + a.profile.max_hz));
    let path = |stem: &str| {
        debug_assert!(STEMS.contains(&stem), "{stem} is not listed in STEMS");
        chart_path(dir, stem, format)
    };

    let mut jobs: Vec<(PathBuf, Chart)> = vec![
        (
            path("bode"),
            Chart::Bode(bode(&name, a, &pts, source, peak)),
        ),
        (
            path("polar-2x"),
            Chart::Polar(polar(&name, a, &pts, source, peak)),
        ),
    ];
    if let Some(ts) = a.signals.tilts.as_ref() {
        let why = speed_reason(a, orbit_speed_hz.is_some(), peak);
        if let Some(c) = orbit(&name, a, ts, speed, why) {
            jobs.push((path("orbit"), Chart::Orbit(c)));
        }
        if let Some(c) = cascade(&name, a) {
            jobs.push((path("cascade"), Chart::Cascade(c)));
        }
        if let Some(c) = full_spectrum(&name, a, speed, why) {
            jobs.push((path("full-spectrum"), Chart::Spectrum(c)));
        }
    }
    // Each chart renders on its own; in parallel they take the time of the slowest.
    use rayon::prelude::*;
    jobs.par_iter()
        .map(|(p, c)| draw(p, |tmp| c.render(tmp)))
        .collect::<Result<Vec<()>>>()?;
    Ok(jobs.into_iter().map(|(p, _)| p).collect())
}

enum Chart {
    Bode(BodeChart),
    Polar(PolarChart),
    Orbit(OrbitChart),
    Cascade(CascadeChart),
    Spectrum(SpectrumChart),
}

impl Chart {
    fn render(&self, path: &Path) -> std::result::Result<(), plot::PlotError> {
        match self {
            Chart::Bode(c) => plot::bode_chart(path, c),
            Chart::Polar(c) => plot::polar_chart(path, c),
            Chart::Orbit(c) => plot::orbit_chart(path, c),
            Chart::Cascade(c) => plot::cascade_chart(path, c),
            Chart::Spectrum(c) => plot::spectrum_chart(path, c),
        }
    }
}

fn bode(name: &str, a: &Analysis, pts: &[Point], source: &str, peak: Option<f64>) -> BodeChart {
    let style = if pts.len() > 200 {
        SeriesStyle::Solid
    } else {
        SeriesStyle::LinePoints
    };
    // Forward noise of one phasor: E|n_f|^2 = variance / 2.
    let sigma = |p: &Point| (0.5 * p.variance).sqrt();
    let phase = |h: &Harmonic, p: &Point| {
        if h.forward().norm() > PHASE_MIN_SNR * sigma(p) {
            forward_lag_deg(h)
        } else {
            f64::NAN
        }
    };
    let series = |label: &str,
                  colour: Option<usize>,
                  style: SeriesStyle,
                  width: Option<f64>,
                  f: &dyn Fn(&Point) -> (f64, f64)| BodeSeries {
        label: label.into(),
        points: pts
            .iter()
            .map(|p| {
                let (amp, ph) = f(p);
                (p.speed_hz, amp, ph)
            })
            .collect(),
        style,
        colour,
        width,
    };
    let max = pts
        .iter()
        .map(|p| p.x1.forward().norm().max(p.x2.forward().norm()))
        .fold(0.0, f64::max);
    let thin = (pts.len() > 200).then_some(1.0);
    let noise_label = if a.profile.kind.is_ramp() {
        "noise, 1σ of one revolution"
    } else {
        "noise, 1σ of a plateau mean"
    };
    BodeChart {
        title: format!("Bode plot, 1X and 2X: {name}"),
        note: format!(
            "{} profile, {source}; forward whirl; phase lag behind the keyphasor where the amplitude exceeds {PHASE_MIN_SNR:.0}σ",
            a.profile.kind.name()
        ),
        x_label: "shaft speed [Hz]".into(),
        amplitude_label: "amplitude [rad]".into(),
        phase_label: "phase lag [deg]".into(),
        series: vec![
            series("2X forward", Some(1), style, None, &|p| {
                (p.x2.forward().norm(), phase(&p.x2, p))
            }),
            series("1X forward", Some(0), style, None, &|p| {
                (p.x1.forward().norm(), phase(&p.x1, p))
            }),
            series(noise_label, None, SeriesStyle::Dashed, Some(1.5), &|p| {
                (sigma(p), f64::NAN)
            }),
            series("2X backward", Some(2), style, thin, &|p| {
                (p.x2.backward().norm(), f64::NAN)
            }),
        ],
        log_amplitude: true,
        amplitude_floor: (max > 0.0).then_some(max * 1e-5),
        vlines: peak
            .filter(|_| a.profile.kind != ProfileKind::Constant)
            .map(|s| vec![(s, format!("2X peak {s:.2} Hz"))])
            .unwrap_or_default(),
    }
}

/// Label candidates for the polar plot: the peak's neighbourhood first
/// (where the vector turns), then round speeds over the run, then its ends.
fn polar_labels(pts: &[Point], peak: Option<usize>) -> Vec<usize> {
    let nearest = |s: f64| {
        (0..pts.len()).min_by(|&a, &b| {
            (pts[a].speed_hz - s)
                .abs()
                .total_cmp(&(pts[b].speed_hz - s).abs())
        })
    };
    let mut out = Vec::new();
    let (lo, hi) = pts
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), p| {
            (l.min(p.speed_hz), h.max(p.speed_hz))
        });
    if let Some(k) = peak {
        let f = pts[k].speed_hz;
        for d in [0.1, -0.1, 0.2, -0.2, 0.35, -0.35, 0.5, -0.5, 1.0, -1.0] {
            out.extend(nearest(f + d).filter(|&i| (pts[i].speed_hz - f - d).abs() < 0.05));
        }
    }
    let span = hi - lo;
    if span > 0.0 {
        let step = [0.05, 0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0]
            .into_iter()
            .find(|s| span / s <= 10.0)
            .unwrap_or(span / 10.0);
        let mut s = (lo / step).ceil() * step;
        while s <= hi {
            out.extend(nearest(s));
            s += step;
        }
    }
    out.extend([0, pts.len() - 1]);
    out
}

/// Moving means over `RAMP_BIN_REVOLUTIONS` consecutive ramp points
/// (phasors averaged as complex numbers), which the polar plot shows: one
/// revolution's vector scatters by its noise in every direction.
fn smoothed(pts: &[Point]) -> Vec<Point> {
    let n = bode::RAMP_BIN_REVOLUTIONS;
    let half = n / 2;
    (0..pts.len())
        .map(|i| {
            let lo = i.saturating_sub(half);
            let c = &pts[lo..(lo + n).min(pts.len())];
            let k = c.len() as f64;
            let mean = |f: fn(&Point) -> Harmonic| {
                let (xi, eta) = c
                    .iter()
                    .fold((Complex::default(), Complex::default()), |(a, b), p| {
                        (a + f(p).xi, b + f(p).eta)
                    });
                Harmonic {
                    xi: xi / k,
                    eta: eta / k,
                }
            };
            Point {
                speed_hz: pts[i].speed_hz,
                x1: mean(|p| p.x1),
                x2: mean(|p| p.x2),
                variance: c.iter().map(|p| p.variance).sum::<f64>() / (k * k),
            }
        })
        .collect()
}

fn polar(name: &str, a: &Analysis, pts: &[Point], source: &str, peak: Option<f64>) -> PolarChart {
    let binned_pts;
    let (pts, source) = if a.profile.kind.is_ramp() {
        binned_pts = smoothed(pts);
        (
            &binned_pts[..],
            format!("moving means of {} revolutions", bode::RAMP_BIN_REVOLUTIONS),
        )
    } else {
        (pts, source.to_string())
    };
    let peak_index = peak.and_then(|f| {
        (0..pts.len()).min_by(|&a, &b| {
            (pts[a].speed_hz - f)
                .abs()
                .total_cmp(&(pts[b].speed_hz - f).abs())
        })
    });
    PolarChart {
        title: format!("2X polar plot: {name}"),
        notes: vec![
            "2X forward whirl vector".into(),
            "angle: phase lag behind the keyphasor,".into(),
            "clockwise from 0° at the right".into(),
            source,
        ],
        unit: "µrad".into(),
        points: pts
            .iter()
            .map(|p| {
                (
                    p.speed_hz,
                    1e6 * p.x2.forward().norm(),
                    forward_lag_deg(&p.x2),
                )
            })
            .collect(),
        label: "2X forward".into(),
        labelled: polar_labels(pts, peak_index),
        peak: peak_index,
        peak_label: match (peak, a.peak) {
            (Some(f), Some(p)) => format!("2X peak {f:.2} Hz, {:.0} µrad", 1e6 * p.forward_2x_rad),
            _ => String::new(),
        },
    }
}

/// The revolutions the orbit shows: at a ramp's speed, around the
/// revolution nearest it; on a plateau, its latest (settled) revolutions.
fn orbit_revolutions(a: &Analysis, speed: f64) -> Option<&[RevolutionSummary]> {
    let revs = &a.signals.revolutions;
    let n = ORBIT_REVOLUTIONS.min(revs.len());
    let end = match a.profile.kind {
        ProfileKind::Dwell | ProfileKind::Constant => {
            let w = spectrum::spectrum_window(a, speed)?;
            revs.partition_point(|r| r.end_s <= w.end_s + 1e-9)
        }
        ProfileKind::RunUp | ProfileKind::CoastDown => {
            let k = spectrum::nearest_revolution(revs, speed)?;
            (k + n.div_ceil(2)).min(revs.len())
        }
    };
    let start = end.saturating_sub(n);
    let run = &revs[start..(start + n).min(revs.len())];
    run.windows(2)
        .all(|w| w[1].revolution == w[0].revolution + 1)
        .then_some(run)
}

fn orbit(name: &str, a: &Analysis, ts: &TiltSeries, speed: f64, why: &str) -> Option<OrbitChart> {
    let run = orbit_revolutions(a, speed)?;
    let (t0, t1) = (run[0].start_s, run[run.len() - 1].end_s);
    let fs = ts.sample_rate_hz;
    let i0 = (((t0 - ts.t0) * fs).ceil().max(0.0) as usize).min(ts.xi.len());
    let i1 = ((((t1 - ts.t0) * fs).floor() + 1.0).max(0.0) as usize).min(ts.xi.len());
    let raw: Vec<(f64, f64)> = (i0..i1)
        .map(|j| (f64::from(ts.xi[j]), f64::from(ts.eta[j])))
        .collect();
    let good: Vec<&(f64, f64)> = raw
        .iter()
        .filter(|p| p.0.is_finite() && p.1.is_finite())
        .collect();
    if good.len() < 8 {
        return None;
    }
    let mean = (
        good.iter().map(|p| p.0).sum::<f64>() / good.len() as f64,
        good.iter().map(|p| p.1).sum::<f64>() / good.len() as f64,
    );
    let micro = |p: (f64, f64)| (1e6 * (p.0 - mean.0), 1e6 * (p.1 - mean.1));
    let path: Vec<(f64, f64)> = raw.iter().map(|p| micro(*p)).collect();
    // The tracker's view: mean + 1X + 2X of each revolution, angle linear in time.
    let mut reference = Vec::with_capacity(path.len());
    for r in run {
        let period = r.end_s - r.start_s;
        // Drawn smooth, whatever the sample rate.
        let n = ((period * fs).round() as usize).max(180);
        for q in 0..n {
            let th = std::f64::consts::TAU * q as f64 / n as f64;
            let e1 = Complex::from_polar(1.0, th);
            let e2 = e1 * e1;
            let x = r.mean_tilt[0] + (r.x1.xi * e1).re + (r.x2.xi * e2).re;
            let y = r.mean_tilt[1] + (r.x1.eta * e1).re + (r.x2.eta * e2).re;
            reference.push(micro((x, y)));
        }
    }
    if let Some(p) = reference.first().copied() {
        reference.push(p);
    }
    let keyphasor: Vec<(f64, f64)> = run
        .iter()
        .map(|r| r.start_s)
        .chain(std::iter::once(t1))
        .map(|t| {
            let [x, y] = spectrum::tilt_at(ts, t);
            micro((x, y))
        })
        .filter(|p| p.0.is_finite() && p.1.is_finite())
        .collect();
    let at = run.iter().map(|r| r.speed_hz).sum::<f64>() / run.len() as f64;
    Some(OrbitChart {
        title: format!(
            "Tilt orbit at {at:.2} Hz ({why}), {} revolutions from t = {t0:.2} s: {name}",
            run.len()
        ),
        note: format!(
            "static sag removed (mean γξ = {} µrad, γη = {} µrad); the shaft turns counter-clockwise (ξ towards η); \
             arrows: direction of whirl",
            signed(1e6 * mean.0, 1),
            signed(1e6 * mean.1, 1)
        ),
        x_label: "tilt γξ [µrad]".into(),
        y_label: "tilt γη [µrad]".into(),
        path,
        path_label: "measured tilts".into(),
        reference,
        reference_label: "tracked 1X + 2X".into(),
        keyphasor,
        keyphasor_label: "keyphasor pulse".into(),
    })
}

fn cascade(name: &str, a: &Analysis) -> Option<CascadeChart> {
    let c = spectrum::order_cascade(a, MAX_ORDER, CASCADE_STEP)?;
    if c.rows.is_empty() {
        return None;
    }
    let mut revs: Vec<usize> = c.rows.iter().map(|r| r.revolutions).collect();
    revs.sort_unstable();
    let median = revs[revs.len() / 2];
    let (y_label, rows_are) = match (c.axis, c.bin_hz) {
        (spectrum::CascadeAxis::Time, _) => ("time [s]", "one row per stretch of time".to_string()),
        (_, Some(bin)) => ("shaft speed [Hz]", format!("one row per {bin} Hz of speed")),
        (_, None) => (
            "shaft speed [Hz]",
            "one row per settled plateau".to_string(),
        ),
    };
    Some(CascadeChart {
        title: format!("Cascade of the full order spectrum: {name}"),
        note: format!(
            "{rows_are} (about {median} revolutions, Hann window, resampled in shaft angle); orders > 0: forward whirl, < 0: backward"
        ),
        x_label: "order [multiple of shaft speed]".into(),
        y_label: y_label.into(),
        z_label: "amplitude of γξ + iγη [rad]".into(),
        columns: c.orders.clone(),
        rows: c
            .rows
            .iter()
            .map(|r| (r.y, r.amplitude_rad.clone()))
            .collect(),
        marks: vec![
            (-2.0, "−2X".into()),
            (-1.0, "−1X".into()),
            (1.0, "1X".into()),
            (2.0, "2X".into()),
        ],
        decades: 4.0,
    })
}

/// The full spectrum at `speed` and the lines read off it: (+1X, -1X,
/// +2X, -2X) amplitudes [rad].
pub fn spectrum_at(a: &Analysis, speed: f64) -> Option<(SpectrumWindow, FullSpectrum, [f64; 4])> {
    let ts = a.signals.tilts.as_ref()?;
    let w = spectrum::spectrum_window(a, speed)?;
    let s = spectrum::full_spectrum(ts, w.start_s, w.end_s, (MAX_ORDER + 1.0) * w.speed_hz)?;
    let half = (3.0 * s.resolution_hz).max(0.02 * w.speed_hz);
    let read = |f: f64| s.peak_near(f, half).map_or(f64::NAN, |p| p.amplitude_rad);
    let lines = [
        read(w.speed_hz),
        read(-w.speed_hz),
        read(2.0 * w.speed_hz),
        read(-2.0 * w.speed_hz),
    ];
    Some((w, s, lines))
}

fn full_spectrum(name: &str, a: &Analysis, speed: f64, why: &str) -> Option<SpectrumChart> {
    let (w, s, lines) = spectrum_at(a, speed)?;
    let f = w.speed_hz;
    // A line no higher than the spectrum's typical level is noise: say so.
    let mut sorted: Vec<f64> = s
        .amplitude_rad
        .iter()
        .copied()
        .filter(|v| v.is_finite())
        .collect();
    sorted.sort_by(f64::total_cmp);
    let typical = sorted.get(sorted.len() / 2).copied().unwrap_or(0.0);
    let marks = [
        (2.0 * f, "2X forward", lines[2]),
        (-2.0 * f, "2X backward", lines[3]),
        (f, "1X forward", lines[0]),
        (-f, "1X backward", lines[1]),
    ]
    .into_iter()
    .filter(|m| m.2.is_finite())
    .map(|(freq_hz, what, amp)| SpectrumMark {
        freq_hz,
        amplitude: amp,
        label: if amp > NOISE_LINE_FACTOR * typical {
            format!("{what} {} rad", sci(amp, 2))
        } else {
            format!("{what}: noise ({} rad)", sci(amp, 1))
        },
    })
    .collect();
    let max = s.amplitude_rad.iter().copied().fold(0.0, f64::max);
    Some(SpectrumChart {
        title: format!("Full spectrum at {f:.2} Hz shaft speed ({why}): {name}"),
        note: format!(
            "FFT of γξ + iγη over t = {:.2} to {:.2} s ({} samples, Hann window, mean removed, resolution {:.2} Hz)",
            s.start_s, s.end_s, s.samples, s.resolution_hz
        ),
        x_label: "frequency [Hz] (positive: forward whirl, negative: backward whirl)".into(),
        y_label: "amplitude [rad]".into(),
        freq_hz: s.freq_hz,
        amplitude: s.amplitude_rad,
        log_y: true,
        floor: (max > 0.0).then_some(max * 1e-6),
        marks,
        halves: Some(("← backward whirl".into(), "forward whirl →".into())),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_in_scientific_notation() {
        assert_eq!(sci(3.5234e-3, 2), "3.52×10⁻³");
        assert_eq!(sci(4.8e-7, 1), "4.8×10⁻⁷");
        assert_eq!(sci(12.0, 0), "1×10¹");
        assert_eq!(signed(-3.25, 1), "\u{2212}3.2");
        assert_eq!(signed(-0.01, 1), "0.0");
        let h = Harmonic {
            xi: Complex::from_polar(1.0, -0.5),
            eta: -Complex::<f64>::i() * Complex::from_polar(1.0, -0.5),
        };
        assert!((forward_lag_deg(&h) - 0.5f64.to_degrees()).abs() < 1e-9);
    }
}
