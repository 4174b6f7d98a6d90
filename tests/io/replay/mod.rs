//! `crackrig replay` as a pipeline under test sees it: the built binary run
//! on the fixture recording (and on a 10 s recording simulated once per
//! test run), its stdout, UDP datagrams and Foxglove WebSocket frames
//! compared with what the file holds, its pacing timed, and bad input
//! refused with clear messages.

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader, Read};
use std::net::UdpSocket;
use std::path::Path;
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

mod common;

use common::{DAMAGED, FAILURE, ten_seconds};
use crackrig::record::{Decoded, RecordMessage, Recording, SCHEMA_PROBES};
use prost::Message as _;

const FIXTURE: &str = "fixtures/tiny-gfc.mcap";

fn crackrig() -> Command {
    Command::new(env!("CARGO_BIN_EXE_crackrig"))
}

fn run(args: &[&str]) -> Output {
    crackrig().args(args).output().unwrap()
}

fn ok(args: &[&str]) -> Output {
    let out = run(args);
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// Fails with bad input (status 1).
fn fails(args: &[&str]) -> String {
    fails_with(FAILURE, args)
}

/// Fails with exit status `code` and one `error: ` line.
fn fails_with(code: i32, args: &[&str]) -> String {
    let run = common::crackrig(args);
    let err = run.failed_with(code, &format!("{args:?}"));
    assert!(err.starts_with("error: "), "{err}");
    err.to_string()
}

/// Every message of a recording in the order replay plays them: log time,
/// then file order.
fn in_replay_order(path: &Path, keep: impl Fn(&str) -> bool) -> Vec<RecordMessage> {
    let rec = Recording::open(path).unwrap();
    let mut all: Vec<RecordMessage> = rec
        .messages()
        .map(Result::unwrap)
        .filter(|m| keep(&m.topic))
        .collect();
    all.sort_by_key(|m| m.log_time_ns);
    all
}

fn not_truth(topic: &str) -> bool {
    !topic.starts_with("/truth/")
}

fn lines(out: &Output) -> Vec<serde_json::Value> {
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{e}: {l}")))
        .collect()
}

fn f32s(v: &serde_json::Value) -> Vec<f32> {
    serde_json::from_value(v.clone()).unwrap()
}

/// Checks the decoded JSON of one message against the message itself.
fn check_json(json: &serde_json::Value, m: &RecordMessage) {
    assert_eq!(json["topic"], m.topic.as_str());
    assert_eq!(json["log_time_ns"].as_u64(), Some(m.log_time_ns));
    let j = &json["message"];
    let f = |k: &str| j[k].as_f64().unwrap_or_else(|| panic!("{k} in {j}"));
    match m.decode().unwrap() {
        Decoded::Probes(b) => {
            assert_eq!(j["first_sample"].as_u64(), Some(b.first_sample));
            assert_eq!(f("sample_rate_hz"), b.sample_rate_hz);
            assert_eq!(f32s(&j["probe_a"]), b.probe_a);
            assert_eq!(f32s(&j["probe_b"]), b.probe_b);
            assert_eq!(f32s(&j["probe_c"]), b.probe_c);
            assert_eq!(
                j["clipped_samples"].as_u64(),
                Some(b.clipped_samples.into())
            );
        }
        Decoded::Keyphasor(k) => {
            assert_eq!(j["revolution"].as_u64(), Some(k.revolution));
            assert_eq!(f("time_s"), k.time_s);
        }
        Decoded::Revolution(r) => {
            assert_eq!(j["revolution"].as_u64(), Some(r.revolution));
            assert_eq!(f("speed_hz"), r.speed_hz);
            assert_eq!(f("tilt_2x_rad"), r.tilt_2x_rad);
            assert_eq!(f("tilt_2x_phase_deg"), r.tilt_2x_phase_deg);
            assert_eq!(f("tilt_xi_mean_rad"), r.tilt_xi_mean_rad);
        }
        Decoded::TruthState(s) => {
            assert_eq!(f("angle_rad"), s.angle_rad);
            assert_eq!(f("tilt_xi_rad"), s.tilt_xi_rad);
            assert_eq!(j["stable"].as_bool(), Some(s.stable));
        }
        Decoded::TruthCrack(c) => {
            assert_eq!(j["model"], c.model.as_str());
            assert_eq!(f("depth_pct"), c.depth_pct);
            assert_eq!(f("resonance_2x_hz"), c.resonance_2x_hz);
        }
        Decoded::Other => panic!("unknown schema {}", m.schema_name),
    }
}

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
    let report = String::from_utf8(out.stderr).unwrap();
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
    let counts = |out: &Output| {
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
    let report = String::from_utf8(out.stderr).unwrap();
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
            &format!(
                "{} replay {FIXTURE} --max-rate --loop | head -1",
                env!("CARGO_BIN_EXE_crackrig")
            ),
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
    let err = fails(&["replay", FIXTURE, "--to", "tcp://127.0.0.1:1"]);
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
    let report = String::from_utf8(out.stderr.clone()).unwrap();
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

/// Byte offsets of the chunk records of an MCAP file.
fn chunk_offsets(data: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut pos = 8;
    while pos + 9 <= data.len() {
        let op = data[pos];
        let len = u64::from_le_bytes(data[pos + 1..pos + 9].try_into().unwrap()) as usize;
        if op == 0x0f {
            break;
        }
        if op == 0x06 {
            out.push((pos, pos + 9 + len));
        }
        pos += 9 + len;
    }
    out
}

#[test]
fn incomplete_files_are_refused_unless_allowed_and_corrupt_ones_fail_clearly() {
    let dir = tempfile::tempdir().unwrap();
    let data = std::fs::read(ten_seconds()).unwrap();
    let chunks = chunk_offsets(&data);
    assert!(chunks.len() >= 2, "{chunks:?}");
    let (last_start, last_end) = *chunks.last().unwrap();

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
    let note = String::from_utf8(out.stderr.clone()).unwrap();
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
    let (s, e) = chunks[1];
    bad[(s + e) / 2] ^= 0x55;
    let bad_path = dir.path().join("bad.mcap");
    std::fs::write(&bad_path, &bad).unwrap();
    for check in [true, false] {
        let mut args = vec!["replay", bad_path.to_str().unwrap(), "--max-rate"];
        if check {
            args.push("--check");
        }
        let out = run(&args);
        let err = String::from_utf8(out.stderr).unwrap();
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
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!err.contains("panicked"), "cut at {cut_at}: {err}");
        assert!(
            out.status.code() == Some(0) || err.contains("error: "),
            "cut at {cut_at}: {err}"
        );
    }
}

/// Decodes one datagram by the layout documented in README.md.
struct Datagram {
    channel: u16,
    sequence: u32,
    log_time_ns: u64,
    topic: String,
    schema: String,
    payload: Vec<u8>,
}

fn parse_datagram(d: &[u8]) -> Datagram {
    assert_eq!(&d[0..4], b"CRKR");
    assert_eq!(u16::from_le_bytes([d[4], d[5]]), 1, "version");
    let tl = u16::from_le_bytes([d[6], d[7]]) as usize;
    let sl = u16::from_le_bytes([d[8], d[9]]) as usize;
    Datagram {
        channel: u16::from_le_bytes([d[10], d[11]]),
        sequence: u32::from_le_bytes(d[12..16].try_into().unwrap()),
        log_time_ns: u64::from_le_bytes(d[16..24].try_into().unwrap()),
        topic: String::from_utf8(d[24..24 + tl].to_vec()).unwrap(),
        schema: String::from_utf8(d[24 + tl..24 + tl + sl].to_vec()).unwrap(),
        payload: d[24 + tl + sl..].to_vec(),
    }
}

#[test]
fn udp_on_loopback_receives_every_datagram_of_a_short_replay() {
    let rx = UdpSocket::bind("127.0.0.1:0").unwrap();
    rx.set_read_timeout(Some(Duration::from_millis(200)))
        .unwrap();
    let to = format!("udp://{}", rx.local_addr().unwrap());
    let child = crackrig()
        .args(["replay", FIXTURE, "--rate", "4", "--to", &to])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut got = Vec::new();
    let mut buf = vec![0u8; 65_536];
    let finished = wait_while_receiving(child, || {
        while let Ok(n) = rx.recv(&mut buf) {
            got.push(parse_datagram(&buf[..n]));
        }
    });
    let report = String::from_utf8(finished.stderr).unwrap();
    assert!(finished.status.success(), "{report}");
    let want = in_replay_order(Path::new(FIXTURE), not_truth);
    let ids: BTreeMap<String, u16> = Recording::open(Path::new(FIXTURE))
        .unwrap()
        .channels()
        .into_iter()
        .map(|c| (c.topic, c.id))
        .collect();
    assert_eq!(got.len(), want.len(), "{report}");
    for (k, (d, m)) in got.iter().zip(&want).enumerate() {
        assert_eq!(d.sequence, k as u32);
        assert_eq!(d.topic, m.topic);
        assert_eq!(d.channel, ids[&m.topic]);
        assert_eq!(d.schema, m.schema_name);
        assert_eq!(d.log_time_ns, m.log_time_ns);
        assert_eq!(d.payload, m.data);
    }
    let block = got.iter().find(|d| d.schema == SCHEMA_PROBES).unwrap();
    let b = crackrig::record::ProbeBlock::decode(block.payload.as_slice()).unwrap();
    assert_eq!(b.probe_a.len(), 500);
    assert!(
        report.contains(&format!("{to}: 221 datagrams sent")),
        "{report}"
    );
    assert!(report.contains("0 dropped"), "{report}");
}

/// Runs `receive` until the child exits (and once more after), then
/// returns its output.
fn wait_while_receiving(mut child: Child, mut receive: impl FnMut()) -> Output {
    let deadline = Instant::now() + Duration::from_secs(20);
    loop {
        receive();
        if child.try_wait().unwrap().is_some() {
            receive();
            return child.wait_with_output().unwrap();
        }
        assert!(Instant::now() < deadline, "replay did not end");
    }
}

/// The ten-line receiver of README.md, run as it is printed there.
#[test]
fn the_python_receiver_in_the_readme_works() {
    let readme = std::fs::read_to_string("README.md").unwrap();
    let start = readme
        .find("```python\nimport socket, struct, sys")
        .expect("the UDP receiver in README.md");
    let code = &readme[start + "```python\n".len()..];
    let code = &code[..code.find("```").unwrap()];
    assert!(code.lines().count() <= 10, "{code}");
    let dir = tempfile::tempdir().unwrap();
    let script = dir.path().join("receiver.py");
    std::fs::write(&script, code).unwrap();
    let port = UdpSocket::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let mut py = Command::new("python3")
        .arg(&script)
        .arg(port.to_string())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut out = BufReader::new(py.stdout.take().unwrap());
    let mut first = String::new();
    out.read_line(&mut first).unwrap();
    assert_eq!(first.trim(), format!("listening on udp://127.0.0.1:{port}"));
    ok(&[
        "replay",
        FIXTURE,
        "--rate",
        "8",
        "--to",
        &format!("udp://127.0.0.1:{port}"),
    ]);
    std::thread::sleep(Duration::from_millis(500));
    py.kill().unwrap();
    let _ = py.wait();
    let mut text = String::new();
    out.read_to_string(&mut text).unwrap();
    let rows: Vec<Vec<&str>> = text.lines().map(|l| l.split(' ').collect()).collect();
    let want = in_replay_order(Path::new(FIXTURE), not_truth);
    assert_eq!(rows.len(), want.len(), "{text}");
    for (k, (r, m)) in rows.iter().zip(&want).enumerate() {
        assert_eq!(r[0], k.to_string());
        assert_eq!(r[1], format!("{:.6}", m.log_time_ns as f64 * 1e-9));
        assert_eq!(r[2], m.topic);
        assert_eq!(r[3], m.schema_name);
        assert_eq!(r[4], m.data.len().to_string());
    }
}

#[test]
fn websocket_client_subscribes_to_probes_and_receives_probe_blocks() {
    use tungstenite::client::IntoClientRequest as _;
    use tungstenite::{Message, stream::MaybeTlsStream};

    let mut child = crackrig()
        .args([
            "replay",
            FIXTURE,
            "--rate",
            "10",
            "--to",
            "ws://127.0.0.1:0",
            "--wait-for-subscriber",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stderr = BufReader::new(child.stderr.take().unwrap());
    let mut first = String::new();
    stderr.read_line(&mut first).unwrap();
    let url = first
        .split_whitespace()
        .find(|w| w.starts_with("ws://"))
        .unwrap_or_else(|| panic!("{first}"))
        .to_string();
    let err_thread = std::thread::spawn(move || {
        let mut rest = String::new();
        stderr.read_to_string(&mut rest).unwrap();
        rest
    });

    // Without the subprotocol: refused at the handshake.
    match tungstenite::connect(url.as_str()) {
        Err(tungstenite::Error::Http(resp)) => assert_eq!(resp.status(), 400),
        other => panic!(
            "expected HTTP 400, got {:?}",
            other.map(|(_, r)| r.status())
        ),
    }

    let mut req = url.as_str().into_client_request().unwrap();
    req.headers_mut()
        .insert("Sec-WebSocket-Protocol", "foxglove.sdk.v1".parse().unwrap());
    let (mut ws, resp) = tungstenite::connect(req).unwrap();
    assert_eq!(resp.headers()["sec-websocket-protocol"], "foxglove.sdk.v1");
    if let MaybeTlsStream::Plain(s) = ws.get_mut() {
        s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    }
    let text = |ws: &mut tungstenite::WebSocket<_>| -> serde_json::Value {
        match ws.read().unwrap() {
            Message::Text(t) => serde_json::from_str(t.as_str()).unwrap(),
            other => panic!("{other:?}"),
        }
    };
    let info = text(&mut ws);
    assert_eq!(info["op"], "serverInfo");
    let adv = text(&mut ws);
    assert_eq!(adv["op"], "advertise");
    let chans = adv["channels"].as_array().unwrap();
    let topics: Vec<&str> = chans.iter().map(|c| c["topic"].as_str().unwrap()).collect();
    assert_eq!(
        topics,
        ["/rig/probes", "/rig/keyphasor", "/rig/revolution"],
        "no truth"
    );
    let probes = chans.iter().find(|c| c["topic"] == "/rig/probes").unwrap();
    assert_eq!(probes["schemaName"], SCHEMA_PROBES);
    assert_eq!(probes["encoding"], "protobuf");
    assert_eq!(probes["schemaEncoding"], "protobuf");
    use base64::Engine as _;
    let fds = base64::engine::general_purpose::STANDARD
        .decode(probes["schema"].as_str().unwrap())
        .unwrap();
    let pool = prost_reflect::DescriptorPool::decode(fds.as_slice()).unwrap();
    assert!(pool.get_message_by_name(SCHEMA_PROBES).is_some());

    let channel_id = probes["id"].as_u64().unwrap();
    ws.send(Message::text(
        serde_json::json!({"op": "subscribe", "subscriptions": [{"id": 42, "channelId": channel_id}]})
            .to_string(),
    ))
    .unwrap();
    let mut blocks = Vec::new();
    loop {
        match ws.read() {
            Ok(Message::Binary(b)) => {
                assert_eq!(b[0], 1, "message data opcode");
                assert_eq!(u32::from_le_bytes(b[1..5].try_into().unwrap()), 42);
                let t = u64::from_le_bytes(b[5..13].try_into().unwrap());
                let block = crackrig::record::ProbeBlock::decode(&b[13..]).unwrap();
                blocks.push((t, block));
            }
            Ok(Message::Close(_)) => {}
            Ok(other) => panic!("{other:?}"),
            Err(tungstenite::Error::ConnectionClosed) => break,
            Err(e) => panic!("{e}"),
        }
    }
    let want = in_replay_order(Path::new(FIXTURE), |t| t == "/rig/probes");
    assert_eq!(blocks.len(), want.len());
    for ((t, b), m) in blocks.iter().zip(&want) {
        assert_eq!(*t, m.log_time_ns);
        assert_eq!(b.encode_to_vec(), m.data);
    }
    let status = child.wait().unwrap();
    let report = err_thread.join().unwrap();
    assert!(status.success(), "{report}");
    assert!(
        report.contains(&format!(
            "(foxglove.sdk.v1): {} messages queued, 0 dropped",
            want.len()
        )),
        "{report}"
    );
}

#[test]
fn a_websocket_replay_without_clients_plays_on_schedule_and_ends() {
    // 2 s of data at --rate 10 is 0.2 s of playing; without
    // --wait-for-subscriber nothing may hold it back for a client. The bound
    // is generous (a loaded CI machine), the failure it catches is a replay
    // that never ends.
    let mut child = crackrig()
        .args([
            "replay",
            FIXTURE,
            "--rate",
            "10",
            "--to",
            "ws://127.0.0.1:0",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(15);
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if std::time::Instant::now() > deadline {
            let _ = child.kill();
            panic!("a websocket replay with no client did not end within 15 s");
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    };
    let mut err = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    assert!(status.success(), "{err}");
    assert!(
        err.contains("0 clients") || err.contains("no client"),
        "{err}"
    );
}

/// The note line's "log time A to B s" and its message count ("N messages",
/// or "about N messages" for an estimate).
fn note_of(out: &Output) -> (String, String) {
    let err = String::from_utf8_lossy(&out.stderr);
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
    let chunks = chunk_offsets(&data);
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
    let (s, e) = chunks[k];
    let mut bad = data.clone();
    bad[(s + e) / 2] ^= 0x55;
    let bad_path = dir.path().join("bad.mcap");
    std::fs::write(&bad_path, &bad).unwrap();
    let bad_s = bad_path.to_str().unwrap();
    let out = run(&["replay", bad_s, "--max-rate", "-q"]);
    let err = String::from_utf8(out.stderr).unwrap();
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
