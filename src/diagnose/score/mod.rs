//! Scoring diagnoses against the truth over a dataset: per file (detected,
//! estimate, error, within tolerance), per stated noise level (detection
//! rate, false alarms, mean absolute errors, share within tolerance, share
//! ambiguous) and per crack and noise level, with the noise level at which
//! diagnosis of each crack depth stops working (the share within tolerance
//! falls below one half), a confusion matrix of the fault classes per
//! noise level, and the crack errors of runs where a crack shares the rotor
//! with another fault, apart from the rest. Estimates can come from
//! `crackdiag` itself or from someone else's pipeline (a JSON-lines file),
//! scored the same way.
//!
//! Everything here is ordered by file name and free of timings, so the same
//! files give the same scores whatever the job count.
//!
//! [`tables`] groups the scores, [`markdown`] writes them out for a reader,
//! [`external`] reads and scores another pipeline's estimates.

mod external;
mod markdown;
mod tables;

use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::diagnose::{Diagnosis, Truth};
use crate::error::{Error, Result};
use crate::faults::FaultClass;

pub use external::{Estimates, ExternalEstimate, read_estimates, score_external};
pub use tables::{Breakdown, Confusion, Scores, SummaryRow, tabulate};

/// What counts as a correct diagnosis.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Tolerance {
    pub depth_pp: f64,
    /// Location tolerance as a share of each file's shaft length [%].
    pub location_pct: f64,
}

impl Tolerance {
    /// The location tolerance on a shaft of `shaft_mm` [mm].
    pub fn location_mm(&self, shaft_mm: f64) -> f64 {
        self.location_pct / 100.0 * shaft_mm
    }
}

/// One file's outcome: a row of `results.csv`. Its column names mean what
/// they mean in a dataset's `manifest.csv` (`case_id`, `file`, `truth_...`,
/// `noise_tilt_rad_rms`, from the recording's metadata), with `est_...` for
/// the estimate and `error_...` for estimate minus truth, so the two tables
/// join on `case_id` and no name stands for two things.
#[derive(Debug, Clone, Serialize)]
pub struct FileScore {
    /// The recording's file stem: a dataset's case id.
    pub case_id: String,
    pub file: String,
    /// The probe noise the recording states (`noise.tilt_rad_rms`).
    pub noise_tilt_rad_rms: f64,
    /// The shaft length the recording states (`rig.shaft_length_mm`).
    pub rig_shaft_length_mm: f64,
    pub truth_crack_model: String,
    pub truth_depth_pct: f64,
    pub truth_location_mm: f64,
    /// The run's fault label and the faults present beside the crack
    /// (`+`-joined, empty for none), from the truth.
    pub truth_fault_class: FaultClass,
    pub truth_other_faults: String,
    /// How the true crack breathes (`gaping`, `cosine`, `response`; empty
    /// uncracked).
    pub truth_crack_breathing: String,
    /// The class the diagnosis gave (none for a failure).
    pub est_fault_class: Option<FaultClass>,
    pub detected: bool,
    pub est_depth_pct: Option<f64>,
    pub est_location_mm: Option<f64>,
    pub error_depth_pp: Option<f64>,
    pub error_location_mm: Option<f64>,
    pub within_tolerance: bool,
    pub ambiguous: bool,
    /// Why a file could not be diagnosed (then it counts as a miss).
    pub failure: Option<String>,
}

impl FileScore {
    pub(super) fn cracked(&self) -> bool {
        self.truth_crack_model != "none"
    }

    pub(super) fn set_faults(&mut self, truth: TruthFaults, est: Option<FaultClass>) {
        self.truth_fault_class = truth.class;
        self.truth_other_faults = truth.others;
        self.truth_crack_breathing = truth.breathing;
        self.est_fault_class = est;
    }
}

/// What the truth says of a run's faults: its label and the faults other
/// than the crack.
#[derive(Debug, Clone, PartialEq)]
pub struct TruthFaults {
    pub class: FaultClass,
    pub others: String,
    pub breathing: String,
}

impl TruthFaults {
    pub fn of(t: Option<&Truth>) -> TruthFaults {
        match t {
            Some(t) => TruthFaults {
                class: t.fault_class,
                others: t
                    .faults
                    .iter()
                    .filter(|c| **c != FaultClass::Crack)
                    .map(|c| c.name())
                    .collect::<Vec<_>>()
                    .join("+"),
                breathing: t.breathing.clone(),
            },
            None => TruthFaults {
                class: FaultClass::Unknown,
                others: String::new(),
                breathing: String::new(),
            },
        }
    }
}

