//! The TOML schema of a scenario file, in edge units: one table per part
//! of the run, each with the serde struct of its own file (`crack.rs`,
//! `speed.rs`, ...). Unknown keys are errors, in files and in `--set`
//! alike, because a misspelled key silently falling back to a default would
//! label a dataset with a crack it does not contain.

use serde::{Deserialize, Serialize};

use super::crack::CrackTable;
use super::daq::DaqTable;
use super::imbalance::ImbalanceTable;
use super::noise::NoiseTable;
use super::probes::ProbesTable;
use super::run::RunTable;
use super::speed::SpeedTable;
use super::{misalignment, rub, runout, tap};
use crate::error::Error;
use crate::rig::RigTable;

#[derive(Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(super) struct ScenarioFile {
    pub(super) name: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub(super) seed: Option<u64>,
    #[serde(default)]
    pub(super) rig: RigTable,
    pub(super) crack: CrackTable,
    #[serde(default)]
    pub(super) imbalance: ImbalanceTable,
    pub(super) speed: SpeedTable,
    #[serde(default)]
    pub(super) probes: ProbesTable,
    #[serde(default)]
    pub(super) noise: NoiseTable,
    #[serde(default)]
    pub(super) daq: DaqTable,
    #[serde(default)]
    pub(super) run: RunTable,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub(super) as_built: Option<toml::Table>,
    #[serde(default, skip_serializing_if = "runout::RunoutTable::is_empty")]
    pub(super) runout: runout::RunoutTable,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub(super) tap: Option<tap::TapTable>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub(super) misalignment: Option<misalignment::MisalignmentTable>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub(super) rub: Option<rub::RubTable>,
}

/// A document that does not parse or fit the schema.
pub(super) fn parse_error(context: &str, e: toml::de::Error) -> Error {
    Error::Toml {
        document: context.to_string(),
        message: e.to_string().trim_end().to_string(),
    }
}
