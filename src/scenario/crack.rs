//! The `[crack]` table: the crack model (`none`, `notch`, `gfc`), its depth
//! and location along the shaft, and the c45 convention. Depth and location
//! are required for a cracked rotor and ignored for `none`; the bounds
//! themselves are checked by [`Crack::new`], which knows the rig.

use serde::{Deserialize, Serialize};

use super::missing;
use super::units::MM;
use crate::crack::{C45Convention, Crack, CrackModel};
use crate::error::{Error, Result};
use crate::rig::Rig;

#[derive(Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(super) struct CrackTable {
    pub(super) model: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) depth_pct: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) location_mm: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) c45: Option<String>,
}

impl CrackTable {
    pub(super) fn validate(&self, source: &str, rig: &Rig) -> Result<Crack> {
        let model = CrackModel::parse(&self.model)?;
        // Depth and location are ignored for `none`, so that a sweep can put
        // an uncracked control case next to cracked ones.
        if model == CrackModel::None {
            return Ok(Crack::none());
        }
        let why = format!("for crack.model = {:?}", self.model);
        let depth = self
            .depth_pct
            .ok_or_else(|| missing(source, "crack.depth_pct", &why))?;
        let location = self
            .location_mm
            .ok_or_else(|| missing(source, "crack.location_mm", &why))?;
        let c45 = match self.c45.as_deref().unwrap_or("full") {
            "full" => C45Convention::Full,
            "table" => C45Convention::Table,
            other => return Err(Error::unknown("crack.c45", other, C45Convention::NAMES)),
        };
        // Crack::new checks depth and location; for a notch the location
        // bound leaves room for the notch width before the shaft end.
        let crack = Crack::new(model, depth, location, c45, rig)?;
        debug_assert_eq!(crack.location, MM.si(location));
        Ok(crack)
    }
}

#[cfg(test)]
mod tests {
    use crate::crack::Crack;
    use crate::scenario::Scenario;
    use crate::scenario::test_support::{GFC, err, mentions};

    #[test]
    fn out_of_range_values_name_field_value_and_range() {
        mentions(
            &err(&["crack.depth_pct=75"]),
            &["crack.depth_pct", "75", "between 0 and 60"],
        );
        mentions(
            &err(&["crack.location_mm=95"]),
            &[
                "crack.location_mm",
                "95",
                "between 0 and 88.9",
                "within the shaft",
            ],
        );
        // A notch 1 mm wide must end on the shaft: L1 <= 88.9 - 1.0 mm.
        mentions(
            &err(&["crack.model=notch", "crack.location_mm=88.5"]),
            &["crack.location_mm", "88.5", "87.9", "notch must fit"],
        );
        mentions(
            &err(&["crack.model=deep"]),
            &["crack.model", "deep", "none, notch, gfc"],
        );
        mentions(&err(&["crack.c45=half"]), &["crack.c45", "full, table"]);
        // A required key the chosen variant needs.
        let no_depth = GFC.replace("depth_pct = 40.0\n", "");
        mentions(
            &Scenario::from_toml(&no_depth, "f", &[])
                .unwrap_err()
                .to_string(),
            &["f", "crack.depth_pct is required"],
        );
        // An uncracked rotor needs neither depth nor location.
        let none = "name = \"u\"\n[crack]\nmodel = \"none\"\n[speed]\nprofile = \"constant\"\n\
                    start_hz = 50\nduration_s = 1\n[noise]\ntilt_rad_rms = 0\n";
        assert_eq!(
            Scenario::from_toml(none, "f", &[]).unwrap().crack,
            Crack::none()
        );
    }
}
