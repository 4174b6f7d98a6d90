//! The figures of a diagnosis and of a score report: the measured 2X Bode
//! curve with the model's curve for the estimate (amplitude and phase), the
//! contour map of the 2X resonance speed with the candidates, the estimate
//! and the truth marked, and accuracy against noise on a log axis with the
//! paper's 0.5e-4 rad marked. `crackdiag diagnose --plot-dir` also writes the
//! vibration plots of [`super::report`].

use std::path::{Path, PathBuf};

use crate::cli::write_atomically;
use crate::error::{Error, Result};
use crate::maps;
use crate::plot::{
    self, ContourChart, LabelFormat, LineChart, Marker, MarkerKind, Series, SeriesStyle,
};

use super::model::{CrackSpace, model_curve};
use super::score::Report;
use super::{Diagnosis, Options, fit_data};
use crate::analysis::Analysis;

/// The resolution the paper asks probes to resolve [rad].
pub const PAPER_RESOLUTION_RAD: f64 = 0.5e-4;

fn draw(
    path: &Path,
    f: impl FnOnce(&Path) -> std::result::Result<(), plot::PlotError>,
) -> Result<()> {
    write_atomically(path, |tmp| f(tmp).map_err(|e| Error::Model(e.to_string())))
}

fn stem(d: &Diagnosis) -> String {
    Path::new(&d.file)
        .file_name()
        .map_or_else(|| d.file.clone(), |n| n.to_string_lossy().into_owned())
}

/// The diagnosis figures' own stems (the vibration plots come on top).
const DIAGNOSIS_PLOTS: [&str; 3] = ["bode-2x-fit", "bode-2x-phase-fit", "map-candidates"];

/// The score report's figures.
const SCORE_PLOTS: [&str; 2] = ["accuracy.png", "error.png"];

/// Every file [`diagnosis_plots`] may write into `dir`, for the overwrite
/// check before work starts ([`crate::cli::check_outputs`]).
pub fn diagnosis_plot_paths(dir: &Path, ext: &str) -> Vec<PathBuf> {
    let mut paths: Vec<PathBuf> = DIAGNOSIS_PLOTS
        .iter()
        .map(|stem| dir.join(format!("{stem}.{ext}")))
        .collect();
    paths.extend(super::report::plot_paths(dir, ext));
    paths
}

/// Every file [`score_plots`] may write into `dir`.
pub fn score_plot_paths(dir: &Path) -> Vec<PathBuf> {
    SCORE_PLOTS.iter().map(|name| dir.join(name)).collect()
}

/// Writes the diagnosis figures (and the vibration plots) into `dir`.
pub fn diagnosis_plots(
    d: &Diagnosis,
    a: &Analysis,
    opts: &Options,
    dir: &Path,
    ext: &str,
) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    let name = stem(d);
    let space = CrackSpace::new(&a.signals.calibration.rig, opts.assume, opts.convention);
    let (data, _) = fit_data(a);
    // Measured forward 2X and phase.
    let measured: Vec<(f64, f64)> = data
        .points
        .iter()
        .map(|p| (p.speed_hz, p.x2.forward().norm()))
        .collect();
    let mut measured_phase: Vec<(f64, f64)> = data
        .points
        .iter()
        .map(|p| (p.speed_hz, phase_deg(p.x2.forward())))
        .collect();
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
    if let Some(e) = d.estimate
        && let Some(rotor) = space.rotor(e.depth_pct, e.location_mm)
    {
        let m = model_curve(&rotor, &data);
        let (_, rot_deg) = super::fit::residuals(&data.points, &m);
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
            .map(|(p, h)| (p.speed_hz, phase_deg(h.forward() * rot)))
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
    }
    let mut vlines = Vec::new();
    if let Some(f) = d.measured.resonance_2x_hz {
        vlines.push((f, format!("measured peak {f:.3} Hz")));
    }
    let p = dir.join(format!("{}.{ext}", DIAGNOSIS_PLOTS[0]));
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
    let p = dir.join(format!("{}.{ext}", DIAGNOSIS_PLOTS[1]));
    draw(&p, |path| {
        plot::line_chart(
            path,
            &LineChart {
                title: format!(
                    "2X forward phase (model turned by the fitted crack orientation): {name}"
                ),
                x_label: "shaft speed [Hz]".into(),
                y_label: "2X forward phase [deg] (angle of the forward whirl phasor)".into(),
                series: phase,
                vlines,
                ..Default::default()
            },
        )
    })?;
    out.push(p);
    out.push(map_plot(d, &space, dir, ext, &name)?);
    out.extend(super::report::report_plots(d, a, dir, ext, None)?);
    Ok(out)
}

/// arg in degrees, in (-180, 180]; [`unwrap`] makes a curve continuous.
fn phase_deg(z: nalgebra::Complex<f64>) -> f64 {
    z.arg().to_degrees()
}

/// Adds whole turns so that consecutive phases differ by at most 180
/// degrees: the swing through a resonance reads as one continuous drop.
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