/// The case id of a recording: its file stem.
pub fn case_id(name: &str) -> String {
    Path::new(name)
        .file_stem()
        .map_or_else(|| name.to_string(), |s| s.to_string_lossy().into_owned())
}

/// Scores one diagnosis (which must carry the truth).
pub fn score_diagnosis(d: &Diagnosis, name: &str, shaft_mm: f64, tol: &Tolerance) -> FileScore {
    let truth = d.truth.as_ref();
    let est = d.estimate;
    let mut s = from_parts(
        name,
        d.stated_noise_rad_rms.unwrap_or(f64::NAN),
        shaft_mm,
        truth.map_or("unknown", |t| t.model.as_str()),
        truth.map_or(f64::NAN, |t| t.depth_pct),
        truth.map_or(f64::NAN, |t| t.location_mm),
        d.detected,
        est.map(|e| (e.depth_pct, e.location_mm)),
        d.ambiguous,
        tol,
    );
    s.set_faults(TruthFaults::of(truth), Some(d.fault.class));
    s
}

#[allow(clippy::too_many_arguments)]
pub(super) fn from_parts(
    name: &str,
    noise: f64,
    shaft_mm: f64,
    model: &str,
    depth: f64,
    location: f64,
    detected: bool,
    est: Option<(f64, f64)>,
    ambiguous: bool,
    tol: &Tolerance,
) -> FileScore {
    let cracked = model != "none";
    let (de, le) = match (cracked, est) {
        (true, Some((d, l))) => (Some(d - depth), Some(l - location)),
        _ => (None, None),
    };
    let within = if cracked {
        detected
            && matches!((de, le), (Some(a), Some(b)) if a.abs() <= tol.depth_pp && b.abs() <= tol.location_mm(shaft_mm))
    } else {
        !detected
    };
    FileScore {
        case_id: case_id(name),
        file: name.to_string(),
        noise_tilt_rad_rms: noise,
        rig_shaft_length_mm: shaft_mm,
        truth_crack_model: model.to_string(),
        truth_depth_pct: depth,
        truth_location_mm: location,
        truth_fault_class: if cracked {
            FaultClass::Crack
        } else {
            FaultClass::None
        },
        truth_other_faults: String::new(),
        truth_crack_breathing: String::new(),
        est_fault_class: None,
        detected,
        est_depth_pct: est.map(|e| e.0),
        est_location_mm: est.map(|e| e.1),
        error_depth_pp: de,
        error_location_mm: le,
        within_tolerance: within,
        ambiguous,
        failure: None,
    }
}

/// A file that could not be diagnosed.
pub fn failed(name: &str, noise: f64, truth: Option<&Truth>, why: String) -> FileScore {
    let mut s = from_parts(
        name,
        noise,
        f64::NAN,
        truth.map_or("unknown", |t| t.model.as_str()),
        truth.map_or(f64::NAN, |t| t.depth_pct),
        truth.map_or(f64::NAN, |t| t.location_mm),
        false,
        None,
        false,
        &Tolerance {
            depth_pp: 0.0,
            location_pct: 0.0,
        },
    );
    s.within_tolerance = false;
    s.failure = Some(why);
    s.set_faults(TruthFaults::of(truth), None);
    s
}

/// The recordings named on the command line: files as given, directories
/// searched (not recursively) for `*.mcap`, sorted.
pub fn collect_files(inputs: &[PathBuf]) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for p in inputs {
        if p.is_dir() {
            let rd = std::fs::read_dir(p).map_err(|e| Error::io(p, e))?;
            for entry in rd {
                let entry = entry.map_err(|e| Error::io(p, e))?;
                let path = entry.path();
                let name = entry.file_name();
                let name = name.to_string_lossy();
                if path.extension().is_some_and(|x| x == "mcap") && !name.starts_with('.') {
                    out.push(path);
                }
            }
        } else if p.is_file() {
            out.push(p.clone());
        } else {
            return Err(Error::io(
                p,
                std::io::Error::new(std::io::ErrorKind::NotFound, "no such file or directory"),
            ));
        }
    }
    out.sort();
    out.dedup();
    Ok(out)
}
