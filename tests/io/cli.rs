//! The command lines of `crackrig` and `crackdiag` as users and later tools
//! call them: the JSON contract of `model`, the CSV columns of `map`,
//! `campbell` and `locus`, clear errors that state each cause once, the
//! exit statuses of README.md ("Exit status"), the overwrite policy of
//! every command that writes files ("Output files"), and a quiet end when
//! the reader of stdout has gone (`| head`).

use crate::common;

use std::path::{Path, PathBuf};

use crate::common::{
    CRACKDIAG, CRACKRIG, DAMAGED, FAILURE, Run, USAGE, crackdiag, crackrig,
    quiet_when_stdout_closed, with_closed_stdout,
};

const FIXTURE: &str = "fixtures/tiny-gfc.mcap";

fn ok(args: &[&str]) -> String {
    crackrig(args).succeeded(&format!("crackrig {args:?}"))
}

fn fails(args: &[&str]) -> String {
    crackrig(args)
        .failed_with(FAILURE, &format!("crackrig {args:?}"))
        .to_string()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn model_json_has_the_contract_fields() {
    let text = ok(&[
        "model",
        "--crack",
        "gfc",
        "--depth-pct",
        "40",
        "--location-mm",
        "6.35",
        "--speed-hz",
        "53.9",
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let res = v["resonance_2x_hz"].as_f64().unwrap();
    assert!((res - 53.988).abs() < 0.01, "{res}");
    assert!(v["peak_2x_rad"].as_f64().unwrap() > 1e-3);
    assert!((v["peak_2x_speed_hz"].as_f64().unwrap() - res).abs() < 0.01);
    let f: Vec<f64> = v["natural_frequencies_at_rest_hz"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert!(f.windows(2).all(|w| w[0] <= w[1]) && f.len() == 4);
    let c = v["compliance"].as_array().unwrap();
    assert_eq!(c.len(), 4);
    assert!(c.iter().all(|row| row.as_array().unwrap().len() == 4));
    let s = &v;
    for key in [
        "tilt_2x_rad",
        "tilt_static_rad",
        "forward_hz",
        "backward_hz",
    ] {
        assert!(s[key].as_f64().unwrap() > 0.0, "{key}");
    }
    assert_eq!(s["stable"], serde_json::Value::Bool(true));
}

#[test]
fn model_reads_a_rig_file_and_prints_text() {
    let text = ok(&["model", "--rig", "fixtures/rig-stiff-long.toml"]);
    assert!(
        text.contains("2X") && text.contains("natural frequencies"),
        "{text}"
    );
    let paper = ok(&["model", "--rig", "scenarios/rig-paper.toml", "--json"]);
    let v: serde_json::Value = serde_json::from_str(&paper).unwrap();
    assert!((v["resonance_2x_hz"].as_f64().unwrap() - 60.69).abs() < 0.005);
}

#[test]
fn bad_input_names_the_field_value_and_range() {
    // The edge names the flag the user typed, not the library's field.
    let e = fails(&["model", "--crack", "gfc", "--depth-pct", "75"]);
    assert!(e.contains("--depth-pct = 75") && e.contains("60"), "{e}");
    let e = fails(&["model", "--rig", "nonexistent.toml"]);
    assert!(e.contains("nonexistent.toml"), "{e}");
    let e = fails(&["map", "--crack", "gfc", "--depth-pct", "0:60"]);
    assert!(
        e.contains("--depth-pct") && e.contains("start:stop:step"),
        "{e}"
    );
}

#[test]
fn map_csv_has_the_documented_columns() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("map.csv");
    ok(&[
        "map",
        "--crack",
        "gfc",
        "--depth-pct",
        "0:60:20",
        "--location-pct",
        "0:100:50",
        "-o",
        csv.to_str().unwrap(),
    ]);
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next().unwrap(),
        "depth_pct,location_pct,location_mm,resonance_2x_hz,peak_2x_rad,peak_2x_speed_hz"
    );
    assert_eq!(lines.count(), 4 * 3);
    // Only the CSV is left: no temporary files.
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
}

#[test]
fn locus_points_lie_on_the_contour_and_unreachable_ones_say_so() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("locus.csv");
    let text = ok(&[
        "locus",
        "--crack",
        "gfc",
        "--resonance-hz",
        "58",
        "--depth-pct",
        "10:60:5",
        "-o",
        csv.to_str().unwrap(),
    ]);
    assert!(text.contains("unreachable"), "{text}");
    let body = std::fs::read_to_string(&csv).unwrap();
    let rows: Vec<Vec<f64>> = body
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    assert!(rows.len() >= 5);
    for r in &rows {
        let j = ok(&[
            "model",
            "--crack",
            "gfc",
            "--depth-pct",
            &r[0].to_string(),
            "--location-mm",
            &r[1].to_string(),
            "--json",
        ]);
        let v: serde_json::Value = serde_json::from_str(&j).unwrap();
        assert!((v["resonance_2x_hz"].as_f64().unwrap() - 58.0).abs() < 1e-6);
    }
    // Above the undamaged 2X resonance nothing can be reached.
    let e = fails(&["locus", "--crack", "gfc", "--resonance-hz", "73"]);
    assert!(e.contains("73") && e.contains("reachable"), "{e}");
}

#[test]
fn campbell_csv_and_summary() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("campbell.csv");
    let text = ok(&[
        "campbell",
        "--crack",
        "gfc",
        "--speeds-hz",
        "0:200:1",
        "-o",
        csv.to_str().unwrap(),
    ]);
    assert!(
        text.contains("53.988") && text.contains("unstable"),
        "{text}"
    );
    let body = std::fs::read_to_string(&csv).unwrap();
    assert!(
        body.starts_with("speed_hz,forward_1_hz,backward_1_hz,forward_2_hz,backward_2_hz,stable")
    );
    assert_eq!(body.lines().count(), 202);
}

