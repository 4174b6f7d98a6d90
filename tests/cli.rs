//! The `crackrig` command line as users and later tools call it: the JSON
//! contract of `model`, the CSV columns of `map`, `campbell` and `locus`,
//! and clear errors with a non-zero status for bad input.

use std::process::Command;

fn crackrig(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_crackrig"))
        .args(args)
        .output()
        .unwrap()
}

fn ok(args: &[&str]) -> String {
    let out = crackrig(args);
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

fn fails(args: &[&str]) -> String {
    let out = crackrig(args);
    assert!(!out.status.success(), "{args:?} should fail");
    String::from_utf8(out.stderr).unwrap()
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
    let e = fails(&["model", "--crack", "gfc", "--depth-pct", "75"]);
    assert!(
        e.contains("crack.depth_pct") && e.contains("75") && e.contains("60"),
        "{e}"
    );
    let e = fails(&["model", "--crack", "crack"]);
    assert!(e.contains("crack.model") && e.contains("gfc"), "{e}");
    let e = fails(&["model", "--rig", "nonexistent.toml"]);
    assert!(e.contains("nonexistent.toml"), "{e}");
    let e = fails(&["map", "--crack", "gfc", "--depth-pct", "0:60"]);
    assert!(
        e.contains("--depth-pct") && e.contains("start:stop:step"),
        "{e}"
    );
    let e = fails(&["model", "--crack", "gfc", "--c45", "half"]);
    assert!(e.contains("c45") && e.contains("table"), "{e}");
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

/// A copy of the recording `src` in the layout before messages were in
/// log-time order: each probe block logged at its first sample.
fn log_blocks_at_first_sample(src: &str, dst: &std::path::Path) {
    use prost::Message as _;
    let bytes = std::fs::read(src).unwrap();
    let file = std::io::BufWriter::new(std::fs::File::create(dst).unwrap());
    let mut w = mcap::WriteOptions::new()
        .library("test")
        .create(file)
        .unwrap();
    let mut ids = std::collections::HashMap::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        let id = *ids.entry(m.channel.id).or_insert_with(|| {
            let schema = m.channel.schema.as_ref().unwrap();
            let sid = w
                .add_schema(&schema.name, &schema.encoding, &schema.data)
                .unwrap();
            w.add_channel(
                sid,
                &m.channel.topic,
                &m.channel.message_encoding,
                &m.channel.metadata,
            )
            .unwrap()
        });
        let mut log_time = m.log_time;
        if m.channel.topic == "/rig/probes" {
            let b = crackrig::record::ProbeBlock::decode(&*m.data).unwrap();
            log_time = crackrig::record::proto::timestamp_ns(&b.timestamp.unwrap()).unwrap();
        }
        let header = mcap::records::MessageHeader {
            channel_id: id,
            sequence: m.sequence,
            log_time,
            publish_time: log_time,
        };
        w.write_to_known_channel(&header, &m.data).unwrap();
    }
    w.finish().unwrap();
}

#[test]
fn info_runs_the_doctor_and_shows_the_embedded_texts_on_request() {
    let fixture = "fixtures/tiny-gfc.mcap";
    let text = ok(&["info", fixture]);
    assert!(text.contains("\nDoctor:            clean\n"), "{text}");
    assert!(
        !text.contains("--- scenario.toml ---") && !text.contains("--- truth.json ---"),
        "{text}"
    );
    let scenario = std::fs::read_to_string("fixtures/tiny-gfc.toml").unwrap();
    let with = ok(&["info", fixture, "--scenario"]);
    assert!(
        with.starts_with(&text) && with.ends_with(&format!("\n--- scenario.toml ---\n{scenario}")),
        "{with}"
    );
    let with = ok(&["info", fixture, "--truth"]);
    assert!(
        with.contains("\n--- truth.json ---\n{\n  \"clipped_samples\": 0,"),
        "{with}"
    );
    assert!(!with.contains("--- scenario.toml ---"));
    let v: serde_json::Value = serde_json::from_str(&ok(&["info", fixture, "--json"])).unwrap();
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
    let out = crackrig(&["info", old]);
    assert!(!out.status.success());
    let stdout = String::from_utf8(out.stdout).unwrap();
    assert!(
        stdout.contains("\nDoctor:            8 problems\n"),
        "{stdout}"
    );
    assert!(
        stdout.contains("log_time_order: Message.log_time 0 on \"/rig/probes\" (sequence 0)"),
        "{stdout}"
    );
    let stderr = String::from_utf8(out.stderr).unwrap();
    assert!(stderr.contains("the doctor found 8 problem(s)"), "{stderr}");
    let out = crackrig(&["info", old, "--json"]);
    assert!(!out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["doctor"]["clean"], false);
    assert_eq!(v["doctor"]["problems"][0]["check"], "log_time_order");
    assert_eq!(v["doctor"]["problems"].as_array().unwrap().len(), 8);
}
