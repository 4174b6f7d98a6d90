//! The dataset card, `DATASET.md`, for the person who finds the directory a
//! year later without the sweep file or this code: what the dataset is and
//! how to regenerate it, the rig and the factors, the seed policy, every
//! truth column and recorded field with its unit, how to load it, and the
//! SHA-256 of every recording. The card is a pure function of a [`CardSpec`]
//! (what the sweep says of the whole dataset) and the finished
//! `manifest.csv` (the hashes), with no timestamps and no absolute paths, so
//! reruns, job counts and a merge of shards all write the same bytes. A shard
//! cannot write it (it lacks the other shards' hashes), so it keeps its spec
//! beside its manifest for `--merge`.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::schema::{MANIFEST_COLUMNS, TOPICS, TRUTH_KEYS};
use super::sources::{self, Source};
use super::{MANIFEST, factor_column, sha256_file};
use crate::output::write_text;
use crate::error::{Error, Result};
use crate::rig::round_edge;
use crate::scenario::Sweep;
use crate::simulate::rig_metadata;

/// One factor of the sweep with its levels (TOML value text, as written in
/// the manifest's factor column).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Factor {
    pub key: String,
    pub levels: Vec<String>,
}

/// One rig, instrument or run setting with its distinct values over the
/// cases, in case order (one value when the whole dataset shares it).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Setting {
    pub key: String,
    pub values: Vec<String>,
}

/// What the card says of the whole sweep, apart from the per-file hashes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CardSpec {
    pub sweep_name: String,
    /// The sweep file's copy in the dataset, which the command that
    /// regenerates the dataset reads.
    pub sweep_file: String,
    /// The base scenario's copy in the dataset.
    pub base_scenario: String,
    /// Both copies with their hashes and text ([`sources`]), so that
    /// `--merge` can write them whichever shard's directory lacks them.
    pub sources: Vec<Source>,
    /// `crackrig <version>`, as in each recording's metadata.
    pub software: String,
    pub cases: usize,
    pub replicates: u32,
    /// The base scenario's seed (0 when it gives none).
    pub base_seed: u64,
    pub factors: Vec<Factor>,
    /// Keys of the `crackrig` metadata record (without the per-case
    /// `scenario.name` and `seed`, and `software`), then `profile.*`: the
    /// speed profile's duration and speed range.
    pub settings: Vec<Setting>,
}

/// Metadata keys that differ in every case or are stated elsewhere on the card.
const NOT_SETTINGS: [&str; 3] = ["software", "scenario.name", "seed"];

/// The order of the settings table, by key prefix.
const SETTING_GROUPS: [&str; 8] = [
    "rig.",
    "probes.",
    "adc.",
    "daq.",
    "noise.",
    "speed.",
    "start_from",
    "profile.",
];

impl CardSpec {
    /// Describes `sweep`. Builds every case's scenario (as
    /// [`Sweep::validate_all`] does) to find the settings that vary.
    pub fn new(sweep: &Sweep) -> Result<CardSpec> {
        let sources = sources::of(sweep);
        let mut values: BTreeMap<String, Vec<String>> = BTreeMap::new();
        let mut note = |k: &str, v: String| {
            let seen = values.entry(k.to_string()).or_default();
            if !seen.contains(&v) {
                seen.push(v);
            }
        };
        for case in sweep.cases() {
            let s = sweep.scenario(&case)?;
            for (k, v) in rig_metadata(&s)? {
                if !NOT_SETTINGS.contains(&k.as_str()) {
                    note(&k, v);
                }
            }
            let p = s.profile();
            note("profile.duration_s", round_edge(p.duration_s()).to_string());
            note(
                "profile.min_speed_hz",
                round_edge(p.min_speed_hz()).to_string(),
            );
            note(
                "profile.max_speed_hz",
                round_edge(p.max_speed_hz()).to_string(),
            );
        }
        let mut settings: Vec<Setting> = values
            .into_iter()
            .map(|(key, values)| Setting { key, values })
            .collect();
        // The preset first: the rest of the rig is read against it.
        settings.sort_by_key(|s| {
            let group = SETTING_GROUPS
                .iter()
                .position(|g| s.key.starts_with(g))
                .unwrap_or(SETTING_GROUPS.len());
            (group, s.key != "rig.preset")
        });
        Ok(CardSpec {
            sweep_name: sweep.name.clone(),
            sweep_file: sources[0].file.clone(),
            base_scenario: sources[1].file.clone(),
            sources,
            software: format!("crackrig {}", env!("CARGO_PKG_VERSION")),
            cases: sweep.len(),
            replicates: sweep.replicates,
            base_seed: base_seed(&sweep.base_text),
            factors: sweep
                .factors
                .iter()
                .map(|(key, levels)| Factor {
                    key: key.clone(),
                    levels: levels.iter().map(toml::Value::to_string).collect(),
                })
                .collect(),
            settings,
        })
    }

