//! Writing a calibrated rig file: each table in a fixed order, every number
//! as inline TOML that reads back to the same double, a comment on top
//! naming the recordings it came from.

use serde::Serialize;

use super::CalibratedRig;
use super::document::{NotIdentified, TermDoc};
use crate::calibrate::runout::PROBE_NAMES;

impl CalibratedRig {
    /// The file's text (see the module documentation).
    pub fn to_toml(&self) -> String {
        let mut w = Lines(String::from(
            "# A calibrated rig for `crackdiag diagnose --rig`: the nominal [rig] with what\n\
             # calibration identified, each calibrated key's 1-sigma in [rig_uncertainty]\n\
             # (same key, same unit), their correlations in [rig_correlation], and the\n\
             # slow-roll runout in [runout_compensation].\n",
        ));
        if !self.sources.is_empty() {
            // JSON quoting keeps a name with a line break on the comment's line.
            let names: Vec<String> = self
                .sources
                .iter()
                .map(|n| serde_json::to_string(n).unwrap_or_default())
                .collect();
            w.raw(&format!(
                "# written by crackdiag calibrate from: {}",
                names.join(", ")
            ));
        }
        let rig = toml::to_string(&self.table).expect("a [rig] table serializes to TOML");
        w.raw(&format!("\n[rig]\n{rig}\n[rig_uncertainty]"));
        for (k, v) in &self.uncertainty.std {
            w.kv(k, inline(v));
        }
        w.raw("\n[rig_correlation]");
        for (a, b, r) in &self.uncertainty.correlation {
            w.kv(&format!("{a}:{b}"), inline(r));
        }
        if let Some(v) = &self.runout {
            w.raw("\n[runout_compensation]");
            w.kv("speed_hz", inline(&v.speed_hz));
            w.kv("revolutions", v.revolutions.to_string());
            w.kv("first_natural_hz", inline(&v.first_natural_hz));
            w.raw(&format!(
                    "# (speed_hz / first_natural_hz)^2 = {:.2e}: the 1X vectors also hold about this fraction\n\
                     # of the rotor's response to speed-driven forces (imbalance); 2X is runout on a healthy rotor.",
                    v.dynamic_fraction()
            ));
            for (name, terms) in PROBE_NAMES.iter().zip(&v.probes) {
                let docs: Vec<TermDoc> = terms
                    .iter()
                    .map(|t| {
                        let (um, phase_deg, um_std) = t.edge();
                        TermDoc {
                            order: t.order,
                            um,
                            phase_deg,
                            um_std,
                        }
                    })
                    .collect();
                w.kv(name, inline(&docs));
            }
        }
        w.raw("\n[calibration]");
        w.kv("sources", inline(&self.sources));
        w.kv("identified", inline(&self.identified));
        let ni: Vec<NotIdentified> = self
            .not_identified
            .iter()
            .map(|(k, w)| NotIdentified {
                key: k.clone(),
                why: w.clone(),
            })
            .collect();
        w.kv("not_identified", inline(&ni));
        w.kv("warnings", inline(&self.warnings));
        w.0
    }
}

/// A value as inline TOML (a number that reads back to the same double, an
/// escaped string, an inline array or table in field order).
fn inline(v: &impl Serialize) -> String {
    let mut out = String::new();
    v.serialize(toml::ser::ValueSerializer::new(&mut out))
        .expect("numbers, strings and arrays of them serialize to TOML");
    out
}

/// A TOML text built line by line.
struct Lines(String);

impl Lines {
    fn raw(&mut self, text: &str) {
        self.0.push_str(text);
        self.0.push('\n');
    }

    fn kv(&mut self, k: &str, v: String) {
        self.raw(&format!("{} = {v}", key(k)));
    }
}

/// A key, bare when TOML allows it, quoted otherwise.
fn key(k: &str) -> String {
    let bare = !k.is_empty()
        && k.chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
    if bare { k.to_string() } else { inline(&k) }
}