fn map_plot(
    d: &Diagnosis,
    space: &CrackSpace,
    dir: &Path,
    ext: &str,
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
    if let Some(e) = d.estimate {
        markers.push(Marker {
            x: to_pct(e.location_mm),
            y: e.depth_pct,
            label: "estimate".into(),
            kind: MarkerKind::Estimate,
        });
    }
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
    let mut levels = Vec::new();
    if let Some(f) = d
        .paper
        .as_ref()
        .map(|p| p.resonance_2x_hz)
        .or(d.measured.resonance_2x_hz)
    {
        levels.push(f);
    }
    let chart = ContourChart {
        title: format!(
            "2X resonance speed [Hz] of a {} crack (c45 {}), with the diagnosis of {name}",
            space.model.name(),
            space.convention.name()
        ),
        x_label: "crack location L1 [% of shaft length]".into(),
        y_label: "crack depth [% of diameter]".into(),
        z_label: "2X resonance shaft speed [Hz]".into(),
        x: m.locations_pct.clone(),
        y: m.depths_pct.clone(),
        z: m.grid(|p| p.resonance_2x_hz),
        levels: Vec::new(),
        log_levels: false,
        label_format: LabelFormat::Fixed(1),
        markers,
        secondary_x: Some((
            "crack location L1 [mm]".into(),
            rig.shaft_length * 1e3 / 100.0,
        )),
    };
    let p = dir.join(format!("{}.{ext}", DIAGNOSIS_PLOTS[2]));
    draw(&p, |path| plot::contour_chart(path, &chart))?;
    Ok(p)
}

/// Accuracy and error against noise, from a score report.
pub fn score_plots(r: &Report, dir: &Path) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    let positive = |x: f64| x > 0.0 && x.is_finite();
    // One series per truth depth: share within tolerance.
    let mut depths: Vec<f64> = r
        .files
        .iter()
        .filter(|f| f.truth_crack_model != "none")
        .map(|f| f.truth_depth_pct)
        .collect();
    depths.sort_by(f64::total_cmp);
    depths.dedup();
    let mut share = Vec::new();
    let mut mae_d = Vec::new();
    let mut mae_l = Vec::new();
    for &depth in &depths {
        let mut by_noise: std::collections::BTreeMap<u64, (usize, usize, Vec<f64>, Vec<f64>)> =
            Default::default();
        for f in r.files.iter().filter(|f| {
            f.truth_depth_pct == depth
                && f.truth_crack_model != "none"
                && positive(f.noise_tilt_rad_rms)
        }) {
            let e = by_noise.entry(f.noise_tilt_rad_rms.to_bits()).or_default();
            e.0 += 1;
            e.1 += usize::from(f.within_tolerance);
            if let Some(x) = f.error_depth_pp {
                e.2.push(x.abs());
            }
            if let Some(x) = f.error_location_mm {
                e.3.push(x.abs());
            }
        }
        let mean = |v: &[f64]| {
            if v.is_empty() {
                f64::NAN
            } else {
                v.iter().sum::<f64>() / v.len() as f64
            }
        };
        share.push(Series {
            label: format!("{depth} % deep cracks"),
            points: by_noise
                .iter()
                .map(|(k, v)| (f64::from_bits(*k), 100.0 * v.1 as f64 / v.0 as f64))
                .collect(),
            style: SeriesStyle::LinePoints,
        });
        mae_d.push(Series {
            label: format!("depth error, {depth} % cracks [pp]"),
            points: by_noise
                .iter()
                .map(|(k, v)| (f64::from_bits(*k), mean(&v.2)))
                .collect(),
            style: SeriesStyle::LinePoints,
        });
        mae_l.push(Series {
            label: format!("location error, {depth} % cracks [mm]"),
            points: by_noise
                .iter()
                .map(|(k, v)| (f64::from_bits(*k), mean(&v.3)))
                .collect(),
            style: SeriesStyle::Dashed,
        });
    }
    let detect = Series {
        label: "detection rate, all cracks".into(),
        points: r
            .by_noise
            .iter()
            .filter(|x| positive(x.noise_tilt_rad_rms) && x.detection_rate.is_finite())
            .map(|x| (x.noise_tilt_rad_rms, 100.0 * x.detection_rate))
            .collect(),
        style: SeriesStyle::Dashed,
    };
    if share.iter().all(|s| s.points.is_empty()) {
        return Ok(out);
    }
    share.push(detect);
    let vline = vec![(PAPER_RESOLUTION_RAD, "paper: 0.5e-4 rad".to_string())];
    let p = dir.join(SCORE_PLOTS[0]);
    draw(&p, |path| {
        plot::line_chart(
            path,
            &LineChart {
                title: format!(
                    "Diagnoses within {} pp of depth and {} % of the shaft length, against probe noise",
                    r.tolerance.depth_pp, r.tolerance.location_pct
                ),
                x_label: "probe noise, equivalent tilt [rad RMS per sample]".into(),
                y_label: "share of runs [%]".into(),
                series: share,
                log_x: true,
                vlines: vline.clone(),
                ..Default::default()
            },
        )
    })?;
    out.push(p);
    mae_d.extend(mae_l);
    // Errors that are all zero or missing (no estimates) have no point on a
    // log axis: the plot is left out rather than failing a report whose
    // other files are written.
    let drawable = |s: &Series| s.points.iter().any(|&(x, y)| positive(x) && positive(y));
    if !mae_d.iter().any(drawable) {
        return Ok(out);
    }
    let p = dir.join(SCORE_PLOTS[1]);
    draw(&p, |path| {
        plot::line_chart(
            path,
            &LineChart {
                title: "Mean absolute error of the estimate against probe noise".into(),
                x_label: "probe noise, equivalent tilt [rad RMS per sample]".into(),
                y_label: "mean absolute error [pp of depth or mm]".into(),
                series: mae_d,
                log_x: true,
                log_y: true,
                vlines: vline,
                ..Default::default()
            },
        )
    })?;
    out.push(p);
    Ok(out)
}
