//! The scores as Markdown (`crackdiag score` prints it and writes it to
//! `report.md`): the tolerance, the tables by noise level and by crack, the
//! confusion matrices, where diagnosis stops working and the files that
//! could not be diagnosed.

use super::external::NO_ESTIMATE;
use super::{FileScore, Scores, SummaryRow};

fn pct(x: f64) -> String {
    if x.is_nan() {
        "–".into()
    } else {
        format!("{:.0} %", 100.0 * x)
    }
}

/// Fixed-point, or two significant digits for values below 0.01 (an
/// error of 0.004 pp is not 0.00).
fn num(x: f64, digits: usize) -> String {
    if x.is_nan() {
        "–".into()
    } else if x != 0.0 && x.abs() < 0.01 {
        format!("{x:.1e}")
    } else {
        format!("{x:.digits$}")
    }
}

impl Scores {
    /// The scores as Markdown (`report.md`).
    pub fn markdown(&self, title: &str) -> String {
        let mut o = String::new();
        let t = &self.tolerance;
        o.push_str(&format!("# {title}\n\n"));
        o.push_str(&format!(
            "{} files. A diagnosis is within tolerance when the crack is detected and the estimate is within \
             {} pp of depth and {} % of the shaft length in location of the truth; an uncracked file is within tolerance when no \
             crack is detected. Noise is the stated probe resolution (equivalent tilt, rad RMS per sample).\n\n",
            self.files.len(),
            t.depth_pp,
            t.location_pct
        ));
        if let Some(missing) = self.without_estimate.as_ref().filter(|m| !m.is_empty()) {
            o.push_str("## Recordings without an estimate\n\n");
            o.push_str(&format!(
                "{} of {} recordings have no estimate in the estimates file; each counts as a miss:\n\n",
                missing.len(),
                self.files.len()
            ));
            for m in missing {
                o.push_str(&format!("- {m}\n"));
            }
            o.push('\n');
        }
        o.push_str("## By noise level\n\n");
        o.push_str("| noise [rad RMS] | files | detection rate | false alarms | depth MAE [pp] | location MAE [mm] | within tolerance | ambiguous |\n");
        o.push_str("|---:|---:|---:|---:|---:|---:|---:|---:|\n");
        for r in &self.by_noise {
            o.push_str(&format!(
                "| {:.0e} | {} | {} | {} | {} | {} | {} | {} |\n",
                r.noise_tilt_rad_rms,
                r.files,
                pct(r.detection_rate),
                pct(r.false_alarm_rate),
                num(r.depth_mae_pp, 2),
                num(r.location_mae_mm, 2),
                pct(r.within_tolerance),
                pct(r.ambiguous)
            ));
        }
        let alone = |r: &&SummaryRow| r.truth_other_faults.as_deref().is_none_or(str::is_empty);
        o.push_str("\n## By crack and noise level\n\n");
        self.crack_table(&mut o, alone);
        if self.by_crack.iter().any(|r| !alone(&r)) {
            o.push_str("\n## Cracks sharing the rotor with another fault\n\n");
            self.crack_table(&mut o, |r| !alone(r));
        }
        o.push_str("\n## Fault classes by noise level\n\n");
        o.push_str(
            "Rows are the true class (the truth's `fault_class`; a crack with another fault is labelled a crack), \
             columns the class given.\n",
        );
        for c in &self.confusion {
            o.push_str(&format!(
                "\n{:.0e} rad RMS: {} of {} files given their true class.\n\n",
                c.noise_tilt_rad_rms,
                pct(c.accuracy),
                c.files()
            ));
            let names: Vec<&str> = c.classes.iter().map(|k| k.name()).collect();
            o.push_str(&format!(
                "| truth \\ given | {} | failed |\n",
                names.join(" | ")
            ));
            o.push_str(&format!("|---|{}---:|\n", "---:|".repeat(names.len())));
            for (t, row) in c.counts.iter().enumerate() {
                if row.iter().sum::<usize>() + c.failed[t] == 0 {
                    continue;
                }
                let cells: Vec<String> = row.iter().map(usize::to_string).collect();
                o.push_str(&format!(
                    "| {} | {} | {} |\n",
                    names[t],
                    cells.join(" | "),
                    c.failed[t]
                ));
            }
        }
        o.push_str("\n## Where diagnosis stops working\n\n");
        for b in &self.breakdown {
            let line = match (b.works_up_to_rad_rms, b.fails_from_rad_rms) {
                (Some(w), Some(f)) => format!(
                    "- {} % cracks: within tolerance in at least half the runs up to {:.0e} rad RMS, not from {:.0e} rad RMS on.\n",
                    b.truth_depth_pct, w, f
                ),
                (Some(w), None) => format!(
                    "- {} % cracks: within tolerance in at least half the runs at every level tested (up to {:.0e} rad RMS).\n",
                    b.truth_depth_pct, w
                ),
                (None, Some(f)) => format!(
                    "- {} % cracks: not within tolerance in half the runs even at the lowest level tested ({:.0e} rad RMS).\n",
                    b.truth_depth_pct, f
                ),
                (None, None) => String::new(),
            };
            o.push_str(&line);
        }
        // Those without an estimate are listed above.
        let failures: Vec<&FileScore> = self
            .files
            .iter()
            .filter(|f| f.failure.is_some() && f.failure.as_deref() != Some(NO_ESTIMATE))
            .collect();
        if !failures.is_empty() {
            o.push_str("\n## Files that could not be diagnosed\n\n");
            for f in failures {
                o.push_str(&format!(
                    "- {}: {}\n",
                    f.file,
                    f.failure.as_deref().unwrap_or("")
                ));
            }
        }
        o
    }
}

impl Scores {
    /// The by-crack table of the rows `keep` selects.
    fn crack_table(&self, o: &mut String, keep: impl Fn(&&SummaryRow) -> bool) {
        o.push_str("| crack | noise [rad RMS] | files | detected | depth MAE [pp] | location MAE [mm] | within tolerance | ambiguous |\n");
        o.push_str("|---|---:|---:|---:|---:|---:|---:|---:|\n");
        for r in self.by_crack.iter().filter(keep) {
            o.push_str(&format!(
                "| {} | {:.0e} | {} | {} | {} | {} | {} | {} |\n",
                r.crack_label(),
                r.noise_tilt_rad_rms,
                r.files,
                pct(r.detection_rate),
                num(r.depth_mae_pp, 2),
                num(r.location_mae_mm, 2),
                pct(r.within_tolerance),
                pct(r.ambiguous)
            ));
        }
    }
}