    /// Keeps the spec for a later `--merge` (a shard's sidecar file).
    pub fn write(&self, path: &Path) -> Result<()> {
        let text = serde_json::to_string_pretty(self).map_err(|e| Error::Model(e.to_string()))?;
        write_text(path, &(text + "\n"))
    }

    /// The spec of the shards whose manifests are `parts`: each shard's
    /// `manifest-K-of-N.card.json`, which must all describe the same sweep
    /// (the same sweep file and base scenario, byte for byte).
    pub fn merge(parts: &[PathBuf]) -> Result<CardSpec> {
        let mut first: Option<(PathBuf, CardSpec)> = None;
        for csv in parts {
            let path = csv.with_extension("card.json");
            let text = std::fs::read_to_string(&path).map_err(|e| Error::Parse {
                context: path.display().to_string(),
                message: format!(
                    "cannot read the shard's card spec ({e}): it is written beside {} by \
                         `crackrig sweep --shard K/N`; rerun that shard into this directory \
                         (complete recordings are kept), then --merge again",
                    csv.display()
                ),
            })?;
            let spec: CardSpec = serde_json::from_str(&text).map_err(|e| Error::Parse {
                context: path.display().to_string(),
                message: e.to_string(),
            })?;
            match &first {
                None => first = Some((path, spec)),
                Some((p0, s0)) => {
                    if spec != *s0 {
                        return Err(Error::Model(format!(
                            "{} and {} describe different sweeps (or crackrig versions): \
                             shards of one dataset must come from the same sweep file and \
                             the same crackrig",
                            p0.display(),
                            path.display()
                        )));
                    }
                }
            }
        }
        first
            .map(|(_, s)| s)
            .ok_or_else(|| Error::Model("no shard manifests to take the card spec from".into()))
    }
}

/// The base scenario's seed, as the sweep computes it.
fn base_seed(base_text: &str) -> u64 {
    toml::from_str::<toml::Table>(base_text)
        .ok()
        .and_then(|t| t.get("seed").and_then(toml::Value::as_integer))
        .map_or(0, |s| s.max(0) as u64)
}

/// One recording as the card lists it, from the manifest.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FileHash {
    pub file: String,
    pub sha256: String,
}

/// The `file` and `sha256` columns of a manifest, in row order.
pub fn manifest_hashes(manifest: &Path) -> Result<Vec<FileHash>> {
    let err = |m: String| Error::Parse {
        context: manifest.display().to_string(),
        message: m,
    };
    let mut r = csv::Reader::from_path(manifest).map_err(|e| err(e.to_string()))?;
    let header = r.headers().map_err(|e| err(e.to_string()))?.clone();
    let col = |name: &str| {
        header.iter().position(|h| h == name).ok_or_else(|| {
            err(format!(
                "no {name} column: the manifest was written by an older crackrig; rerun the \
                 sweep into this directory (complete recordings are kept, and hashed)"
            ))
        })
    };
    let (file, sha) = (col("file")?, col("sha256")?);
    let mut out = Vec::new();
    for rec in r.records() {
        let rec = rec.map_err(|e| err(e.to_string()))?;
        out.push(FileHash {
            file: rec.get(file).unwrap_or_default().to_string(),
            sha256: rec.get(sha).unwrap_or_default().to_string(),
        });
    }
    Ok(out)
}

