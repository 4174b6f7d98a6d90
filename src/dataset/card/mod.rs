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

mod render;
mod words;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

pub use render::Card;

use super::sha256_file;
use super::sources::{self, Source};
use crate::error::{Error, Result};
use crate::output::write_text;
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
            let text = std::fs::read_to_string(&path).map_err(|e| Error::Unsuitable {
                path: path.display().to_string(),
                problem: format!(
                    "cannot read the shard's card spec ({e}): it is written beside {} by \
                         `crackrig sweep --shard K/N`; rerun that shard into this directory \
                         (complete recordings are kept), then --merge again",
                    csv.display()
                ),
            })?;
            let spec: CardSpec = serde_json::from_str(&text).map_err(|e| Error::Syntax {
                input: path.display().to_string(),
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
    let err = |m: String| Error::Syntax {
        input: manifest.display().to_string(),
        message: m,
    };
    let lacks = |m: String| Error::Unsuitable {
        path: manifest.display().to_string(),
        problem: m,
    };
    let mut r = csv::Reader::from_path(manifest).map_err(|e| err(e.to_string()))?;
    let header = r.headers().map_err(|e| err(e.to_string()))?.clone();
    let col = |name: &str| {
        header.iter().position(|h| h == name).ok_or_else(|| {
            lacks(format!(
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

/// The card's Markdown ([`Card`]).
pub fn render(spec: &CardSpec, files: &[FileHash], manifest_sha256: &str) -> String {
    Card {
        spec,
        files,
        manifest_sha256,
    }
    .to_string()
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
