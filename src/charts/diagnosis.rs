//! The charts of one diagnosis (`crackdiag diagnose --plot-dir`): the
//! measured 2X Bode curve with the model's curve for the estimate (amplitude
//! and phase), and the contour map of the 2X resonance speed with the
//! candidates, the estimate and the truth marked; the vibration plots of
//! [`super::vibration`] come with them.

use std::path::{Path, PathBuf};

use crate::analysis::Analysis;
use crate::diagnose::fit::residuals;
use crate::diagnose::model::{CrackSpace, FitData, model_curve};
use crate::diagnose::{Diagnosis, Options, fit_data};
use crate::error::Result;
use crate::maps;
use crate::plot::{self, LineChart, Marker, MarkerKind, Series, SeriesStyle};

use super::vibration::lag_deg;
use super::{Format, chart_path, draw, recording_name, vibration};

/// The diagnosis charts' own stems (the vibration plots come on top).
const STEMS: [&str; 3] = ["bode-2x-fit", "bode-2x-phase-fit", "map-candidates"];

/// Every file [`write`] may write into `dir`, for the overwrite check
/// before work starts ([`crate::output::check_outputs`]).
pub fn paths(dir: &Path, format: Format) -> Vec<PathBuf> {
    let mut paths: Vec<PathBuf> = STEMS
        .iter()
        .map(|stem| chart_path(dir, stem, format))
        .collect();
    paths.extend(vibration::paths(dir, format));
    paths
}

/// Writes the diagnosis charts (and the vibration plots) into `dir`.
pub fn write(
    d: &Diagnosis,
    a: &Analysis,
    opts: &Options,
    dir: &Path,
    format: Format,
) -> Result<Vec<PathBuf>> {
    let name = recording_name(&d.file);
    let space = CrackSpace::new(&a.signals.calibration.rig, opts.assume, opts.convention);
    let (data, _) = fit_data(a);
    let (amp, phase) = bode_2x_series(d, a, &space, &data);
    let mut vlines = Vec::new();
    if let Some(f) = d.measured.resonance_2x_hz {
        vlines.push((f, format!("measured peak {f:.3} Hz")));
    }
    let mut out = Vec::new();
    let p = chart_path(dir, STEMS[0], format);
    draw(&p, |path| {
        plot::line_chart(
            path,
            &LineChart {
                title: format!("2X forward tilt against shaft speed: {name}"),
                x_label: "shaft speed [Hz]".into(),
                y_label: "2X forward tilt amplitude [rad]".into(),
                series: amp,
                log_y: true,
                vlines: vlines.clone(),
                ..Default::default()
            },
        )
    })?;
    out.push(p);
    let p = chart_path(dir, STEMS[1], format);
    draw(&p, |path| {
        plot::line_chart(
            path,
            &LineChart {
                title: format!(
                    "2X forward phase lag (model turned by the fitted crack orientation): {name}"
                ),
                x_label: "shaft speed [Hz]".into(),
                y_label: "phase lag behind the keyphasor [deg]".into(),
                series: phase,
                vlines,
                ..Default::default()
            },
        )
    })?;
    out.push(p);
    out.push(map_plot(d, &space, dir, format, &name)?);
    out.extend(vibration::write(d, a, dir, format, None)?);
    Ok(out)
}

