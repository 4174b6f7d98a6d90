//! The `[tap]` table: an impact test of the rotor at rest (`[speed] profile
//! = "tap"`). The rotor is struck once with an instrumented hammer and rings
//! down; the probes record the free decay of its modes at rest, from which
//! `crackdiag calibrate` identifies the stiffness and damping of the machine
//! as built. The strike happens at t = 0, where the record starts.

use serde::{Deserialize, Serialize};

use super::speed::SpeedTable;
use super::units::{DEG, MM};
use super::{SpeedPlan, not_applicable};
use crate::dynamics::rest::Tap;
use crate::error::{Result, check_positive, check_range};
use crate::rig::Rig;

/// Impulse of the default strike [N s]: a light hammer tap.
const IMPULSE_N_S: f64 = 0.02;
/// Length of the default record [s]: about ten decay time constants of the
/// first mode at the paper's damping.
const RECORD_S: f64 = 3.0;
/// Longest record a tap test may ask for [s].
const MAX_RECORD_S: f64 = 60.0;

#[derive(Debug, Default, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(super) struct TapTable {
    pub(super) impulse_n_s: Option<f64>,
    pub(super) location_mm: Option<f64>,
    pub(super) direction_deg: Option<f64>,
    pub(super) record_s: Option<f64>,
}

impl TapTable {
    /// The plan and the strike of a tap test. Every `[speed]` key but the
    /// profile is refused: the rotor does not turn.
    pub(super) fn validate(
        &self,
        source: &str,
        speed: &SpeedTable,
        rig: &Rig,
    ) -> Result<(SpeedPlan, Tap)> {
        let why =
            "to speed.profile = \"tap\" (the rotor is at rest; the [tap] table describes the test)";
        for (field, given) in [
            ("speed.start_hz", speed.start_hz.is_some()),
            ("speed.end_hz", speed.end_hz.is_some()),
            ("speed.rate_hz_per_s", speed.rate_hz_per_s.is_some()),
            ("speed.duration_s", speed.duration_s.is_some()),
            ("speed.step_hz", speed.step_hz.is_some()),
            ("speed.speeds_hz", speed.speeds_hz.is_some()),
            ("speed.settle_s", speed.settle_s.is_some()),
            ("speed.record_s", speed.record_s.is_some()),
            (
                "speed.transition_rate_hz_per_s",
                speed.transition_rate_hz_per_s.is_some(),
            ),
            ("speed.start_from", speed.start_from.is_some()),
        ] {
            if given {
                return Err(not_applicable(source, field, why));
            }
        }
        let direction_deg = check_range(
            "tap.direction_deg",
            self.direction_deg.unwrap_or(0.0),
            -360.0,
            360.0,
            "degrees",
        )?;
        let location_mm = self
            .location_mm
            .unwrap_or_else(|| MM.edge(rig.shaft_length));
        let tap = Tap {
            impulse_n_s: self.impulse_n_s.unwrap_or(IMPULSE_N_S),
            location: MM.si(location_mm),
            direction: DEG.si(direction_deg),
        };
        // The impulse's bound and the rotor's span (a strike on the
        // massless shaft has no meaning in the model) are the model's.
        tap.validate(rig)?;
        let record_s = check_positive(
            "tap.record_s",
            self.record_s.unwrap_or(RECORD_S),
            MAX_RECORD_S,
            "s",
        )?;
        Ok((SpeedPlan::Tap { record_s }, tap))
    }

    /// The table with every default written out, for the effective scenario.
    pub(super) fn effective(spec: &Tap, record_s: f64) -> TapTable {
        TapTable {
            impulse_n_s: Some(spec.impulse_n_s),
            location_mm: Some(MM.edge(spec.location)),
            direction_deg: Some(DEG.edge(spec.direction)),
            record_s: Some(record_s),
        }
    }
}
