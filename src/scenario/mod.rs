//! Scenario files: the TOML schema of one simulated test run (rig, crack,
//! imbalance, speed profile, probes, noise, data acquisition), its
//! validation, and the `--set key=value` overrides. A [`Scenario`] is SI
//! inside; the edge units live only in the TOML structs of this module and
//! in the key names (`location_mm`, `gap_um_rms`, ...). Each table has a
//! file of its own holding its serde struct, defaults and validation
//! (`crack.rs`, `speed.rs`, `probes.rs`, ...; the edge-unit conversions are
//! in `units.rs`); this file assembles them. Submodules also own the speed
//! profiles ([`profile`]) and factorial sweeps over scenarios ([`sweep`]).
//!
//! Every rejected value names its dotted TOML path, the value and the allowed
//! range; unknown keys are errors everywhere, in files and in `--set` alike,
//! because a misspelled key silently falling back to a default would label a
//! dataset with a crack it does not contain. The bundled files in
//! `scenarios/` document the schema by example.

pub mod as_built;
mod crack;
mod daq;
mod imbalance;
mod misalignment;
mod noise;
mod probes;
pub mod profile;
mod rub;
mod run;
pub mod runout;
mod speed;
pub mod sweep;
pub mod tap;
#[cfg(test)]
mod test_support;
mod units;

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::crack::Crack;
use crate::dynamics::integrate::Imbalance;
use crate::error::{Error, Result};
use crate::rig::{Rig, RigTable};
use crack::CrackTable;
use daq::DaqTable;
use imbalance::ImbalanceTable;
use noise::NoiseTable;
use probes::ProbesTable;
use run::RunTable;
use speed::SpeedTable;
use units::{DEG, MM, MV, UM, V_PER_MM};

pub use as_built::AsBuilt;
pub use daq::{DaqSpec, MIN_SAMPLES_PER_REV};
pub use noise::{NoiseLevel, NoiseSpec};
pub use probes::ProbeSpec;
pub use profile::{Profile, Segment, SegmentKind, SpeedPlan};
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

    /// The effective scenario (after overrides) as a TOML document in edge
    /// units, with every default written out. [`Scenario::from_toml`] reads
    /// it back to an equal scenario (apart from `text` and `overrides`):
    /// each edge value is chosen so that converting it to SI gives back the
    /// stored value bit for bit.
    pub fn to_toml(&self) -> String {
        let crack = CrackTable::effective(&self.crack);
        let mut speed = SpeedTable {
            start_from: match self.speed {
                SpeedPlan::Tap { .. } => None,
                _ => Some(self.start_from.name().into()),
            },
            ..SpeedTable::default()
        };
        speed.profile = self.speed.name().into();
        match &self.speed {
            SpeedPlan::Ramp {
                start_hz,
                end_hz,
                rate_hz_per_s,
            } => {
                speed.start_hz = Some(*start_hz);
                speed.end_hz = Some(*end_hz);
                speed.rate_hz_per_s = Some(*rate_hz_per_s);
            }
            SpeedPlan::Dwell {
                levels_hz,
                settle_s,
                record_s,
                transition_rate_hz_per_s,
            } => {
                speed.speeds_hz = Some(levels_hz.clone());
                speed.settle_s = Some(*settle_s);
                speed.record_s = Some(*record_s);
                speed.transition_rate_hz_per_s = Some(*transition_rate_hz_per_s);
            }
            SpeedPlan::Constant {
                speed_hz,
                duration_s,
            } => {
                speed.start_hz = Some(*speed_hz);
                speed.duration_s = Some(*duration_s);
            }
            SpeedPlan::Tap { .. } => {}
        }
        let tap = match (&self.speed, &self.tap) {
            (SpeedPlan::Tap { record_s }, Some(spec)) => {
                Some(tap::TapTable::effective(spec, *record_s))
            }
            _ => None,
        };
        let p = &self.probes;
        let mut noise = NoiseTable {
            adc_bits: Some(self.noise.adc_bits),
            adc_range_v: Some([self.noise.adc_range.0, self.noise.adc_range.1]),
            ..NoiseTable::default()
        };
        match self.noise.level {
            NoiseLevel::TiltRadRms(v) => noise.tilt_rad_rms = Some(v),
            NoiseLevel::GapMRms(v) => noise.gap_um_rms = Some(UM.edge(v)),
            NoiseLevel::VoltageVRms(v) => noise.voltage_mv_rms = Some(MV.edge(v)),
        }
        let file = ScenarioFile {
            name: self.name.clone(),
            seed: Some(self.seed),
            rig: self.rig_table.clone(),
            crack,
            imbalance: ImbalanceTable {
                mass_eccentricity_kg_m: Some(self.imbalance.mass_eccentricity),
                phase_deg: Some(DEG.edge(self.imbalance.phase)),
            },
            speed,
            probes: ProbesTable {
                radius_mm: Some(MM.edge(p.radius)),
                angles_deg: Some(p.angles.iter().map(|&a| DEG.edge(a)).collect()),
                gap_mm: Some(MM.edge(p.gap)),
                sensitivity_v_per_mm: Some(V_PER_MM.edge(p.sensitivity)),
                linear_range_mm: Some([MM.edge(p.linear_range.0), MM.edge(p.linear_range.1)]),
            },
            noise,
            daq: DaqTable {
                sample_rate_hz: Some(self.daq.sample_rate),
                block_size: Some(self.daq.block_size),
                truth_rate_hz: Some(self.daq.truth_rate),
            },
            run: RunTable {
                on_unstable: Some(self.on_unstable.name().into()),
            },
            as_built: self.as_built_table.to_toml(),
            runout: runout::RunoutTable::effective(&self.as_built.probes.runout),
            tap,
            misalignment: self
                .misalignment
                .as_ref()
                .map(misalignment::MisalignmentTable::effective),
            rub: self.rub.as_ref().map(rub::RubTable::effective),
        };
        // Every field is a plain number, string or array, which TOML can
        // always represent.
        toml::to_string(&file).expect("a scenario serializes to TOML")
    }
}