// ---------------------------------------------------------------------------
// A closed stdout: every command that prints ends quietly with status 0, as
// `replay` does, and still writes the files it was asked for.

fn crackrig_quiet(args: &[&str]) -> Run {
    quiet_when_stdout_closed(CRACKRIG, args)
}

fn crackdiag_quiet(args: &[&str]) -> Run {
    quiet_when_stdout_closed(CRACKDIAG, args)
}

#[test]
fn closed_stdout_model() {
    crackrig_quiet(&["model", "--crack", "gfc", "--speed-hz", "50"]);
    crackrig_quiet(&["model", "--crack", "gfc", "--json"]);
}

#[test]
fn closed_stdout_campbell() {
    crackrig_quiet(&["campbell", "--crack", "gfc"]);
    let dir = tempfile::tempdir().unwrap();
    let plot = dir.path().join("campbell.svg");
    crackrig_quiet(&["campbell", "--speeds-hz", "0:100:10", "--plot", s(&plot)]);
    assert!(plot.is_file(), "the plot is written all the same");
}

#[test]
fn closed_stdout_map() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("map.csv");
    let grid = ["--depth-pct", "0:60:30", "--location-pct", "0:100:50"];
    crackrig_quiet(&[&["map", "--crack", "gfc"][..], &grid].concat());
    crackrig_quiet(&[&["map", "--crack", "notch", "-o", s(&csv)][..], &grid].concat());
    assert!(csv.is_file());
}

#[test]
fn closed_stdout_locus() {
    crackrig_quiet(&["locus", "--resonance-hz", "58", "--depth-pct", "10:60:5"]);
}

#[test]
fn closed_stdout_simulate() {
    let dir = tempfile::tempdir().unwrap();
    for (name, json) in [("text.mcap", false), ("json.mcap", true)] {
        let out = dir.path().join(name);
        let mut args = vec!["simulate", "fixtures/tiny-gfc.toml", "-o", s(&out)];
        if json {
            args.push("--json");
        }
        crackrig_quiet(&args);
        crackrig::record::Recording::open(&out).expect("a complete recording");
    }
}

#[test]
fn closed_stdout_sweep() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    crackrig_quiet(&["sweep", "fixtures/tiny-sweep.toml", "-o", s(&data)]);
    assert!(data.join("manifest.csv").is_file());
    crackrig_quiet(&["sweep", "--verify", s(&data)]);
    // A verdict is kept: a mismatch found is status 3 whoever reads stdout.
    let first = std::fs::read_dir(&data)
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.extension().is_some_and(|e| e == "mcap"))
        .unwrap();
    let mut bytes = std::fs::read(&first).unwrap();
    let mid = bytes.len() / 2;
    bytes[mid] ^= 0x40;
    std::fs::write(&first, &bytes).unwrap();
    let run = with_closed_stdout(CRACKRIG, &["sweep", "--verify", s(&data)]);
    run.failed_with(
        DAMAGED,
        "sweep --verify of a damaged dataset, stdout closed",
    );
}

