//! Scenario files: one simulated test run (rig, crack, imbalance, speed
//! profile, probes, noise, data acquisition). A [`Scenario`] is SI inside;
//! the edge units live only in the TOML structs of this module and in the
//! key names (`location_mm`, `gap_um_rms`, ...). This file holds the model
//! and reads it; each concept has one home beside it: the schema
//! (`schema.rs`), validation (`validate.rs`), the `--set` overrides
//! (`overrides.rs`), the effective document that round-trips the units
//! (`effective.rs`, conversions in `units.rs`), and each table's serde
//! struct, defaults and checks (`crack.rs`, `speed.rs`, `probes.rs`, ...).
//! Submodules also own the speed profiles ([`profile`]) and factorial
//! sweeps over scenarios ([`sweep`]).
//!
//! Every rejected value names its dotted TOML path, the value and the allowed
//! range; unknown keys are errors everywhere, in files and in `--set` alike,
//! because a misspelled key silently falling back to a default would label a
//! dataset with a crack it does not contain. The bundled files in
//! `scenarios/` document the schema by example.

pub mod as_built;
mod crack;
mod daq;
mod effective;
mod imbalance;
mod misalignment;
mod noise;
mod overrides;
mod probes;
pub mod profile;
mod rub;
mod run;
pub mod runout;
mod schema;
mod speed;
pub mod sweep;
pub mod tap;
#[cfg(test)]
mod test_support;
mod units;
mod validate;

use std::path::Path;

use crate::crack::Crack;
use crate::dynamics::integrate::Imbalance;
use crate::error::{Error, Result};
use crate::rig::{Rig, RigTable};
use overrides::set_dotted;
use schema::{ScenarioFile, parse_error};
use validate::{missing, not_applicable};

pub use overrides::parse_override;
pub(crate) use validate::check_name;

pub use as_built::AsBuilt;
pub use daq::{DaqSpec, MIN_SAMPLES_PER_REV};
pub use noise::{NoiseLevel, NoiseSpec};
pub use probes::ProbeSpec;
pub use profile::{PlanKind, Profile, Segment, SegmentKind, SpeedPlan};
pub use run::OnUnstable;
pub use speed::{MAX_DURATION_S, MAX_SPEED_HZ, StartFrom};
pub use sweep::{Case, Sweep};

/// One validated scenario, SI inside.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// `[A-Za-z0-9._-]+`; used in output file names.
    pub name: String,
    /// Seed of every random draw of the run.
    pub seed: u64,
    pub rig: Rig,
    /// The `[rig]` table as written (after overrides), not expanded from the
    /// preset, so that [`Scenario::to_toml`] writes back what the user chose.
    pub rig_table: RigTable,
    pub crack: Crack,
    pub imbalance: Imbalance,
    pub speed: SpeedPlan,
    pub start_from: StartFrom,
    pub probes: ProbeSpec,
    pub noise: NoiseSpec,
    pub daq: DaqSpec,
    pub on_unstable: OnUnstable,
    /// The machine the simulation runs (`[as_built]`, `[runout]`): the
    /// nominal rig and probes unless the scenario says otherwise.
    pub as_built: AsBuilt,
    /// The strike of a tap test (`speed.profile = "tap"`).
    pub tap: Option<crate::dynamics::rest::Tap>,
    /// The drive coupling's misalignment (`[misalignment]`).
    pub misalignment: Option<crate::faults::misalignment::Misalignment>,
    /// A rub at the seal face (`[rub]`).
    pub rub: Option<crate::faults::rub::RubSpec>,
    as_built_table: as_built::AsBuiltTable,
    /// The exact source text the scenario was read from, before overrides.
    pub text: String,
    /// The `--set` overrides applied, in order.
    pub overrides: Vec<(String, String)>,
}

impl Scenario {
    /// Reads a scenario from TOML text, applying `overrides` (dotted key,
    /// value text) in order. `source` names the text in errors.
    pub fn from_toml(text: &str, source: &str, overrides: &[(String, String)]) -> Result<Self> {
        let file: ScenarioFile = if overrides.is_empty() {
            // Straight from the text, so that errors carry line numbers.
            toml::from_str(text).map_err(|e| parse_error(source, e))?
        } else {
            let mut table: toml::Table =
                toml::from_str(text).map_err(|e| parse_error(source, e))?;
            for (key, value) in overrides {
                set_dotted(&mut table, key, value)?;
            }
            let context = format!(
                "{source} with --set {}",
                overrides
                    .iter()
                    .map(|(k, v)| format!("{k}={v}"))
                    .collect::<Vec<_>>()
                    .join(" --set ")
            );
            table.try_into().map_err(|e| parse_error(&context, e))?
        };
        let mut scenario = file.validate(source)?;
        scenario.text = text.to_string();
        scenario.overrides = overrides.to_vec();
        Ok(scenario)
    }

