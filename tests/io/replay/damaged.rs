//! Replay of files that are incomplete or damaged (refused unless allowed,
//! or played up to the damage), and the plan from the summary, which must
//! send the same bytes as the verifying first pass.

use std::path::Path;

use crackrig::record::Recording;
use mcap::records::op;

use super::{FIXTURE, check_json, fails, fails_with, in_replay_order, lines, not_truth, ok, run};
use crate::common::framing::{self, Record};
use crate::common::{self, DAMAGED, Run, ten_seconds};

#[test]
fn incomplete_files_are_refused_unless_allowed_and_corrupt_ones_fail_clearly() {
    let dir = tempfile::tempdir().unwrap();
    let data = std::fs::read(ten_seconds()).unwrap();
    let chunks = framing::records_of(&data, op::CHUNK);
    assert!(chunks.len() >= 2, "{chunks:?}");
    let Record {
        start: last_start,
        end: last_end,
        ..
    } = *chunks.last().unwrap();

    // Still being written: cut inside the last chunk, no footer.
    let cut = dir.path().join("cut.mcap");
    std::fs::write(&cut, &data[..(last_start + last_end) / 2]).unwrap();
    let cut_s = cut.to_str().unwrap();
    let err = fails_with(DAMAGED, &["replay", cut_s, "--max-rate"]);
    assert!(err.contains("no footer"), "{err}");
    assert!(err.contains("replay refuses an incomplete file"), "{err}");
    assert!(
        err.contains("--allow-incomplete plays its intact prefix"),
        "{err}"
    );

    let out = ok(&["replay", cut_s, "--max-rate", "--allow-incomplete"]);
    let note = out.stderr.clone();
    assert!(note.starts_with("warning: "), "{note}");
    assert!(note.contains("replaying its intact prefix"), "{note}");
    let prefix = Recording::open_prefix(&cut).unwrap();
    let mut want: Vec<_> = prefix
        .messages()
        .map(Result::unwrap)
        .filter(|m| not_truth(&m.topic))
        .collect();
    want.sort_by_key(|m| m.log_time_ns);
    let got = lines(&out);
    assert!(
        !want.is_empty() && got.len() == want.len(),
        "{} vs {}",
        got.len(),
        want.len()
    );
    for (j, m) in got.iter().zip(&want) {
        check_json(j, m);
    }

    // A damaged chunk: with --check, an error before anything is sent
    // (without it, see a_damaged_chunk_ends_the_replay_after_what_came_before).
    let mut bad = data.clone();
    let Record {
        start: s, end: e, ..
    } = chunks[1];
    bad[(s + e) / 2] ^= 0x55;
    let bad_path = dir.path().join("bad.mcap");
    std::fs::write(&bad_path, &bad).unwrap();
    for check in [true, false] {
        let mut args = vec!["replay", bad_path.to_str().unwrap(), "--max-rate"];
        if check {
            args.push("--check");
        }
        let out = run(&args);
        let err = out.stderr;
        assert_eq!(out.status.code(), Some(DAMAGED), "{args:?}: {err}");
        assert!(err.contains(&format!("chunk at byte {s}")), "{err}");
        assert!(err.contains("CRC") || err.contains("corrupt"), "{err}");
        if check {
            assert!(out.stdout.is_empty(), "nothing sent from a damaged file");
        }
    }

    // Not a recording at all, empty, missing.
    let txt = dir.path().join("notes.mcap");
    std::fs::write(&txt, "hello\n").unwrap();
    let err = fails(&["replay", txt.to_str().unwrap()]);
    assert!(
        err.contains("not an MCAP file: bad magic at byte 0"),
        "{err}"
    );
    std::fs::write(&txt, "").unwrap();
    let err = fails(&["replay", txt.to_str().unwrap()]);
    assert!(err.contains("empty file"), "{err}");
    let err = fails(&["replay", dir.path().join("missing.mcap").to_str().unwrap()]);
    assert!(err.contains("No such file"), "{err}");

    // Every cut of the small fixture: a clear error or its intact prefix.
    let fixture = std::fs::read(FIXTURE).unwrap();
    for cut_at in [
        0,
        4,
        8,
        30,
        200,
        fixture.len() / 2,
        fixture.len() - 30,
        fixture.len() - 1,
    ] {
        std::fs::write(&cut, &fixture[..cut_at]).unwrap();
        let out = run(&["replay", cut_s, "--max-rate", "--allow-incomplete"]);
        let err = &out.stderr;
        assert!(!err.contains("panicked"), "cut at {cut_at}: {err}");
        assert!(
            out.status.code() == Some(0) || err.contains("error: "),
            "cut at {cut_at}: {err}"
        );
    }
}

/// The note line's "log time A to B s" and its message count ("N messages",
/// or "about N messages" for an estimate).
fn note_of(out: &Run) -> (String, String) {
    let err = &out.stderr;
    let note = err.lines().find(|l| l.starts_with("replaying ")).unwrap();
    let count = note.split(" topics, ").nth(1).unwrap();
    let count = count[..count.find(" messages").unwrap()].to_string();
    let at = note.find("log time ").unwrap();
    let times = note[at..note[at..].find(" s,").unwrap() + at].to_string();
    (count, times)
}