/// The 2X curves of the two Bode charts, amplitude and phase: the measured
/// forward 2X, and with an estimate the model's for it (plus, on a ramp,
/// the steady state the sweep shifts the peak from).
fn bode_2x_series(
    d: &Diagnosis,
    a: &Analysis,
    space: &CrackSpace,
    data: &FitData,
) -> (Vec<Series>, Vec<Series>) {
    let measured: Vec<(f64, f64)> = data
        .points
        .iter()
        .map(|p| (p.speed_hz, p.x2.forward().norm()))
        .collect();
    let mut measured_phase: Vec<(f64, f64)> = data
        .points
        .iter()
        .map(|p| (p.speed_hz, lag_deg(p.x2.forward())))
        .collect();
    // From the first point's lag in [0, 360), as `crackdiag report`'s Bode
    // plot draws it, so that the two charts of one run read alike.
    unwrap(&mut measured_phase);
    let style = if data.points.len() > 200 {
        SeriesStyle::Points
    } else {
        SeriesStyle::LinePoints
    };
    let mut amp = vec![Series {
        label: format!("measured ({})", a.bode.source),
        points: measured,
        style,
    }];
    let mut phase = vec![Series {
        label: "measured".into(),
        points: measured_phase,
        style,
    }];
    let Some(e) = d.estimate else {
        return (amp, phase);
    };
    let Some(rotor) = space.rotor(e.depth_pct, e.location_mm) else {
        return (amp, phase);
    };
    let m = model_curve(&rotor, data);
    let (_, rot_deg) = residuals(&data.points, &m);
    let rot = nalgebra::Complex::from_polar(1.0, rot_deg.to_radians());
    let label = format!(
        "model, {} {:.2} % at {:.2} mm",
        d.assume, e.depth_pct, e.location_mm
    );
    amp.push(Series {
        label: label.clone(),
        points: data
            .points
            .iter()
            .zip(&m)
            .map(|(p, h)| (p.speed_hz, h.forward().norm()))
            .collect(),
        style: SeriesStyle::Solid,
    });
    let mut model_phase: Vec<(f64, f64)> = data
        .points
        .iter()
        .zip(&m)
        .map(|(p, h)| (p.speed_hz, lag_deg(h.forward() * rot)))
        .collect();
    unwrap(&mut model_phase);
    // Both curves start on the same turn.
    if let (Some(a), Some(b)) = (phase[0].points.first(), model_phase.first()) {
        let shift = 360.0 * ((a.1 - b.1) / 360.0).round();
        model_phase.iter_mut().for_each(|p| p.1 += shift);
    }
    phase.push(Series {
        label,
        points: model_phase,
        style: SeriesStyle::Solid,
    });
    if data.transient.is_some() {
        let (lo, hi) = (a.profile.min_hz, a.profile.max_hz);
        amp.push(Series {
            label: "model, steady state (no sweep)".into(),
            points: (0..=400)
                .map(|k| {
                    let f = lo + (hi - lo) * k as f64 / 400.0;
                    (f, rotor.steady_state(f).tilt_2x.forward().norm())
                })
                .collect(),
            style: SeriesStyle::Dashed,
        });
    }
    (amp, phase)
}

/// Adds whole turns so that consecutive phases differ by at most 180
/// degrees: the swing through a resonance reads as one continuous rise of
/// the lag.
fn unwrap(points: &mut [(f64, f64)]) {
    let mut offset = 0.0;
    let mut prev: Option<f64> = None;
    for p in points.iter_mut() {
        let raw = p.1;
        if let Some(q) = prev {
            let jump = raw + offset - q;
            offset -= 360.0 * (jump / 360.0).round();
        }
        p.1 = raw + offset;
        prev = Some(p.1);
    }
}

/// The 2X resonance map of the assumed crack model with the candidates,
/// the estimate and (for a simulated run) the truth marked.
fn map_plot(
    d: &Diagnosis,
    space: &CrackSpace,
    dir: &Path,
    format: Format,
    name: &str,
) -> Result<PathBuf> {
    let rig = &space.rig;
    let depths: Vec<f64> = (0..=30)
        .map(|k| 2.0 * k as f64)
        .filter(|&x| x <= space.max_depth_pct)
        .collect();
    let l_pct_max = 100.0 * space.max_location_mm / (rig.shaft_length * 1e3);
    let locs: Vec<f64> = (0..=24).map(|k| l_pct_max * k as f64 / 24.0).collect();
    let m = maps::map(rig, space.model, space.convention, &depths, &locs)?;
    let to_pct = |mm: f64| 100.0 * mm / (rig.shaft_length * 1e3);
    let mut markers: Vec<Marker> = d
        .candidates
        .iter()
        .enumerate()
        .map(|(k, c)| Marker {
            x: to_pct(c.location_mm),
            y: c.depth_pct,
            label: format!("candidate {}", k + 1),
            kind: MarkerKind::Candidate,
        })
        .collect();
    if let Some(t) = &d.truth
        && t.model != "none"
    {
        markers.push(Marker {
            x: to_pct(t.location_mm),
            y: t.depth_pct,
            label: format!("truth ({})", t.model),
            kind: MarkerKind::Truth,
        });
    }
    if let Some(e) = d.estimate {
        markers.push(Marker {
            x: to_pct(e.location_mm),
            y: e.depth_pct,
            label: "estimate".into(),
            kind: MarkerKind::Estimate,
        });
    }
    let mut chart = super::model::map_chart(
        rig,
        &m,
        format!(
            "2X resonance speed [Hz] of a {} crack (c45 {}), with the diagnosis of {name}",
            space.model.name(),
            space.convention.name()
        ),
        "2X resonance shaft speed [Hz]",
        m.grid(|p| p.resonance_2x_hz),
        false,
    );
    chart.markers = markers;
    let p = chart_path(dir, STEMS[2], format);
    draw(&p, |path| plot::contour_chart(path, &chart))?;
    Ok(p)
}
