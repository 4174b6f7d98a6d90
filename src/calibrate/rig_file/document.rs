//! The file's tables as serde reads and writes them, so that unknown tables
//! and keys are refused by name; the `[rig]` table is the scenario's own
//! [`RigTable`].

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::rig::RigTable;

/// The document as it is read: tables and keys checked by serde.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct Doc {
    pub(super) rig: RigTable,
    #[serde(default)]
    pub(super) rig_uncertainty: BTreeMap<String, f64>,
    #[serde(default)]
    pub(super) rig_correlation: BTreeMap<String, f64>,
    #[serde(default)]
    pub(super) runout_compensation: Option<toml::Table>,
    pub(super) calibration: CalibrationDoc,
}

#[derive(Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct CalibrationDoc {
    #[serde(default)]
    pub(super) sources: Vec<String>,
    #[serde(default)]
    pub(super) identified: Vec<String>,
    #[serde(default)]
    pub(super) not_identified: Vec<NotIdentified>,
    #[serde(default)]
    pub(super) warnings: Vec<String>,
}

#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct NotIdentified {
    pub(super) key: String,
    pub(super) why: String,
}

#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct TermDoc {
    pub(super) order: u32,
    pub(super) um: f64,
    pub(super) phase_deg: f64,
    pub(super) um_std: f64,
}

/// Keys of `[runout_compensation]` other than the probes.
pub(super) const RUNOUT_KEYS: [&str; 3] = ["speed_hz", "revolutions", "first_natural_hz"];
