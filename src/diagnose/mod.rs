//! Crack diagnosis from a recording: the analysis chain ([`crate::analysis`])
//! gives the measured 2X Bode curve; [`paper`] inverts its two identifiers
//! (resonance speed and magnitude) the way the paper's Section 5 does, and
//! [`fit`] fits the whole curve with the model ([`model`]). The truth stored
//! in a recording is read only after the estimate is made, to report the
//! error ([`truth`]); [`score`] does that over many files. Before any crack
//! is estimated, [`fault`] says which fault makes the 2X: depth and
//! location are estimated only when it is a crack.

pub mod calibrated;
pub mod fault;
pub mod fit;
pub mod model;
pub mod paper;
pub mod score;

pub mod text;
pub mod truth;
pub mod warnings;

use std::path::Path;

use serde::Serialize;

use crate::analysis::{self, Analysis, ReadOptions, SignalSummary};
use crate::calibrate::rig_file::CalibratedRig;
use crate::crack::{C45Convention, CrackModel};
use crate::error::{Error, Result};
use crate::faults::FaultClass;
use crate::record::Recording;

pub use fault::{FaultDiagnosis, FaultEvidence};
pub use fit::FitResult;
pub use model::{CrackSpace, FitData, FitPoint, Transient};
pub use paper::{Candidate, PaperResult};
pub use truth::Truth;
pub use warnings::{Warning, WarningKind};

/// Which diagnostic procedure (also `crackdiag --method`'s values).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// Fit the whole 2X Bode curve, amplitude and phase (default)
    Fit,
    /// The paper's Section 5: resonance speed picks a contour, magnitude the point
    Paper,
}

/// How to diagnose.
#[derive(Debug, Clone, Copy)]
pub struct Options {
    pub method: Method,
    /// The crack model the analyzer assumes (may differ from the data's).
    pub assume: CrackModel,
    pub convention: C45Convention,
    pub false_alarm_rate: f64,
    pub allow_incomplete: bool,
    /// Keep the tilt series (for spectra in reports).
    pub keep_tilts: bool,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            method: Method::Fit,
            assume: CrackModel::Gfc,
            convention: C45Convention::Full,
            false_alarm_rate: analysis::bode::DEFAULT_FALSE_ALARM_RATE,
            allow_incomplete: false,
            keep_tilts: false,
        }
    }
}

/// What was measured, before any crack model.
#[derive(Debug, Clone, Serialize)]
pub struct Measured {
    /// Apparent 2X resonance: shaft speed of the 2X peak [Hz] and the
    /// forward 2X amplitude there [rad]. On a ramp, shifted by the sweep.
    pub resonance_2x_hz: Option<f64>,
    pub peak_2x_rad: Option<f64>,
    /// Speed spacing of the Bode points and how many the peak fit used.
    pub spacing_hz: Option<f64>,
    pub peak_points: usize,
    /// Measured tilt noise per sample [rad RMS], and the part the scatter showed.
    pub noise_rad_rms: f64,
    pub noise_scatter_rad_rms: f64,
    pub bode_points: usize,
    pub bode_source: &'static str,
}

/// The crack estimate.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Estimate {
    pub depth_pct: f64,
    pub location_mm: f64,
    /// One standard deviation (fit method only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub depth_std_pp: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub location_std_mm: Option<f64>,
}

/// Estimate minus truth.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct EstimateError {
    pub depth_pp: f64,
    pub location_mm: f64,
}

/// The profile the estimate came from.
#[derive(Debug, Clone, Serialize)]
pub struct ProfileSummary {
    pub kind: &'static str,
    pub min_hz: f64,
    pub max_hz: f64,
    pub rate_hz_per_s: f64,
    pub plateaus: usize,
    /// What the test plan in the metadata says, for comparison.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stated: Option<String>,
    /// How the sweep's shift of the peak was handled.
    pub ramp_handling: &'static str,
}

