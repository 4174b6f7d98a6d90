//! The `[runout]` table: what each probe reads that is not the rotor's
//! motion, mechanical (target surface form) and electrical (target material
//! variations) alike, as orders of the shaft angle:
//! `probe_a = [{ order = 1, um = 3.0, phase_deg = 20.0 }, ...]` adds
//! `um cos(order theta + phase_deg)` micrometres to probe A's gap at every
//! speed, at rest included. The truth of a run holds it; the monitoring
//! side has to measure it (slow-roll compensation).

use serde::{Deserialize, Serialize};

use super::units::{DEG, UM};
use crate::daq::RunoutTerm;
use crate::error::{Error, Result, check_range};

/// Highest order a runout term may have (the order tracker fits up to 4X;
/// higher orders are accepted for spectra).
const MAX_ORDER: u32 = 16;
/// Largest runout amplitude [um]: a tenth of the probes' 2 mm linear range.
const MAX_UM: f64 = 200.0;

/// Probe names in the order of the probe array.
pub const PROBE_KEYS: [&str; 3] = ["probe_a", "probe_b", "probe_c"];

#[derive(Debug, Default, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RunoutTable {
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub(super) probe_a: Vec<TermTable>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub(super) probe_b: Vec<TermTable>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub(super) probe_c: Vec<TermTable>,
}

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(super) struct TermTable {
    pub(super) order: u32,
    pub(super) um: f64,
    #[serde(default)]
    pub(super) phase_deg: f64,
}

impl RunoutTable {
    /// Each probe's terms, validated, SI.
    pub(super) fn validate(&self) -> Result<[Vec<RunoutTerm>; 3]> {
        let mut out: [Vec<RunoutTerm>; 3] = Default::default();
        for (k, terms) in [&self.probe_a, &self.probe_b, &self.probe_c]
            .into_iter()
            .enumerate()
        {
            for (i, t) in terms.iter().enumerate() {
                let field = |f: &str| format!("runout.{}[{i}].{f}", PROBE_KEYS[k]);
                if !(1..=MAX_ORDER).contains(&t.order) {
                    return Err(Error::range(
                        &field("order"),
                        t.order,
                        format!("must be an order from 1 to {MAX_ORDER}"),
                    ));
                }
                if terms[..i].iter().any(|u| u.order == t.order) {
                    return Err(Error::range(
                        &field("order"),
                        t.order,
                        "must differ from the probe's other runout orders (give one term per order)",
                    ));
                }
                let um = check_range(&field("um"), t.um, 0.0, MAX_UM, "um")?;
                let phase =
                    check_range(&field("phase_deg"), t.phase_deg, -360.0, 360.0, "degrees")?;
                out[k].push(RunoutTerm {
                    order: t.order,
                    amplitude: UM.si(um),
                    phase: DEG.si(phase),
                });
            }
        }
        Ok(out)
    }

    /// The table back from validated terms, in edge units.
    pub(super) fn effective(terms: &[Vec<RunoutTerm>; 3]) -> RunoutTable {
        let table = |k: usize| {
            terms[k]
                .iter()
                .map(|t| TermTable {
                    order: t.order,
                    um: UM.edge(t.amplitude),
                    phase_deg: DEG.edge(t.phase),
                })
                .collect()
        };
        RunoutTable {
            probe_a: table(0),
            probe_b: table(1),
            probe_c: table(2),
        }
    }

    pub(super) fn is_empty(&self) -> bool {
        self.probe_a.is_empty() && self.probe_b.is_empty() && self.probe_c.is_empty()
    }
}
