//! Scenario files: the TOML schema of one simulated test run (rig, crack,
//! imbalance, speed profile, probes, noise, data acquisition), its
//! validation, and the `--set key=value` overrides. A [`Scenario`] is SI
//! inside; the edge units live only in the TOML structs of this module and
//! in the key names (`location_mm`, `gap_um_rms`, ...). Submodules own the
//! speed profiles ([`profile`]) and factorial sweeps over scenarios
//! ([`sweep`]).
//!
//! Every rejected value names its dotted TOML path, the value and the allowed
//! range; unknown keys are errors everywhere, in files and in `--set` alike,
//! because a misspelled key silently falling back to a default would label a
//! dataset with a crack it does not contain. The bundled files in
//! `scenarios/` document the schema by example.

pub mod profile;
pub mod sweep;

use std::f64::consts::PI;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::crack::{C45Convention, Crack, CrackModel};
use crate::dynamics::integrate::Imbalance;
use crate::error::{Error, Result, check_positive, check_range};
use crate::rig::{Rig, RigTable};

pub use profile::{Profile, Segment, SegmentKind, SpeedPlan};
pub use sweep::{Case, Sweep};

/// Longest run a scenario may describe [s].
pub const MAX_DURATION_S: f64 = 3600.0;
/// Highest shaft speed a scenario may ask for [Hz].
pub const MAX_SPEED_HZ: f64 = 500.0;
/// The sample rate must be at least this many times the highest shaft speed,
/// which keeps 2X at no more than a fifth of the sample rate: well inside
/// Nyquist, with room for the anti-alias roll-off of a real DAQ.
pub const MIN_SAMPLES_PER_REV: f64 = 10.0;
/// Most dwell levels a scenario may list (checked before they are expanded).
const MAX_DWELL_LEVELS: usize = 100_000;

/// How the simulation starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StartFrom {
    /// From the steady response at the first speed: no start-up transient.
    Steady,
    /// From rest (zero deflection and velocity): a start-up transient.
    Rest,
}

impl StartFrom {
    pub const NAMES: &'static [&'static str] = &["steady", "rest"];

    pub fn name(self) -> &'static str {
        match self {
            StartFrom::Steady => "steady",
            StartFrom::Rest => "rest",
        }
    }
}

/// What to do when the rotor goes unstable during the run (internal damping
/// above the forward critical speed, docs/design.md, convention 8).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OnUnstable {
    /// Stop with a message that says where and why.
    Error,
    /// Keep recording; the truth channel marks the unstable stretch.
    Record,
}

impl OnUnstable {
    pub const NAMES: &'static [&'static str] = &["error", "record"];

    pub fn name(self) -> &'static str {
        match self {
            OnUnstable::Error => "error",
            OnUnstable::Record => "record",
        }
    }
}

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

/// White Gaussian noise per probe, in whichever quantity the user thinks in.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum NoiseLevel {
    /// Equivalent tilt resolution [rad RMS].
    TiltRadRms(f64),
    /// Gap noise [m RMS].
    GapMRms(f64),
    /// Output voltage noise [V RMS].
    VoltageVRms(f64),
}

/// Noise and the ADC.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NoiseSpec {
    pub level: NoiseLevel,
    /// ADC resolution; 0 means no quantisation.
    pub adc_bits: u32,
    /// ADC input range [V].
    pub adc_range: (f64, f64),
}

/// Data acquisition rates and message sizes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DaqSpec {
    /// Probe sample rate [Hz].
    pub sample_rate: f64,
    /// Samples per probe message.
    pub block_size: usize,
    /// Rate of truth-state messages [Hz]; divides `sample_rate` evenly.
    pub truth_rate: f64,
}

impl DaqSpec {
    /// Probe samples per truth message (validated to be a whole number).
    pub fn truth_decimation(&self) -> usize {
        (self.sample_rate / self.truth_rate).round() as usize
    }
}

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
        let crack = if self.crack.model == CrackModel::None {
            CrackTable {
                model: "none".into(),
                ..CrackTable::default()
            }
        } else {
            CrackTable {
                model: self.crack.model.name().into(),
                depth_pct: Some(edge(self.crack.depth_ratio, |p| p / 100.0, 100.0)),
                location_mm: Some(MM.edge(self.crack.location)),
                c45: Some(self.crack.convention.name().into()),
            }
        };
        let mut speed = SpeedTable {
            start_from: Some(self.start_from.name().into()),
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
        }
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
        };
        // Every field is a plain number, string or array, which TOML can
        // always represent.
        toml::to_string(&file).expect("a scenario serializes to TOML")
    }
}