/// One file's diagnosis, as `crackdiag diagnose --json` prints it.
#[derive(Debug, Clone, Serialize)]
pub struct Diagnosis {
    pub file: String,
    pub method: Method,
    pub assume: &'static str,
    pub c45: &'static str,
    pub profile: ProfileSummary,
    pub signals: SignalSummary,
    /// A crack detected: 2X above the noise (`detection`) and classed as a
    /// crack (`fault`).
    pub detected: bool,
    /// The 2X detection test.
    pub detection: analysis::Detection,
    /// Which fault makes the 2X, with its evidence.
    pub fault: FaultDiagnosis,
    pub measured: Measured,
    pub candidates: Vec<Candidate>,
    pub ambiguous: bool,
    pub estimate: Option<Estimate>,
    /// Why there is no estimate, when there is none.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub no_estimate_reason: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub paper: Option<PaperResult>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fit: Option<FitResult>,
    /// Stated probe noise from the metadata [rad RMS] (for grouping scores).
    pub stated_noise_rad_rms: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub truth: Option<Truth>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<EstimateError>,
    /// Conditions under which the numbers are less than they look.
    pub warnings: Vec<Warning>,
    /// What the reader should know (an incomplete file analysed, no crack found...).
    pub notes: Vec<String>,
    /// Which rig the model used.
    pub rig: RigUsed,
}

/// The rig the diagnosis modelled the machine with.
#[derive(Debug, Clone, Serialize)]
pub struct RigUsed {
    /// `nominal` (the recording's calibration metadata) or `calibrated`.
    pub source: &'static str,
    /// The calibrated rig file, when one was given.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub file: Option<String>,
    /// Whether slow-roll runout vectors were subtracted from 1X and 2X.
    pub runout_compensated: bool,
}

impl RigUsed {
    fn of(rig: Option<(&CalibratedRig, &str)>) -> RigUsed {
        match rig {
            None => RigUsed {
                source: "nominal",
                file: None,
                runout_compensated: false,
            },
            Some((r, file)) => RigUsed {
                source: "calibrated",
                file: Some(file.to_string()),
                runout_compensated: r.runout.is_some(),
            },
        }
    }
}

/// Diagnoses the recording at `path` on its nominal rig.
pub fn diagnose(path: &Path, opts: &Options) -> Result<(Diagnosis, Analysis)> {
    diagnose_with(path, opts, None)
}

/// Diagnoses the recording at `path`; with `rig` (a calibrated rig and the
/// name of its file) on that rig, runout compensated, with the
/// calibration's uncertainty in the estimate's.
pub fn diagnose_with(
    path: &Path,
    opts: &Options,
    rig: Option<(&CalibratedRig, &str)>,
) -> Result<(Diagnosis, Analysis)> {
    let rec = if opts.allow_incomplete {
        Recording::open_prefix(path)?
    } else {
        Recording::open(path)?
    };
    diagnose_recording(&rec, opts, rig)
}

/// [`diagnose_with`] on a recording already open (for a caller that reads
/// it for something else too, such as scoring).
pub fn diagnose_recording(
    rec: &Recording,
    opts: &Options,
    rig: Option<(&CalibratedRig, &str)>,
) -> Result<(Diagnosis, Analysis)> {
    let read = ReadOptions {
        allow_incomplete: opts.allow_incomplete,
        keep_tilts: opts.keep_tilts,
    };
    let mut signals = analysis::Signals::from_recording(rec, read)?;
    let file = rec.path().display().to_string();
    if signals.pulses.len() < 2 {
        return Err(Error::Unsuitable {
            path: file,
            problem: "the shaft does not turn in this recording (no keyphasor pulses): a record at rest, \
                      such as a tap test, calibrates the rig (crackdiag calibrate); a diagnosis needs a run"
                .into(),
        });
    }
    if let Some((r, _)) = rig {
        calibrated::apply(r, &mut signals, &file)?;
    }
    let a = analysis::analyse_signals(signals, opts.false_alarm_rate)?;
    let mut d = diagnose_analysis_with(&a, opts, &file, rig)?;
    // Truth only now, after the estimate.
    d.truth = truth::read(rec)?;
    d.error = match (&d.truth, &d.estimate) {
        (Some(t), Some(e)) if t.model != "none" => Some(EstimateError {
            depth_pp: e.depth_pct - t.depth_pct,
            location_mm: e.location_mm - t.location_mm,
        }),
        _ => None,
    };
    Ok((d, a))
}

/// The diagnosis of an analysed recording (no truth is looked at), with the
/// warnings of what it found.
pub fn diagnose_analysis(a: &Analysis, opts: &Options, file: &str) -> Result<Diagnosis> {
    diagnose_analysis_with(a, opts, file, None)
}

/// [`diagnose_analysis`] on a calibrated rig (when given), whose
/// uncertainty the fit carries.
fn diagnose_analysis_with(
    a: &Analysis,
    opts: &Options,
    file: &str,
    rig: Option<(&CalibratedRig, &str)>,
) -> Result<Diagnosis> {
    let mut d = estimate(a, opts, file, rig)?;
    d.warnings = warnings::warnings(a, d.detection.detected, d.fit.as_ref(), &d.fault);
    Ok(d)
}

