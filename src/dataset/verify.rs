//! `crackrig sweep --verify DIR`: checks a dataset against its manifest and
//! its card, so that a copy, a download or an archive restored years later
//! can be trusted before anyone draws conclusions from it. Every file the
//! manifest lists must exist and hash to its `sha256`; so must the other
//! files the card lists (the copies of the sweep file and base scenario, and
//! `manifest.csv` itself), and the card must give each recording the
//! manifest's hash. Every `.mcap` in the directory must be listed (an
//! unlisted recording is either junk or a case the manifest lost, and either
//! way the dataset is not what its card says).

use std::collections::BTreeSet;
use std::path::Path;

use rayon::prelude::*;
use serde::Serialize;

use super::card::{FileHash, listed_hashes, manifest_hashes};
use super::{CARD, MANIFEST, sha256_file};
use crate::error::{Error, Result};

/// One way a dataset differs from its manifest.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
#[serde(tag = "problem", rename_all = "snake_case")]
pub enum Problem {
    /// Listed (in `listed_in`), not in the directory.
    Missing { file: String, listed_in: String },
    /// Present, with other bytes than the hash `listed_in` gives.
    Mismatch {
        file: String,
        listed_in: String,
        listed: String,
        actual: String,
    },
    /// A recording in the directory that the manifest does not list.
    Unlisted { file: String },
    /// Listed but unreadable (permissions, a directory of that name...).
    Unreadable { file: String, error: String },
    /// A recording the card and the manifest give different hashes (or
    /// that one of them does not list).
    CardDisagrees {
        file: String,
        card: Option<String>,
        manifest: Option<String>,
    },
}

impl std::fmt::Display for Problem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Problem::Missing { file, listed_in } => {
                write!(
                    f,
                    "missing   {file}: listed in {listed_in}, not in the directory"
                )
            }
            Problem::Mismatch {
                file,
                listed_in,
                listed,
                actual,
            } => write!(
                f,
                "mismatch  {file}: sha256 {actual} on disk, {listed} in {listed_in}"
            ),
            Problem::Unlisted { file } => {
                let why = if file.starts_with('.') && file.contains(".partial-") {
                    " (a partial file of an interrupted or running sweep)"
                } else {
                    ""
                };
                write!(
                    f,
                    "unlisted  {file}: in the directory, not in {MANIFEST}{why}"
                )
            }
            Problem::Unreadable { file, error } => write!(f, "unreadable {file}: {error}"),
            Problem::CardDisagrees {
                file,
                card,
                manifest,
            } => {
                let said = |h: &Option<String>| h.clone().unwrap_or_else(|| "nothing".into());
                write!(
                    f,
                    "card      {file}: sha256 {} in {CARD}, {} in {MANIFEST}",
                    said(card),
                    said(manifest)
                )
            }
        }
    }
}

/// The outcome of [`verify`].
#[derive(Debug, Clone, Serialize)]
pub struct Verification {
    pub dir: String,
    /// Files the manifest lists.
    pub listed: usize,
    /// Listed files whose hash matches.
    pub matching: usize,
    /// The files the card lists besides the recordings.
    pub others: Vec<String>,
    /// Those of them whose hash matches.
    pub others_matching: usize,
    pub problems: Vec<Problem>,
}

impl Verification {
    pub fn is_ok(&self) -> bool {
        self.problems.is_empty()
    }

    fn count(&self, what: fn(&Problem) -> bool) -> usize {
        self.problems.iter().filter(|p| what(p)).count()
    }

    /// One line: what was checked and what was found.
    pub fn summary(&self) -> String {
        let mut s = format!(
            "{}: {} of {} listed recordings match {MANIFEST}, {} of {} other files ({}) match {CARD}",
            self.dir,
            self.matching,
            self.listed,
            self.others_matching,
            self.others.len(),
            self.others.join(", ")
        );
        let parts: Vec<String> = [
            (
                self.count(|p| matches!(p, Problem::Missing { .. })),
                "missing",
            ),
            (
                self.count(|p| matches!(p, Problem::Mismatch { .. })),
                "with another sha256",
            ),
            (
                self.count(|p| matches!(p, Problem::Unreadable { .. })),
                "unreadable",
            ),
            (
                self.count(|p| matches!(p, Problem::Unlisted { .. })),
                "unlisted",
            ),
            (
                self.count(|p| matches!(p, Problem::CardDisagrees { .. })),
                "listed otherwise on the card",
            ),
        ]
        .iter()
        .filter(|(n, _)| *n > 0)
        .map(|(n, what)| format!("{n} {what}"))
        .collect();
        if parts.is_empty() {
            s.push_str("; no unlisted recordings");
        } else {
            s.push_str("; ");
            s.push_str(&parts.join(", "));
        }
        s
    }
}

