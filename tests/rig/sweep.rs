//! `crackrig sweep`: datasets that do not depend on how they were made.
//! The job count, an interruption and resume, or a split into shards give
//! the same files, the same manifest and the same card; the card and
//! `--verify` hold every recording to its hash.

use std::path::Path;
use std::process::Command;

use mcap::records::op;
use sha2::Digest;

use crate::common::{CRACKRIG, crackrig as run, framing, python3, run_command};

fn crackrig(args: &[&str]) -> String {
    let out = run(args);
    assert!(out.status.success(), "{args:?}: {}", out.stderr);
    String::from_utf8(out.stdout).unwrap()
}

/// Runs a command that must fail; gives its stdout and stderr together.
fn crackrig_fails(args: &[&str]) -> String {
    let out = run(args);
    let text = format!("{}{}", out.stdout_text(), out.stderr);
    assert!(!out.status.success(), "{args:?} succeeded: {text}");
    text
}

fn sha256_hex(bytes: &[u8]) -> String {
    sha2::Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

fn sweep_into(dir: &Path, extra: &[&str]) -> String {
    let mut args = vec![
        "sweep",
        "fixtures/tiny-sweep.toml",
        "--out",
        dir.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    crackrig(&args)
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
    assert_eq!(
        reference.len(),
        8,
        "four recordings, the manifest, the card, the sweep file and its base"
    );
    assert!(
        reference == contents(&two),
        "--jobs 1 and --jobs 2 differ (recordings, manifest.csv or DATASET.md)"
    );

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
        "sha256",
        "truth_depth_pct",
        "truth_resonance_2x_hz",
        "noise_tilt_rad_rms",
        "factor_crack_depth_pct",
        "factor_noise_tilt_rad_rms",
    ] {
        assert!(
            header.split(',').any(|c| c == col),
            "{col} missing from {header}"
        );
    }
    assert!(!header.contains('.'), "a column name with a dot: {header}");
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
    assert!(
        reference == contents(&two),
        "the resumed dataset differs (the skipped cases must keep their hashes)"
    );
    crackrig(&["sweep", "--verify", two.to_str().unwrap()]);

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
    // A shard cannot write the card: it lacks the other shards' hashes.
    assert!(!sharded.join("DATASET.md").exists());
    // A damaged recording of shard 1 is rewritten by a rerun of shard 1,
    // checked against that shard's manifest.
    let victim = sharded.join(&files[2].0);
    flip(&victim, files[2].1.len() / 2);
    let (out, notes) = sweep_with_notes("fixtures/tiny-sweep.toml", &sharded, &["--shard", "1/2"]);
    assert!(
        out.contains("2 cases (1 written, 1 already complete)"),
        "{out}"
    );
    assert!(notes.contains(&files[2].0), "{notes}");
    // Shards run elsewhere may send only their recordings and manifests:
    // the merge writes the sweep file and base from the shards' specs.
    std::fs::remove_file(sharded.join("sweep.toml")).unwrap();
    std::fs::remove_file(sharded.join("tiny-gfc.toml")).unwrap();
    crackrig(&["sweep", "--merge", "-o", s]);
    let merged: Vec<_> = contents(&sharded)
        .into_iter()
        .filter(|f| !f.0.starts_with("manifest-"))
        .collect();
    assert!(
        reference == merged,
        "sharded + merged dataset differs (recordings, manifest.csv or DATASET.md)"
    );
}

#[test]
fn merging_part_of_a_sweep_is_refused() {
    let root = tempfile::tempdir().unwrap();
    sweep_into(root.path(), &["--shard", "2/2"]);
    let e = crackrig_fails(&["sweep", "--merge", "--out", root.path().to_str().unwrap()]);
    assert!(
        e.contains("2 of the sweep's 4 cases") && e.contains("--shard"),
        "{e}"
    );
    assert!(!root.path().join("manifest.csv").exists());
    assert!(!root.path().join("DATASET.md").exists());
    // And --verify says what to do with shard manifests.
    let e = crackrig_fails(&["sweep", "--verify", root.path().to_str().unwrap()]);
    assert!(e.contains("--merge"), "{e}");
}

#[test]
fn card_lists_every_factor_level_and_hash() {
    let root = tempfile::tempdir().unwrap();
    let dir = root.path();
    sweep_into(dir, &[]);
    let card = std::fs::read_to_string(dir.join("DATASET.md")).unwrap();

    let sweep =
        crackrig::scenario::Sweep::from_file(Path::new("fixtures/tiny-sweep.toml")).unwrap();
    assert!(card.starts_with("# Dataset `tiny-sweep`\n"), "{card}");
    assert!(card.contains(&format!("crackrig {}", env!("CARGO_PKG_VERSION"))));
    assert!(card.contains("crackrig sweep sweep.toml --out DIR"));
    assert!(card.contains("| base scenario | `tiny-gfc.toml` |"));
    // Nothing tied to this machine or this run.
    let here = std::env::current_dir().unwrap();
    for tied in [dir.to_str().unwrap(), here.to_str().unwrap()] {
        assert!(!card.contains(tied), "the card names {tied}");
    }
    for (key, levels) in &sweep.factors {
        let row = card
            .lines()
            .find(|l| l.starts_with(&format!("| `{key}` |")))
            .unwrap_or_else(|| panic!("no row for factor {key}"));
        for level in levels {
            assert!(
                row.contains(&format!("`{level}`")),
                "{key} = {level}: {row}"
            );
        }
    }
    // The seed policy, the truth columns and the layout are there.
    assert!(card.contains("every case has the seed 7"), "{card}");
    for needle in [
        "`truth_resonance_2x_hz` | Hz",
        "`truth_peak_2x_rad` | rad",
        "`truth_location_mm` | mm",
        "`noise_tilt_rad_rms` | rad RMS",
        "| `crack.depth_pct` | `factor_crack_depth_pct` | % |",
        "`/rig/probes` | `crackrig.v1.ProbeBlock`",
        "`/truth/crack` | `crackrig.v1.TruthCrack`",
        "`probe_a` | V",
        "`rig.shaft_length_mm` | `88.9` | mm",
        "`rig.preset` | `paper`",
        "crackdiag score DIR",
    ] {
        assert!(card.contains(needle), "{needle} missing from the card");
    }

    // Every recording is listed with the hash of its bytes, as in the manifest.
    let listed: Vec<(String, String)> = card
        .lines()
        .filter_map(|l| {
            let (hash, file) = l.split_once("  ")?;
            (hash.len() == 64 && hash.chars().all(|c| c.is_ascii_hexdigit()))
                .then(|| (file.to_string(), hash.to_string()))
        })
        .collect();
    let mut files = recordings(dir);
    assert_eq!(files.len(), 4);
    files.extend(["sweep.toml", "tiny-gfc.toml", "manifest.csv"].map(String::from));
    assert_eq!(
        listed.iter().map(|l| l.0.clone()).collect::<Vec<_>>(),
        files
    );
    let mut manifest = csv::Reader::from_path(dir.join("manifest.csv")).unwrap();
    let header = manifest.headers().unwrap().clone();
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let (file_col, sha_col) = (col("file"), col("sha256"));
    let rows: Vec<csv::StringRecord> = manifest.records().map(|r| r.unwrap()).collect();
    for (file, hash) in &listed {
        let actual = sha256_hex(&std::fs::read(dir.join(file)).unwrap());
        assert_eq!(*hash, actual, "{file}");
        if !file.ends_with(".mcap") {
            continue;
        }
        let row = rows.iter().find(|r| &r[file_col] == file).unwrap();
        assert_eq!(&row[sha_col], hash, "{file} in manifest.csv");
    }
}

#[test]
fn the_cards_python_example_runs() {
    // The reference readers, which .ci/run installs with pip.
    let root = tempfile::tempdir().unwrap();
    let dir = root.path().join("data");
    sweep_into(&dir, &[]);
    let card = std::fs::read_to_string(dir.join("DATASET.md")).unwrap();
    let code: String = card
        .split("```python\n")
        .nth(1)
        .and_then(|rest| rest.split("```").next())
        .expect("a python block")
        .to_string();
    let script = root.path().join("load.py");
    std::fs::write(&script, code).unwrap();
    let stdout = python3(&[script.as_os_str(), dir.as_os_str()]);
    assert_eq!(stdout.lines().count(), 4, "{stdout}");
    assert!(
        stdout
            .contains("c0002-depth40-noise0-r0: gfc 40 % at 6.35 mm, true 2X resonance 53.988 Hz"),
        "{stdout}"
    );
}

#[test]
fn verify_finds_changed_missing_and_unlisted_recordings() {
    let root = tempfile::tempdir().unwrap();
    let dir = root.path();
    let d = dir.to_str().unwrap();
    sweep_into(dir, &[]);
    let out = crackrig(&["sweep", "--verify", d]);
    assert!(
        out.contains(
            "4 of 4 listed recordings match manifest.csv, 3 of 3 other files (sweep.toml, \
             tiny-gfc.toml, manifest.csv) match DATASET.md; no unlisted recordings"
        ),
        "{out}"
    );

    // A changed copy of the sweep file, base scenario or manifest.
    for other in ["sweep.toml", "tiny-gfc.toml", "manifest.csv"] {
        let path = dir.join(other);
        let good = std::fs::read(&path).unwrap();
        let mut bad = good.clone();
        bad.extend_from_slice(b"\n");
        std::fs::write(&path, &bad).unwrap();
        let e = crackrig_fails(&["sweep", "--verify", d]);
        assert!(
            e.lines().any(|l| l.starts_with("mismatch")
                && l.contains(other)
                && l.contains(&sha256_hex(&bad))
                && l.ends_with("in DATASET.md")),
            "{other}: {e}"
        );
        std::fs::write(&path, &good).unwrap();
    }
    // A card whose hash of a recording is not the manifest's.
    let card_path = dir.join("DATASET.md");
    let card = std::fs::read_to_string(&card_path).unwrap();
    let first = sha256_hex(&std::fs::read(dir.join("c0000-depth20-noise0-r0.mcap")).unwrap());
    std::fs::write(&card_path, card.replace(&first, &"1".repeat(64))).unwrap();
    let e = crackrig_fails(&["sweep", "--verify", d]);
    assert!(
        e.lines()
            .any(|l| l.starts_with("card") && l.contains("c0000-depth20-noise0-r0.mcap")),
        "{e}"
    );
    std::fs::remove_file(&card_path).unwrap();
    let e = crackrig_fails(&["sweep", "--verify", d]);
    assert!(
        e.lines()
            .any(|l| l.starts_with("missing") && l.contains("DATASET.md")),
        "{e}"
    );
    std::fs::write(&card_path, card).unwrap();
    crackrig(&["sweep", "--verify", d]);

    let victim = "c0001-depth20-noise1e-5-r0.mcap";
    let path = dir.join(victim);
    let good = std::fs::read(&path).unwrap();

    // One bit flipped inside one recording.
    let mut bad = good.clone();
    bad[good.len() / 2] ^= 0x01;
    std::fs::write(&path, &bad).unwrap();
    let e = crackrig_fails(&["sweep", "--verify", d]);
    let line = e
        .lines()
        .find(|l| l.contains(victim))
        .unwrap_or_else(|| panic!("{victim} not named: {e}"));
    assert!(line.starts_with("mismatch"), "{line}");
    assert!(
        line.contains(&sha256_hex(&good)) && line.contains(&sha256_hex(&bad)),
        "both hashes: {line}"
    );
    assert!(
        e.contains("does not match its manifest and card: 1 problem"),
        "{e}"
    );
    std::fs::write(&path, &good).unwrap();
    crackrig(&["sweep", "--verify", d]);

    // One recording deleted.
    std::fs::remove_file(&path).unwrap();
    let e = crackrig_fails(&["sweep", "--verify", d]);
    assert!(
        e.lines()
            .any(|l| l.starts_with("missing") && l.contains(victim)),
        "{e}"
    );
    assert!(e.contains("3 of 4 listed recordings match"), "{e}");
    std::fs::write(&path, &good).unwrap();

    // A recording the manifest does not list.
    std::fs::write(dir.join("stray.mcap"), &good).unwrap();
    let e = crackrig_fails(&["sweep", "--verify", d]);
    assert!(
        e.lines()
            .any(|l| l.starts_with("unlisted") && l.contains("stray.mcap")),
        "{e}"
    );
    assert!(e.contains("4 of 4 listed recordings match"), "{e}");
    std::fs::remove_file(dir.join("stray.mcap")).unwrap();
    crackrig(&["sweep", "--verify", d]);

    // Not a dataset at all.
    let e = crackrig_fails(&[
        "sweep",
        "--verify",
        root.path().join("nope").to_str().unwrap(),
    ]);
    assert!(e.contains("nope") && e.contains("no such directory"), "{e}");
}

/// Flips one bit of the file at byte `at`.
fn flip(path: &Path, at: usize) {
    let mut b = std::fs::read(path).unwrap();
    b[at] ^= 0x01;
    std::fs::write(path, b).unwrap();
}

/// Byte offset of the middle of the first top-level record with `opcode`.
fn middle_of_record(path: &Path, opcode: u8) -> usize {
    let b = std::fs::read(path).unwrap();
    framing::records_of(&b, opcode)
        .first()
        .unwrap_or_else(|| panic!("no record {opcode:#x} in {}", path.display()))
        .middle()
}

/// The recordings of a dataset directory, sorted.
fn recordings(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".mcap"))
        .collect();
    v.sort();
    v
}

