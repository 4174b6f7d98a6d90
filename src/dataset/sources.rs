//! The sweep file and its base scenario, copied into the dataset so that the
//! card's command (`crackrig sweep sweep.toml --out DIR`, run in the dataset
//! directory) regenerates it from the dataset alone. The sweep file is
//! copied as `sweep.toml`, the base under its own file name (or `base.toml`
//! if that name is one the dataset uses for something else), byte for byte
//! but for the sweep's `base` value, which is rewritten only when it does
//! not already name the copy. Since the copies are what a regeneration
//! reads, a regeneration writes the same copies: their names and bytes
//! depend only on the sweep, never on where its file was. The card lists
//! their hashes, so `--verify` covers them.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::{CARD, MANIFEST, sha256_bytes};
use crate::error::{Error, Result};
use crate::output::write_text;
use crate::scenario::Sweep;

/// Name of the sweep file's copy in the dataset.
pub const SWEEP_COPY: &str = "sweep.toml";
/// Name of the base scenario's copy when its own name is taken.
const BASE_FALLBACK: &str = "base.toml";

/// One copied file: its name in the dataset, its SHA-256 and its text.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Source {
    pub file: String,
    pub sha256: String,
    pub text: String,
}

impl Source {
    fn new(file: &str, text: String) -> Source {
        Source {
            file: file.into(),
            sha256: sha256_bytes(text.as_bytes()),
            text,
        }
    }
}

/// Whether `name` is a file name the dataset uses for anything but a copy.
fn taken(name: &str) -> bool {
    name == SWEEP_COPY
        || name == MANIFEST
        || name == CARD
        || name.starts_with("manifest-")
        || name.starts_with('.')
        || name.ends_with(".mcap")
}

/// The copies of `sweep`: the sweep file, then its base scenario.
pub fn of(sweep: &Sweep) -> Vec<Source> {
    let base = sweep
        .base_path
        .file_name()
        .and_then(|n| n.to_str())
        .filter(|n| !taken(n))
        .unwrap_or(BASE_FALLBACK);
    vec![
        Source::new(SWEEP_COPY, sweep.text_with_base(base)),
        Source::new(base, sweep.base_text.clone()),
    ]
}

/// Writes the copies into `dir`. A file already there with the same bytes
/// is left alone. One with other bytes is replaced only if `ours` says it
/// is an earlier copy of this dataset (the card or a shard's spec lists it);
/// anything else, such as the sweep file itself when `dir` is its own
/// directory, is refused rather than overwritten.
pub fn write(dir: &Path, sources: &[Source], ours: impl Fn(&str) -> bool) -> Result<()> {
    // Every copy is checked before any is written, so that a refusal
    // leaves the directory as it was.
    let mut due = Vec::new();
    for s in sources {
        let path = dir.join(&s.file);
        match std::fs::read(&path) {
            Ok(bytes) if bytes == s.text.as_bytes() => continue,
            Ok(_) if !ours(&s.file) => {
                return Err(Error::Model(format!(
                    "{} exists and is not this dataset's copy of its {}: the dataset keeps \
                     its sweep file as {SWEEP_COPY} and its base scenario under its own name; \
                     move the file or choose another --out directory",
                    path.display(),
                    if s.file == SWEEP_COPY {
                        "sweep file"
                    } else {
                        "base scenario"
                    }
                )));
            }
            Ok(_) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(Error::io(&path, e)),
        }
        due.push((path, s));
    }
    for (path, s) in due {
        write_text(&path, &s.text)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sweep_in(dir: &Path, base_ref: &str, base_name: &str) -> Sweep {
        let base_dir = dir.join("scenarios");
        std::fs::create_dir_all(&base_dir).unwrap();
        std::fs::write(
            base_dir.join(base_name),
            "name = \"b\"\n[crack]\nmodel = \"none\"\n",
        )
        .unwrap();
        let p = dir.join("study.toml");
        std::fs::write(
            &p,
            format!("[sweep]\nbase = {base_ref:?}\nname = \"s\"\n[sweep.factors]\nseed = [1, 2]\n"),
        )
        .unwrap();
        Sweep::from_file(&p).unwrap()
    }

    #[test]
    fn copies_are_named_by_the_sweep_alone() {
        let dir = tempfile::tempdir().unwrap();
        let s = sweep_in(dir.path(), "scenarios/run.toml", "run.toml");
        let c = of(&s);
        assert_eq!(c[0].file, "sweep.toml");
        assert_eq!(c[1].file, "run.toml");
        assert_eq!(c[1].text, s.base_text);
        let t: toml::Table = toml::from_str(&c[0].text).unwrap();
        assert_eq!(t["sweep"]["base"].as_str(), Some("run.toml"));
        assert_eq!(c[0].sha256, sha256_bytes(c[0].text.as_bytes()));

        // An absolute path to the base gives the same copies.
        let abs = dir.path().join("scenarios/run.toml");
        let s2 = sweep_in(dir.path(), abs.to_str().unwrap(), "run.toml");
        let c2 = of(&s2);
        assert_eq!(c2, c);

        // A base whose name the dataset uses for its own files.
        let s3 = sweep_in(dir.path(), "scenarios/sweep.toml", "sweep.toml");
        assert_eq!(of(&s3)[1].file, "base.toml");
    }

    #[test]
    fn a_foreign_file_is_not_overwritten() {
        let dir = tempfile::tempdir().unwrap();
        let s = sweep_in(dir.path(), "scenarios/run.toml", "run.toml");
        let out = dir.path().join("data");
        std::fs::create_dir(&out).unwrap();
        std::fs::write(out.join("run.toml"), "mine").unwrap();
        let e = write(&out, &of(&s), |_| false).unwrap_err().to_string();
        assert!(
            e.contains("run.toml") && e.contains("not this dataset's copy"),
            "{e}"
        );
        assert_eq!(
            std::fs::read_to_string(out.join("run.toml")).unwrap(),
            "mine"
        );
        // An earlier copy of this dataset is replaced.
        write(&out, &of(&s), |f| f == "run.toml").unwrap();
        assert_eq!(
            std::fs::read_to_string(out.join("run.toml")).unwrap(),
            s.base_text
        );
    }
}