/// [`diagnose_analysis`] before the warnings: detection, then the estimate
/// by the chosen method where there is a crack to estimate.
fn estimate(
    a: &Analysis,
    opts: &Options,
    file: &str,
    rig: Option<(&CalibratedRig, &str)>,
) -> Result<Diagnosis> {
    let cal = &a.signals.calibration;
    let space = CrackSpace::new(&cal.rig, opts.assume, opts.convention);
    let mut notes = Vec::new();
    if !a.signals.complete {
        notes.push(format!(
            "the file is incomplete; only its intact prefix ({:.3} s) was analysed: {}",
            a.signals.duration_s(),
            a.signals.problem.as_deref().unwrap_or("cut short")
        ));
    }
    let measured = Measured {
        resonance_2x_hz: a.peak.map(|p| p.speed_hz),
        peak_2x_rad: a.peak.map(|p| p.forward_2x_rad),
        spacing_hz: a.peak.map(|p| p.spacing_hz),
        peak_points: a.peak.map_or(0, |p| p.points_used),
        noise_rad_rms: a.floor.tilt_rad_rms,
        noise_scatter_rad_rms: a.floor.scatter_rad_rms,
        bode_points: a.bode.points.len(),
        bode_source: a.bode.source,
    };
    let (data, seed) = fit_data(a);
    let fault = fault::classify(a, &space, &data);
    let ramp_handling = match (a.profile.kind.is_ramp(), opts.method) {
        (false, _) => "none needed: settled plateaus are steady-state points",
        (true, Method::Fit) => {
            "the transient is modelled: the fit simulates the rotor along the measured speed over the whole ramp"
        }
        (true, Method::Paper) => {
            "the identifiers are corrected by the transient model's shift of the apparent peak"
        }
    };
    let profile = ProfileSummary {
        kind: a.profile.kind.name(),
        min_hz: a.profile.min_hz,
        max_hz: a.profile.max_hz,
        rate_hz_per_s: a.profile.rate_hz_per_s,
        plateaus: a.profile.plateaus.len(),
        stated: cal.stated_profile.clone(),
        ramp_handling,
    };
    let mut d = Diagnosis {
        file: file.to_string(),
        method: opts.method,
        assume: opts.assume.name(),
        c45: opts.convention.name(),
        profile,
        signals: a.signal_summary(),
        detected: a.detection.detected && fault.class == FaultClass::Crack,
        detection: a.detection,
        fault,
        measured,
        candidates: Vec::new(),
        ambiguous: false,
        estimate: None,
        no_estimate_reason: None,
        paper: None,
        fit: None,
        stated_noise_rad_rms: cal.stated_noise_rad_rms,
        truth: None,
        error: None,
        warnings: Vec::new(),
        notes,
        rig: RigUsed::of(rig),
    };
    if a.profile.kind == analysis::ProfileKind::Constant {
        d.notes
            .push("a constant-speed run has no Bode curve: detection only".into());
        d.no_estimate_reason = Some("a constant-speed run has no Bode curve".into());
        return Ok(d);
    }
    if !d.detection.detected {
        d.notes.push(format!(
            "no crack detected: no 2X above the noise floor at a false-alarm rate of {}",
            opts.false_alarm_rate
        ));
        d.no_estimate_reason = Some("no 2X above the noise".into());
        return Ok(d);
    }
    if d.fault.class != FaultClass::Crack {
        d.no_estimate_reason = Some(format!(
            "the 2X is classed as {} ({}); a depth and location are estimated for a crack only",
            d.fault.class.name(),
            d.fault.reason
        ));
        return Ok(d);
    }
    if opts.assume == CrackModel::None {
        d.no_estimate_reason = Some("the assumed crack model is none".into());
        return Ok(d);
    }
    match opts.method {
        Method::Paper => {
            let (Some(f), Some(amp)) = (d.measured.resonance_2x_hz, d.measured.peak_2x_rad) else {
                return Ok(d);
            };
            let p = paper::paper(&space, f, amp, &data);
            d.candidates = p.candidates.clone();
            d.ambiguous = p.candidates.len() > 1;
            d.estimate = p.candidates.first().map(|c| Estimate {
                depth_pct: c.depth_pct,
                location_mm: c.location_mm,
                depth_std_pp: None,
                location_std_mm: None,
            });
            if p.candidates.is_empty() {
                d.notes.push(format!(
                    "no {} crack on the rig has a 2X peak of {:.4e} rad at {:.4} Hz",
                    opts.assume.name(),
                    p.peak_2x_rad,
                    p.resonance_2x_hz
                ));
            }
            d.paper = Some(p);
        }
        Method::Fit => {
            let perturbations = match rig {
                Some((r, _)) => {
                    let (p, notes) = calibrated::perturbations(r, &cal.probes, &data.points)?;
                    d.notes.extend(notes);
                    p
                }
                None => Vec::new(),
            };
            if let Some(r) = fit::fit_with(&space, &data, &seed, &perturbations) {
                d.candidates = std::iter::once(Candidate {
                    depth_pct: r.depth_pct,
                    location_mm: r.location_mm,
                })
                .chain(
                    r.alternatives
                        .iter()
                        .filter(|x| x.delta_chi2 < fit::CHI2_2DOF_95 * r.chi2_reduced.max(1.0))
                        .map(|x| Candidate {
                            depth_pct: x.depth_pct,
                            location_mm: x.location_mm,
                        }),
                )
                .collect();
                d.ambiguous = r.ambiguous;
                d.estimate = Some(Estimate {
                    depth_pct: r.depth_pct,
                    location_mm: r.location_mm,
                    depth_std_pp: Some(r.depth_std_pp),
                    location_std_mm: Some(r.location_std_mm),
                });
                d.fit = Some(r);
            }
        }
    }
    if d.estimate.is_none() {
        d.no_estimate_reason = Some(format!(
            "no {} crack on the rig matches the measured 2X",
            opts.assume.name()
        ));
    }
    Ok(d)
}