#[test]
fn closed_stdout_info() {
    crackrig_quiet(&["info", FIXTURE]);
    crackrig_quiet(&["info", FIXTURE, "--json"]);
    // An incomplete file stays status 3.
    let dir = tempfile::tempdir().unwrap();
    let cut = cut_fixture(dir.path());
    let run = with_closed_stdout(CRACKRIG, &["info", s(&cut), "--json"]);
    run.failed_with(DAMAGED, "info --json of a cut file, stdout closed");
}

#[test]
fn closed_stdout_replay() {
    crackrig_quiet(&["replay", FIXTURE, "--max-rate"]);
    crackrig_quiet(&["replay", FIXTURE, "--max-rate", "--format", "csv"]);
}

#[test]
fn closed_stdout_diagnose() {
    crackdiag_quiet(&["diagnose", FIXTURE]);
    crackdiag_quiet(&["diagnose", FIXTURE, "--json"]);
}

#[test]
fn closed_stdout_score() {
    crackdiag_quiet(&["score", FIXTURE]);
    let dir = tempfile::tempdir().unwrap();
    let report = dir.path().join("report");
    crackdiag_quiet(&["score", FIXTURE, "-o", s(&report)]);
    assert!(report.join("report.md").is_file());
}

#[test]
fn closed_stdout_report() {
    let dir = tempfile::tempdir().unwrap();
    crackdiag_quiet(&["report", FIXTURE, "--plot-dir", s(dir.path())]);
    assert!(dir.path().join("bode.png").is_file());
}

// ---------------------------------------------------------------------------
// Each cause once.

#[test]
fn an_io_cause_is_stated_once() {
    let run = crackrig(&["simulate", "nonexist.toml"]);
    run.failed_with(FAILURE, "a missing scenario");
    assert_eq!(
        run.stderr,
        "error: nonexist.toml: No such file or directory (os error 2)\n"
    );
    let dir = tempfile::tempdir().unwrap();
    let run = crackrig(&["simulate", s(dir.path())]);
    run.failed_with(FAILURE, "a directory for a scenario");
    assert_eq!(
        run.stderr,
        format!("error: {}: Is a directory (os error 21)\n", s(dir.path()))
    );
    let run = crackdiag(&["diagnose", "nonexist.mcap"]);
    run.failed_with(FAILURE, "a missing recording");
    assert_eq!(
        run.stderr,
        "crackdiag: error: nonexist.mcap: No such file or directory (os error 2)\n"
    );
    let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let to = format!("ws://{}", taken.local_addr().unwrap());
    let run = crackrig(&["replay", FIXTURE, "--to", &to, "-q"]);
    run.failed_with(FAILURE, "a WebSocket port in use");
    assert_eq!(
        run.stderr,
        format!("error: --to {to}: Address already in use (os error 98)\n")
    );
}

// ---------------------------------------------------------------------------
// Exit statuses: 0 ok, 1 failure, 2 usage, 3 damaged or incomplete data.

/// A 10 s recording at 10 kHz (three chunks) cut to two thirds of its
/// bytes: a recording cut short with an intact prefix to analyse.
fn cut_fixture(dir: &Path) -> PathBuf {
    let whole = common::ten_seconds();
    let bytes = std::fs::read(whole).unwrap();
    let cut = dir.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 2 / 3]).unwrap();
    cut
}

