//! Replay to stdout: NDJSON and CSV carry exactly the file's messages and
//! values, truth is withheld unless asked for, topic patterns select, the
//! window cuts, the pacing keeps time, and a closed pipe or Ctrl-C ends
//! the replay cleanly.

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader, Read};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use crackrig::record::{Decoded, Recording};

use super::{
    FIXTURE, check_json, crackrig, fails, fails_with, in_replay_order, lines, not_truth, ok,
};
use crate::common::{CRACKRIG, Run, ten_seconds};

#[test]
fn ndjson_carries_exactly_the_messages_and_values_of_the_file() {
    let out = ok(&["replay", FIXTURE, "--max-rate", "--include-truth"]);
    let got = lines(&out);
    let want = in_replay_order(Path::new(FIXTURE), |_| true);
    assert_eq!(want.len(), 623);
    assert_eq!(got.len(), want.len());
    for (j, m) in got.iter().zip(&want) {
        check_json(j, m);
    }
    let report = out.stderr;
    assert!(report.contains("623 messages"), "{report}");
    assert!(!report.contains("not sent"), "{report}");
}

#[test]
fn truth_is_withheld_by_default_and_topic_patterns_select() {
    let rec = Recording::open(Path::new(FIXTURE)).unwrap();
    let file_counts: BTreeMap<String, u64> = rec
        .channels()
        .into_iter()
        .map(|c| (c.topic, c.message_count))
        .collect();
    let counts = |out: &Run| {
        let mut c = BTreeMap::new();
        for j in lines(out) {
            *c.entry(j["topic"].as_str().unwrap().to_string())
                .or_insert(0u64) += 1;
        }
        c
    };

    let out = ok(&["replay", FIXTURE, "--max-rate"]);
    let want: BTreeMap<String, u64> = file_counts
        .iter()
        .filter(|(t, _)| not_truth(t))
        .map(|(t, n)| (t.clone(), *n))
        .collect();
    assert_eq!(counts(&out), want);
    let report = out.stderr;
    assert!(
        report.contains(
            "not sent: /truth/state, /truth/crack (ground truth; --include-truth sends it)"
        ),
        "{report}"
    );
    for (topic, n) in &want {
        assert!(
            report
                .lines()
                .any(|l| l.split_whitespace().collect::<Vec<_>>()[..2]
                    == [topic.as_str(), &n.to_string()]),
            "{topic} {n} in {report}"
        );
    }

    let out = ok(&[
        "replay",
        FIXTURE,
        "--max-rate",
        "--topics",
        "/rig/*",
        "--exclude-topics",
        "/rig/keyphasor",
    ]);
    let c = counts(&out);
    assert_eq!(
        c.keys().collect::<Vec<_>>(),
        ["/rig/probes", "/rig/revolution"]
    );
    assert_eq!(c["/rig/revolution"], file_counts["/rig/revolution"]);

    let out = ok(&["replay", FIXTURE, "--max-rate", "--topics", "re:^/rig/rev"]);
    assert_eq!(counts(&out).keys().collect::<Vec<_>>(), ["/rig/revolution"]);

    let out = ok(&[
        "replay",
        FIXTURE,
        "--max-rate",
        "--topics",
        "/truth/crack",
        "--include-truth",
    ]);
    assert_eq!(counts(&out)["/truth/crack"], 1);

    let err = fails(&["replay", FIXTURE, "--topics", "/truth/*"]);
    assert!(
        err.contains(
            "only ground truth (/truth/state, /truth/crack) is selected; --include-truth sends it"
        ),
        "{err}"
    );
    let err = fails(&["replay", FIXTURE, "--topics", "/rig/prob"]);
    assert!(
        err.contains("--topics = \"/rig/prob\": matches no topic of"),
        "{err}"
    );
    assert!(err.contains("/rig/probes, /rig/keyphasor"), "{err}");
}