/// Runs the sweep and gives (stdout, stderr).
fn sweep_with_notes(sweep: &str, dir: &Path, extra: &[&str]) -> (String, String) {
    let mut args = vec!["sweep", sweep, "--out", dir.to_str().unwrap()];
    args.extend_from_slice(extra);
    let out = run(&args);
    let (stdout, stderr) = (out.stdout_text(), out.stderr);
    assert!(out.status.success(), "{args:?}: {stderr}");
    (stdout, stderr)
}

const MESSAGE_INDEX: u8 = op::MESSAGE_INDEX;
const CHUNK: u8 = op::CHUNK;

#[test]
fn a_resumed_sweep_rewrites_damaged_recordings_instead_of_rehashing_them() {
    let root = tempfile::tempdir().unwrap();
    let dir = root.path().join("d");
    sweep_into(&dir, &[]);
    let original = contents(&dir);
    let files = recordings(&dir);
    let sweep = "fixtures/tiny-sweep.toml";

    // With the manifest there: one bit flipped in the middle of a recording.
    let victim = dir.join(&files[0]);
    let len = std::fs::metadata(&victim).unwrap().len() as usize;
    flip(&victim, len / 2);
    let (out, notes) = sweep_with_notes(sweep, &dir, &[]);
    assert!(out.contains("1 written, 3 already complete"), "{out}");
    assert!(
        notes.contains(&files[0]) && notes.contains("did not verify"),
        "{notes}"
    );
    assert!(
        original == contents(&dir),
        "the rewritten recording, manifest.csv or DATASET.md differs from the original"
    );
    crackrig(&["sweep", "--verify", dir.to_str().unwrap()]);

    // An intact recording of another case under this case's name.
    std::fs::copy(dir.join(&files[1]), dir.join(&files[2])).unwrap();
    let (out, notes) = sweep_with_notes(sweep, &dir, &[]);
    assert!(out.contains("1 written, 3 already complete"), "{out}");
    assert!(notes.contains("another scenario"), "{notes}");
    assert!(original == contents(&dir));

    // An intact recording whose hash is not the manifest's.
    let manifest = dir.join("manifest.csv");
    let text = std::fs::read_to_string(&manifest).unwrap();
    let good = sha256_hex(&std::fs::read(dir.join(&files[3])).unwrap());
    std::fs::write(&manifest, text.replace(&good, &"0".repeat(64))).unwrap();
    let (out, notes) = sweep_with_notes(sweep, &dir, &[]);
    assert!(out.contains("1 written, 3 already complete"), "{out}");
    assert!(notes.contains("is not the 0000"), "{notes}");
    assert!(original == contents(&dir));

    // Killed before its manifest was written: nothing to compare a hash
    // with, so every kept file must pass a full CRC check. A flipped byte in
    // a message index lies outside every chunk (no chunk CRC covers it).
    std::fs::remove_file(&manifest).unwrap();
    std::fs::remove_file(dir.join("DATASET.md")).unwrap();
    let (a, b) = (dir.join(&files[1]), dir.join(&files[3]));
    flip(&a, middle_of_record(&a, MESSAGE_INDEX));
    flip(&b, middle_of_record(&b, CHUNK));
    let (out, notes) = sweep_with_notes(sweep, &dir, &[]);
    assert!(out.contains("2 written, 2 already complete"), "{out}");
    assert!(
        notes.contains(&files[1]) && notes.contains(&files[3]),
        "{notes}"
    );
    assert!(original == contents(&dir));
    crackrig(&["sweep", "--verify", dir.to_str().unwrap()]);
}