#[test]
fn the_summary_plan_sends_the_same_bytes_as_the_first_pass() {
    // --check plans by reading every message (the plan before the summary
    // was used); without it the plan reads the summary and the end chunks.
    let windows: [&[&str]; 6] = [
        &[],
        &["--include-truth"],
        &["--topics", "/rig/probes", "--format", "csv"],
        &["--start-offset", "0.5", "--duration", "1"],
        &["--start-offset", "1.99"],
        &["--duration", "5"],
    ];
    for file in [Path::new(FIXTURE), ten_seconds()] {
        for w in windows {
            let mut args = vec!["replay", file.to_str().unwrap(), "--max-rate"];
            args.extend_from_slice(w);
            let summary = ok(&args);
            args.push("--check");
            let checked = ok(&args);
            assert!(!summary.stdout.is_empty(), "{args:?}");
            assert!(
                summary.stdout == checked.stdout,
                "{args:?}: the bytes differ"
            );
            let (n_summary, t_summary) = note_of(&summary);
            let (n_checked, t_checked) = note_of(&checked);
            assert_eq!(t_summary, t_checked, "{args:?}");
            let sent = summary.stdout.split(|&b| b == b'\n').count() - 1;
            if !w.contains(&"--format") {
                assert_eq!(n_checked, sent.to_string(), "{args:?}");
            }
            // A window's count is an estimate, and says so; the whole file's
            // (also a window that holds all of it) is the statistics'.
            let windowed = w.contains(&"--start-offset") || w.contains(&"--duration");
            if n_summary.starts_with("about ") {
                assert!(windowed, "{args:?}: {n_summary}");
            } else {
                assert_eq!(n_summary, n_checked, "{args:?}");
            }
            if w.contains(&"--start-offset") {
                assert!(n_summary.starts_with("about "), "{args:?}: {n_summary}");
            }
        }
    }
    // A window across the 10 s file's chunk boundary plays exactly the
    // window, as the library reads it.
    let out = ok(&[
        "replay",
        ten_seconds().to_str().unwrap(),
        "--max-rate",
        "--start-offset",
        "4.5",
        "--duration",
        "4",
    ]);
    let want: Vec<_> = in_replay_order(ten_seconds(), not_truth)
        .into_iter()
        .filter(|m| (4_500_000_000..8_500_000_000).contains(&m.log_time_ns))
        .collect();
    let got = lines(&out);
    assert!(want.len() > 100);
    assert_eq!(got.len(), want.len());
    for (j, m) in got.iter().zip(&want) {
        check_json(j, m);
    }
}

#[test]
fn a_damaged_chunk_ends_the_replay_after_what_came_before() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("40s.mcap");
    common::crackrig(&[
        "simulate",
        "fixtures/tiny-gfc.toml",
        "-o",
        path.to_str().unwrap(),
        "--set",
        "speed.duration_s=40",
        "--set",
        "daq.sample_rate_hz=10000",
    ])
    .succeeded("simulate a 40 s recording");
    let data = std::fs::read(&path).unwrap();
    let chunks = framing::records_of(&data, op::CHUNK);
    assert!(chunks.len() >= 6, "{chunks:?}");
    let intact = ok(&["replay", path.to_str().unwrap(), "--max-rate", "-q"]).stdout;
    // Messages of the chunks before chunk k, by the library.
    let rec = Recording::open(&path).unwrap();
    let spans = rec.chunk_spans().unwrap();
    let before = |k: usize| -> usize {
        spans[..k]
            .iter()
            .map(|s| {
                rec.chunk_messages(s)
                    .unwrap()
                    .map(Result::unwrap)
                    .filter(|m| not_truth(&m.topic))
                    .count()
            })
            .sum()
    };
    let k = 4;
    let Record {
        start: s, end: e, ..
    } = chunks[k];
    let mut bad = data.clone();
    bad[(s + e) / 2] ^= 0x55;
    let bad_path = dir.path().join("bad.mcap");
    std::fs::write(&bad_path, &bad).unwrap();
    let bad_s = bad_path.to_str().unwrap();
    let out = run(&["replay", bad_s, "--max-rate", "-q"]);
    let err = out.stderr;
    assert_eq!(out.status.code(), Some(DAMAGED), "{err}");
    assert!(err.contains(&format!("chunk at byte {s}")), "{err}");
    // The start of the intact replay, none of the damaged chunk: the reorder
    // heap holds back at most about one chunk's span of log time (the lag
    // bound from the chunk indexes), so all of chunks 0..k-2 was sent.
    let sent = out.stdout.split(|&b| b == b'\n').count() - 1;
    assert!(intact.starts_with(&out.stdout), "not the intact start");
    assert!(
        sent >= before(k - 2) && sent <= before(k),
        "{sent} sent; {} before chunk {}, {} before chunk {k}",
        before(k - 2),
        k - 2,
        before(k)
    );
    // With --check, nothing.
    let out = run(&["replay", bad_s, "--max-rate", "-q", "--check"]);
    assert_eq!(out.status.code(), Some(DAMAGED));
    assert!(
        out.stdout.is_empty(),
        "--check sent data from a damaged file"
    );
}