/// Checks the dataset in `dir` against its `manifest.csv`. Fails only when
/// there is no manifest to check against; differences are [`Problem`]s.
pub fn verify(dir: &Path) -> Result<Verification> {
    if !dir.is_dir() {
        return Err(Error::Model(format!(
            "{}: no such directory to verify",
            dir.display()
        )));
    }
    let manifest = dir.join(MANIFEST);
    if !manifest.is_file() {
        let shards = std::fs::read_dir(dir)
            .map_err(|e| Error::io(dir, e))?
            .filter_map(|e| e.ok())
            .any(|e| {
                e.file_name()
                    .to_str()
                    .is_some_and(|n| n.starts_with("manifest-") && n.ends_with(".csv"))
            });
        let hint = if shards {
            format!(
                "it holds shard manifests: join them first with `crackrig sweep --merge --out {}`",
                dir.display()
            )
        } else {
            "is it a dataset directory written by `crackrig sweep`?".into()
        };
        return Err(Error::Model(format!(
            "{}: no {MANIFEST} to verify against; {hint}",
            dir.display()
        )));
    }
    let listed = manifest_hashes(&manifest)?;
    let results: Vec<Option<Problem>> =
        listed.par_iter().map(|f| check(dir, f, MANIFEST)).collect();
    let matching = results.iter().filter(|r| r.is_none()).count();
    let mut problems: Vec<Problem> = results.into_iter().flatten().collect();

    // The card: its recordings as in the manifest, its other files on disk.
    let card = match std::fs::read_to_string(dir.join(CARD)) {
        Ok(text) => listed_hashes(&text).ok_or_else(|| Problem::Unreadable {
            file: CARD.into(),
            error: format!(
                "no list of hashes under \"{}\"",
                super::card::HASHES_HEADING
            ),
        }),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Err(Problem::Missing {
            file: CARD.into(),
            listed_in: "the dataset (every sweep writes it)".into(),
        }),
        Err(e) => Err(Problem::Unreadable {
            file: CARD.into(),
            error: e.to_string(),
        }),
    };
    let (mut others, mut others_matching) = (Vec::new(), 0);
    match card {
        Ok(on_card) => {
            for f in &listed {
                let said = on_card.iter().find(|c| c.file == f.file);
                if said.is_none_or(|c| c.sha256 != f.sha256) {
                    problems.push(Problem::CardDisagrees {
                        file: f.file.clone(),
                        card: said.map(|c| c.sha256.clone()),
                        manifest: Some(f.sha256.clone()),
                    });
                }
            }
            for c in &on_card {
                if listed.iter().any(|f| f.file == c.file) {
                    continue;
                }
                if c.file.ends_with(".mcap") {
                    problems.push(Problem::CardDisagrees {
                        file: c.file.clone(),
                        card: Some(c.sha256.clone()),
                        manifest: None,
                    });
                    continue;
                }
                others.push(c.file.clone());
                match check(dir, c, CARD) {
                    None => others_matching += 1,
                    Some(p) => problems.push(p),
                }
            }
        }
        Err(p) => problems.push(p),
    }

    let names: BTreeSet<&str> = listed.iter().map(|f| f.file.as_str()).collect();
    let mut unlisted: Vec<String> = std::fs::read_dir(dir)
        .map_err(|e| Error::io(dir, e))?
        .filter_map(|e| e.ok())
        .filter(|e| e.path().is_file())
        .filter_map(|e| e.file_name().to_str().map(str::to_string))
        .filter(|n| n.ends_with(".mcap") && !names.contains(n.as_str()))
        .collect();
    unlisted.sort();
    problems.extend(unlisted.into_iter().map(|file| Problem::Unlisted { file }));
    Ok(Verification {
        dir: dir.display().to_string(),
        listed: listed.len(),
        matching,
        others,
        others_matching,
        problems,
    })
}

/// Whether the file `f` names in `dir` has the hash `listed_in` gives it.
fn check(dir: &Path, f: &FileHash, listed_in: &str) -> Option<Problem> {
    let path = dir.join(&f.file);
    if !path.exists() {
        return Some(Problem::Missing {
            file: f.file.clone(),
            listed_in: listed_in.into(),
        });
    }
    match sha256_file(&path) {
        Ok(actual) if actual == f.sha256 => None,
        Ok(actual) => Some(Problem::Mismatch {
            file: f.file.clone(),
            listed_in: listed_in.into(),
            listed: f.sha256.clone(),
            actual,
        }),
        Err(e) => Some(Problem::Unreadable {
            file: f.file.clone(),
            error: e.to_string(),
        }),
    }
}