#[test]
fn usage_errors_exit_2() {
    for args in [
        &["model", "--bogus"][..],
        &["simulate"],
        &["sweep", "-o", "somewhere"],
        &["replay", FIXTURE, "--loop-delay", "1"],
    ] {
        let run = crackrig(args);
        run.no_panic(&format!("{args:?}"));
        assert_eq!(run.code(), Some(USAGE), "{args:?}: {}", run.stderr);
        assert!(run.stderr.contains("Usage:"), "{args:?}: {}", run.stderr);
    }
    for args in [
        &["diagnose"][..],
        &["diagnose", FIXTURE, "--method", "guess"],
        &["report", FIXTURE],
    ] {
        let run = crackdiag(args);
        assert_eq!(run.code(), Some(USAGE), "{args:?}: {}", run.stderr);
    }
    // Names are typed at the edge, so both tools refuse a bad one alike:
    // the flag, the value and the choices.
    for (run, flag, choices) in [
        (
            crackrig(&["model", "--crack", "crack"]),
            "--crack",
            "none, notch, gfc",
        ),
        (
            crackrig(&["model", "--crack", "gfc", "--c45", "half"]),
            "--c45",
            "full, table",
        ),
        (
            crackdiag(&["diagnose", FIXTURE, "--c45", "half"]),
            "--c45",
            "full, table",
        ),
    ] {
        assert_eq!(run.code(), Some(USAGE), "{}", run.stderr);
        assert!(
            run.stderr.contains(flag)
                && run
                    .stderr
                    .contains(&format!("[possible values: {choices}]")),
            "{}",
            run.stderr
        );
    }
}

#[test]
fn bad_input_exits_1() {
    fails(&["model", "--crack", "gfc", "--depth-pct", "75"]);
    fails(&["info", "fixtures/tiny-gfc.toml"]);
    let run = crackdiag(&["diagnose", "fixtures/tiny-gfc.toml"]);
    let msg = run.failed_with(FAILURE, "diagnose of a TOML file");
    assert!(msg.contains("not an MCAP file"), "{msg}");
    let run = crackdiag(&["diagnose", FIXTURE, "--false-alarm-rate", "0.9"]);
    run.failed_with(FAILURE, "a false-alarm rate out of range");
}

#[test]
fn damaged_or_incomplete_data_exits_3() {
    let dir = tempfile::tempdir().unwrap();
    let cut = cut_fixture(dir.path());
    let run = crackrig(&["info", s(&cut)]);
    let msg = run.failed_with(DAMAGED, "info of a cut file");
    assert!(msg.contains("intact prefix"), "{msg}");
    assert!(run.stdout_text().contains("INCOMPLETE"), "described first");
    crackrig(&["replay", s(&cut), "--max-rate"]).failed_with(DAMAGED, "replay of a cut file");
    let run = crackdiag(&["diagnose", s(&cut)]);
    let msg = run.failed_with(DAMAGED, "diagnose of a cut file");
    assert!(
        msg.contains("truncated at byte")
            && msg.ends_with("; --allow-incomplete analyses its intact prefix\n"),
        "{msg}"
    );
    let plots = dir.path().join("plots");
    let run = crackdiag(&["report", s(&cut), "--plot-dir", s(&plots)]);
    run.failed_with(DAMAGED, "report of a cut file");
    assert!(!plots.exists(), "a refused report creates nothing");
    // Asked to analyse the prefix, it does, and says so.
    let text = crackdiag(&["diagnose", s(&cut), "--allow-incomplete"])
        .succeeded("diagnose --allow-incomplete of a cut file");
    assert!(text.contains("incomplete"), "{text}");

    // A dataset that does not match its manifest.
    let data = dir.path().join("data");
    ok(&["sweep", "fixtures/tiny-sweep.toml", "-o", s(&data)]);
    ok(&["sweep", "--verify", s(&data)]);
    std::fs::write(data.join("stray.mcap"), b"").unwrap();
    let run = crackrig(&["sweep", "--verify", s(&data)]);
    let msg = run.failed_with(DAMAGED, "verify of a dataset with an unlisted file");
    assert!(
        msg.contains("does not match its manifest and card: 1 problem"),
        "{msg}"
    );
}

#[test]
fn help_lists_the_exit_statuses() {
    for (bin, args) in [
        (CRACKRIG, &["--help"][..]),
        (CRACKRIG, &["info", "--help"]),
        (CRACKRIG, &["sweep", "--help"]),
        (CRACKDIAG, &["--help"]),
        (CRACKDIAG, &["diagnose", "--help"]),
    ] {
        let text = common::run(bin, args).succeeded(&format!("{bin} {args:?}"));
        let table = &text[text.find("Exit status:").expect("an exit status table")..];
        for line in ["\n  0  ", "\n  1  ", "\n  2  ", "\n  3  ", "\n  130  "] {
            assert!(table.contains(line), "{args:?}: {line:?} in {table}");
        }
    }
}

