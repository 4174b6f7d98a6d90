//! Crack diagnosis from a recording: the analysis chain ([`crate::analysis`])
//! gives the measured 2X Bode curve, which [`fit_data`] turns into the
//! model's data; [`paper`] inverts its two identifiers (resonance speed and
//! magnitude) the way the paper's Section 5 does, and [`fit`] fits the whole
//! curve with the model ([`model`]). Before any crack is estimated,
//! [`fault`] says which fault makes the 2X: depth and location are
//! estimated only when it is a crack (`estimate` decides and says why
//! not). The truth stored in a recording is read only after the estimate
//! is made, to give the error ([`truth`]); [`score`] does that over many
//! files. This module holds the options, the diagnosis and the entry
//! points.

pub mod calibrated;
mod estimate;
pub mod fault;
pub mod fit;
mod fit_data;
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
use crate::record::Recording;

pub use fault::{FaultDiagnosis, FaultEvidence};
pub use fit::FitResult;
pub use fit_data::fit_data;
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
    let mut d = diagnose_analysis(&a, opts, &file, rig)?;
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

/// The diagnosis of an analysed recording (no truth is looked at), on a
/// calibrated rig (when given) whose uncertainty the fit carries, with the
/// warnings of what it found.
fn diagnose_analysis(
    a: &Analysis,
    opts: &Options,
    file: &str,
    rig: Option<(&CalibratedRig, &str)>,
) -> Result<Diagnosis> {
    let mut d = estimate::estimate(a, opts, file, rig)?;
    d.warnings = warnings::warnings(a, d.detection.detected, d.fit.as_ref(), &d.fault);
    Ok(d)
}
