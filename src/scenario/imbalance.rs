//! The `[imbalance]` table: the rotor's residual imbalance as a mass
//! eccentricity [kg m] and its phase, both optional (a balanced rotor by
//! default).

use serde::{Deserialize, Serialize};

use super::units::DEG;
use crate::dynamics::integrate::Imbalance;
use crate::error::{Result, check_range};

#[derive(Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(super) struct ImbalanceTable {
    pub(super) mass_eccentricity_kg_m: Option<f64>,
    pub(super) phase_deg: Option<f64>,
}

impl ImbalanceTable {
    pub(super) fn validate(&self) -> Result<Imbalance> {
        let me = check_range(
            "imbalance.mass_eccentricity_kg_m",
            self.mass_eccentricity_kg_m.unwrap_or(0.0),
            0.0,
            1e-2,
            "kg m",
        )?;
        let phase = check_range(
            "imbalance.phase_deg",
            self.phase_deg.unwrap_or(0.0),
            -360.0,
            360.0,
            "degrees",
        )?;
        Ok(Imbalance {
            mass_eccentricity: me,
            phase: DEG.si(phase),
        })
    }
}

#[cfg(test)]
mod tests {
    use crate::scenario::test_support::{err, mentions};

    #[test]
    fn out_of_range_values_name_field_value_and_range() {
        mentions(
            &err(&["imbalance.mass_eccentricity_kg_m=-1e-5"]),
            &["imbalance.mass_eccentricity_kg_m", "between 0 and 0.01"],
        );
        mentions(
            &err(&["imbalance.phase_deg=400"]),
            &["imbalance.phase_deg", "400", "360"],
        );
    }
}