// ---------------------------------------------------------------------------
// One overwrite policy: an existing output is refused unless --force, and a
// refused command writes nothing.

/// Runs `bin args` with the files `existing` already there: refused with
/// status 1, each named, none changed and none of `absent` written; then
/// with `--force`: done, and every one of both written anew.
fn refused_unless_forced(bin: &str, args: &[&str], existing: &[PathBuf], absent: &[PathBuf]) {
    for p in existing {
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(p, "precious").unwrap();
    }
    let what = format!("{bin} {args:?}");
    let run = common::run(bin, args);
    let msg = run.failed_with(FAILURE, &what);
    assert!(msg.contains("--force"), "{what}: {msg}");
    for p in existing {
        assert!(msg.contains(s(p)), "{what} names {}: {msg}", p.display());
        assert_eq!(std::fs::read_to_string(p).unwrap(), "precious", "{what}");
    }
    for p in absent {
        assert!(!p.exists(), "{what} wrote {} though refused", p.display());
    }
    let forced = [args, &["--force"]].concat();
    common::run(bin, &forced).succeeded(&format!("{what} --force"));
    for p in existing.iter().chain(absent) {
        let body = std::fs::read(p).unwrap();
        assert_ne!(body, b"precious", "{what} --force: {}", p.display());
    }
    for dir in existing.iter().chain(absent).filter_map(|p| p.parent()) {
        for entry in std::fs::read_dir(dir).unwrap() {
            let name = entry.unwrap().file_name();
            assert!(
                !name.to_string_lossy().contains(".partial-"),
                "{what}: {name:?} left"
            );
        }
    }
}

#[test]
fn crackrig_outputs_are_replaced_only_with_force() {
    let dir = tempfile::tempdir().unwrap();
    let p = |name: &str| dir.path().join(name);
    refused_unless_forced(
        CRACKRIG,
        &[
            "campbell",
            "--speeds-hz",
            "0:100:10",
            "-o",
            s(&p("c.csv")),
            "--plot",
            s(&p("c.png")),
        ],
        &[p("c.png")],
        &[p("c.csv")],
    );
    // The peak plot of map is an output too.
    refused_unless_forced(
        CRACKRIG,
        &[
            "map",
            "--crack",
            "gfc",
            "--depth-pct",
            "0:60:30",
            "--location-pct",
            "0:100:50",
            "-o",
            s(&p("m.csv")),
            "--plot",
            s(&p("m.svg")),
        ],
        &[p("m-peak.svg")],
        &[p("m.csv"), p("m.svg")],
    );
    refused_unless_forced(
        CRACKRIG,
        &[
            "locus",
            "--resonance-hz",
            "58",
            "--depth-pct",
            "30:60:10",
            "-o",
            s(&p("l.csv")),
            "--plot",
            s(&p("l.svg")),
        ],
        &[p("l.csv")],
        &[p("l.svg")],
    );
    refused_unless_forced(
        CRACKRIG,
        &[
            "simulate",
            "fixtures/tiny-gfc.toml",
            "-o",
            s(&p("run.mcap")),
        ],
        &[p("run.mcap")],
        &[],
    );
}

#[test]
fn crackdiag_outputs_are_replaced_only_with_force() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().join("diagnose");
    refused_unless_forced(
        CRACKDIAG,
        &["diagnose", FIXTURE, "--plot-dir", s(&d)],
        &[d.join("orbit.png")],
        &[
            d.join("bode-2x-fit.png"),
            d.join("map-candidates.png"),
            d.join("bode.png"),
        ],
    );
    let r = dir.path().join("report");
    refused_unless_forced(
        CRACKDIAG,
        &["report", FIXTURE, "--plot-dir", s(&r), "--format", "svg"],
        &[r.join("bode.svg")],
        &[r.join("polar-2x.svg"), r.join("cascade.svg")],
    );
    let o = dir.path().join("score");
    refused_unless_forced(
        CRACKDIAG,
        &["score", FIXTURE, "-o", s(&o)],
        &[o.join("summary.csv")],
        &[o.join("results.csv"), o.join("report.md")],
    );
}

