//! The tables of a set of scored files: per stated noise level, per crack
//! and noise level, the confusion matrix of the fault classes per noise
//! level, and where diagnosis of each crack depth stops working. Noise levels
//! and cracks are keyed by the bit patterns of their values, so that the
//! rows come out in order of the values whatever the order of the files.

use std::collections::BTreeMap;

use serde::Serialize;

use crate::faults::FaultClass;

use super::FileScore;
use super::Tolerance;
use super::external::NO_ESTIMATE;

/// One row of the summary by noise level (or by crack and noise level).
#[derive(Debug, Clone, Serialize)]
pub struct SummaryRow {
    /// The true crack of a by-crack row (none in a by-noise row).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub truth_crack_model: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub truth_depth_pct: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub truth_location_mm: Option<f64>,
    /// The faults sharing the rotor with the crack of a by-crack row
    /// (`+`-joined; empty: the crack alone).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub truth_other_faults: Option<String>,
    /// How the crack of a by-crack row breathes.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub truth_crack_breathing: Option<String>,
    pub noise_tilt_rad_rms: f64,
    pub files: usize,
    pub cracked: usize,
    /// Cracked files detected / cracked files.
    pub detection_rate: f64,
    /// Uncracked files reported cracked / uncracked files (NaN if none).
    pub false_alarm_rate: f64,
    pub depth_mae_pp: f64,
    pub location_mae_mm: f64,
    /// Cracked files detected and within tolerance / cracked files.
    pub within_tolerance: f64,
    pub ambiguous: f64,
    pub failures: usize,
}

impl SummaryRow {
    /// The crack of a by-crack row, e.g. `gfc 40% at 6.35 mm` (empty in a
    /// by-noise row).
    pub fn crack_label(&self) -> String {
        match (
            &self.truth_crack_model,
            self.truth_depth_pct,
            self.truth_location_mm,
        ) {
            (Some(m), Some(d), Some(l)) => {
                let mut label = format!("{m} {d}% at {l} mm");
                if let Some(b) = self
                    .truth_crack_breathing
                    .as_deref()
                    .filter(|b| !b.is_empty() && *b != "gaping")
                {
                    label.push_str(&format!(", breathing ({b})"));
                }
                if let Some(o) = self.truth_other_faults.as_deref().filter(|o| !o.is_empty()) {
                    label.push_str(&format!(" with {o}"));
                }
                label
            }
            _ => String::new(),
        }
    }
}

/// A true crack: model, depth [%], location [mm], the other faults, how it
/// breathes.
type Crack = (String, f64, f64, String, String);

fn summarise(crack: Option<Crack>, noise: f64, rows: &[&FileScore]) -> SummaryRow {
    let cracked: Vec<&&FileScore> = rows.iter().filter(|r| r.cracked()).collect();
    let clean: Vec<&&FileScore> = rows.iter().filter(|r| !r.cracked()).collect();
    let share = |n: usize, of: usize| {
        if of == 0 {
            f64::NAN
        } else {
            n as f64 / of as f64
        }
    };
    let mae = |f: fn(&FileScore) -> Option<f64>| {
        let v: Vec<f64> = cracked.iter().filter_map(|r| f(r)).map(f64::abs).collect();
        if v.is_empty() {
            f64::NAN
        } else {
            v.iter().sum::<f64>() / v.len() as f64
        }
    };
    SummaryRow {
        truth_crack_model: crack.as_ref().map(|c| c.0.clone()),
        truth_depth_pct: crack.as_ref().map(|c| c.1),
        truth_location_mm: crack.as_ref().map(|c| c.2),
        truth_other_faults: crack.as_ref().map(|c| c.3.clone()),
        truth_crack_breathing: crack.as_ref().map(|c| c.4.clone()),
        noise_tilt_rad_rms: noise,
        files: rows.len(),
        cracked: cracked.len(),
        detection_rate: share(cracked.iter().filter(|r| r.detected).count(), cracked.len()),
        false_alarm_rate: share(clean.iter().filter(|r| r.detected).count(), clean.len()),
        depth_mae_pp: mae(|r| r.error_depth_pp),
        location_mae_mm: mae(|r| r.error_location_mm),
        within_tolerance: share(
            cracked.iter().filter(|r| r.within_tolerance).count(),
            cracked.len(),
        ),
        ambiguous: share(
            cracked.iter().filter(|r| r.ambiguous).count(),
            cracked.len(),
        ),
        failures: rows.iter().filter(|r| r.failure.is_some()).count(),
    }
}

/// Noise levels as sortable keys (bit patterns of non-negative floats sort
/// like the floats).
fn key(x: f64) -> u64 {
    if x.is_nan() {
        u64::MAX
    } else {
        x.max(0.0).to_bits()
    }
}

/// The tables of a set of scored files: what `crackdiag score` writes
/// (results, summary, by crack, confusion) and prints as Markdown.
#[derive(Debug, Clone, Serialize)]
pub struct Scores {
    pub tolerance: Tolerance,
    pub files: Vec<FileScore>,
    pub by_noise: Vec<SummaryRow>,
    /// By crack and noise level: the cracks alone first, then those that
    /// share the rotor with another fault (`truth_other_faults`).
    pub by_crack: Vec<SummaryRow>,
    /// The fault classes given against the truth's, per noise level.
    pub confusion: Vec<Confusion>,
    /// For each truth depth: the noise levels between which the share
    /// within tolerance first falls below one half.
    pub breakdown: Vec<Breakdown>,
    /// Scoring an estimates file: the recordings it has no estimate for
    /// (each counted as a miss).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub without_estimate: Option<Vec<String>>,
}