#[test]
fn a_sweep_over_another_base_rewrites_every_case_with_the_same_id() {
    // The same case ids, but another imbalance in the base: the files from
    // the first sweep are intact, but they are not this sweep's.
    let root = tempfile::tempdir().unwrap();
    let dir = root.path().join("d");
    sweep_into(&dir, &[]);
    let before = contents(&dir);
    let other = root.path().join("other");
    std::fs::create_dir(&other).unwrap();
    std::fs::copy("fixtures/tiny-sweep.toml", other.join("tiny-sweep.toml")).unwrap();
    let base = std::fs::read_to_string("fixtures/tiny-gfc.toml").unwrap();
    let changed = base.replace(
        "mass_eccentricity_kg_m = 1e-5",
        "mass_eccentricity_kg_m = 2e-5",
    );
    assert_ne!(base, changed);
    std::fs::write(other.join("tiny-gfc.toml"), changed).unwrap();
    let (out, _) = sweep_with_notes(other.join("tiny-sweep.toml").to_str().unwrap(), &dir, &[]);
    assert!(out.contains("4 written, 0 already complete"), "{out}");
    let after = contents(&dir);
    for f in recordings(&dir) {
        let of = |v: &[(String, Vec<u8>)]| v.iter().find(|x| x.0 == f).unwrap().1.clone();
        assert!(
            of(&before) != of(&after),
            "{f} was kept from the other sweep"
        );
    }
    crackrig(&["sweep", "--verify", dir.to_str().unwrap()]);
}

