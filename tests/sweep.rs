//! `crackrig sweep`: datasets that do not depend on how they were made.
//! The job count, an interruption and resume, or a split into shards give
//! the same files and the same manifest.

use std::path::Path;
use std::process::Command;

fn crackrig(args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_crackrig"))
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

/// Every file of a directory with its bytes, sorted by name.
fn contents(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let p = e.unwrap().path();
            (
                p.file_name().unwrap().to_string_lossy().into_owned(),
                std::fs::read(&p).unwrap(),
            )
        })
        .collect();
    v.sort();
    v
}

#[test]
fn job_count_resume_and_shards_give_the_same_dataset() {
    let root = tempfile::tempdir().unwrap();
    let (one, two) = (root.path().join("one"), root.path().join("two"));
    crackrig(&[
        "sweep",
        "fixtures/tiny-sweep.toml",
        "-o",
        one.to_str().unwrap(),
        "--jobs",
        "1",
    ]);
    crackrig(&[
        "sweep",
        "fixtures/tiny-sweep.toml",
        "-o",
        two.to_str().unwrap(),
        "--jobs",
        "2",
    ]);
    let reference = contents(&one);
    assert_eq!(reference.len(), 5, "four recordings and the manifest");
    assert!(reference == contents(&two), "--jobs 1 and --jobs 2 differ");

    // The manifest names every factor as a column and lists every case.
    let manifest = String::from_utf8(
        reference
            .iter()
            .find(|f| f.0 == "manifest.csv")
            .unwrap()
            .1
            .clone(),
    )
    .unwrap();
    let header = manifest.lines().next().unwrap();
    for col in [
        "case_id",
        "file",
        "depth_pct",
        "resonance_2x_hz",
        "crack.depth_pct",
        "noise.tilt_rad_rms",
    ] {
        assert!(
            header.split(',').any(|c| c == col),
            "{col} missing from {header}"
        );
    }
    assert_eq!(manifest.lines().count(), 5);

    // Interrupted: one file lost, one cut short. A rerun rewrites exactly those.
    let files: Vec<_> = reference
        .iter()
        .filter(|f| f.0.ends_with(".mcap"))
        .collect();
    std::fs::remove_file(two.join(&files[0].0)).unwrap();
    let cut = &files[1].1[..files[1].1.len() / 2];
    std::fs::write(two.join(&files[1].0), cut).unwrap();
    let out = crackrig(&[
        "sweep",
        "fixtures/tiny-sweep.toml",
        "-o",
        two.to_str().unwrap(),
    ]);
    assert!(out.contains("2 written, 2 already complete"), "{out}");
    assert!(reference == contents(&two), "the resumed dataset differs");

    // Two shards and a merge give the same files and manifest.
    let sharded = root.path().join("sharded");
    let s = sharded.to_str().unwrap();
    crackrig(&[
        "sweep",
        "fixtures/tiny-sweep.toml",
        "-o",
        s,
        "--shard",
        "1/2",
    ]);
    crackrig(&[
        "sweep",
        "fixtures/tiny-sweep.toml",
        "-o",
        s,
        "--shard",
        "2/2",
    ]);
    crackrig(&["sweep", "--merge", "-o", s]);
    let merged: Vec<_> = contents(&sharded)
        .into_iter()
        .filter(|f| !f.0.starts_with("manifest-"))
        .collect();
    assert!(reference == merged, "sharded + merged dataset differs");
}
