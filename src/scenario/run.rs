//! The `[run]` table: what the simulation does when the rotor goes unstable
//! ([`OnUnstable`]).

use serde::{Deserialize, Serialize};

/// What to do when the rotor goes unstable during the run (internal damping
/// above the forward critical speed, docs/design.md, convention 8).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum OnUnstable {
    /// Stop with a message that says where and why.
    Error,
    /// Keep recording; the truth channel marks the unstable stretch.
    Record,
}

impl OnUnstable {
    /// The name `run.on_unstable` takes.
    pub fn name(self) -> String {
        crate::names::name(&self)
    }
}

#[derive(Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RunTable {
    pub(super) on_unstable: Option<String>,
}

impl RunTable {
    pub(super) fn validate(&self) -> crate::Result<OnUnstable> {
        crate::names::parse(
            "run.on_unstable",
            self.on_unstable.as_deref().unwrap_or("error"),
        )
    }
}

#[cfg(test)]
mod tests {
    use crate::scenario::test_support::{err, mentions};

    #[test]
    fn out_of_range_values_name_field_value_and_range() {
        mentions(
            &err(&["run.on_unstable=ignore"]),
            &["run.on_unstable", "error, record"],
        );
    }
}
