//! Fault injection against the built `crackrig` binary: runs killed with
//! SIGKILL at random moments, recordings cut short at every record boundary
//! and at random offsets, bytes flipped inside chunks, files that are empty
//! or not MCAP at all, an output directory that cannot be written, a full
//! disk, and an output that already exists. Each case checks what the tool
//! promises (docs/robustness.md): a non-zero exit with a message that says
//! what is wrong and where, never a panic (exit 101, "panicked at") and
//! never a hang (every run has a deadline), and never a file under its
//! final name that is not a complete recording.
//!
//! Randomness comes from a fixed seed, so a failure reproduces. Cases that
//! need privileges the machine may not give (a second user, a mount
//! namespace) say why they are skipped instead of passing silently.
//!
//! The cases are split by what they damage: the recording's bytes
//! (damaged), a run killed midway (killed), an output place that cannot
//! be written (unwritable), and a consumer that stops reading (stalled).

mod damaged;
mod killed;
mod stalled;
mod unwritable;

use std::path::{Path, PathBuf};

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crackrig::record::Recording;

pub(super) use crate::common::CRACKRIG as BIN;

pub(super) const FIXTURE: &str = "fixtures/tiny-gfc.mcap";

/// A fixed-seed generator for kill times and offsets, so that the cases
/// are the same on every run.
pub(super) fn rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

pub(super) fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Lists a directory: recordings under their final names, and the rest.
pub(super) fn listing(dir: &Path) -> (Vec<PathBuf>, Vec<String>) {
    let mut finals = Vec::new();
    let mut others = Vec::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        let name = p.file_name().unwrap().to_string_lossy().into_owned();
        if name.starts_with('.') && name.contains(".partial-") {
            others.push(name);
        } else if name.ends_with(".mcap") {
            finals.push(p);
        } else {
            others.push(name);
        }
    }
    finals.sort();
    others.sort();
    (finals, others)
}

pub(super) fn assert_complete(path: &Path, what: &str) {
    match Recording::open(path) {
        Ok(r) => assert!(
            r.is_complete(),
            "{what}: {} is not complete",
            path.display()
        ),
        Err(e) => panic!(
            "{what}: {} under its final name is not a recording: {e}",
            path.display()
        ),
    }
}