/// The command the card gives to regenerate its dataset, with `DIR` as `out`.
fn cards_command(card: &str, out: &Path) -> Vec<String> {
    let (_, rest) = card
        .split_once("Regenerate the dataset")
        .expect("the card says how to regenerate it");
    let line = rest
        .split("```sh\n")
        .nth(1)
        .and_then(|b| b.lines().next())
        .unwrap()
        .to_string();
    let words: Vec<String> = line.split_whitespace().map(String::from).collect();
    assert_eq!(words[0], "crackrig", "{line}");
    words[1..]
        .iter()
        .map(|w| {
            if w == "DIR" {
                out.to_str().unwrap().to_string()
            } else {
                w.clone()
            }
        })
        .collect()
}

#[test]
fn the_cards_command_regenerates_the_dataset_from_the_dataset_alone() {
    let root = tempfile::tempdir().unwrap();
    // A sweep whose base is named by an absolute path, somewhere else: the
    // dataset's copy must name its own copy of the base instead.
    let elsewhere = root.path().join("elsewhere");
    std::fs::create_dir(&elsewhere).unwrap();
    let base = std::fs::canonicalize("fixtures/tiny-gfc.toml").unwrap();
    let text = std::fs::read_to_string("fixtures/tiny-sweep.toml")
        .unwrap()
        .replace(
            "base = \"tiny-gfc.toml\"",
            &format!("base = {:?}", base.to_str().unwrap()),
        );
    let sweep = elsewhere.join("study.toml");
    std::fs::write(&sweep, &text).unwrap();

    for (name, sweep) in [
        ("plain", Path::new("fixtures/tiny-sweep.toml")),
        ("absolute", sweep.as_path()),
    ] {
        let made = root.path().join(format!("{name}-made"));
        crackrig(&[
            "sweep",
            sweep.to_str().unwrap(),
            "--out",
            made.to_str().unwrap(),
        ]);
        let original = contents(&made);
        let copy = |file: &str| {
            std::fs::read_to_string(made.join(file)).unwrap_or_else(|e| panic!("{file}: {e}"))
        };
        assert_eq!(
            copy("tiny-gfc.toml"),
            std::fs::read_to_string("fixtures/tiny-gfc.toml").unwrap()
        );
        let sweep_copy = copy("sweep.toml");
        if name == "plain" {
            assert_eq!(
                sweep_copy,
                std::fs::read_to_string("fixtures/tiny-sweep.toml").unwrap(),
                "a sweep whose base is beside it is copied byte for byte"
            );
        } else {
            assert!(
                sweep_copy.contains("base = \"tiny-gfc.toml\""),
                "{sweep_copy}"
            );
            assert_eq!(
                sweep_copy.replace("base = \"tiny-gfc.toml\"", ""),
                text.replace(&format!("base = {:?}", base.to_str().unwrap()), ""),
                "only the base is rewritten"
            );
        }

        // Only the dataset directory, moved elsewhere, and the card's
        // command run inside it.
        let alone = root.path().join(format!("{name}-alone"));
        std::fs::create_dir(&alone).unwrap();
        for (file, bytes) in &original {
            std::fs::write(alone.join(file), bytes).unwrap();
        }
        let regen = root.path().join(format!("{name}-regenerated"));
        let args = cards_command(&copy("DATASET.md"), &regen);
        let out = run_command(Command::new(CRACKRIG).args(&args).current_dir(&alone));
        assert!(
            out.status.success(),
            "{args:?} in {}: {}",
            alone.display(),
            out.stderr
        );
        assert!(
            original == contents(&regen),
            "{name}: the card's command gives other bytes than the original sweep"
        );
        crackrig(&["sweep", "--verify", regen.to_str().unwrap()]);
    }
}
