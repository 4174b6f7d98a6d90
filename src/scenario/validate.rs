//! Validation of a scenario file: each table checked against the rig and
//! the other tables it depends on, into a [`Scenario`] in SI units. Every
//! rejected value names its dotted TOML path, the value and the allowed
//! range.

use super::schema::ScenarioFile;
use super::{PlanKind, Profile, Scenario, StartFrom, as_built, misalignment};
use crate::error::{Error, Result};

impl ScenarioFile {
    pub(super) fn validate(self, source: &str) -> Result<Scenario> {
        check_name("name", &self.name)?;
        let rig = self.rig.to_rig()?;
        let crack = self.crack.validate(source, &rig)?;
        let imbalance = self.imbalance.validate()?;
        let (speed, start_from, tap) = if matches!(self.speed.kind(), Ok(PlanKind::Tap)) {
            let (plan, spec) =
                self.tap
                    .clone()
                    .unwrap_or_default()
                    .validate(source, &self.speed, &rig)?;
            (plan, StartFrom::Steady, Some(spec))
        } else {
            if self.tap.is_some() {
                return Err(not_applicable(
                    source,
                    "[tap]",
                    &format!(
                        "to speed.profile = {:?} (a tap test needs speed.profile = \"tap\")",
                        self.speed.profile
                    ),
                ));
            }
            let (plan, start_from) = self.speed.validate(source)?;
            (plan, start_from, None)
        };
        let rub = self
            .rub
            .as_ref()
            .map(|t| t.validate(source, &rig, &speed))
            .transpose()?;
        let as_built_table = as_built::AsBuiltTable::from_toml(self.as_built)?;
        let probes = self.probes.validate()?;
        let runout = self.runout.validate()?;
        let seed = self.seed.unwrap_or(0);
        let as_built = as_built_table.validate(&self.rig, &probes, runout, seed)?;
        let misalignment =
            misalignment::MisalignmentTable::validate(self.misalignment.as_ref(), &as_built.rig)?;
        let noise = self.noise.validate(source, &probes)?;
        let daq = self.daq.validate(&Profile::new(&speed))?;
        let on_unstable = self.run.validate()?;
        Ok(Scenario {
            name: self.name,
            seed,
            rig,
            rig_table: self.rig,
            crack,
            imbalance,
            speed,
            start_from,
            probes,
            noise,
            daq,
            on_unstable,
            as_built,
            tap,
            misalignment,
            rub,
            as_built_table,
            text: String::new(),
            overrides: Vec::new(),
        })
    }
}

/// A key the chosen variant needs but the file leaves out.
pub(super) fn missing(source: &str, field: &str, why: &str) -> Error {
    Error::Toml {
        document: source.to_string(),
        message: format!("{field} is required {why}"),
    }
}

/// A key that does not apply to the chosen variant: rejected rather than
/// ignored, since its author evidently expected it to do something.
pub(super) fn not_applicable(source: &str, field: &str, why: &str) -> Error {
    Error::Conflict {
        settings: source.to_string(),
        message: format!("{field} does not apply {why}"),
    }
}

/// Checks a name used in file names.
pub(crate) fn check_name(field: &str, name: &str) -> Result<()> {
    let ok = !name.is_empty()
        && name.len() <= 200
        && name != "."
        && name != ".."
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-'));
    if ok {
        Ok(())
    } else {
        Err(Error::range(
            field,
            format!("{name:?}"),
            "must be 1 to 200 of the characters A-Z a-z 0-9 . _ - (it is used in file names)",
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_support::{GFC, err, mentions};
    use super::super::*;

    #[test]
    fn out_of_range_values_name_field_value_and_range() {
        mentions(&err(&["name=a/b"]), &["name", "a/b", "file names"]);
        mentions(
            &err(&["rig.poisson_ratio=0.7"]),
            &["rig.poisson_ratio", "0.49"],
        );
        mentions(
            &err(&["rig.preset=lab"]),
            &["rig.preset", "lab", "paper-inboard"],
        );
        let no_name = GFC.replace("name = \"t\"\n", "");
        mentions(
            &Scenario::from_toml(&no_name, "f", &[])
                .unwrap_err()
                .to_string(),
            &["f", "missing field `name`"],
        );
    }

    #[test]
    fn misspelled_keys_are_rejected_in_files_and_overrides() {
        let e = Scenario::from_toml(&GFC.replace("depth_pct", "depht_pct"), "f.toml", &[])
            .unwrap_err()
            .to_string();
        mentions(&e, &["f.toml", "depht_pct", "line"]);
        let e = err(&["crack.depht_pct=30"]);
        mentions(
            &e,
            &[
                "t.toml",
                "--set crack.depht_pct=30",
                "depht_pct",
                "depth_pct",
            ],
        );
        let e = err(&["crak.depth_pct=30"]);
        mentions(&e, &["crak"]);
        let e = err(&["crack.depth_pct.x=30"]);
        mentions(&e, &["--set", "crack.depth_pct is a value"]);
        let e = err(&["colour=blue"]);
        mentions(&e, &["colour"]);
        let e = Scenario::from_toml(&format!("{GFC}\n[probes]\nradius = 3.0\n"), "f", &[])
            .unwrap_err()
            .to_string();
        mentions(&e, &["radius", "radius_mm"]);
    }
}
