//! Which recordings a rerun of a sweep may keep, and the hash it may write
//! for them. A recording under a case's file name is kept only when its
//! bytes are provably the ones this sweep would write: every CRC of the file
//! holds ([`record::intact`]), it is the case's scenario and this crackrig
//! (its attachments and metadata say so), and, when the manifest the run
//! rewrites already lists the file, its SHA-256 is the one listed there.
//! Anything else is rewritten, and since a case's bytes depend only on its
//! scenario, the rewrite restores the original bytes. A file just written
//! passes the same check before its hash goes into the manifest, so the
//! manifest never holds the hash of a file that does not verify.

use std::collections::BTreeMap;
use std::path::Path;

use super::sha256_bytes;
use crate::error::{Error, Result};
use crate::record::{self, ATTACHMENT_EFFECTIVE, ATTACHMENT_SCENARIO, Recording};
use crate::scenario::Scenario;

/// The hashes the existing manifest lists, by file name. An unreadable
/// manifest lists nothing (every kept file then stands on its own checks),
/// and says why.
pub(super) fn listed_hashes(manifest: &Path) -> (BTreeMap<String, String>, Option<String>) {
    if !manifest.exists() {
        return (BTreeMap::new(), None);
    }
    match super::card::manifest_hashes(manifest) {
        Ok(rows) => (rows.into_iter().map(|r| (r.file, r.sha256)).collect(), None),
        Err(e) => (BTreeMap::new(), Some(e.to_string())),
    }
}

/// A recording that verifies: its SHA-256 and its metadata records.
pub(super) struct Verified {
    pub sha256: String,
    pub metadata: BTreeMap<String, BTreeMap<String, String>>,
}

/// What to do with the file already under a case's name.
pub(super) enum Kept {
    /// Keep it: it verifies.
    Keep(Verified),
    /// Write the case: nothing is there.
    Absent,
    /// Write the case over a file that does not verify, for this reason.
    Damaged { why: String },
}

/// Decides whether the file at `path` may stand for the case `scenario`;
/// `listed` is its hash in the existing manifest, if that lists it.
pub(super) fn kept(path: &Path, scenario: &Scenario, listed: Option<&str>) -> Kept {
    if !path.exists() {
        return Kept::Absent;
    }
    match verified(path, scenario) {
        Ok(v) => match listed {
            Some(want) if want != v.sha256 => Kept::Damaged {
                why: format!("its sha256 {} is not the {want} of the manifest", v.sha256),
            },
            _ => Kept::Keep(v),
        },
        Err(why) => Kept::Damaged { why },
    }
}

/// A recording this run has just written, once it verifies.
pub(super) fn written(path: &Path, scenario: &Scenario) -> Result<Verified> {
    verified(path, scenario).map_err(|why| {
        Error::Model(format!(
            "{}: the recording just written does not verify ({why}); the disk or the \
             filesystem may be failing",
            path.display()
        ))
    })
}

/// The file's SHA-256 and metadata if it is intact and made from
/// `scenario` by this crackrig; otherwise why not.
fn verified(path: &Path, scenario: &Scenario) -> std::result::Result<Verified, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("cannot read it: {e}"))?;
    record::intact::check(&bytes)?;
    let sha256 = sha256_bytes(&bytes);
    drop(bytes);
    let rec = Recording::open(path).map_err(|e| e.to_string())?;
    let attachments = rec.attachments().map_err(|e| e.to_string())?;
    let text = |name: &str| {
        attachments
            .iter()
            .find(|a| a.name == name)
            .map(|a| a.data.as_slice())
    };
    if text(ATTACHMENT_SCENARIO) != Some(scenario.text.as_bytes())
        || text(ATTACHMENT_EFFECTIVE) != Some(scenario.to_toml().as_bytes())
    {
        return Err(format!(
            "it was made from another scenario than this case's (its {ATTACHMENT_SCENARIO} or \
             {ATTACHMENT_EFFECTIVE} differs)"
        ));
    }
    let metadata: BTreeMap<String, BTreeMap<String, String>> = rec
        .metadata()
        .map_err(|e| e.to_string())?
        .into_iter()
        .collect();
    let software = metadata
        .get("crackrig")
        .and_then(|m| m.get("software").cloned());
    let ours = format!("crackrig {}", env!("CARGO_PKG_VERSION"));
    if software.as_deref() != Some(ours.as_str()) {
        return Err(format!(
            "it was written by {}, not {ours}",
            software.as_deref().unwrap_or("an unknown program")
        ));
    }
    Ok(Verified { sha256, metadata })
}