    /// Reads a scenario file, applying `overrides`.
    pub fn from_file(path: &Path, overrides: &[(String, String)]) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        Scenario::from_toml(&text, &path.display().to_string(), overrides)
    }

    /// The run's faults: the crack and the loads beside it.
    pub fn faults(&self) -> crate::faults::Faults<'_> {
        crate::faults::Faults {
            crack: &self.crack,
            misalignment: self.misalignment.as_ref(),
            rub: self.rub,
        }
    }

    /// The speed profile this scenario runs.
    pub fn profile(&self) -> Profile {
        Profile::new(&self.speed)
    }

    /// Length of the run [s].
    pub fn duration_s(&self) -> f64 {
        self.profile().duration_s()
    }
}

#[cfg(test)]
mod tests {
    use std::f64::consts::PI;

    use super::test_support::{GFC, assert_round_trip, mentions, with};
    use super::*;
    use crate::crack::CrackModel;

    #[test]
    fn defaults_and_si_units() {
        let s = with(&[]).unwrap();
        assert_eq!(s.seed, 0);
        assert_eq!(s.rig, Rig::paper());
        assert_eq!(s.crack.model, CrackModel::Gfc);
        assert_eq!(s.crack.depth_ratio, 0.4);
        assert!((s.crack.location - 6.35e-3).abs() < 1e-15);
        assert_eq!(s.imbalance, Imbalance::default());
        assert_eq!(s.start_from, StartFrom::Steady);
        assert_eq!(s.probes.radius, 0.03);
        assert!((s.probes.angles[1] - 2.0 * PI / 3.0).abs() < 1e-15);
        assert!((s.probes.gap - 1.27e-3).abs() < 1e-15);
        assert!((s.probes.sensitivity - 7870.0).abs() < 1e-9);
        assert_eq!(s.noise.adc_bits, 16);
        assert_eq!(s.noise.adc_range, (-24.0, 0.0));
        assert_eq!(s.daq.sample_rate, 10_000.0);
        assert_eq!(s.daq.block_size, 1000);
        assert_eq!(s.daq.truth_decimation(), 50);
        assert_eq!(s.on_unstable, OnUnstable::Error);
        assert_eq!(s.duration_s(), 100.0);
        assert_eq!(s.text, GFC);
    }

    #[test]
    fn syntax_errors_name_the_source_and_line() {
        let e = Scenario::from_toml("name = \"t\"\n[crack\n", "broken.toml", &[])
            .unwrap_err()
            .to_string();
        mentions(&e, &["broken.toml", "line 2"]);
    }

    #[test]
    fn unreadable_file_names_the_path() {
        let e = Scenario::from_file(Path::new("/no/such/dir/scenario.toml"), &[]).unwrap_err();
        assert!(matches!(e, Error::Io { .. }));
        mentions(&e.to_string(), &["/no/such/dir/scenario.toml"]);
    }

    /// Every bundled scenario and sweep parses; the `rig-*.toml` files hold
    /// only a `[rig]` table (for `--rig`) and are skipped.

    #[test]
    fn bundled_scenarios_parse() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let mut seen = 0;
        for dir in ["scenarios", "fixtures"] {
            let mut paths: Vec<_> = std::fs::read_dir(root.join(dir))
                .unwrap()
                .map(|e| e.unwrap().path())
                .filter(|p| p.extension().is_some_and(|e| e == "toml"))
                .collect();
            paths.sort();
            for path in paths {
                let text = std::fs::read_to_string(&path).unwrap();
                let table: toml::Table = toml::from_str(&text).unwrap();
                if table.contains_key("sweep") {
                    let sweep = Sweep::from_file(&path).unwrap_or_else(|e| panic!("{e}"));
                    sweep.validate_all().unwrap_or_else(|e| panic!("{e}"));
                    seen += 1;
                } else if table.contains_key("name") {
                    let s = Scenario::from_file(&path, &[]).unwrap_or_else(|e| panic!("{e}"));
                    assert_eq!(
                        path.file_stem().unwrap().to_str().unwrap(),
                        s.name,
                        "a bundled scenario is named after its file"
                    );
                    assert_round_trip(&s);
                    seen += 1;
                }
            }
        }
        assert!(seen >= 7, "only {seen} bundled scenarios found");
    }

    #[test]
    fn bundled_profiles_bracket_the_resonance() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
        let load = |name: &str| Scenario::from_file(&root.join(name), &[]).unwrap();
        let gfc = load("gfc-40pct-6mm-runup.toml");
        let p = gfc.profile();
        assert!(p.min_speed_hz() < 53.99 - 3.0 && p.max_speed_hz() > 53.99 + 3.0);
        assert!(
            (90.0..=110.0).contains(&p.duration_s()),
            "{}",
            p.duration_s()
        );
        let notch = load("notch-40pct-6mm-runup.toml").profile();
        assert!(notch.min_speed_hz() < 59.37 - 3.0 && notch.max_speed_hz() > 59.37 + 3.0);
        let dwell = load("gfc-40pct-6mm-dwell.toml").profile();
        assert_eq!(dwell.record_windows().count(), 21);
        let coast = load("gfc-40pct-6mm-coastdown.toml").profile();
        assert!(coast.speed_hz_at(0.0) > coast.speed_hz_at(coast.duration_s()));
    }
}
