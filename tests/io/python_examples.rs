//! The Python examples (examples/python/bode.py and dataset.py) against
//! crackdiag: runs tests/python/test_examples.py with the binaries this
//! build made. That script makes a short dwell-step run, a short run-up (quiet and noisy) and
//! a small dataset, diagnoses them with crackdiag, runs both examples on the
//! same files and compares the numbers (its module doc gives the tolerances
//! and why).
//!
//! The examples need numpy, matplotlib and the mcap readers, which .ci/run
//! installs. Without them this test fails and says what to install: a
//! silently skipped check would let the examples rot.

use std::process::Command;

const CRACKRIG: &str = env!("CARGO_BIN_EXE_crackrig");
const CRACKDIAG: &str = env!("CARGO_BIN_EXE_crackdiag");
const INSTALL: &str = "python3 -m pip install -r examples/python/requirements.txt";
/// Test cases in test_examples.py: fewer ran means some were lost.
const PYTHON_TESTS: usize = 7;

#[test]
fn python_examples_agree_with_crackdiag() {
    let root = env!("CARGO_MANIFEST_DIR");
    let probe = Command::new("python3")
        .args(["-c", "import numpy, matplotlib, mcap, mcap_protobuf"])
        .current_dir(root)
        .output()
        .unwrap_or_else(|e| {
            panic!("python3 is not on PATH ({e}): install Python 3, then `{INSTALL}`")
        });
    assert!(
        probe.status.success(),
        "python3 cannot import what the examples need: `{INSTALL}`\n{}",
        String::from_utf8_lossy(&probe.stderr)
    );

    let out = Command::new("python3")
        .args(["tests/python/test_examples.py", "-v"])
        .env("CRACKRIG", CRACKRIG)
        .env("CRACKDIAG", CRACKDIAG)
        .current_dir(root)
        .output()
        .expect("run python3");
    // unittest reports on stderr.
    let report = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success(),
        "tests/python/test_examples.py failed:\n{report}\n{}",
        String::from_utf8_lossy(&out.stdout)
    );
    let ran = format!("Ran {PYTHON_TESTS} tests");
    assert!(
        report.contains(&ran) && !report.contains("skipped"),
        "expected `{ran}` with none skipped:\n{report}"
    );
}
