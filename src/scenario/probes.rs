//! The `[probes]` table: radius, angles, static gap, sensitivity and linear
//! range of the three eddy-current proximity probes, each with an API 670
//! default. The probe model itself is in `daq::probes`.

use serde::{Deserialize, Serialize};

use super::units::{DEG, MM, V_PER_MM};
use crate::error::{Error, Result, check_positive, check_range};

/// The three eddy-current proximity probes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProbeSpec {
    /// Radius on the rotor face [m].
    pub radius: f64,
    /// Angular positions on the stator [rad].
    pub angles: [f64; 3],
    /// Static gap [m].
    pub gap: f64,
    /// Sensitivity S [V/m]; the output is -S x gap.
    pub sensitivity: f64,
    /// Gap range over which the probe is linear [m]; outside it the output
    /// clips.
    pub linear_range: (f64, f64),
}

#[derive(Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(super) struct ProbesTable {
    pub(super) radius_mm: Option<f64>,
    pub(super) angles_deg: Option<Vec<f64>>,
    pub(super) gap_mm: Option<f64>,
    pub(super) sensitivity_v_per_mm: Option<f64>,
    pub(super) linear_range_mm: Option<[f64; 2]>,
}

// Defaults of the optional keys (API 670 probe figures, docs/design.md, "The
// virtual rig").
const PROBE_RADIUS_MM: f64 = 30.0;
const PROBE_ANGLES_DEG: [f64; 3] = [0.0, 120.0, 240.0];
const PROBE_GAP_MM: f64 = 1.27;
const PROBE_SENSITIVITY_V_PER_MM: f64 = 7.87;
const PROBE_LINEAR_RANGE_MM: [f64; 2] = [0.25, 2.29];

impl ProbesTable {
    pub(super) fn validate(&self) -> Result<ProbeSpec> {
        let radius = check_positive(
            "probes.radius_mm",
            self.radius_mm.unwrap_or(PROBE_RADIUS_MM),
            200.0,
            "mm",
        )?;
        let angles = self
            .angles_deg
            .clone()
            .unwrap_or_else(|| PROBE_ANGLES_DEG.to_vec());
        let shown = format!("{angles:?}");
        let angles: [f64; 3] = angles.try_into().map_err(|_| {
            Error::range(
                "probes.angles_deg",
                &shown,
                "must list exactly 3 angles in degrees",
            )
        })?;
        for a in angles {
            check_range("probes.angles_deg", a, -360.0, 360.0, "degrees")?;
        }
        for i in 0..3 {
            for j in i + 1..3 {
                let d = (angles[i] - angles[j]).rem_euclid(360.0);
                if d.min(360.0 - d) < 1e-6 {
                    return Err(Error::range(
                        "probes.angles_deg",
                        &shown,
                        "the 3 angles must be distinct modulo 360 degrees",
                    ));
                }
            }
        }
        let [lo, hi] = self.linear_range_mm.unwrap_or(PROBE_LINEAR_RANGE_MM);
        if !(lo.is_finite() && hi.is_finite() && lo >= 0.0 && lo < hi && hi <= 100.0) {
            return Err(Error::range(
                "probes.linear_range_mm",
                format!("[{lo}, {hi}]"),
                "must be [low, high] with 0 <= low < high <= 100 mm",
            ));
        }
        let gap = self.gap_mm.unwrap_or(PROBE_GAP_MM);
        check_range(
            "probes.gap_mm",
            gap,
            lo,
            hi,
            "mm (the probes' linear range, probes.linear_range_mm)",
        )?;
        let sensitivity = check_positive(
            "probes.sensitivity_v_per_mm",
            self.sensitivity_v_per_mm
                .unwrap_or(PROBE_SENSITIVITY_V_PER_MM),
            100.0,
            "V/mm",
        )?;
        Ok(ProbeSpec {
            radius: MM.si(radius),
            angles: angles.map(|a| DEG.si(a)),
            gap: MM.si(gap),
            sensitivity: V_PER_MM.si(sensitivity),
            linear_range: (MM.si(lo), MM.si(hi)),
        })
    }
}

#[cfg(test)]
mod tests {
    use crate::scenario::test_support::{err, mentions};

    #[test]
    fn out_of_range_values_name_field_value_and_range() {
        mentions(
            &err(&["probes.radius_mm=0"]),
            &["probes.radius_mm", "200 mm"],
        );
        mentions(
            &err(&["probes.angles_deg=[0, 120]"]),
            &["probes.angles_deg", "exactly 3"],
        );
        mentions(
            &err(&["probes.angles_deg=[0, 120, 360]"]),
            &["probes.angles_deg", "distinct"],
        );
        mentions(
            &err(&["probes.gap_mm=2.5"]),
            &["probes.gap_mm", "2.5", "between 0.25 and 2.29"],
        );
        mentions(
            &err(&["probes.sensitivity_v_per_mm=150"]),
            &["probes.sensitivity_v_per_mm", "150", "100 V/mm"],
        );
    }
}