/// The confusion matrix of one noise level: `counts[t][e]` files of true
/// class `classes[t]` given class `classes[e]`; a file that could not be
/// diagnosed counts in `failed[t]`.
#[derive(Debug, Clone, Serialize)]
pub struct Confusion {
    pub noise_tilt_rad_rms: f64,
    pub classes: Vec<FaultClass>,
    pub counts: Vec<Vec<usize>>,
    pub failed: Vec<usize>,
    /// Files given their true class / files.
    pub accuracy: f64,
}

impl Confusion {
    fn of(noise: f64, rows: &[&FileScore]) -> Confusion {
        let classes = FaultClass::ALL.to_vec();
        let n = classes.len();
        let idx = |c: FaultClass| classes.iter().position(|x| *x == c).unwrap_or(n - 1);
        let mut counts = vec![vec![0; n]; n];
        let mut failed = vec![0; n];
        for f in rows {
            let t = idx(f.truth_fault_class);
            match f.est_fault_class {
                Some(e) => counts[t][idx(e)] += 1,
                None => failed[t] += 1,
            }
        }
        let right = rows
            .iter()
            .filter(|f| f.est_fault_class == Some(f.truth_fault_class))
            .count();
        Confusion {
            noise_tilt_rad_rms: noise,
            accuracy: if rows.is_empty() {
                f64::NAN
            } else {
                right as f64 / rows.len() as f64
            },
            classes,
            counts,
            failed,
        }
    }

    pub(super) fn files(&self) -> usize {
        self.failed.iter().sum::<usize>() + self.counts.iter().flatten().sum::<usize>()
    }
}

#[derive(Debug, Clone, Serialize)]
pub struct Breakdown {
    pub truth_depth_pct: f64,
    /// Highest noise level at which diagnosis still works (share >= 1/2), if any.
    pub works_up_to_rad_rms: Option<f64>,
    /// Lowest noise level at which it no longer does, if any.
    pub fails_from_rad_rms: Option<f64>,
}

/// Tabulates scored files; `files` are sorted by name first.
pub fn tabulate(mut files: Vec<FileScore>, tol: Tolerance) -> Scores {
    files.sort_by(|a, b| a.file.cmp(&b.file));
    let mut by_noise: BTreeMap<u64, Vec<&FileScore>> = BTreeMap::new();
    type CrackKey = (String, String, String, u64, u64, u64);
    let mut by_crack: BTreeMap<CrackKey, Vec<&FileScore>> = BTreeMap::new();
    for f in &files {
        by_noise
            .entry(key(f.noise_tilt_rad_rms))
            .or_default()
            .push(f);
        if f.cracked() {
            by_crack
                .entry((
                    f.truth_other_faults.clone(),
                    f.truth_crack_breathing.clone(),
                    f.truth_crack_model.clone(),
                    key(f.truth_depth_pct),
                    key(f.truth_location_mm),
                    key(f.noise_tilt_rad_rms),
                ))
                .or_default()
                .push(f);
        }
    }
    let noise_rows: Vec<SummaryRow> = by_noise
        .iter()
        .map(|(k, v)| summarise(None, f64::from_bits(*k), v))
        .collect();
    let confusion: Vec<Confusion> = by_noise
        .iter()
        .map(|(k, v)| Confusion::of(f64::from_bits(*k), v))
        .collect();
    let crack_rows: Vec<SummaryRow> = by_crack
        .iter()
        .map(|((o, b, m, d, l, n), v)| {
            let crack = (
                m.clone(),
                f64::from_bits(*d),
                f64::from_bits(*l),
                o.clone(),
                b.clone(),
            );
            summarise(Some(crack), f64::from_bits(*n), v)
        })
        .collect();
    let breakdown = breakdown(&files);
    let without_estimate = without_estimate(&files);
    Scores {
        tolerance: tol,
        files,
        by_noise: noise_rows,
        by_crack: crack_rows,
        confusion,
        breakdown,
        without_estimate,
    }
}

/// For each truth depth, over all locations: the noise levels between which
/// the share within tolerance first falls below one half.
fn breakdown(files: &[FileScore]) -> Vec<Breakdown> {
    let mut by_depth: BTreeMap<u64, BTreeMap<u64, Vec<&FileScore>>> = BTreeMap::new();
    for f in files.iter().filter(|f| f.cracked()) {
        by_depth
            .entry(key(f.truth_depth_pct))
            .or_default()
            .entry(key(f.noise_tilt_rad_rms))
            .or_default()
            .push(f);
    }
    by_depth
        .iter()
        .map(|(d, levels)| {
            let mut works = None;
            let mut fails = None;
            for (n, v) in levels {
                let ok = v.iter().filter(|f| f.within_tolerance).count() * 2 >= v.len();
                if ok && fails.is_none() {
                    works = Some(f64::from_bits(*n));
                } else if !ok && fails.is_none() {
                    fails = Some(f64::from_bits(*n));
                }
            }
            Breakdown {
                truth_depth_pct: f64::from_bits(*d),
                works_up_to_rad_rms: works,
                fails_from_rad_rms: fails,
            }
        })
        .collect()
}

/// Scoring an estimates file: the recordings it has no estimate for.
fn without_estimate(files: &[FileScore]) -> Option<Vec<String>> {
    files
        .iter()
        .any(|f| f.failure.as_deref() == Some(NO_ESTIMATE))
        .then(|| {
            files
                .iter()
                .filter(|f| f.failure.as_deref() == Some(NO_ESTIMATE))
                .map(|f| f.file.clone())
                .collect()
        })
}
