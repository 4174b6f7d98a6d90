//! The `[crack]` table: the crack model (`none`, `notch`, `gfc`), its depth
//! and location along the shaft, the c45 convention, and whether the crack
//! breathes (`breathing`, with the cosine model's `breathing_open_deg`).
//! Depth and location are required for a cracked rotor and ignored for
//! `none`; the bounds themselves are checked by [`Crack::new`], which knows
//! the rig, and which cracks can breathe by [`Breathing::check`].

use serde::{Deserialize, Serialize};

use super::units::{DEG, MM};
use super::{missing, not_applicable};
use crate::crack::{Breathing, C45Convention, Crack, CrackModel};
use crate::error::Result;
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
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) breathing: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) breathing_open_deg: Option<f64>,
}

/// The crack library's names of the values this table gives it, and the
/// table's keys for them.
const KEYS: &[(&str, &str)] = &[
    ("model", "crack.model"),
    ("depth_pct", "crack.depth_pct"),
    ("location_mm", "crack.location_mm"),
    ("convention", "crack.c45"),
    ("breathing", "crack.breathing"),
    ("open_deg", "crack.breathing_open_deg"),
];

impl CrackTable {
    pub(super) fn validate(&self, source: &str, rig: &Rig) -> Result<Crack> {
        self.crack(source, rig).map_err(|e| e.renamed(KEYS))
    }

    fn crack(&self, source: &str, rig: &Rig) -> Result<Crack> {
        let model = CrackModel::parse(&self.model)?;
        let breathing_name = self.breathing.as_deref().unwrap_or("gaping");
        if self.breathing_open_deg.is_some() && breathing_name != "cosine" {
            return Err(not_applicable(
                source,
                "crack.breathing_open_deg",
                &format!("to crack.breathing = {breathing_name:?} (only to \"cosine\")"),
            ));
        }
        let breathing = Breathing::parse(breathing_name, self.breathing_open_deg)?;
        // Depth and location are ignored for `none`, so that a sweep can put
        // an uncracked control case next to cracked ones.
        if model == CrackModel::None {
            return Crack::none().with_breathing(breathing);
        }
        let why = format!("for crack.model = {:?}", self.model);
        let depth = self
            .depth_pct
            .ok_or_else(|| missing(source, "crack.depth_pct", &why))?;
        let location = self
            .location_mm
            .ok_or_else(|| missing(source, "crack.location_mm", &why))?;
        let c45 = C45Convention::parse(self.c45.as_deref().unwrap_or("full"))?;
        // Crack::new checks depth and location; for a notch the location
        // bound leaves room for the notch width before the shaft end.
        let crack = Crack::new(model, depth, location, c45, rig)?.with_breathing(breathing)?;
        debug_assert_eq!(crack.location, MM.si(location));
        Ok(crack)
    }

    /// The table of an effective scenario: every value written out, except
    /// a gaping crack's `breathing`, so that the files of runs without a
    /// breathing crack stay as they were.
    pub(super) fn effective(crack: &Crack) -> Self {
        if crack.model == CrackModel::None {
            return CrackTable {
                model: "none".into(),
                ..CrackTable::default()
            };
        }
        CrackTable {
            model: crack.model.name().into(),
            depth_pct: Some(super::units::edge(crack.depth_ratio, |p| p / 100.0, 100.0)),
            location_mm: Some(MM.edge(crack.location)),
            c45: Some(crack.convention.name().into()),
            breathing: (!crack.breathing.is_gaping()).then(|| crack.breathing.name()),
            breathing_open_deg: match crack.breathing {
                Breathing::Cosine { open_rad } => Some(DEG.edge(open_rad)),
                _ => None,
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::crack::{Breathing, Crack};
    use crate::scenario::Scenario;
    use crate::scenario::test_support::{GFC, assert_round_trip, err, mentions, with};

    #[test]
    fn breathing_is_checked_by_name_and_value_and_only_for_a_crack_that_can_close() {
        mentions(
            &err(&["crack.breathing=open"]),
            &["crack.breathing", "open", "gaping, cosine, response"],
        );
        mentions(
            &err(&["crack.breathing=cosine", "crack.breathing_open_deg=400"]),
            &["crack.breathing_open_deg", "400", "between 0 and 360"],
        );
        mentions(
            &err(&["crack.breathing=response", "crack.breathing_open_deg=30"]),
            &["crack.breathing_open_deg", "does not apply", "\"response\""],
        );
        mentions(
            &err(&["crack.breathing_open_deg=30"]),
            &["crack.breathing_open_deg", "does not apply", "\"gaping\""],
        );
        mentions(
            &err(&["crack.model=notch", "crack.breathing=cosine"]),
            &["crack.breathing", "cosine", "notch", "never touch"],
        );
        mentions(
            &err(&["crack.model=none", "crack.breathing=response"]),
            &["crack.breathing", "response", "none"],
        );
        mentions(
            &err(&["crack.c45=table", "crack.breathing=response"]),
            &["crack.breathing", "response", "crack.c45 = \"full\""],
        );
        // What is allowed: a notch or no crack that does not breathe, a
        // table-convention crack that breathes with the angle.
        assert!(with(&["crack.model=notch", "crack.breathing=gaping"]).is_ok());
        assert!(with(&["crack.model=none", "crack.breathing=gaping"]).is_ok());
        assert!(with(&["crack.c45=table", "crack.breathing=cosine"]).is_ok());
    }

    #[test]
    fn breathing_round_trips_and_a_gaping_crack_writes_nothing_new() {
        let s = with(&["crack.breathing=cosine", "crack.breathing_open_deg=33.3"]).unwrap();
        assert_eq!(
            s.crack.breathing,
            Breathing::Cosine {
                open_rad: 33.3 * (std::f64::consts::PI / 180.0)
            }
        );
        assert_round_trip(&s);
        assert!(s.to_toml().contains("breathing_open_deg = 33.3"));
        let s = with(&["crack.breathing=response"]).unwrap();
        assert_eq!(s.crack.breathing, Breathing::Response);
        assert_round_trip(&s);
        // Cosine's open range defaults to pure Mayes-Davies.
        let s = with(&["crack.breathing=cosine"]).unwrap();
        assert_eq!(s.crack.breathing, Breathing::Cosine { open_rad: 0.0 });
        let gaping = with(&["crack.breathing=gaping"]).unwrap();
        assert!(
            !gaping.to_toml().contains("breathing"),
            "{}",
            gaping.to_toml()
        );
        assert_eq!(gaping.crack, with(&[]).unwrap().crack);
    }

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
