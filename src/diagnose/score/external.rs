//! Estimates from someone else's pipeline: a JSON-lines file read and
//! checked against the recordings to score, and each estimate scored
//! against a file's truth the way `crackdiag`'s own diagnoses are.

use std::collections::BTreeMap;
use std::path::Path;

use serde::Deserialize;

use crate::diagnose::Truth;
use crate::error::{Error, Result};
use crate::faults::FaultClass;

use super::{FileScore, Tolerance, TruthFaults, case_id, from_parts};

/// One line of an estimates file from another pipeline, named as in
/// `results.csv` (`est_depth_pct`, `est_location_mm`; `depth_pct` and
/// `location_mm` are read too).
#[derive(Debug, Clone, Deserialize)]
pub struct ExternalEstimate {
    /// The recording's file name (or path), or its case id (file stem).
    #[serde(default)]
    pub file: Option<String>,
    #[serde(default, alias = "case", alias = "id")]
    pub case_id: Option<String>,
    #[serde(default)]
    pub detected: Option<bool>,
    #[serde(default, alias = "depth_pct")]
    pub est_depth_pct: Option<f64>,
    #[serde(default, alias = "location_mm")]
    pub est_location_mm: Option<f64>,
    #[serde(default)]
    pub ambiguous: Option<bool>,
    /// The fault class given (`none`, `crack`, `misalignment`, `rub` or
    /// `unknown`); without it, `crack` when detected, else `none`.
    #[serde(default)]
    pub fault: Option<FaultClass>,
    /// Its line in the file, from 1.
    #[serde(skip)]
    pub line: usize,
}

impl ExternalEstimate {
    /// The case id this estimate is for: the file stem or the given id.
    pub fn case(&self) -> Option<String> {
        self.case_id
            .clone()
            .or_else(|| self.file.as_deref().map(case_id))
    }
}

/// The estimates of a JSON-lines file, by case id.
#[derive(Debug, Clone)]
pub struct Estimates {
    /// The file, as named on the command line.
    pub path: String,
    pub by_case: BTreeMap<String, ExternalEstimate>,
}

/// Reads a JSON-lines estimates file; errors name the line.
pub fn read_estimates(path: &Path) -> Result<Estimates> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let mut out = BTreeMap::new();
    for (i, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let ctx = || format!("{} line {}", path.display(), i + 1);
        let mut e: ExternalEstimate = serde_json::from_str(line).map_err(|e| Error::Syntax {
            input: ctx(),
            message: format!("not an estimate object ({{\"file\" or \"case_id\", \"est_depth_pct\", \"est_location_mm\"}}): {e}"),
        })?;
        e.line = i + 1;
        let case = e.case().ok_or_else(|| Error::Syntax {
            input: ctx(),
            message: "an estimate needs \"file\" or \"case_id\"".into(),
        })?;
        if let Some(first) = out.insert(case.clone(), e) {
            return Err(Error::Conflict {
                settings: ctx(),
                message: format!(
                    "a second estimate for {case} (the first is on line {})",
                    first.line
                ),
            });
        }
    }
    Ok(Estimates {
        path: path.display().to_string(),
        by_case: out,
    })
}

impl Estimates {
    /// Checks the estimates against the recordings to score (their file
    /// names): an estimate for a recording that is not among them is an
    /// error naming its line (a typo or another dataset's file, which
    /// would otherwise be dropped unseen). Gives the recordings that have
    /// no estimate, in order.
    pub fn check(&self, recordings: &[String]) -> Result<Vec<String>> {
        let mut ids: BTreeMap<String, &str> = BTreeMap::new();
        for r in recordings {
            if let Some(other) = ids.insert(case_id(r), r) {
                return Err(Error::Model(format!(
                    "two recordings to score, {other} and {r}, have the case id {}: an estimate \
                     could mean either; score them separately",
                    case_id(r)
                )));
            }
        }
        let mut unknown: Vec<&ExternalEstimate> = self
            .by_case
            .iter()
            .filter(|(case, _)| !ids.contains_key(*case))
            .map(|(_, e)| e)
            .collect();
        unknown.sort_by_key(|e| e.line);
        if let Some(first) = unknown.first() {
            let more = match unknown.len() - 1 {
                0 => String::new(),
                1 => format!(" (and line {})", unknown[1].line),
                n => format!(" (and {n} more lines, from line {})", unknown[1].line),
            };
            return Err(Error::Conflict {
                settings: format!("{} line {}", self.path, first.line),
                message: format!(
                    "an estimate for {}, which is not among the {} recordings to score{more}: \
                     check the name, or score the dataset it belongs to",
                    first.case().unwrap_or_default(),
                    recordings.len()
                ),
            });
        }
        Ok(recordings
            .iter()
            .filter(|r| !self.by_case.contains_key(&case_id(r)))
            .cloned()
            .collect())
    }
}

/// The failure of a recording the estimates file says nothing of.
pub(super) const NO_ESTIMATE: &str = "no estimate for this recording in the estimates file";

/// Scores an external estimate against a file's truth. A missing `detected`
/// means detected when a depth is given.
pub fn score_external(
    name: &str,
    noise: f64,
    shaft_mm: f64,
    truth: &Truth,
    e: Option<&ExternalEstimate>,
    tol: &Tolerance,
) -> FileScore {
    let est = e.and_then(|e| e.est_depth_pct.zip(e.est_location_mm));
    let detected = e.is_some_and(|e| e.detected.unwrap_or(est.is_some()));
    let mut s = from_parts(
        name,
        noise,
        shaft_mm,
        &truth.model,
        truth.depth_pct,
        truth.location_mm,
        detected,
        est,
        e.and_then(|e| e.ambiguous).unwrap_or(false),
        tol,
    );
    let class = e.map(|e| {
        e.fault.unwrap_or(if detected {
            FaultClass::Crack
        } else {
            FaultClass::None
        })
    });
    s.set_faults(TruthFaults::of(Some(truth)), class);
    if e.is_none() {
        s.failure = Some(NO_ESTIMATE.into());
    }
    s
}
