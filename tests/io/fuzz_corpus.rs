//! Replays the committed fuzz inputs through the fuzz targets' checks, as a
//! normal test: every file under `tests/fuzz-regressions/<target>/` (the
//! inputs that once crashed, hung or exhausted memory, and a small
//! minimised corpus of each target) goes through the same code as
//! `cargo fuzz run <target>` (fuzz/src/lib.rs, included here by path).
//! CI cannot build the nightly-only sanitizer targets cheaply, so this is
//! how it keeps the fuzzers' findings fixed (docs/robustness.md).
//!
//! A check panics when the library breaks a promise; here each input runs
//! under `catch_unwind` on a thread of its own, with a deadline, so that
//! one run names every failing file, a hang included. The release profile
//! has no overflow checks (the fuzz build has), so the findings are also
//! held to their outcome: the inputs that once broke the library are
//! listed in `EXPECTED` with the outcome they must have now (an error
//! naming what is wrong, or acceptance), so that "no panic" cannot hide a
//! silent wrong answer, or a fix that turned a clear error into a silent
//! success.

#[path = "../../fuzz/src/lib.rs"]
#[allow(dead_code)]
mod harness;

use std::panic::AssertUnwindSafe;
use std::path::{Path, PathBuf};

use harness::Outcome;

const ROOT: &str = "tests/fuzz-regressions";
/// An input that takes longer than this hangs: each takes milliseconds, and
/// libFuzzer's own limit was 10 s (`-timeout=10`).
const HANG: std::time::Duration = std::time::Duration::from_secs(10);

/// (target, file name, expected outcome): `accepted`, or `rejected: TEXT`
/// where TEXT must appear in the error. Read from `ROOT/EXPECTED`.
fn expectations() -> Vec<(String, String, String)> {
    let text = std::fs::read_to_string(Path::new(ROOT).join("EXPECTED")).unwrap_or_default();
    text.lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .map(|l| {
            let (file, want) = l
                .split_once(' ')
                .unwrap_or_else(|| panic!("EXPECTED: {l:?}"));
            let (target, name) = file
                .split_once('/')
                .unwrap_or_else(|| panic!("EXPECTED: {l:?}"));
            (
                target.to_string(),
                name.to_string(),
                want.trim().to_string(),
            )
        })
        .collect()
}

/// Every file under `ROOT/target`, recursively, sorted.
fn inputs(target: &str) -> Vec<PathBuf> {
    fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
        let Ok(entries) = std::fs::read_dir(dir) else {
            return;
        };
        for e in entries.flatten() {
            let p = e.path();
            if p.is_dir() {
                walk(&p, out);
            } else {
                out.push(p);
            }
        }
    }
    let mut out = Vec::new();
    walk(&Path::new(ROOT).join(target), &mut out);
    out.sort();
    out
}

/// Runs `check` on every input of `target`, failing with the list of files
/// that panicked or did not end as `EXPECTED` says.
fn replay_target(target: &str, check: fn(&[u8]) -> Outcome) {
    let files = inputs(target);
    assert!(
        !files.is_empty(),
        "no inputs under {ROOT}/{target}: the corpus is part of the test"
    );
    let expected = expectations();
    let mut failures = Vec::new();
    for path in &files {
        let data = std::fs::read(path).unwrap();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        // On its own thread, so that a hang is reported (and left behind)
        // instead of stopping the whole test run.
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            let _ = tx.send(std::panic::catch_unwind(AssertUnwindSafe(|| check(&data))));
        });
        let outcome = match rx.recv_timeout(HANG) {
            Ok(Ok(o)) => o,
            Ok(Err(e)) => {
                let why = e
                    .downcast_ref::<String>()
                    .cloned()
                    .or_else(|| e.downcast_ref::<&str>().map(|s| s.to_string()))
                    .unwrap_or_default();
                failures.push(format!("{}: panicked: {why}", path.display()));
                continue;
            }
            Err(_) => {
                failures.push(format!(
                    "{}: still running after {HANG:?} (a hang)",
                    path.display()
                ));
                continue;
            }
        };
        let want = expected
            .iter()
            .find(|(t, n, _)| t == target && *n == name)
            .map(|e| e.2.as_str());
        match (want, &outcome) {
            (None, _) => {}
            (Some("accepted"), Outcome::Accepted) => {}
            (Some(w), Outcome::Rejected(msg))
                if w.strip_prefix("rejected: ")
                    .is_some_and(|t| msg.contains(t)) => {}
            (Some(w), o) => failures.push(format!("{}: expected {w}, got {o:?}", path.display())),
        }
    }
    // Every listed input exists, so that a rename cannot drop one silently.
    for (t, n, _) in expected.iter().filter(|e| e.0 == target) {
        if !files
            .iter()
            .any(|p| p.file_name().is_some_and(|f| f == n.as_str()))
        {
            failures.push(format!("EXPECTED lists {t}/{n}, which is missing"));
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} inputs failed:\n{}",
        failures.len(),
        files.len(),
        failures.join("\n")
    );
}

#[test]
fn scenario_corpus() {
    replay_target("scenario", harness::scenario);
}

#[test]
fn mcap_read_corpus() {
    replay_target("mcap_read", harness::mcap_read);
}

#[test]
fn replay_encode_corpus() {
    replay_target("replay_encode", harness::replay_encode);
}

#[test]
fn the_corpus_stays_small() {
    // The committed corpus is for regressions, not a fuzzing campaign:
    // under 1 MB so that the test stays fast and the repository light.
    let total: u64 = ["scenario", "mcap_read", "replay_encode"]
        .iter()
        .flat_map(|t| inputs(t))
        .map(|p| std::fs::metadata(p).unwrap().len())
        .sum();
    assert!(total < 1 << 20, "{total} bytes under {ROOT}");
}