/// Splits a `--set` argument `key=value` at the first `=`.
pub fn parse_override(arg: &str) -> Result<(String, String)> {
    let bad = |why: &str| Error::Parse {
        context: format!("--set {arg:?}"),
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
                return Err(Error::Parse {
                    context: format!("--set {key}={value}"),
                    message: format!("{} is a value, not a table", parts[..=i].join(".")),
                });
            }
        };
    }
    here.insert(last.to_string(), parsed);
    Ok(())
}

fn parse_error(context: &str, e: toml::de::Error) -> Error {
    Error::Parse {
        context: context.to_string(),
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

/// A number for a message, without the round-off tail of a computed value.
fn num(v: f64) -> String {
    format!("{v:.9e}")
        .parse::<f64>()
        .map_or_else(|_| v.to_string(), |r| r.to_string())
}

/// A conversion from an edge unit to SI by multiplication.
#[derive(Clone, Copy)]
struct Unit(f64);

const MM: Unit = Unit(1e-3);
const UM: Unit = Unit(1e-6);
const MV: Unit = Unit(1e-3);
const V_PER_MM: Unit = Unit(1e3);
const DEG: Unit = Unit(PI / 180.0);

impl Unit {
    fn si(self, edge: f64) -> f64 {
        edge * self.0
    }

    fn edge(self, si: f64) -> f64 {
        edge(si, |e| e * self.0, 1.0 / self.0)
    }
}

/// The edge value that `to_si` maps to `si` exactly: plain division would
/// not always survive the round trip (6.35 mm -> m -> mm is
/// 6.3500000000000005), and of the values that do, the shortest decimal
/// reads best (120 degrees, not 119.99999999999999).
fn edge(si: f64, to_si: impl Fn(f64) -> f64, per_si: f64) -> f64 {
    let guess = si * per_si;
    for digits in 1..=17 {
        let short = format!("{:.*e}", digits - 1, guess)
            .parse::<f64>()
            .unwrap_or(guess);
        if to_si(short) == si {
            return short;
        }
    }
    let (mut up, mut down) = (guess, guess);
    for _ in 0..64 {
        if to_si(up) == si {
            return up;
        }
        if to_si(down) == si {
            return down;
        }
        up = next_ulp(up, true);
        down = next_ulp(down, false);
    }
    guess
}

/// The neighbouring double above (`up`) or below `x` (`f64::next_up` needs a
/// newer Rust than the crate's MSRV).
fn next_ulp(x: f64, up: bool) -> f64 {
    if !x.is_finite() {
        return x;
    }
    if x == 0.0 {
        let tiny = f64::from_bits(1);
        return if up { tiny } else { -tiny };
    }
    let bits = x.to_bits();
    // Magnitude grows with the bit pattern on both sides of zero.
    if (x > 0.0) == up {
        f64::from_bits(bits + 1)
    } else {
        f64::from_bits(bits - 1)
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
}

#[derive(Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
struct CrackTable {
    model: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    depth_pct: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    location_mm: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    c45: Option<String>,
}

#[derive(Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
struct ImbalanceTable {
    mass_eccentricity_kg_m: Option<f64>,
    phase_deg: Option<f64>,
}

#[derive(Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
struct SpeedTable {
    profile: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    start_hz: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    end_hz: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    rate_hz_per_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    duration_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    step_hz: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    speeds_hz: Option<Vec<f64>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    settle_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    record_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    transition_rate_hz_per_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    start_from: Option<String>,
}

#[derive(Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
struct ProbesTable {
    radius_mm: Option<f64>,
    angles_deg: Option<Vec<f64>>,
    gap_mm: Option<f64>,
    sensitivity_v_per_mm: Option<f64>,
    linear_range_mm: Option<[f64; 2]>,
}

#[derive(Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
struct NoiseTable {
    #[serde(skip_serializing_if = "Option::is_none")]
    tilt_rad_rms: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    gap_um_rms: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    voltage_mv_rms: Option<f64>,
    adc_bits: Option<u32>,
    adc_range_v: Option<[f64; 2]>,
}

#[derive(Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
struct DaqTable {
    sample_rate_hz: Option<f64>,
    block_size: Option<usize>,
    truth_rate_hz: Option<f64>,
}

#[derive(Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
struct RunTable {
    on_unstable: Option<String>,
}

// Defaults of the optional keys (API 670 probe figures, docs/design.md, "The
// virtual rig").
const PROBE_RADIUS_MM: f64 = 30.0;
const PROBE_ANGLES_DEG: [f64; 3] = [0.0, 120.0, 240.0];
const PROBE_GAP_MM: f64 = 1.27;
const PROBE_SENSITIVITY_V_PER_MM: f64 = 7.87;
const PROBE_LINEAR_RANGE_MM: [f64; 2] = [0.25, 2.29];
const ADC_BITS: u32 = 16;
const ADC_RANGE_V: [f64; 2] = [-24.0, 0.0];
const SAMPLE_RATE_HZ: f64 = 10_000.0;
const BLOCK_SIZE: usize = 1000;
const TRUTH_RATE_HZ: f64 = 200.0;
const TRANSITION_RATE_HZ_PER_S: f64 = 2.0;

impl ScenarioFile {
    fn validate(self, source: &str) -> Result<Scenario> {
        check_name("name", &self.name)?;
        let rig = self.rig.to_rig()?;
        let crack = self.crack.validate(source, &rig)?;
        let imbalance = self.imbalance.validate()?;
        let (speed, start_from) = self.speed.validate(source)?;
        let probes = self.probes.validate()?;
        let noise = self.noise.validate(source, &probes)?;
        let daq = self.daq.validate(&Profile::new(&speed))?;
        let on_unstable = match self.run.on_unstable.as_deref().unwrap_or("error") {
            "error" => OnUnstable::Error,
            "record" => OnUnstable::Record,
            other => return Err(Error::unknown("run.on_unstable", other, OnUnstable::NAMES)),
        };
        Ok(Scenario {
            name: self.name,
            seed: self.seed.unwrap_or(0),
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
            text: String::new(),
            overrides: Vec::new(),
        })
    }
}

/// A key the chosen variant needs but the file leaves out.
fn missing(source: &str, field: &str, why: &str) -> Error {
    Error::Parse {
        context: source.to_string(),
        message: format!("{field} is required {why}"),
    }
}

/// A key that does not apply to the chosen variant: rejected rather than
/// ignored, since its author evidently expected it to do something.
fn not_applicable(source: &str, field: &str, why: &str) -> Error {
    Error::Parse {
        context: source.to_string(),
        message: format!("{field} does not apply {why}"),
    }
}

impl CrackTable {
    fn validate(&self, source: &str, rig: &Rig) -> Result<Crack> {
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

impl ImbalanceTable {
    fn validate(&self) -> Result<Imbalance> {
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

fn check_speed(field: &str, v: f64) -> Result<f64> {
    check_positive(field, v, MAX_SPEED_HZ, "Hz")
}

impl SpeedTable {
    fn validate(&self, source: &str) -> Result<(SpeedPlan, StartFrom)> {
        let start_from = match self.start_from.as_deref().unwrap_or("steady") {
            "steady" => StartFrom::Steady,
            "rest" => StartFrom::Rest,
            other => return Err(Error::unknown("speed.start_from", other, StartFrom::NAMES)),
        };
        let why = format!("to speed.profile = {:?}", self.profile);
        let need = |field: &str, v: Option<f64>| {
            v.ok_or_else(|| {
                missing(
                    source,
                    field,
                    &format!("for speed.profile = {:?}", self.profile),
                )
            })
        };
        let reject = |fields: &[(&str, bool)]| -> Result<()> {
            match fields.iter().find(|(_, given)| *given) {
                Some((field, _)) => Err(not_applicable(source, field, &why)),
                None => Ok(()),
            }
        };
        let plan = match self.profile.as_str() {
            "ramp" => {
                reject(&[
                    ("speed.duration_s", self.duration_s.is_some()),
                    ("speed.step_hz", self.step_hz.is_some()),
                    ("speed.speeds_hz", self.speeds_hz.is_some()),
                    ("speed.settle_s", self.settle_s.is_some()),
                    ("speed.record_s", self.record_s.is_some()),
                    (
                        "speed.transition_rate_hz_per_s",
                        self.transition_rate_hz_per_s.is_some(),
                    ),
                ])?;
                let start_hz =
                    check_speed("speed.start_hz", need("speed.start_hz", self.start_hz)?)?;
                let end_hz = check_speed("speed.end_hz", need("speed.end_hz", self.end_hz)?)?;
                let rate = check_positive(
                    "speed.rate_hz_per_s",
                    need("speed.rate_hz_per_s", self.rate_hz_per_s)?,
                    1000.0,
                    "Hz/s",
                )?;
                if start_hz == end_hz {
                    return Err(Error::range(
                        "speed.end_hz",
                        end_hz,
                        "must differ from speed.start_hz for a ramp (use profile = \"constant\")",
                    ));
                }
                let duration = (end_hz - start_hz).abs() / rate;
                if duration > MAX_DURATION_S {
                    return Err(Error::range(
                        "speed.rate_hz_per_s",
                        rate,
                        format!(
                            "must be at least {} Hz/s so that the ramp from {start_hz} to {end_hz} Hz \
                             lasts at most {MAX_DURATION_S} s (it would last {} s)",
                            num((end_hz - start_hz).abs() / MAX_DURATION_S),
                            num(duration)
                        ),
                    ));
                }
                SpeedPlan::Ramp {
                    start_hz,
                    end_hz,
                    rate_hz_per_s: rate,
                }
            }
            "constant" => {
                reject(&[
                    ("speed.end_hz", self.end_hz.is_some()),
                    ("speed.rate_hz_per_s", self.rate_hz_per_s.is_some()),
                    ("speed.step_hz", self.step_hz.is_some()),
                    ("speed.speeds_hz", self.speeds_hz.is_some()),
                    ("speed.settle_s", self.settle_s.is_some()),
                    ("speed.record_s", self.record_s.is_some()),
                    (
                        "speed.transition_rate_hz_per_s",
                        self.transition_rate_hz_per_s.is_some(),
                    ),
                ])?;
                SpeedPlan::Constant {
                    speed_hz: check_speed(
                        "speed.start_hz",
                        need("speed.start_hz", self.start_hz)?,
                    )?,
                    duration_s: check_positive(
                        "speed.duration_s",
                        need("speed.duration_s", self.duration_s)?,
                        MAX_DURATION_S,
                        "s",
                    )?,
                }
            }
            "dwell" => self.dwell(source, &why)?,
            other => {
                return Err(Error::unknown(
                    "speed.profile",
                    other,
                    &["ramp", "dwell", "constant"],
                ));
            }
        };
        Ok((plan, start_from))
    }

    fn dwell(&self, source: &str, why: &str) -> Result<SpeedPlan> {
        if self.rate_hz_per_s.is_some() {
            return Err(not_applicable(
                source,
                "speed.rate_hz_per_s",
                &format!("{why} (between levels use speed.transition_rate_hz_per_s)"),
            ));
        }
        if self.duration_s.is_some() {
            return Err(not_applicable(source, "speed.duration_s", why));
        }
        let need = |field: &str, v: Option<f64>| {
            v.ok_or_else(|| missing(source, field, "for speed.profile = \"dwell\""))
        };
        let levels_hz = match (&self.speeds_hz, self.step_hz) {
            (Some(_), Some(_)) => {
                return Err(Error::Parse {
                    context: source.to_string(),
                    message: "speed.speeds_hz and speed.step_hz are alternatives: give one".into(),
                });
            }
            (Some(list), None) => {
                for (field, given) in [
                    ("speed.start_hz", self.start_hz),
                    ("speed.end_hz", self.end_hz),
                ] {
                    if given.is_some() {
                        return Err(not_applicable(
                            source,
                            field,
                            "with an explicit speed.speeds_hz list",
                        ));
                    }
                }
                if list.is_empty() || list.len() > MAX_DWELL_LEVELS {
                    return Err(Error::range(
                        "speed.speeds_hz",
                        format!("a list of {}", list.len()),
                        format!("must list 1 to {MAX_DWELL_LEVELS} speeds"),
                    ));
                }
                for &v in list {
                    check_speed("speed.speeds_hz", v)?;
                }
                list.clone()
            }
            (None, step) => {
                let start = check_speed("speed.start_hz", need("speed.start_hz", self.start_hz)?)?;
                let end = check_speed("speed.end_hz", need("speed.end_hz", self.end_hz)?)?;
                let step = need("speed.step_hz", step).map_err(|_| {
                    missing(
                        source,
                        "speed.step_hz (or a speed.speeds_hz list)",
                        "for speed.profile = \"dwell\"",
                    )
                })?;
                let step = check_positive("speed.step_hz", step, MAX_SPEED_HZ, "Hz")?;
                // Inclusive of the end within round-off, like the CLI's
                // start:stop:step ranges.
                let count = ((end - start).abs() / step + 1e-9).floor() + 1.0;
                if count > MAX_DWELL_LEVELS as f64 {
                    return Err(Error::range(
                        "speed.step_hz",
                        step,
                        format!(
                            "must be at least {} Hz: at most {MAX_DWELL_LEVELS} levels",
                            num((end - start).abs() / (MAX_DWELL_LEVELS - 1) as f64)
                        ),
                    ));
                }
                let sign = if end < start { -1.0 } else { 1.0 };
                // Rounded to 1e-9 Hz so that 53.5 + 3 x 0.05 is 53.65 as
                // written, not 53.650000000000006.
                (0..count as usize)
                    .map(|i| ((start + sign * step * i as f64) * 1e9).round() / 1e9)
                    .collect()
            }
        };
        let settle_s = check_range(
            "speed.settle_s",
            need("speed.settle_s", self.settle_s)?,
            0.0,
            MAX_DURATION_S,
            "s",
        )?;
        let record_s = check_positive(
            "speed.record_s",
            need("speed.record_s", self.record_s)?,
            MAX_DURATION_S,
            "s",
        )?;
        let transition = check_positive(
            "speed.transition_rate_hz_per_s",
            self.transition_rate_hz_per_s
                .unwrap_or(TRANSITION_RATE_HZ_PER_S),
            1000.0,
            "Hz/s",
        )?;
        let plan = SpeedPlan::Dwell {
            levels_hz,
            settle_s,
            record_s,
            transition_rate_hz_per_s: transition,
        };
        let duration = Profile::new(&plan).duration_s();
        if duration > MAX_DURATION_S {
            let SpeedPlan::Dwell { levels_hz, .. } = &plan else {
                unreachable!()
            };
            return Err(Error::range(
                "speed",
                format!(
                    "{} levels x (settle_s {settle_s} + record_s {record_s}) + transitions = {} s",
                    levels_hz.len(),
                    num(duration)
                ),
                format!(
                    "the run must last at most {MAX_DURATION_S} s: use fewer levels or shorter \
                     speed.settle_s / speed.record_s"
                ),
            ));
        }
        Ok(plan)
    }
}

impl ProbesTable {
    fn validate(&self) -> Result<ProbeSpec> {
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

impl NoiseTable {
    fn validate(&self, source: &str, probes: &ProbeSpec) -> Result<NoiseSpec> {
        let given: Vec<&str> = [
            ("noise.tilt_rad_rms", self.tilt_rad_rms),
            ("noise.gap_um_rms", self.gap_um_rms),
            ("noise.voltage_mv_rms", self.voltage_mv_rms),
        ]
        .iter()
        .filter(|(_, v)| v.is_some())
        .map(|(k, _)| *k)
        .collect();
        if given.len() != 1 {
            return Err(Error::Parse {
                context: source.to_string(),
                message: format!(
                    "give exactly one of noise.tilt_rad_rms, noise.gap_um_rms or \
                     noise.voltage_mv_rms (0 for noise-free); {}",
                    if given.is_empty() {
                        "none is given".to_string()
                    } else {
                        format!("{} are given", given.join(" and "))
                    }
                ),
            });
        }
        let level = if let Some(v) = self.tilt_rad_rms {
            NoiseLevel::TiltRadRms(check_range("noise.tilt_rad_rms", v, 0.0, 1e-2, "rad")?)
        } else if let Some(v) = self.gap_um_rms {
            NoiseLevel::GapMRms(UM.si(check_range("noise.gap_um_rms", v, 0.0, 1000.0, "um")?))
        } else {
            let v = self.voltage_mv_rms.unwrap_or_default();
            NoiseLevel::VoltageVRms(MV.si(check_range(
                "noise.voltage_mv_rms",
                v,
                0.0,
                10_000.0,
                "mV",
            )?))
        };
        let adc_bits = self.adc_bits.unwrap_or(ADC_BITS);
        if adc_bits != 0 && !(8..=24).contains(&adc_bits) {
            return Err(Error::range(
                "noise.adc_bits",
                adc_bits,
                "must be 0 (no quantisation) or 8 to 24",
            ));
        }
        let [lo, hi] = self.adc_range_v.unwrap_or(ADC_RANGE_V);
        if !(lo.is_finite() && hi.is_finite() && lo < hi && lo >= -1000.0 && hi <= 1000.0) {
            return Err(Error::range(
                "noise.adc_range_v",
                format!("[{lo}, {hi}]"),
                "must be [low, high] with -1000 <= low < high <= 1000 V",
            ));
        }
        // A static output outside the ADC range would clip every sample.
        let static_v = -probes.sensitivity * probes.gap;
        if adc_bits != 0 && !(lo..=hi).contains(&static_v) {
            return Err(Error::range(
                "noise.adc_range_v",
                format!("[{lo}, {hi}]"),
                format!(
                    "must contain the probes' static output -S x gap = {} V (probe outputs are negative)",
                    num(static_v)
                ),
            ));
        }
        Ok(NoiseSpec {
            level,
            adc_bits,
            adc_range: (lo, hi),
        })
    }
}

impl DaqTable {
    fn validate(&self, profile: &Profile) -> Result<DaqSpec> {
        let sample_rate = check_positive(
            "daq.sample_rate_hz",
            self.sample_rate_hz.unwrap_or(SAMPLE_RATE_HZ),
            1e6,
            "Hz",
        )?;
        let max_hz = profile.max_speed_hz();
        let min_rate = MIN_SAMPLES_PER_REV * max_hz;
        if sample_rate < min_rate {
            return Err(Error::range(
                "daq.sample_rate_hz",
                sample_rate,
                format!(
                    "must be at least {} Hz for this speed profile: {MIN_SAMPLES_PER_REV} x its \
                     highest shaft speed of {} Hz, so that 2X is at most a fifth of the sample rate",
                    num(min_rate),
                    num(max_hz)
                ),
            ));
        }
        let block_size = self.block_size.unwrap_or(BLOCK_SIZE);
        if !(10..=100_000).contains(&block_size) {
            return Err(Error::range(
                "daq.block_size",
                block_size,
                "must be between 10 and 100000 samples",
            ));
        }
        let truth_rate = check_positive(
            "daq.truth_rate_hz",
            self.truth_rate_hz.unwrap_or(TRUTH_RATE_HZ),
            sample_rate,
            "Hz (daq.sample_rate_hz)",
        )?;
        let ratio = sample_rate / truth_rate;
        if (ratio - ratio.round()).abs() > 1e-9 {
            return Err(Error::range(
                "daq.truth_rate_hz",
                truth_rate,
                format!(
                    "must divide daq.sample_rate_hz = {sample_rate} Hz evenly (it gives {} samples per \
                     truth message){}",
                    num(ratio),
                    even_divisor(sample_rate, ratio)
                        .map_or(String::new(), |r| format!(", e.g. {} Hz", num(r)))
                ),
            ));
        }
        Ok(DaqSpec {
            sample_rate,
            block_size,
            truth_rate,
        })
    }
}

/// The nearest rate to `sample_rate / ratio` that is a whole number of Hz
/// and divides `sample_rate` evenly, as a suggestion in an error message.
///
/// A rate of at least 1 Hz means at most `sample_rate` samples per truth
/// message, so the search runs outwards from the requested ratio over
/// 1..=sample_rate only (at most 1e6 after validation). It once ran up to
/// the ratio itself, which a tiny `truth_rate_hz` (3e-7 Hz) made billions
/// of steps long: the error message hung the tool.
fn even_divisor(sample_rate: f64, ratio: f64) -> Option<f64> {
    let max_k = sample_rate.floor().min(1e6) as u64;
    let base = (ratio.round().max(1.0) as u64).min(max_k);
    (0..=max_k)
        .flat_map(|d| [base.checked_add(d), base.checked_sub(d)])
        .flatten()
        .filter(|k| (1..=max_k).contains(k))
        .map(|k| sample_rate / k as f64)
        .find(|r| r.fract() == 0.0 && sample_rate / r == (sample_rate / r).round())
}

#[cfg(test)]
mod tests {
    use super::*;

    const GFC: &str = r#"
name = "t"
[crack]
model = "gfc"
depth_pct = 40.0
location_mm = 6.35
[speed]
profile = "ramp"
start_hz = 45.0
end_hz = 70.0
rate_hz_per_s = 0.25
[noise]
tilt_rad_rms = 1e-5
"#;

    fn ov(pairs: &[&str]) -> Vec<(String, String)> {
        pairs.iter().map(|a| parse_override(a).unwrap()).collect()
    }

    fn with(pairs: &[&str]) -> Result<Scenario> {
        Scenario::from_toml(GFC, "t.toml", &ov(pairs))
    }

    fn err(pairs: &[&str]) -> String {
        with(pairs).unwrap_err().to_string()
    }

    /// Asserts that `msg` mentions every one of `parts`.
    fn mentions(msg: &str, parts: &[&str]) {
        for p in parts {
            assert!(msg.contains(p), "{msg:?} should mention {p:?}");
        }
    }

    fn assert_round_trip(s: &Scenario) {
        let text = s.to_toml();
        let mut back =
            Scenario::from_toml(&text, "round trip", &[]).unwrap_or_else(|e| panic!("{e}\n{text}"));
        assert_eq!(back.to_toml(), text);
        back.text = s.text.clone();
        back.overrides = s.overrides.clone();
        assert_eq!(&back, s, "\n{text}");
    }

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
    fn edge_values_survive_the_round_trip_exactly() {
        for v in [6.35, 0.1, 0.3, 1.27, 2.29, 88.9, 12.345678, 1e-3, 33.3] {
            let si = MM.si(v);
            assert_eq!(MM.si(MM.edge(si)), si, "{v}");
            let si = DEG.si(v);
            assert_eq!(DEG.si(DEG.edge(si)), si, "{v}");
            let r = v / 100.0;
            assert_eq!(edge(r, |p| p / 100.0, 100.0) / 100.0, r, "{v}");
        }
        assert_eq!(MM.edge(MM.si(6.35)), 6.35);
        assert_eq!(DEG.edge(DEG.si(120.0)), 120.0);
        for x in [1.0, -1.0, 0.0, 6.35, -1e-300] {
            assert!(next_ulp(x, true) > x && next_ulp(x, false) < x, "{x}");
            assert_eq!(next_ulp(next_ulp(x, true), false), x);
        }
        assert_eq!(DEG.edge(DEG.si(240.0)), 240.0);
        let text = with(&[]).unwrap().to_toml();
        assert!(text.contains("angles_deg = [0.0, 120.0, 240.0]"), "{text}");
    }

    #[test]
    fn dwell_levels_and_alternatives() {
        let dwell = GFC
            .replace(
                "profile = \"ramp\"\nstart_hz = 45.0",
                "profile = \"dwell\"\nstart_hz = 53.5",
            )
            .replace(
                "end_hz = 70.0\nrate_hz_per_s = 0.25",
                "end_hz = 54.5\nstep_hz = 0.05\nsettle_s = 3.0\nrecord_s = 2.0",
            );
        let s = Scenario::from_toml(&dwell, "d", &[]).unwrap();
        let SpeedPlan::Dwell {
            levels_hz,
            transition_rate_hz_per_s,
            ..
        } = &s.speed
        else {
            panic!("{:?}", s.speed)
        };
        assert_eq!(levels_hz.len(), 21);
        assert_eq!(levels_hz[3], 53.65);
        assert_eq!(levels_hz[20], 54.5);
        assert_eq!(*transition_rate_hz_per_s, 2.0);
        assert!((s.duration_s() - (21.0 * 5.0 + 20.0 * 0.05 / 2.0)).abs() < 1e-9);
        let e = Scenario::from_toml(&dwell, "d", &ov(&["speed.speeds_hz=[54.0]"]))
            .unwrap_err()
            .to_string();
        mentions(&e, &["speed.speeds_hz", "speed.step_hz"]);
        let e = Scenario::from_toml(&dwell, "d", &ov(&["speed.record_s=0"]))
            .unwrap_err()
            .to_string();
        mentions(&e, &["speed.record_s", "greater than 0"]);
        let e = Scenario::from_toml(&dwell, "d", &ov(&["speed.settle_s=-1"]))
            .unwrap_err()
            .to_string();
        mentions(&e, &["speed.settle_s", "-1", "between 0 and 3600"]);
        let e = Scenario::from_toml(&dwell, "d", &ov(&["speed.record_s=200"]))
            .unwrap_err()
            .to_string();
        mentions(&e, &["speed", "3600 s"]);
        let e = Scenario::from_toml(&dwell, "d", &ov(&["speed.rate_hz_per_s=1"]))
            .unwrap_err()
            .to_string();
        mentions(
            &e,
            &[
                "speed.rate_hz_per_s",
                "does not apply",
                "transition_rate_hz_per_s",
            ],
        );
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
            &err(&["daq.sample_rate_hz=500"]),
            &["daq.sample_rate_hz", "500", "at least 700 Hz", "70 Hz"],
        );
        mentions(
            &err(&["noise.tilt_rad_rms=-1e-5"]),
            &["noise.tilt_rad_rms", "-0.00001", "between 0 and"],
        );
        mentions(
            &err(&["noise.gap_um_rms=0.5"]),
            &[
                "noise.tilt_rad_rms",
                "noise.gap_um_rms",
                "noise.voltage_mv_rms",
                "exactly one",
            ],
        );
        mentions(
            &Scenario::from_toml(
                &GFC.replace("tilt_rad_rms = 1e-5", "adc_bits = 16"),
                "f",
                &[],
            )
            .unwrap_err()
            .to_string(),
            &[
                "noise.tilt_rad_rms",
                "noise.gap_um_rms",
                "noise.voltage_mv_rms",
                "none is given",
            ],
        );
        mentions(
            &err(&["speed.start_hz=600"]),
            &["speed.start_hz", "600", "500 Hz"],
        );
        mentions(
            &err(&["speed.end_hz=0"]),
            &["speed.end_hz", "greater than 0"],
        );
        mentions(
            &err(&["speed.rate_hz_per_s=0"]),
            &["speed.rate_hz_per_s", "greater than 0"],
        );
        mentions(
            &err(&["speed.rate_hz_per_s=0.001"]),
            &["speed.rate_hz_per_s", "0.001", "3600 s"],
        );
        mentions(&err(&["speed.end_hz=45"]), &["speed.end_hz", "constant"]);
        mentions(
            &err(&["speed.duration_s=10"]),
            &["speed.duration_s", "does not apply"],
        );
        mentions(
            &err(&["speed.profile=spin"]),
            &["speed.profile", "spin", "ramp, dwell, constant"],
        );
        mentions(
            &err(&["speed.start_from=cold"]),
            &["speed.start_from", "steady, rest"],
        );
        mentions(
            &err(&["crack.model=deep"]),
            &["crack.model", "deep", "none, notch, gfc"],
        );
        mentions(&err(&["crack.c45=half"]), &["crack.c45", "full, table"]);
        mentions(
            &err(&["run.on_unstable=ignore"]),
            &["run.on_unstable", "error, record"],
        );
        mentions(&err(&["name=a/b"]), &["name", "a/b", "file names"]);
        mentions(
            &err(&["imbalance.mass_eccentricity_kg_m=-1e-5"]),
            &["imbalance.mass_eccentricity_kg_m", "between 0 and 0.01"],
        );
        mentions(
            &err(&["imbalance.phase_deg=400"]),
            &["imbalance.phase_deg", "400", "360"],
        );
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
        mentions(
            &err(&["noise.adc_bits=4"]),
            &["noise.adc_bits", "4", "8 to 24"],
        );
        mentions(
            &err(&["noise.adc_range_v=[0, 24]"]),
            &["noise.adc_range_v", "-9.99"],
        );
        mentions(
            &err(&["daq.block_size=5"]),
            &["daq.block_size", "5", "10 and 100000"],
        );
        mentions(
            &err(&["daq.truth_rate_hz=300"]),
            &[
                "daq.truth_rate_hz",
                "300",
                "divide daq.sample_rate_hz",
                "e.g. 250 Hz",
            ],
        );
        mentions(
            &err(&["daq.truth_rate_hz=20000"]),
            &["daq.truth_rate_hz", "20000"],
        );
        mentions(
            &err(&["rig.poisson_ratio=0.7"]),
            &["rig.poisson_ratio", "0.49"],
        );
        mentions(
            &err(&["rig.preset=lab"]),
            &["rig.preset", "lab", "paper-inboard"],
        );
        // A required key the chosen variant needs.
        let no_depth = GFC.replace("depth_pct = 40.0\n", "");
        mentions(
            &Scenario::from_toml(&no_depth, "f", &[])
                .unwrap_err()
                .to_string(),
            &["f", "crack.depth_pct is required"],
        );
        let no_name = GFC.replace("name = \"t\"\n", "");
        mentions(
            &Scenario::from_toml(&no_name, "f", &[])
                .unwrap_err()
                .to_string(),
            &["f", "missing field `name`"],
        );
        // An uncracked rotor needs neither depth nor location.
        let none = "name = \"u\"\n[crack]\nmodel = \"none\"\n[speed]\nprofile = \"constant\"\n\
                    start_hz = 50\nduration_s = 1\n[noise]\ntilt_rad_rms = 0\n";
        assert_eq!(
            Scenario::from_toml(none, "f", &[]).unwrap().crack,
            Crack::none()
        );
    }

    #[test]
    fn a_tiny_truth_rate_is_refused_with_a_suggestion() {
        // 3e-7 Hz: 3.3e10 samples per truth message, which once made the
        // search for a suggestion run for minutes (found while writing the
        // scenario fuzz target).
        let e = err(&["daq.truth_rate_hz=3e-7"]);
        mentions(&e, &["daq.truth_rate_hz", "must divide", "e.g. 1 Hz"]);
        assert_eq!(even_divisor(10_000.0, 3.3e10), Some(1.0));
        assert_eq!(even_divisor(10_000.0, 3.0), Some(2500.0));
        assert_eq!(even_divisor(0.5, 3.0), None);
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