/// Writes the card for `spec`, the hashes of `manifest` and the hash of
/// `manifest` itself to `path`.
pub fn write_card(path: &Path, spec: &CardSpec, manifest: &Path) -> Result<()> {
    let files = manifest_hashes(manifest)?;
    write_text(path, &render(spec, &files, &sha256_file(manifest)?))
}

/// The heading of the card's hash list ([`listed_hashes`] reads it back).
pub const HASHES_HEADING: &str = "## SHA-256 of every file";

/// The files a card lists with their hashes, in its order: the recordings,
/// the copies of the sweep file and base scenario, and the manifest. None
/// when the text has no hash list (it is not a card).
pub fn listed_hashes(card: &str) -> Option<Vec<FileHash>> {
    let (_, rest) = card.split_once(&format!("\n{HASHES_HEADING}\n"))?;
    let (_, block) = rest.split_once("\n```\n")?;
    let (block, _) = block.split_once("```")?;
    block
        .lines()
        .map(|l| {
            let (sha256, file) = l.split_once("  ")?;
            let hex = sha256.len() == 64 && sha256.bytes().all(|b| b.is_ascii_hexdigit());
            hex.then(|| FileHash {
                file: file.to_string(),
                sha256: sha256.to_string(),
            })
        })
        .collect()
}

/// The unit of a setting, from the suffix its key carries.
fn unit(key: &str) -> &'static str {
    const SUFFIXES: [(&str, &str); 18] = [
        ("_hz_per_s", "Hz/s"),
        ("_kg_m2", "kg m²"),
        ("_kg_m", "kg m"),
        ("_kg", "kg"),
        ("_gpa", "GPa"),
        ("_m_s2", "m/s²"),
        ("_v_per_mm", "V/mm"),
        ("_rad_rms", "rad RMS"),
        ("_um_rms", "µm RMS"),
        ("_mv_rms", "mV RMS"),
        ("_mm", "mm"),
        ("_hz", "Hz"),
        ("_deg", "°"),
        ("_rad", "rad"),
        ("_pct", "%"),
        ("_v", "V"),
        ("_s", "s"),
        (".bits", "bits"),
    ];
    if key == "daq.block_size" {
        return "samples";
    }
    SUFFIXES
        .iter()
        .find(|(s, _)| key.ends_with(s))
        .map_or("", |(_, u)| u)
}

/// What a setting is.
fn describe(key: &str) -> &'static str {
    match key {
        "rig.preset" => {
            "preset the rig starts from: `paper` (CoM 10.4 mm beyond the shaft end, as printed) or `paper-inboard`"
        }
        "rig.shaft_diameter_mm" => "shaft diameter",
        "rig.shaft_length_mm" => "overhung shaft length L, support to shaft end",
        "rig.youngs_modulus_gpa" => "Young's modulus of the shaft",
        "rig.poisson_ratio" => "Poisson's ratio",
        "rig.notch_width_mm" => "width of a machined notch (notch model only)",
        "rig.rotor_mass_kg" => "rotor mass",
        "rig.polar_inertia_kg_m2" => "rotor polar moment of inertia",
        "rig.transverse_inertia_kg_m2" => "rotor transverse moment of inertia",
        "rig.com_offset_mm" => "rotor centre of mass beyond the shaft end (negative: inboard)",
        "rig.damping_beta" => "damping factor β of D = β K0 / (2n), on rotating-frame velocities",
        "rig.gravity_m_s2" => "gravity, fixed in the inertial frame along +ξ",
        "probes.radius_mm" => "radius of the probes on the rotor face",
        "probes.angles_deg" => "angles of probes A, B, C from the ξ axis towards η",
        "probes.gap_mm" => "static gap of each probe",
        "probes.sensitivity_v_per_mm" => "sensitivity S: a probe reads −S × gap",
        "probes.linear_range_mm" => "linear range: a gap outside it clips (counted, flagged)",
        "adc.bits" => "ADC resolution (0: no quantisation)",
        "adc.range_v" => "ADC input range",
        "daq.sample_rate_hz" => "samples per second of each probe",
        "daq.block_size" => "samples of each probe per /rig/probes message",
        "noise.tilt_rad_rms" => "probe noise as equivalent tilt resolution",
        "noise.gap_um_rms" => "probe noise as gap, on each probe",
        "noise.voltage_mv_rms" => "probe noise as voltage, on each probe (white Gaussian)",
        "speed.profile" => "speed profile: `ramp`, `constant` or `dwell` steps",
        "start_from" => {
            "`steady`: the run starts in the steady response at its first speed; `rest`: from rest"
        }
        "profile.duration_s" => "length of each run (not a metadata key: from the speed profile)",
        "profile.min_speed_hz" => "lowest shaft speed of the profile (not a metadata key)",
        "profile.max_speed_hz" => "highest shaft speed of the profile (not a metadata key)",
        _ => "",
    }
}