#[test]
fn csv_has_one_row_per_probe_sample_with_the_stored_volts() {
    let out = ok(&["replay", FIXTURE, "--max-rate", "--format", "csv"]);
    let text = String::from_utf8(out.stdout).unwrap();
    let mut rows = text.lines();
    assert_eq!(rows.next(), Some("time_s,probe_a_v,probe_b_v,probe_c_v"));
    let rows: Vec<Vec<f64>> = rows
        .map(|r| r.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    let blocks: Vec<_> = in_replay_order(Path::new(FIXTURE), |t| t == "/rig/probes")
        .iter()
        .map(|m| match m.decode().unwrap() {
            Decoded::Probes(b) => b,
            other => panic!("{other:?}"),
        })
        .collect();
    let samples: usize = blocks.iter().map(|b| b.probe_a.len()).sum();
    assert_eq!(samples, 4001);
    assert_eq!(rows.len(), samples);
    let mut k = 0;
    for b in &blocks {
        for i in 0..b.probe_a.len() {
            let r = &rows[k];
            let t = (b.first_sample + i as u64) as f64 / b.sample_rate_hz;
            assert_eq!(r[0], t, "row {k}");
            assert_eq!(
                [r[1] as f32, r[2] as f32, r[3] as f32],
                [b.probe_a[i], b.probe_b[i], b.probe_c[i]],
                "row {k}"
            );
            k += 1;
        }
    }
    let err = fails(&[
        "replay",
        FIXTURE,
        "--format",
        "csv",
        "--to",
        "udp://127.0.0.1:9",
    ]);
    assert!(
        err.contains("--format csv: applies to --to stdout only"),
        "{err}"
    );
}

#[test]
fn a_closed_pipe_ends_quietly_with_status_0_and_loops_repeat() {
    let mut child = crackrig()
        .args(["replay", FIXTURE, "--max-rate", "--loop"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdout = BufReader::new(child.stdout.take().unwrap());
    // Three passes of 221 messages, then `| head` closes the pipe.
    let mut got = Vec::new();
    for _ in 0..3 * 221 {
        let mut line = String::new();
        stdout.read_line(&mut line).unwrap();
        let v: serde_json::Value = serde_json::from_str(&line).unwrap();
        got.push((
            v["topic"].as_str().unwrap().to_string(),
            v["log_time_ns"].as_u64().unwrap(),
        ));
    }
    drop(stdout);
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success(), "{:?}", out.status);
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(!err.contains("error") && !err.contains("replayed"), "{err}");
    assert_eq!(got[..221], got[221..442]);
    assert_eq!(got[..221], got[442..]);
    // In log-time order, from the first pulse to the last block, which is
    // logged at its last sample, t = 2 s.
    assert!(got[..221].windows(2).all(|w| w[0].1 <= w[1].1));
    assert_eq!(got[0].0, "/rig/keyphasor");
    assert_eq!(got[220], ("/rig/probes".to_string(), 2_000_000_000));

    // The same through a real shell pipe, `| head -1`.
    let out = Command::new("bash")
        .args([
            "-o",
            "pipefail",
            "-c",
            &format!("{} replay {FIXTURE} --max-rate --loop | head -1", CRACKRIG),
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(String::from_utf8(out.stdout).unwrap().lines().count(), 1);
}

#[test]
fn start_offset_and_duration_cut_the_window() {
    let out = ok(&[
        "replay",
        FIXTURE,
        "--max-rate",
        "--start-offset",
        "0.5",
        "--duration",
        "1",
    ]);
    let got = lines(&out);
    let want: Vec<_> = in_replay_order(Path::new(FIXTURE), not_truth)
        .into_iter()
        .filter(|m| (500_000_000..1_500_000_000).contains(&m.log_time_ns))
        .collect();
    assert!(want.len() > 50);
    assert_eq!(got.len(), want.len());
    for (j, m) in got.iter().zip(&want) {
        check_json(j, m);
    }
    let err = fails(&["replay", FIXTURE, "--start-offset", "3"]);
    assert!(
        err.contains("--start-offset = 3 is out of range: must be between 0 and 2 s (the length of the recording)"),
        "{err}"
    );
    let err = fails(&["replay", FIXTURE, "--rate", "0"]);
    assert_eq!(
        err.trim(),
        "error: --rate = 0 is out of range: must be between 0.01 and 1000"
    );
    let err = fails(&["replay", FIXTURE, "--rate", "5000"]);
    assert!(err.contains("--rate = 5000 is out of range"), "{err}");
    let err = fails(&["replay", FIXTURE, "--duration=-1"]);
    assert!(err.contains("--duration = -1 is out of range"), "{err}");
    // --to is typed at the edge, so clap refuses an unknown target as a
    // usage error (status 2), as it does every value not among the choices.
    let err = fails_with(
        crate::common::USAGE,
        &["replay", FIXTURE, "--to", "tcp://127.0.0.1:1"],
    );
    assert!(
        err.contains("--to = \"tcp://127.0.0.1:1\" is not known"),
        "{err}"
    );
}

/// (worst, p99) lateness in ms from a report.
fn lateness_ms(report: &str) -> (f64, f64) {
    let line = report
        .lines()
        .find(|l| l.starts_with("lateness: worst"))
        .unwrap_or_else(|| panic!("no lateness in {report}"));
    let num = |key: &str| -> f64 {
        let rest = &line[line.find(key).unwrap() + key.len()..];
        rest.split_whitespace().next().unwrap().parse().unwrap()
    };
    (num("worst "), num("p99 "))
}

#[test]
fn ten_seconds_at_rate_10_take_about_one_second_with_small_lateness() {
    let path = ten_seconds();
    let t0 = Instant::now();
    let out = ok(&["replay", path.to_str().unwrap(), "--rate", "10"]);
    let wall = t0.elapsed().as_secs_f64();
    let report = out.stderr.clone();
    let want = in_replay_order(path, not_truth);
    assert_eq!(lines(&out).len(), want.len());
    let (worst, p99) = lateness_ms(&report);
    eprintln!(
        "10 s at --rate 10: {wall:.3} s wall (process included); lateness worst {worst} ms, p99 {p99} ms"
    );
    assert!((0.8..2.5).contains(&wall), "{wall} s\n{report}");
    assert!(p99 < 20.0 && worst < 100.0, "{report}");
    // The last message is due 1 s in: a drifting schedule would end later.
    let inner: f64 = report
        .lines()
        .find(|l| l.starts_with("replayed "))
        .and_then(|l| l.rsplit(" in ").next())
        .and_then(|r| r.split(' ').next())
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("{report}"));
    assert!((1.0..1.2).contains(&inner), "{inner}\n{report}");
}

#[test]
fn ctrl_c_stops_with_a_report_and_status_130() {
    let mut child = crackrig()
        .args(["replay", FIXTURE, "--rate", "0.1"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stderr = BufReader::new(child.stderr.take().unwrap());
    let mut first = String::new();
    stderr.read_line(&mut first).unwrap();
    assert!(first.starts_with("replaying"), "{first}");
    std::thread::sleep(Duration::from_millis(300));
    let kill = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let mut rest = String::new();
    stderr.read_to_string(&mut rest).unwrap();
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(130), "{rest}");
    assert!(
        rest.starts_with("interrupted (Ctrl-C) after replaying"),
        "{rest}"
    );
    assert!(rest.contains("lateness: worst"), "{rest}");
}