/// Seconds before the transient window in which the model starts from the
/// steady state and is not compared (six decay time constants of the rig).
const TRANSIENT_LEAD_S: f64 = 3.0;
/// Revolutions the transient model simulates at most, centred on the
/// apparent peak. The steady model's error off resonance falls only as the
/// square of the detuning (about `n' / delta^2` relative, with `n'` the 2X
/// frequency's sweep rate): with a window of 8 s either side of the peak it
/// was 0.1 to 1 % of the 2X at the window's edges, far above the noise of a
/// fine probe, and the fit's stated uncertainty missed the truth. The whole
/// ramp is therefore simulated; past this many revolutions (about 330 s at
/// 60 Hz, already 8 Hz of detuning either side on a 0.05 Hz/s ramp, where
/// the steady model is within 1e-4 of the 2X) the rest is steady.
const MAX_TRANSIENT_REVOLUTIONS: usize = 20_000;
/// Revolutions averaged into one point outside the transient window, where
/// the 2X changes slowly with speed.
const STEADY_BIN_REVOLUTIONS: usize = 8;
/// Revolutions averaged into one point of the grid's seed data, near the
/// apparent peak (within [`SEED_NEAR_PEAK_HZ`]) and away from it.
const SEED_BIN_REVOLUTIONS: [usize; 2] = [8, 64];
const SEED_NEAR_PEAK_HZ: f64 = 2.0;

/// How many times more revolutions each steady and seed bin holds: one for a
/// ramp of at most [`MAX_TRANSIENT_REVOLUTIONS`] (every bundled ramp), and
/// proportionally more for a longer one, so that the model's points, and
/// with them the cost of every evaluation of the fit and the fault
/// classification, stop growing with the run's length (a one-hour run-up
/// has 207 000 revolutions). The bins then span at most `8 / 20000` of the
/// ramp's speed range each (0.01 Hz on 25 Hz), narrower than the bundled
/// run-up's eight-revolution bins (0.03 to 0.04 Hz), over which the 2X
/// changes by a second-order amount only.
fn bin_widening(revolutions: usize) -> usize {
    revolutions.div_ceil(MAX_TRANSIENT_REVOLUTIONS).max(1)
}