#[test]
fn old_plot_flag_spellings_still_work() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().join("d");
    crackdiag(&["diagnose", FIXTURE, "--plot", s(&d)]).succeeded("diagnose --plot DIR");
    assert!(d.join("bode-2x-fit.png").is_file());
    let r = dir.path().join("r");
    crackdiag(&["report", FIXTURE, "-o", s(&r)]).succeeded("report -o DIR");
    assert!(r.join("bode.png").is_file());
}

/// A copy of the recording `src` in the layout before messages were in
/// log-time order: each probe block logged at its first sample.
fn log_blocks_at_first_sample(src: &str, dst: &std::path::Path) {
    use prost::Message as _;
    let bytes = std::fs::read(src).unwrap();
    common::rewrite_recording(
        &bytes,
        dst,
        |m| {
            Some(if m.channel.topic == "/rig/probes" {
                let b = crackrig::record::ProbeBlock::decode(&*m.data).unwrap();
                crackrig::record::proto::timestamp_ns(&b.timestamp.unwrap()).unwrap()
            } else {
                m.log_time
            })
        },
        |_| false,
    );
}

#[test]
fn info_runs_the_doctor_and_shows_the_embedded_texts_on_request() {
    let fixture = "fixtures/tiny-gfc.mcap";
    let text = ok(&["info", fixture, "--check"]);
    assert!(text.contains("\nDoctor:            clean\n"), "{text}");
    assert!(
        !text.contains("--- scenario.toml ---") && !text.contains("--- truth.json ---"),
        "{text}"
    );
    let scenario = std::fs::read_to_string("fixtures/tiny-gfc.toml").unwrap();
    let with = ok(&["info", fixture, "--check", "--scenario"]);
    assert!(
        with.starts_with(&text) && with.ends_with(&format!("\n--- scenario.toml ---\n{scenario}")),
        "{with}"
    );
    let with = ok(&["info", fixture, "--check", "--truth"]);
    assert!(
        with.contains("\n--- truth.json ---\n{\n  \"as_built\": {")
            && with.contains("\"clipped_samples\": 0,"),
        "{with}"
    );
    assert!(!with.contains("--- scenario.toml ---"));
    let v: serde_json::Value =
        serde_json::from_str(&ok(&["info", fixture, "--check", "--json"])).unwrap();
    assert_eq!(v["doctor"]["clean"], true);
    assert_eq!(v["doctor"]["problems"], serde_json::json!([]));
    assert_eq!(v["scenario_toml"].as_str(), Some(scenario.as_str()));
    assert!(
        v["truth_json"]
            .as_str()
            .unwrap()
            .contains("\"samples\": 4001")
    );

    // Blocks logged at their first sample, as recordings were before: the
    // doctor finds the 8 that are logged before pulses ahead of them.
    let dir = tempfile::tempdir().unwrap();
    let old = dir.path().join("old.mcap");
    log_blocks_at_first_sample(fixture, &old);
    let old = old.to_str().unwrap();
    let out = crackrig(&["info", old, "--check"]);
    assert!(!out.status.success());
    let stdout = out.stdout_text();
    assert!(
        stdout.contains("\nDoctor:            8 problems\n"),
        "{stdout}"
    );
    assert!(
        stdout.contains("log_time_order: Message.log_time 0 on \"/rig/probes\" (sequence 0)"),
        "{stdout}"
    );
    let stderr = &out.stderr;
    assert!(stderr.contains("the doctor found 8 problem(s)"), "{stderr}");
    assert_eq!(out.code(), Some(DAMAGED), "{stderr}");
    let out = crackrig(&["info", old, "--check", "--json"]);
    assert!(!out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["doctor"]["clean"], false);
    assert_eq!(v["doctor"]["problems"][0]["check"], "log_time_order");
    assert_eq!(v["doctor"]["problems"].as_array().unwrap().len(), 8);

    // Without --check, info reads the summary only: no doctor, and the
    // file's summary is intact, so it succeeds.
    let text = ok(&["info", old]);
    assert!(
        text.contains("\nDoctor:            not run (--check runs it"),
        "{text}"
    );
    let v: serde_json::Value = serde_json::from_str(&ok(&["info", old, "--json"])).unwrap();
    assert_eq!(v["doctor"], serde_json::Value::Null);
}