/// Splits a `--set` argument `key=value` at the first `=`.
pub fn parse_override(arg: &str) -> Result<(String, String)> {
    let bad = |why: &str| Error::Syntax {
        input: format!("--set {arg:?}"),
        message: format!("{why}; expects key=value with a dotted key, e.g. crack.depth_pct=30"),
    };
    let (key, value) = arg.split_once('=').ok_or_else(|| bad("no '='"))?;
    let (key, value) = (key.trim(), value.trim());
    if key.is_empty() {
        return Err(bad("empty key"));
    }
    let bare = |s: &str| {
        !s.is_empty()
            && s.chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
    };
    if !key.split('.').all(bare) {
        return Err(bad(
            "the key must be names of A-Z a-z 0-9 _ - joined by '.'",
        ));
    }
    if value.is_empty() {
        return Err(bad("empty value (write \"\" for an empty string)"));
    }
    Ok((key.to_string(), value.to_string()))
}

/// Sets `value` (TOML value text, or a bare word taken as a string) at the
/// dotted `key` of `table`, creating intermediate tables.
fn set_dotted(table: &mut toml::Table, key: &str, value: &str) -> Result<()> {
    // Only a lone value counts: text like `1\nx = 2` is not one, so it
    // becomes a string and fails the schema instead of injecting a key.
    let parsed = value
        .parse::<toml::Value>()
        .unwrap_or_else(|_| toml::Value::String(value.to_string()));
    let parts: Vec<&str> = key.split('.').collect();
    let (last, path) = parts.split_last().expect("split yields at least one part");
    let mut here = table;
    for (i, part) in path.iter().enumerate() {
        let entry = here
            .entry(part.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        here = match entry {
            toml::Value::Table(t) => t,
            _ => {
                return Err(Error::Toml {
                    document: format!("--set {key}={value}"),
                    message: format!("{} is a value, not a table", parts[..=i].join(".")),
                });
            }
        };
    }
    here.insert(last.to_string(), parsed);
    Ok(())
}

fn parse_error(context: &str, e: toml::de::Error) -> Error {
    Error::Toml {
        document: context.to_string(),
        message: e.to_string().trim_end().to_string(),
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

// ---------------------------------------------------------------------------
// The TOML schema, in edge units.

#[derive(Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
struct ScenarioFile {
    name: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    seed: Option<u64>,
    #[serde(default)]
    rig: RigTable,
    crack: CrackTable,
    #[serde(default)]
    imbalance: ImbalanceTable,
    speed: SpeedTable,
    #[serde(default)]
    probes: ProbesTable,
    #[serde(default)]
    noise: NoiseTable,
    #[serde(default)]
    daq: DaqTable,
    #[serde(default)]
    run: RunTable,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    as_built: Option<toml::Table>,
    #[serde(default, skip_serializing_if = "runout::RunoutTable::is_empty")]
    runout: runout::RunoutTable,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    tap: Option<tap::TapTable>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    misalignment: Option<misalignment::MisalignmentTable>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    rub: Option<rub::RubTable>,
}

impl ScenarioFile {
    fn validate(self, source: &str) -> Result<Scenario> {
        check_name("name", &self.name)?;
        let rig = self.rig.to_rig()?;
        let crack = self.crack.validate(source, &rig)?;
        let imbalance = self.imbalance.validate()?;
        let (speed, start_from, tap) = if self.speed.profile == "tap" {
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
        let on_unstable = match self.run.on_unstable.as_deref().unwrap_or("error") {
            "error" => OnUnstable::Error,
            "record" => OnUnstable::Record,
            other => return Err(Error::unknown("run.on_unstable", other, OnUnstable::NAMES)),
        };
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
fn missing(source: &str, field: &str, why: &str) -> Error {
    Error::Toml {
        document: source.to_string(),
        message: format!("{field} is required {why}"),
    }
}

/// A key that does not apply to the chosen variant: rejected rather than
/// ignored, since its author evidently expected it to do something.
fn not_applicable(source: &str, field: &str, why: &str) -> Error {
    Error::Conflict {
        settings: source.to_string(),
        message: format!("{field} does not apply {why}"),
    }
}

#[cfg(test)]
mod tests {
    use std::f64::consts::PI;

    use super::test_support::{GFC, assert_round_trip, err, mentions, with};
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
    fn round_trips_through_to_toml() {
        assert_round_trip(&with(&[]).unwrap());
        assert_round_trip(
            &with(&[
                "seed=42",
                "rig.preset=paper-inboard",
                "rig.shaft_length_mm=80.3",
                "crack.model=notch",
                "crack.location_mm=12.7",
                "crack.depth_pct=33.3",
                "imbalance.mass_eccentricity_kg_m=2.5e-5",
                "imbalance.phase_deg=-37.3",
                "probes.angles_deg=[10.1, 130.7, 250.3]",
                "probes.radius_mm=33.3",
                "probes.gap_mm=1.11",
                "probes.sensitivity_v_per_mm=7.7",
                "probes.linear_range_mm=[0.3, 2.1]",
                "noise.tilt_rad_rms=0.0",
                "noise.adc_bits=0",
                "daq.truth_rate_hz=100",
                "run.on_unstable=record",
                "speed.start_from=rest",
            ])
            .unwrap(),
        );
        let mut gap = GFC.replace("tilt_rad_rms = 1e-5", "gap_um_rms = 0.33");
        assert_round_trip(&Scenario::from_toml(&gap, "t", &[]).unwrap());
        gap = GFC.replace("tilt_rad_rms = 1e-5", "voltage_mv_rms = 2.7");
        assert_round_trip(&Scenario::from_toml(&gap, "t", &[]).unwrap());
        assert_round_trip(&with(&["crack.model=none"]).unwrap());
        assert_round_trip(&with(&["crack.c45=table"]).unwrap());
        let dwell = GFC.replace(
            "end_hz = 70.0\nrate_hz_per_s = 0.25",
            "end_hz = 54.5\nstep_hz = 0.05\nsettle_s = 3\nrecord_s = 2",
        );
        let dwell = dwell.replace(
            "profile = \"ramp\"\nstart_hz = 45.0",
            "profile = \"dwell\"\nstart_hz = 53.5",
        );
        let s = Scenario::from_toml(&dwell, "t", &[]).unwrap();
        assert_round_trip(&s);
        let constant = GFC.replace(
            "profile = \"ramp\"\nstart_hz = 45.0\nend_hz = 70.0\nrate_hz_per_s = 0.25",
            "profile = \"constant\"\nstart_hz = 53.9\nduration_s = 2",
        );
        assert_round_trip(&Scenario::from_toml(&constant, "t", &[]).unwrap());
    }

    #[test]
    fn overrides_change_values() {
        let s = with(&[
            "crack.depth_pct=30",
            "seed=9",
            "name=other-name",
            "speed.end_hz=60.5",
            "probes.angles_deg=[0, 90, 180]",
            "noise.adc_bits=12",
        ])
        .unwrap();
        assert_eq!(s.crack.depth_ratio, 0.3);
        assert_eq!(s.seed, 9);
        assert_eq!(s.name, "other-name");
        assert_eq!(
            s.speed,
            SpeedPlan::Ramp {
                start_hz: 45.0,
                end_hz: 60.5,
                rate_hz_per_s: 0.25
            }
        );
        assert_eq!(s.probes.angles[1], PI / 2.0);
        assert_eq!(s.noise.adc_bits, 12);
        assert_eq!(s.overrides.len(), 6);
        assert_eq!(s.overrides[0], ("crack.depth_pct".into(), "30".into()));
        // The source text is kept as read.
        assert_eq!(s.text, GFC);
        // Later overrides win, and whole tables can be created.
        let s = with(&[
            "crack.depth_pct=30",
            "crack.depth_pct=20",
            "run.on_unstable=\"record\"",
        ])
        .unwrap();
        assert_eq!(s.crack.depth_ratio, 0.2);
        assert_eq!(s.on_unstable, OnUnstable::Record);
    }

    #[test]
    fn parse_override_syntax() {
        assert_eq!(
            parse_override("crack.depth_pct=30").unwrap(),
            ("crack.depth_pct".to_string(), "30".to_string())
        );
        assert_eq!(
            parse_override(" probes.angles_deg = [0, 120, 240] ").unwrap(),
            ("probes.angles_deg".to_string(), "[0, 120, 240]".to_string())
        );
        assert_eq!(parse_override("a=b=c").unwrap().1, "b=c");
        for bad in [
            "crack.depth_pct",
            "=30",
            "crack..depth_pct=3",
            "crack.depth pct=3",
            "seed=",
        ] {
            let e = parse_override(bad).unwrap_err().to_string();
            mentions(&e, &["--set", bad.trim(), "key=value"]);
        }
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