/// Most distinct values of a varying setting the card lists.
const MAX_VALUES: usize = 12;

fn values_cell(values: &[String]) -> String {
    let shown: Vec<String> = values
        .iter()
        .take(MAX_VALUES)
        .map(|v| format!("`{v}`"))
        .collect();
    match values.len() {
        1 => shown[0].clone(),
        n if n > MAX_VALUES => format!(
            "varies: {}; … ({n} values; per case in each recording's metadata)",
            shown.join("; ")
        ),
        _ => format!("varies by case: {}", shown.join("; ")),
    }
}

/// The card's Markdown.
pub fn render(spec: &CardSpec, files: &[FileHash], manifest_sha256: &str) -> String {
    let mut o = String::new();
    // Writing to a String cannot fail.
    macro_rules! w {
        ($($t:tt)*) => {{
            let _ = writeln!(o, $($t)*);
        }};
    }
    let combinations = spec.cases / spec.replicates.max(1) as usize;
    let varied: Vec<&Factor> = spec.factors.iter().filter(|f| f.levels.len() > 1).collect();
    let replicates = format!(
        "{} replicate{}",
        spec.replicates,
        if spec.replicates == 1 { "" } else { "s" }
    );
    let shape = if varied.is_empty() {
        format!("one combination of levels × {replicates}")
    } else {
        format!(
            "{} levels ({}) × {replicates}",
            varied
                .iter()
                .map(|f| f.levels.len().to_string())
                .collect::<Vec<_>>()
                .join(" × "),
            varied
                .iter()
                .map(|f| format!("`{}`", f.key))
                .collect::<Vec<_>>()
                .join(" × ")
        )
    };

    w!("# Dataset `{}`", spec.sweep_name);
    w!();
    w!(
        "{} recordings of the crackrig virtual cracked-rotor test rig (the overhung rig of Varney & Green, \
         \"Rotordynamic Crack Diagnosis: Distinguishing Crack Depth and Location\", DOI 10.1115/1.4025039), \
         one per case of the factorial sweep `{}` over the base scenario `{}`: {shape}.",
        spec.cases,
        spec.sweep_name,
        spec.base_scenario,
    );
    w!();
    w!(
        "Each recording is one MCAP file of one run: what the rig's data-acquisition system records \
         (three eddy-current probe voltages with noise and ADC, a keyphasor, per-revolution 1X/2X \
         tracking), with the exact ground truth of the simulated crack beside it under `/truth/...`. \
         Ground truth is for scoring: a diagnosis should read only `/rig/...` and the `crackrig` metadata."
    );
    w!();

    w!("## Provenance");
    w!();
    w!("| | |");
    w!("|---|---|");
    w!("| generator | {} |", spec.software);
    w!(
        "| sweep file | `{}` (sweep `{}`) |",
        spec.sweep_file,
        spec.sweep_name
    );
    w!("| base scenario | `{}` |", spec.base_scenario);
    w!(
        "| cases | {} ({combinations} combinations of levels × {replicates}) |",
        spec.cases
    );
    w!();
    w!(
        "Both files are in this directory, as the sweep ran them. Regenerate the dataset with the same \
         crackrig version, in this directory:"
    );
    w!();
    w!("```sh");
    w!("crackrig sweep {} --out DIR", spec.sweep_file);
    w!("```");
    w!();
    w!(
        "The same sweep file gives the same bytes, whatever the job count (`--jobs N`) or a split into \
         shards (`--shard K/N` on N machines, then `crackrig sweep --merge --out DIR`): every hash at the \
         end of this card is reproduced. An interrupted sweep resumes: rerun the command. Check a copy with:"
    );
    w!();
    w!("```sh");
    w!("crackrig sweep --verify DIR");
    w!("```");
    w!();

    w!("## Factors");
    w!();
    w!(
        "The cases are every combination of these levels, the first factor varying slowest and the \
         replicates innermost. A case is the base scenario with its levels set, exactly as \
         `crackrig simulate {} --set KEY=LEVEL ...` would set them, with its seed (below) and its case \
         id as its name; the case's full scenario is in its recording (attachment \
         `scenario-effective.toml`).",
        spec.base_scenario
    );
    w!();
    w!("| factor (scenario key) | manifest column | unit | levels |");
    w!("|---|---|---|---|");
    for f in &spec.factors {
        let levels = f
            .levels
            .iter()
            .map(|l| format!("`{l}`"))
            .collect::<Vec<_>>()
            .join(", ");
        let note = if f.levels.len() == 1 {
            " (one level: the same in every case)"
        } else {
            ""
        };
        w!(
            "| `{}` | `{}` | {} | {levels}{note} |",
            f.key,
            factor_column(&f.key),
            unit(&f.key)
        );
    }
    if spec.factors.is_empty() {
        w!("| (none) | | | every case is the base scenario |");
    }
    w!();
    w!(
        "`manifest.csv` has one column per factor holding the case's level, named `factor_` and the \
         factor's key with each dot made an underscore."
    );
    w!();

    w!("## Seeds");
    w!();
    let seed_factor = spec.factors.iter().find(|f| f.key == "seed");
    match seed_factor {
        Some(f) => w!(
            "`seed` is a factor here: a case's seed is its `seed` level (one of {}) plus its replicate \
             index (0 to {}).",
            f.levels.join(", "),
            spec.replicates.saturating_sub(1)
        ),
        None if spec.replicates == 1 => w!(
            "A case's seed is the base scenario's seed plus its replicate index; with one replicate, \
             every case has the seed {}.",
            spec.base_seed
        ),
        None => w!(
            "A case's seed is the base scenario's seed ({}) plus its replicate index (0 to {}), so the \
             seeds run from {} to {}.",
            spec.base_seed,
            spec.replicates - 1,
            spec.base_seed,
            spec.base_seed
                .saturating_add(u64::from(spec.replicates - 1))
        ),
    }
    w!();
    w!(
        "All cases of one replicate share a seed, so the factor levels are compared on the same noise \
         draw (common random numbers), and the replicates show the spread. The seed drives the probe \
         noise only. Each case's seed is in `manifest.csv` (column `seed`) and in its recording \
         (metadata `crackrig`, key `seed`)."
    );
    w!();

    w!("## The rig and the instruments");
    w!();
    w!(
        "As every recording's `crackrig` metadata record gives them: what a monitoring system on the \
         real rig would know. The record also holds `software`, `scenario.name` (the case id) and \
         `seed`. Values that differ between cases are listed in case order."
    );
    w!();
    w!("| key | value | unit | what |");
    w!("|---|---|---|---|");
    for s in &spec.settings {
        w!(
            "| `{}` | {} | {} | {} |",
            s.key,
            values_cell(&s.values),
            unit(&s.key),
            describe(&s.key)
        );
    }
    w!();
    w!(
        "Tilts are rotations of the rotor's centre of mass in the inertial frame: γξ about ξ (gravity \
         acts along +ξ) and γη about η, in radians. Probe k at angle a_k on the face reads the gap \
         `gap + r (γξ sin a_k − γη cos a_k)`. Phases are lags behind the keyphasor in the cosine \
         convention; speeds are shaft speeds in Hz."
    );
    w!();

    w!("## Ground truth");
    w!();
    w!("`manifest.csv`, one row per recording in case order, then one column per factor:");
    w!();
    w!(
        "A column name means one thing in every table crackrig writes, and none holds a dot: \
         `case_id` names the case (the recording's file stem); `truth_...` is the simulated truth, \
         as the recording's `truth` metadata states it; `noise_...` is the probe noise, as its \
         `crackrig` metadata states it (the key with its dot made an underscore); `factor_...` is a \
         sweep factor's level. `crackdiag score DIR -o REPORT_DIR` writes `results.csv` with the same \
         `case_id`, `file`, `truth_...` and `noise_tilt_rad_rms` columns beside its estimates \
         (`est_...`) and their errors (`error_...`), so the two tables join on `case_id`."
    );
    w!();
    w!("| column | unit | what |");
    w!("|---|---|---|");
    for (c, u, m) in MANIFEST_COLUMNS {
        w!("| `{c}` | {u} | {m} |");
    }
    w!();
    w!(
        "The same truth is in every recording: the metadata record `truth`, the topic `/truth/crack`, \
         and the attachment `truth.json` (which adds the sample count, duration, clipping, stability \
         and the speed profile's segments). The keys of the `truth` record:"
    );
    w!();
    w!("| key | unit | what |");
    w!("|---|---|---|");
    for (k, u, m) in TRUTH_KEYS {
        w!("| `{k}` | {u} | {m} |");
    }
    w!();

    w!("## Files");
    w!();
    let width = 18.max(spec.base_scenario.len() + 2);
    w!("```");
    w!("{:width$}this card", "DATASET.md");
    w!(
        "{:width$}one row per recording: case, file, sha256, seed, truth, noise, levels",
        MANIFEST
    );
    w!(
        "{:width$}the sweep file (sweep `{}`)",
        spec.sweep_file,
        spec.sweep_name
    );
    w!("{:width$}its base scenario", spec.base_scenario);
    w!(
        "{:width$}one recording per case ({} files)",
        "CASE_ID.mcap",
        spec.cases
    );
    w!("```");
    w!();
    w!(
        "A recording is MCAP with zstd chunks. Every channel carries protobuf (package `crackrig.v1`) \
         with its FileDescriptorSet embedded as the schema, so standard readers decode it without \
         crackrig. Times are run time from t = 0 of the run: a message's log time is its `timestamp`."
    );
    w!();
    w!("| topic | schema | what |");
    w!("|---|---|---|");
    for t in &TOPICS {
        w!("| `{}` | `{}` | {} |", t.topic, t.schema, t.what);
    }
    w!();
    for t in &TOPICS {
        w!("`{}` (`{}`):", t.topic, t.schema);
        w!();
        w!("| field | unit | what |");
        w!("|---|---|---|");
        for (f, u, m) in t.fields {
            w!("| `{f}` | {u} | {m} |");
        }
        w!();
    }
    w!(
        "Metadata records: `crackrig` (the rig and instruments above, software, case id, seed) and `truth`."
    );
    w!();
    w!(
        "Attachments: `scenario.toml` (the base scenario's exact text), `scenario-effective.toml` (the \
         case's scenario after its levels are set, every default written out: \
         `crackrig simulate scenario-effective.toml` reruns the case) and `truth.json`."
    );
    w!();

    w!("## Loading it");
    w!();
    w!(
        "Python, with the reference MCAP readers (`pip install mcap mcap-protobuf-support`): the truth \
         from the manifest, then each recording's metadata and its per-revolution 2X tilt."
    );
    w!();
    w!("```python");
    o.push_str(PYTHON);
    w!("```");
    w!();
    w!("Run it as `python3 load.py DIR`. From the command line:");
    w!();
    w!("```sh");
    w!(
        "crackrig info DIR/CASE_ID.mcap                  # channels, counts, metadata, scenario, truth"
    );
    w!(
        "crackrig replay DIR/CASE_ID.mcap --to ws        # play it live to Foxglove (ws://127.0.0.1:8765)"
    );
    w!(
        "crackrig replay DIR/CASE_ID.mcap --max-rate     # NDJSON on stdout; --format csv gives the probe samples"
    );
    w!(
        "crackdiag diagnose DIR/CASE_ID.mcap --json      # crack depth and location from the probes alone"
    );
    w!(
        "crackdiag score DIR -o REPORT_DIR               # diagnose every recording, score against its truth"
    );
    w!("```");
    w!();
    w!(
        "Replay withholds `/truth/...` unless given `--include-truth`. In the Foxglove app, open a \
         recording as a local file; the crackrig repository's `examples/foxglove/crackrig.json` is a \
         layout for it (probe voltages, probe orbit, speed, 1X and 2X per revolution, the truth)."
    );
    w!();

    w!("{HASHES_HEADING}");
    w!();
    w!(
        "The recordings, as in `manifest.csv` (column `sha256`), then the copies of the sweep file and \
         its base scenario, and `manifest.csv` itself. In `sha256sum` format: save the block as \
         `SHA256SUMS` in the dataset directory and run `sha256sum -c SHA256SUMS`, or run \
         `crackrig sweep --verify DIR`, which checks every file listed here and also reports recordings \
         the manifest does not list."
    );
    w!();
    w!("```");
    for f in files {
        w!("{}  {}", f.sha256, f.file);
    }
    for f in &spec.sources {
        w!("{}  {}", f.sha256, f.file);
    }
    w!("{manifest_sha256}  {MANIFEST}");
    w!("```");
    o
}

