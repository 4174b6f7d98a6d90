//! The calibrated rig file: what calibration on the healthy machine learned,
//! as a TOML document that diagnosis reads instead of the recording's
//! nominal rig. It holds a complete `[rig]` table, the 1-sigma of each
//! calibrated key in `[rig_uncertainty]` (same key, same unit), their
//! correlations in `[rig_correlation]` (`"key_a:key_b" = r`, so that the
//! covariance is `r sigma_a sigma_b`), the slow-roll runout per probe in
//! `[runout_compensation]`, and in `[calibration]` the recordings it came
//! from, what was and was not identified from them, and warnings.
//!
//! Reading it back gives the same [`CalibratedRig`], and writing that gives
//! the same text: every number is written in its edge unit so that the
//! conversion to SI and back is exact (runout phasors are rounded to 12
//! digits once, when they are made). Unknown tables and keys are refused
//! by name, and a file that cannot describe the recorded machine is
//! refused with [`Error::RigMismatch`] ([`CalibratedRig::check_against`]).

mod document;
mod read;
#[cfg(test)]
mod tests;
mod uncertainty;
mod write;

use std::path::Path;

pub use uncertainty::Uncertainty;

use super::runout::RunoutVectors;
use crate::analysis::Calibration;
use crate::error::{Error, Result};
use crate::rig::{Rig, RigTable, round_edge};

/// Largest relative difference between the calibrated and the recorded
/// geometry (shaft diameter, shaft length, notch width; the CoM offset
/// relative to the shaft length, since it may be zero). Calibration does
/// not change geometry, and the stiffness it fits absorbed the geometry it
/// was fitted with: the shaft's end compliance goes as `L^3 / (E D^4)`, so
/// a diameter off by 0.25 % is a 1 % stiffness error, the size of the
/// modulus error that already moves the 2X resonance about as far as a
/// crack does. A larger difference means another machine (or a typo).
pub const GEOMETRY_TOLERANCE: f64 = 0.0025;

/// What calibration learned about one machine.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibratedRig {
    /// The rig `table` describes (SI).
    pub rig: Rig,
    /// The `[rig]` table as written: every key (see [`CalibratedRig::new`]).
    pub table: RigTable,
    pub uncertainty: Uncertainty,
    /// Slow-roll runout, if a slow roll was among the sources.
    pub runout: Option<RunoutVectors>,
    /// The recordings calibrated on.
    pub sources: Vec<String>,
    /// Keys (of `[rig]`, or `runout_compensation`) that were calibrated.
    pub identified: Vec<String>,
    /// (key, why) of what the sources could not identify.
    pub not_identified: Vec<(String, String)>,
    pub warnings: Vec<String>,
}

impl CalibratedRig {
    /// A calibrated rig of `rig`'s parameters with nothing else yet; its
    /// `[rig]` table has every key, so the file does not depend on a
    /// preset's defaults.
    pub fn new(rig: &Rig) -> Result<CalibratedRig> {
        let table = rig.table();
        Ok(CalibratedRig {
            rig: table.to_rig()?,
            table,
            uncertainty: Uncertainty::default(),
            runout: None,
            sources: Vec::new(),
            identified: Vec::new(),
            not_identified: Vec::new(),
            warnings: Vec::new(),
        })
    }

    /// Reads a calibrated rig file.
    pub fn read(path: &Path) -> Result<CalibratedRig> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        CalibratedRig::from_toml(&text, &path.display().to_string())
    }

    /// Refuses a calibrated rig that cannot be the machine `cal` (a
    /// recording's nominal calibration) was recorded on: geometry that
    /// calibration does not change differing by more than
    /// [`GEOMETRY_TOLERANCE`]. `file` names the calibrated rig file. (The
    /// probe count of the runout table is checked when the file is read:
    /// every recording has three probes.)
    pub fn check_against(&self, cal: &Calibration, file: &str) -> Result<()> {
        let (mine, rec) = (&self.rig, &cal.rig);
        let checks = [
            (
                "shaft_diameter_mm",
                mine.shaft_diameter,
                rec.shaft_diameter,
                rec.shaft_diameter.abs(),
                "",
            ),
            (
                "shaft_length_mm",
                mine.shaft_length,
                rec.shaft_length,
                rec.shaft_length.abs(),
                "",
            ),
            (
                "notch_width_mm",
                mine.notch_width,
                rec.notch_width,
                rec.notch_width.abs(),
                "",
            ),
            (
                "com_offset_mm",
                mine.com_offset,
                rec.com_offset,
                rec.shaft_length.abs(),
                " of the shaft length",
            ),
        ];
        for (name, given, recorded, scale, of) in checks {
            let allowed = GEOMETRY_TOLERANCE * scale;
            // The edge values are rounded to 12 digits: that is not a difference.
            if (given - recorded).abs() > allowed + 1e-11 * scale {
                let mm = |x: f64| round_edge(x * 1e3);
                return Err(Error::RigMismatch {
                    file: file.to_string(),
                    field: format!("rig.{name}"),
                    recorded: format!("{} mm", mm(recorded)),
                    given: format!("{} mm", mm(given)),
                    allowed: format!(
                        "must be {} to {} mm, within {} %{of} of the recorded value: calibration does not change \
                         geometry, so this file was calibrated on another machine",
                        mm(recorded - allowed),
                        mm(recorded + allowed),
                        100.0 * GEOMETRY_TOLERANCE
                    ),
                });
            }
        }
        Ok(())
    }
}
