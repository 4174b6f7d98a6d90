//! Runs killed with SIGKILL at random moments: a killed `simulate` never
//! leaves a partial recording under its final name, and a killed `sweep`
//! resumes to a consistent dataset.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use rand::RngExt;

use super::{BIN, assert_complete, listing, rng, s};
use crate::common::crackrig;

/// Starts `args`, kills it with SIGKILL after `after`, and waits for it.
fn kill_after(args: &[&str], after: Duration) -> bool {
    let mut child = Command::new(BIN)
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while start.elapsed() < after {
        if child.try_wait().unwrap().is_some() {
            return false;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    // Child::kill sends SIGKILL on Unix: no handler, no cleanup.
    let _ = child.kill();
    let status = child.wait().unwrap();
    !status.success()
}

/// A scenario whose run takes about half a second: the fixture's GFC held
/// for 60 s at 10 kHz (600 k samples).
const SLOW: [&str; 5] = [
    "fixtures/tiny-gfc.toml",
    "--set",
    "speed.duration_s=60",
    "--set",
    "daq.sample_rate_hz=10000",
];

#[test]
fn simulate_killed_at_random_moments_never_leaves_a_partial_recording() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run.mcap");
    // How long a whole run takes here, to spread the kills over it.
    let t0 = Instant::now();
    let mut args = vec!["simulate"];
    args.extend(SLOW);
    args.extend(["-o", s(&out)]);
    crackrig(&args).succeeded("the whole run");
    let whole = t0.elapsed();
    assert_complete(&out, "the whole run");
    std::fs::remove_file(&out).unwrap();

    let mut rng = rng(0x5eed_0004);
    let mut killed = 0;
    for i in 0..6 {
        let after = whole.mul_f64(rng.random_range(5..95) as f64 / 100.0);
        let mut a = args.clone();
        a.push("--force");
        if kill_after(&a, after) {
            killed += 1;
        }
        let (finals, others) = listing(dir.path());
        for f in &finals {
            assert_complete(f, &format!("kill {i} after {after:?}"));
        }
        // A killed run cannot remove its temporary file; the next run
        // removes those of processes that are gone (docs/robustness.md).
        assert!(
            others.iter().all(|n| n.starts_with(".run.mcap.partial-")),
            "kill {i}: unexpected files {others:?}"
        );
        assert!(
            others.len() <= 1,
            "kill {i}: stale partial files pile up: {others:?}"
        );
    }
    assert!(
        killed >= 3,
        "only {killed} of 6 runs were killed before they ended"
    );
    // A rerun completes and leaves nothing else behind.
    let mut a = args.clone();
    a.push("--force");
    crackrig(&a).succeeded("the rerun");
    let (finals, others) = listing(dir.path());
    assert_eq!(finals, std::slice::from_ref(&out));
    assert_complete(&out, "the rerun");
    assert!(others.is_empty(), "left behind: {others:?}");
}

/// The manifest's rows as (case_id, file).
fn manifest_rows(dir: &Path) -> Vec<(String, String)> {
    let mut r = csv::Reader::from_path(dir.join("manifest.csv")).unwrap();
    let headers = r.headers().unwrap().clone();
    let col = |name: &str| headers.iter().position(|h| h == name).unwrap();
    let (id, file) = (col("case_id"), col("file"));
    r.records()
        .map(|rec| {
            let rec = rec.unwrap();
            (rec[id].to_string(), rec[file].to_string())
        })
        .collect()
}

#[test]
fn sweep_killed_at_random_moments_resumes_to_a_consistent_dataset() {
    let dir = tempfile::tempdir().unwrap();
    let base = std::fs::canonicalize("fixtures/tiny-gfc.toml").unwrap();
    let sweep = dir.path().join("slow-sweep.toml");
    // Six cases of ~0.3 s each on two workers.
    std::fs::write(
        &sweep,
        format!(
            "[sweep]\nbase = {:?}\nname = \"slow\"\nreplicates = 2\n\n[sweep.factors]\n\
             \"crack.depth_pct\" = [20.0, 30.0, 40.0]\n\"speed.duration_s\" = [30.0]\n\
             \"daq.sample_rate_hz\" = [10000.0]\n",
            base.to_str().unwrap()
        ),
    )
    .unwrap();
    let data = dir.path().join("dataset");
    let args = ["sweep", s(&sweep), "-o", s(&data), "--jobs", "2"];
    let t0 = Instant::now();
    let first = crackrig(&args);
    first.succeeded("the whole sweep");
    let whole = t0.elapsed();
    std::fs::remove_dir_all(&data).unwrap();

    let mut rng = rng(0x5eed_0005);
    for i in 0..6 {
        // Each kill lands somewhere in what is left of the sweep: the
        // cases already complete are skipped, so later runs are shorter.
        let after = whole.mul_f64(rng.random_range(5..60) as f64 / 100.0);
        kill_after(&args, after);
        if !data.exists() {
            continue;
        }
        let (finals, others) = listing(&data);
        for f in &finals {
            assert_complete(f, &format!("sweep kill {i} after {after:?}"));
        }
        // Besides recordings: the manifest and the dataset's description
        // (written whole, at the end), and partial files of case recordings.
        for o in &others {
            assert!(
                !o.ends_with(".mcap") || (o.starts_with(".c") && o.contains(".partial-")),
                "sweep kill {i}: unexpected {o}"
            );
        }
        // At most one stale partial per worker: a rerun removes those of
        // processes that are gone before it writes its own.
        let partials = others.iter().filter(|o| o.contains(".partial-")).count();
        assert!(
            partials <= 2,
            "sweep kill {i}: partial files pile up: {others:?}"
        );
    }
    let rerun = crackrig(&args);
    rerun.succeeded("the resumed sweep");
    let rows = manifest_rows(&data);
    assert_eq!(rows.len(), 6, "every case is listed");
    let mut ids: Vec<&str> = rows.iter().map(|r| r.0.as_str()).collect();
    ids.sort_unstable();
    ids.dedup();
    assert_eq!(ids.len(), 6, "no case is listed twice");
    let (finals, others) = listing(&data);
    let mut listed: Vec<PathBuf> = rows.iter().map(|r| data.join(&r.1)).collect();
    listed.sort();
    assert_eq!(finals, listed, "the files on disk are the files listed");
    for f in &finals {
        assert_complete(f, "the resumed sweep");
    }
    assert!(
        others.iter().any(|o| o == "manifest.csv")
            && others.iter().all(|o| !o.contains(".partial-")),
        "no partial file is left: {others:?}"
    );
}