/// The card's Python example (the sweep tests run it on a real dataset).
const PYTHON: &str = r#"import csv
import sys
from pathlib import Path

from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

root = Path(sys.argv[1] if len(sys.argv) > 1 else ".")
with open(root / "manifest.csv", newline="") as f:
    cases = list(csv.DictReader(f))
for case in cases:
    with open(root / case["file"], "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        meta = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        speed_hz, tilt_2x_rad = [], []
        for _, _, _, rev in reader.iter_decoded_messages(topics=["/rig/revolution"]):
            speed_hz.append(rev.speed_hz)
            tilt_2x_rad.append(rev.tilt_2x_rad)
    peak = max(range(len(tilt_2x_rad)), key=tilt_2x_rad.__getitem__)
    print(
        f"{case['case_id']}: {case['truth_crack_model']} {case['truth_depth_pct']} % at "
        f"{case['truth_location_mm']} mm, true 2X resonance "
        f"{float(case['truth_resonance_2x_hz']):.3f} Hz; "
        f"noise {case['noise_tilt_rad_rms']} rad RMS at "
        f"{meta['crackrig']['daq.sample_rate_hz']} Hz; "
        f"recorded 2X peak {tilt_2x_rad[peak]:.3e} rad at {speed_hz[peak]:.3f} Hz"
    )
"#;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn units_come_from_key_suffixes() {
        for (key, u) in [
            ("rig.shaft_diameter_mm", "mm"),
            ("rig.polar_inertia_kg_m2", "kg m²"),
            ("rig.rotor_mass_kg", "kg"),
            ("imbalance.mass_eccentricity_kg_m", "kg m"),
            ("rig.youngs_modulus_gpa", "GPa"),
            ("rig.gravity_m_s2", "m/s²"),
            ("probes.sensitivity_v_per_mm", "V/mm"),
            ("noise.tilt_rad_rms", "rad RMS"),
            ("noise.gap_um_rms", "µm RMS"),
            ("adc.range_v", "V"),
            ("adc.bits", "bits"),
            ("daq.block_size", "samples"),
            ("speed.duration_s", "s"),
            ("speed.rate_hz_per_s", "Hz/s"),
            ("rig.poisson_ratio", ""),
            ("rig.preset", ""),
        ] {
            assert_eq!(unit(key), u, "{key}");
        }
    }
}