/// The points the model is fitted to, and the binned seed version.
pub fn fit_data(a: &Analysis) -> (FitData, FitData) {
    let pts = &a.bode.points;
    let point = |p: &analysis::BodePoint, revolution: Option<u64>| FitPoint {
        speed_hz: p.speed_hz,
        x2: p.x2,
        weight: if p.variance > 0.0 {
            1.0 / p.variance
        } else {
            1e30
        },
        revolution,
    };
    if !a.profile.kind.is_ramp() {
        let data = FitData {
            points: pts.iter().map(|p| point(p, None)).collect(),
            transient: None,
        };
        return (data.clone(), data);
    }
    let revs = &a.signals.revolutions;
    let f_peak = a.peak.map_or(f64::NAN, |p| p.speed_hz);
    let t_peak = revs
        .iter()
        .min_by(|x, y| {
            (x.speed_hz - f_peak)
                .abs()
                .total_cmp(&(y.speed_hz - f_peak).abs())
        })
        .map_or(0.0, |r| 0.5 * (r.start_s + r.end_s));
    let (t_first, t_last) = (
        revs.first().map_or(0.0, |r| r.start_s),
        revs.last().map_or(0.0, |r| r.end_s),
    );
    let (start, end) = if revs.len() <= MAX_TRANSIENT_REVOLUTIONS {
        (t_first, t_last)
    } else {
        let k_peak = revs.partition_point(|r| r.end_s <= t_peak);
        let lo = k_peak
            .saturating_sub(MAX_TRANSIENT_REVOLUTIONS / 2)
            .min(revs.len() - MAX_TRANSIENT_REVOLUTIONS);
        let hi = lo + MAX_TRANSIENT_REVOLUTIONS - 1;
        let start = if lo == 0 {
            t_first
        } else {
            (revs[lo].start_s - TRANSIENT_LEAD_S).max(t_first)
        };
        (start, revs[hi].end_s)
    };
    let compare_from = if start <= t_first {
        t_first
    } else {
        start + TRANSIENT_LEAD_S
    };
    let in_window: Vec<&crate::daq::RevolutionSummary> = revs
        .iter()
        .filter(|r| r.start_s >= start && r.end_s <= end)
        .collect();
    let mut pulses: Vec<(u64, f64)> = in_window
        .iter()
        .map(|r| (r.revolution, r.start_s))
        .collect();
    if let Some(last) = in_window.last() {
        pulses.push((last.revolution + 1, last.end_s));
    }
    // Pulses must be consecutive for the model's revolutions to line up.
    let consecutive = pulses.windows(2).all(|w| w[1].0 == w[0].0 + 1);
    let transient = if consecutive && !a.profile.kind.is_ramp() {
        None
    } else if consecutive {
        model::PulseProfile::fit(&pulses, start).map(|profile| Transient {
            start_s: start,
            end_s: end,
            profile,
            pulses: pulses.clone(),
            sample_rate_hz: model::MODEL_SAMPLES_PER_REV
                * in_window.iter().map(|r| r.speed_hz).fold(1.0, f64::max),
        })
    } else {
        None
    };
    // Inside the window one point per revolution (the transient model's);
    // outside, bins of the steady model.
    let widen = bin_widening(revs.len());
    let steady_bin = STEADY_BIN_REVOLUTIONS * widen;
    let mut points = Vec::new();
    let mut k = 0;
    while k < pts.len() {
        let r = &revs[k];
        if transient.is_some() && r.start_s >= compare_from && r.end_s <= end {
            points.push(point(&pts[k], Some(r.revolution)));
            k += 1;
            continue;
        }
        let mut n = 1;
        while n < steady_bin
            && k + n < pts.len()
            && !(transient.is_some()
                && revs[k + n].start_s >= compare_from
                && revs[k + n].end_s <= end)
        {
            n += 1;
        }
        points.push(binned(&pts[k..k + n], &a.floor));
        k += n;
    }
    // Seed: steady model on bins, finer near the apparent peak.
    let mut seed = Vec::new();
    let mut k = 0;
    while k < pts.len() {
        let near = (pts[k].speed_hz - f_peak).abs() < SEED_NEAR_PEAK_HZ;
        let n = SEED_BIN_REVOLUTIONS[usize::from(!near)] * widen;
        let chunk = &pts[k..(k + n).min(pts.len())];
        seed.push(binned(chunk, &a.floor));
        k += n;
    }
    (
        FitData { points, transient },
        FitData {
            points: seed,
            transient: None,
        },
    )
}

/// The mean of consecutive revolutions as one steady-model point.
fn binned(chunk: &[analysis::BodePoint], floor: &analysis::NoiseFloor) -> FitPoint {
    let m = chunk.len() as f64;
    let (xi, eta) = chunk.iter().fold(
        (
            nalgebra::Complex::<f64>::default(),
            nalgebra::Complex::<f64>::default(),
        ),
        |(a, b), p| (a + p.x2.xi, b + p.x2.eta),
    );
    let speed = chunk.iter().map(|p| p.speed_hz).sum::<f64>() / m;
    let revolutions: usize = chunk.iter().map(|p| p.revolutions).sum();
    let var = floor.phasor_variance(speed, revolutions);
    FitPoint {
        speed_hz: speed,
        x2: crate::dynamics::harmonic::Harmonic {
            xi: xi / m,
            eta: eta / m,
        },
        weight: if var > 0.0 { 1.0 / var } else { 1e30 },
        revolution: None,
    }
}
