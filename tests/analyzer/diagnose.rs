//! The analyzer against recordings with known truth: zero-noise dwell-step
//! runs of both crack models, truth-blindness, detection on uncracked runs,
//! the paper method's sweep correction, scoring over a noise sweep (and of
//! external estimates), and hostile files.

use std::path::{Path, PathBuf};
use std::process::Command;

use crackrig::crack::{C45Convention, Crack, CrackModel};
use crackrig::diagnose::{self, Method, Options, WarningKind};
use crackrig::scenario::Scenario;
use crackrig::simulate::{self, simulate};
use crackrig::{Rig, Rotor};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use crate::common::{self, CRACKDIAG, CRACKRIG, framing};

fn quiet() -> simulate::Options {
    simulate::Options { progress: false }
}

/// A zero-noise dwell-step run around the crack's 2X peak, with levels out to
/// 5 Hz below and 2 Hz above it so the fit also sees the level off resonance.
fn dwell_run(dir: &Path, model: &str, depth: f64, loc: f64) -> PathBuf {
    let rig = Rig::paper();
    let m = CrackModel::parse(model).unwrap();
    let crack = Crack::new(m, depth, loc, C45Convention::Full, &rig).unwrap();
    let peak = Rotor::new(&rig, &crack)
        .unwrap()
        .peak_2x()
        .unwrap()
        .speed_hz;
    let speeds: Vec<String> = [
        -5.0, -2.0, -1.0, -0.5, -0.3, -0.2, -0.1, -0.05, 0.0, 0.05, 0.1, 0.2, 0.3, 0.5, 1.0, 2.0,
    ]
    .iter()
    .map(|d| format!("{:.4}", peak + d))
    .collect();
    let text = format!(
        "name = \"dwell-{model}-{depth}-{loc}\"\nseed = 3\n[crack]\nmodel = \"{model}\"\ndepth_pct = {depth}\n\
         location_mm = {loc}\n[speed]\nprofile = \"dwell\"\nspeeds_hz = [{}]\nsettle_s = 3.0\nrecord_s = 1.0\n\
         [noise]\ntilt_rad_rms = 0.0\n[daq]\nsample_rate_hz = 2000.0\n",
        speeds.join(", ")
    );
    let s = Scenario::from_toml(&text, "test dwell", &[]).unwrap();
    let out = dir.join(format!("{model}-{depth}-{loc}.mcap"));
    simulate(&s, &out, &quiet()).unwrap();
    out
}

fn ramp_run(dir: &Path, name: &str, sets: &[(&str, &str)]) -> PathBuf {
    let o: Vec<(String, String)> = sets
        .iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect();
    let s = Scenario::from_file(Path::new("fixtures/noise-ramp.toml"), &o).unwrap();
    let out = dir.join(format!("{name}.mcap"));
    simulate(&s, &out, &quiet()).unwrap();
    out
}

fn opts(method: Method, assume: CrackModel) -> Options {
    Options {
        method,
        assume,
        ..Options::default()
    }
}

#[test]
fn zero_noise_dwell_runs_recover_cracks_of_both_models() {
    // Cracks away from any grid point the analyzer uses (its grid has
    // 2.03 pp and 3.86 mm spacing). Tolerance from the issue: 1 pp of depth,
    // 2 % of the 88.9 mm shaft.
    let dir = tempfile::tempdir().unwrap();
    let l_tol = 0.02 * 88.9;
    for (model, depth, loc) in [
        ("gfc", 33.0, 17.3),
        ("gfc", 47.0, 9.1),
        ("gfc", 12.0, 41.7),
        ("notch", 27.0, 12.3),
        ("notch", 44.0, 5.2),
        ("notch", 15.0, 33.3),
    ] {
        let f = dwell_run(dir.path(), model, depth, loc);
        let m = CrackModel::parse(model).unwrap();
        let (d, _) = diagnose::diagnose(&f, &opts(Method::Fit, m)).unwrap();
        assert!(d.detected, "{model} {depth} {loc}: not detected");
        assert_eq!(d.profile.kind, "dwell");
        let e = d.estimate.unwrap();
        assert!(
            (e.depth_pct - depth).abs() <= 1.0 && (e.location_mm - loc).abs() <= l_tol,
            "{model} {depth} % at {loc} mm: estimate {} % at {} mm",
            e.depth_pct,
            e.location_mm
        );
        let err = d.error.unwrap();
        assert!((err.depth_pp - (e.depth_pct - depth)).abs() < 1e-9);
        // The measured steady peak is the model's: the dwell levels bracket
        // it 0.05 Hz apart and the quadratic fit of 1/|X|^2 reads it to a
        // small fraction of that.
        let t = d.truth.as_ref().unwrap();
        let rig = Rig::paper();
        let peak = Rotor::new(
            &rig,
            &Crack::new(m, depth, loc, C45Convention::Full, &rig).unwrap(),
        )
        .unwrap()
        .peak_2x()
        .unwrap();
        let f_meas = d.measured.resonance_2x_hz.unwrap();
        assert!(
            (f_meas - peak.speed_hz).abs() < 0.01,
            "{model}: peak {f_meas} vs {}",
            peak.speed_hz
        );
        let a_meas = d.measured.peak_2x_rad.unwrap();
        assert!(
            (a_meas / peak.magnitude_rad - 1.0).abs() < 0.01,
            "{model}: {a_meas} vs {}",
            peak.magnitude_rad
        );
        assert_eq!(t.model, model);
    }
}

#[test]
fn paper_method_finds_the_crack_on_a_dwell_and_corrects_a_sweep() {
    let dir = tempfile::tempdir().unwrap();
    let f = dwell_run(dir.path(), "gfc", 40.0, 6.35);
    let (d, _) = diagnose::diagnose(&f, &opts(Method::Paper, CrackModel::Gfc)).unwrap();
    let p = d.paper.as_ref().unwrap();
    assert!(!p.ramp_corrected);
    let e = d.estimate.unwrap();
    assert!(
        (e.depth_pct - 40.0).abs() < 0.5 && (e.location_mm - 6.35).abs() < 1.0,
        "{e:?}"
    );
    // At 1 Hz/s the apparent peak is shifted by well over the 0.35 Hz
    // half-power width; the corrected identifiers must land on the steady
    // peak (53.988 Hz, 3.94e-3 rad) to within a tenth of that.
    let f = ramp_run(
        dir.path(),
        "ramp",
        &[
            ("crack.location_mm", "6.35"),
            ("noise.tilt_rad_rms", "1e-6"),
        ],
    );
    let (d, _) = diagnose::diagnose(&f, &opts(Method::Paper, CrackModel::Gfc)).unwrap();
    let apparent = d.measured.resonance_2x_hz.unwrap();
    let p = d.paper.as_ref().unwrap();
    assert!(p.ramp_corrected);
    assert!(
        apparent - 53.988 > 0.2,
        "the sweep should shift the apparent peak up: {apparent}"
    );
    assert!(
        (p.resonance_2x_hz - 53.988).abs() < 0.035,
        "{}",
        p.resonance_2x_hz
    );
    assert!(
        (p.peak_2x_rad / 3.941e-3 - 1.0).abs() < 0.02,
        "{}",
        p.peak_2x_rad
    );
    let e = d.estimate.unwrap();
    assert!((e.depth_pct - 40.0).abs() < 1.0, "{e:?}");
}

/// A copy of `src` without the truth: no /truth channels, no `truth`
/// metadata record, no truth.json attachment.
fn strip_truth(src: &Path, dst: &Path) {
    let bytes = std::fs::read(src).unwrap();
    common::rewrite_recording(
        &bytes,
        dst,
        |m| (!m.channel.topic.starts_with("/truth")).then_some(m.log_time),
        |name| name != "truth",
    );
}

#[test]
fn the_estimate_does_not_depend_on_the_truth_in_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let f = ramp_run(dir.path(), "with-truth", &[("noise.tilt_rad_rms", "5e-5")]);
    let g = dir.path().join("no-truth.mcap");
    strip_truth(&f, &g);
    let rec = crackrig::record::Recording::open(&g).unwrap();
    assert!(
        rec.channels()
            .iter()
            .all(|c| !c.topic.starts_with("/truth"))
    );
    assert!(rec.metadata().unwrap().iter().all(|(n, _)| n != "truth"));
    for method in [Method::Fit, Method::Paper] {
        let o = opts(method, CrackModel::Gfc);
        let (a, _) = diagnose::diagnose(&f, &o).unwrap();
        let (b, _) = diagnose::diagnose(&g, &o).unwrap();
        assert!(a.truth.is_some() && b.truth.is_none() && b.error.is_none());
        let strip = |d: &diagnose::Diagnosis| {
            let mut v = serde_json::to_value(d).unwrap();
            let o = v.as_object_mut().unwrap();
            for k in ["file", "truth", "error"] {
                o.remove(k);
            }
            v
        };
        assert_eq!(
            strip(&a),
            strip(&b),
            "{method:?}: the estimate changed without the truth"
        );
        assert!(a.estimate.is_some());
    }
}

#[test]
fn uncracked_runs_report_no_crack_and_a_small_crack_is_detected() {
    let dir = tempfile::tempdir().unwrap();
    // Five noise draws and the noise-free case (quantisation only): at a
    // false-alarm rate of 1e-3 none may be flagged.
    for (k, noise) in ["1e-5", "1e-5", "1e-5", "1e-4", "1e-3", "0"]
        .iter()
        .enumerate()
    {
        let seed = (100 + k).to_string();
        let f = ramp_run(
            dir.path(),
            &format!("clean-{k}"),
            &[
                ("crack.model", "none"),
                ("noise.tilt_rad_rms", noise),
                ("seed", &seed),
            ],
        );
        let (d, _) = diagnose::diagnose(&f, &Options::default()).unwrap();
        assert!(
            !d.detected,
            "uncracked run {k} (noise {noise}) flagged: {:?}",
            d.detection
        );
        assert!(d.estimate.is_none());
        assert!(d.notes.iter().any(|n| n.contains("no crack detected")));
    }
    // An 8 % crack at 10 mm has a steady 2X peak of 1.7e-4 rad (less after
    // the 1 Hz/s sweep flattens it); one revolution's 2X carries 3.5e-5 rad
    // of noise at 1e-4 rad per sample and 33 samples per revolution, so it
    // must be seen.
    let f = ramp_run(
        dir.path(),
        "small",
        &[
            ("crack.depth_pct", "8"),
            ("crack.location_mm", "10"),
            ("noise.tilt_rad_rms", "1e-4"),
        ],
    );
    let (d, _) = diagnose::diagnose(&f, &Options::default()).unwrap();
    assert!(d.detected, "{:?}", d.detection);
}

/// Runs `cmd`; gives its exit status (-1 for a signal), stdout and stderr.
fn run(cmd: &mut Command) -> (i32, String, String) {
    let out = common::run_command(cmd);
    (out.code().unwrap_or(-1), out.stdout_text(), out.stderr)
}

#[test]
fn score_over_a_noise_sweep_shows_errors_growing_and_is_job_count_independent() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    let (code, _, err) = run(Command::new(CRACKRIG)
        .args(["sweep", "fixtures/noise-sweep.toml", "-o"])
        .arg(&data));
    assert_eq!(code, 0, "{err}");
    let r1 = dir.path().join("r1");
    let r2 = dir.path().join("r2");
    let (code, md, err) = run(Command::new(CRACKDIAG)
        .arg("score")
        .arg(&data)
        .arg("-o")
        .arg(&r1)
        .args(["--jobs", "1"]));
    assert_eq!(code, 0, "{err}");
    let (code, _, err) = run(Command::new(CRACKDIAG)
        .arg("score")
        .arg(&data)
        .arg("-o")
        .arg(&r2)
        .args(["--jobs", "2"]));
    assert_eq!(code, 0, "{err}");
    for f in [
        "results.csv",
        "summary.csv",
        "by-crack.csv",
        "report.md",
        "accuracy.png",
        "error.png",
    ] {
        let (a, b) = (
            std::fs::read(r1.join(f)).unwrap(),
            std::fs::read(r2.join(f)).unwrap(),
        );
        assert!(a == b, "{f} differs between --jobs 1 and --jobs 2");
    }
    assert!(md.contains("## Where diagnosis stops working"), "{md}");
    assert!(
        md.contains("- 20 % cracks:") && md.contains("- 40 % cracks:"),
        "{md}"
    );
    // Errors grow with noise for each crack: the 1e-3 rad runs are worse
    // than the 1e-7 rad runs by far more than run-to-run scatter.
    let mut rd = csv::Reader::from_path(r1.join("results.csv")).unwrap();
    let rows: Vec<csv::StringRecord> = rd.records().map(|r| r.unwrap()).collect();
    let h = rd.headers().unwrap().clone();
    let col = |name: &str| h.iter().position(|x| x == name).unwrap();
    let err_of = |depth: &str, noise: &str| -> f64 {
        rows.iter()
            .filter(|r| {
                r[col("truth_depth_pct")].parse::<f64>().unwrap() == depth.parse::<f64>().unwrap()
                    && r[col("noise_tilt_rad_rms")].parse::<f64>().unwrap()
                        == noise.parse::<f64>().unwrap()
            })
            .map(|r| {
                r[col("error_depth_pp")].parse::<f64>().unwrap().abs()
                    + r[col("error_location_mm")].parse::<f64>().unwrap().abs()
            })
            .sum()
    };
    for depth in ["20", "40"] {
        let (lo, hi) = (err_of(depth, "1e-7"), err_of(depth, "1e-3"));
        assert!(
            hi > 3.0 * lo && hi > err_of(depth, "1e-5"),
            "{depth} %: error {lo} at 1e-7, {hi} at 1e-3"
        );
    }

    // A column name means one thing in the manifest and in results.csv:
    // joined on case_id, every column they share holds the same value.
    let table = |p: &Path| -> (Vec<String>, Vec<csv::StringRecord>) {
        let mut rd = csv::Reader::from_path(p).unwrap();
        let h = rd.headers().unwrap().iter().map(String::from).collect();
        (h, rd.records().map(|r| r.unwrap()).collect())
    };
    let (mh, manifest) = table(&data.join("manifest.csv"));
    let (rh, results) = table(&r1.join("results.csv"));
    for (name, header) in [
        ("manifest.csv", &mh),
        ("results.csv", &rh),
        ("summary.csv", &table(&r1.join("summary.csv")).0),
        ("by-crack.csv", &table(&r1.join("by-crack.csv")).0),
    ] {
        assert!(
            header.iter().all(|c| !c.contains('.')),
            "{name}: {header:?}"
        );
    }
    let shared: Vec<&String> = rh.iter().filter(|c| mh.contains(c)).collect();
    for c in [
        "case_id",
        "file",
        "truth_crack_model",
        "truth_depth_pct",
        "truth_location_mm",
        "noise_tilt_rad_rms",
    ] {
        assert!(
            shared.iter().any(|s| *s == c),
            "{c} is not in both tables: {shared:?}"
        );
    }
    let at = |h: &[String], c: &str| h.iter().position(|x| x == c).unwrap();
    assert_eq!(results.len(), manifest.len());
    for m in &manifest {
        let id = &m[at(&mh, "case_id")];
        let r = results
            .iter()
            .find(|r| &r[at(&rh, "case_id")] == id)
            .unwrap_or_else(|| panic!("{id} is not in results.csv"));
        for c in &shared {
            let (a, b) = (&m[at(&mh, c)], &r[at(&rh, c)]);
            let same = a == b || a.parse::<f64>().is_ok_and(|x| b.parse::<f64>() == Ok(x));
            assert!(same, "{id}: {c} is {a} in manifest.csv, {b} in results.csv");
        }
    }

    // Someone else's estimates: ours, written as JSON lines, score the same
    // (one line with the older key names depth_pct and location_mm).
    let mut lines = Vec::new();
    let recordings = crackrig::diagnose::score::collect_files(std::slice::from_ref(&data)).unwrap();
    for (i, f) in recordings.iter().enumerate() {
        let (code, json, err) = run(Command::new(CRACKDIAG).arg("diagnose").arg(f).arg("--json"));
        assert_eq!(code, 0, "{err}");
        let v: serde_json::Value = serde_json::from_str(&json).unwrap();
        let e = &v["estimate"];
        let prefix = if i == 3 { "" } else { "est_" };
        lines.push(format!(
            "{{\"file\": \"{}\", \"{prefix}depth_pct\": {}, \"{prefix}location_mm\": {}}}\n",
            f.file_name().unwrap().to_string_lossy(),
            e["depth_pct"],
            e["location_mm"]
        ));
    }
    let lines: String = lines.concat();
    let est = dir.path().join("estimates.jsonl");
    std::fs::write(&est, &lines).unwrap();
    let r3 = dir.path().join("r3");
    let (code, _, err) = run(Command::new(CRACKDIAG)
        .arg("score")
        .arg("--estimates")
        .arg(&est)
        .arg(&data)
        .arg("-o")
        .arg(&r3));
    assert_eq!(code, 0, "{err}");
    let within = |p: &Path| -> Vec<String> {
        let mut rd = csv::Reader::from_path(p.join("results.csv")).unwrap();
        let h = rd.headers().unwrap().clone();
        let c = h.iter().position(|x| x == "within_tolerance").unwrap();
        rd.records().map(|r| r.unwrap()[c].to_string()).collect()
    };
    assert_eq!(within(&r1), within(&r3));

    // Recordings without an estimate are named, counted and scored as misses.
    let some: String = lines.lines().skip(2).map(|l| format!("{l}\n")).collect();
    std::fs::write(&est, &some).unwrap();
    let r4 = dir.path().join("r4");
    let (code, md, err) = run(Command::new(CRACKDIAG)
        .arg("score")
        .arg("--estimates")
        .arg(&est)
        .arg(&data)
        .arg("-o")
        .arg(&r4));
    assert_eq!(code, 0, "{err}");
    let unscored: Vec<String> = recordings[..2]
        .iter()
        .map(|f| f.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert!(
        err.contains(&format!(
            "2 of 8 recordings have no estimate in {}",
            est.display()
        )) && unscored.iter().all(|u| err.contains(u.as_str())),
        "{err}"
    );
    let section = md
        .split_once("## Recordings without an estimate")
        .unwrap_or_else(|| panic!("{md}"))
        .1;
    assert!(
        section.contains("2 of 8 recordings have no estimate"),
        "{md}"
    );
    for u in &unscored {
        assert!(section.contains(&format!("- {u}\n")), "{u}: {md}");
    }
    let mut rd = csv::Reader::from_path(r4.join("results.csv")).unwrap();
    let h = rd.headers().unwrap().clone();
    let (fc, wc) = (
        h.iter().position(|x| x == "failure").unwrap(),
        h.iter().position(|x| x == "within_tolerance").unwrap(),
    );
    for r in rd.records().map(|r| r.unwrap()) {
        let missing = unscored.iter().any(|u| r[1] == **u);
        assert_eq!(r[fc].contains("no estimate"), missing, "{r:?}");
        if missing {
            assert_eq!(&r[wc], "false");
        }
    }

    // An estimate for a recording that is not in the dataset is refused,
    // naming its line and the recording.
    let stray = format!(
        "{}{}{{\"case_id\": \"c0099-nowhere-r0\", \"est_depth_pct\": 30, \"est_location_mm\": 10}}\n{}",
        lines.lines().next().unwrap(),
        "\n",
        lines
            .lines()
            .skip(1)
            .map(|l| format!("{l}\n"))
            .collect::<String>()
    );
    std::fs::write(&est, stray).unwrap();
    let (code, _, err) = run(Command::new(CRACKDIAG)
        .arg("score")
        .arg("--estimates")
        .arg(&est)
        .arg(&data));
    assert_ne!(code, 0);
    assert!(
        err.contains("line 2")
            && err.contains("c0099-nowhere-r0")
            && err.contains("not among the 8"),
        "{err}"
    );
    // A malformed estimates line is refused by line number.
    std::fs::write(
        &est,
        "{\"file\": \"x.mcap\", \"depth_pct\": 1, \"location_mm\": 2}\nnot json\n",
    )
    .unwrap();
    let (code, _, err) = run(Command::new(CRACKDIAG)
        .arg("score")
        .arg("--estimates")
        .arg(&est)
        .arg(&data));
    assert_ne!(code, 0);
    assert!(err.contains("line 2"), "{err}");
}

#[test]
fn hostile_files_get_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let good = ramp_run(dir.path(), "good", &[("speed.end_hz", "54")]);
    let bytes = std::fs::read(&good).unwrap();
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        ("empty", Vec::new(), "mcap"),
        (
            "text",
            b"rotor speed,2x amplitude\n50,0.001\n".to_vec(),
            "mcap",
        ),
        (
            "truncated",
            bytes[..bytes.len() / 2].to_vec(),
            "--allow-incomplete",
        ),
        (
            "flipped",
            {
                let mut b = bytes.clone();
                for k in (2000..b.len() - 2000).step_by(997) {
                    b[k] ^= 0x5a;
                }
                b
            },
            "",
        ),
    ];
    for (name, data, expect) in cases {
        let p = dir.path().join(format!("{name}.mcap"));
        std::fs::write(&p, data).unwrap();
        let (code, _, err) = run(Command::new(CRACKDIAG).arg("diagnose").arg(&p));
        assert!(code != 0 && code != 101, "{name}: exit {code}");
        assert!(!err.contains("panicked"), "{name}: {err}");
        assert!(
            err.contains(&*p.file_name().unwrap().to_string_lossy()) || err.contains("mcap"),
            "{name}: {err}"
        );
        assert!(
            err.to_lowercase().contains(&expect.to_lowercase()),
            "{name}: expected {expect:?} in {err}"
        );
    }
    // The intact prefix of a truncated file can be analysed, and says so
    // (a file of several chunks, cut in its last one).
    let long = ramp_run(dir.path(), "long", &[("daq.sample_rate_hz", "20000")]);
    let b = std::fs::read(&long).unwrap();
    let p = dir.path().join("truncated-long.mcap");
    std::fs::write(&p, &b[..b.len() * 9 / 10]).unwrap();
    let (code, out, err) = run(Command::new(CRACKDIAG)
        .arg("diagnose")
        .arg(&p)
        .arg("--allow-incomplete"));
    assert_eq!(code, 0, "{err}");
    assert!(
        out.contains("incomplete") && out.contains("intact prefix"),
        "{out}"
    );
    // A recording without probe channels says what is missing.
    let p = dir.path().join("no-probes.mcap");
    {
        let mut w =
            mcap::Writer::new(std::io::BufWriter::new(std::fs::File::create(&p).unwrap())).unwrap();
        let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
        for idx in &summary.metadata_indexes {
            w.write_metadata(&mcap::read::metadata(&bytes, idx).unwrap())
                .unwrap();
        }
        w.finish().unwrap();
    }
    let (code, _, err) = run(Command::new(CRACKDIAG).arg("diagnose").arg(&p));
    assert!(code != 0 && code != 101);
    assert!(
        err.contains("/rig/probes") && err.contains("/rig/keyphasor"),
        "{err}"
    );
    // Bad options name the option and the range.
    let (code, _, err) = run(Command::new(CRACKDIAG)
        .arg("diagnose")
        .arg(&good)
        .args(["--false-alarm-rate", "2"]));
    assert_ne!(code, 0);
    assert!(
        err.contains("--false-alarm-rate") && err.contains("(0, 0.5]"),
        "{err}"
    );
}

#[test]
fn clipped_samples_are_left_out_and_counted() {
    // A linear range of 1.20-1.34 mm around the 1.27 mm static gap: near
    // the resonance the 2X tilt (up to ~3e-3 rad x 30 mm = 90 um) drives
    // the probes out of it. Those samples must be counted and the probes
    // left out of the solve, and the crack still found.
    let dir = tempfile::tempdir().unwrap();
    let f = ramp_run(
        dir.path(),
        "clipped",
        &[
            ("crack.location_mm", "6.35"),
            ("probes.linear_range_mm", "[1.20, 1.34]"),
            ("noise.tilt_rad_rms", "1e-6"),
        ],
    );
    let (d, _) = diagnose::diagnose(&f, &Options::default()).unwrap();
    assert!(d.signals.clipped_samples > 100, "{:?}", d.signals);
    assert!(
        d.warnings
            .iter()
            .any(|w| w.kind == WarningKind::Clipping && w.message.contains("linear range")),
        "{:?}",
        d.warnings
    );
    assert!(d.detected);
    let e = d.estimate.unwrap();
    assert!((e.depth_pct - 40.0).abs() < 2.0, "{e:?}");
}

#[test]
fn cut_and_corrupted_recordings_never_panic_the_analyzer() {
    let dir = tempfile::tempdir().unwrap();
    let good = ramp_run(
        dir.path(),
        "good",
        &[("speed.end_hz", "55"), ("daq.block_size", "100")],
    );
    let bytes = std::fs::read(&good).unwrap();
    let mut cuts: Vec<usize> = framing::records(&bytes).iter().map(|r| r.start).collect();
    cuts.extend(cuts.clone().iter().map(|c| c + 5));
    // Random offsets from a fixed seed, the same on every run.
    let mut rng = ChaCha8Rng::seed_from_u64(0x2545_f491_4f6c_dd1d);
    cuts.extend((0..40).map(|_| rng.random_range(0..bytes.len())));
    let p = dir.path().join("cut.mcap");
    let (mut refused, mut analysed) = (0, 0);
    for &c in &cuts {
        std::fs::write(&p, &bytes[..c.min(bytes.len())]).unwrap();
        for allow in [false, true] {
            let o = Options {
                allow_incomplete: allow,
                ..Options::default()
            };
            let r = std::panic::catch_unwind(|| diagnose::diagnose(&p, &o).map(|(d, _)| d));
            match r {
                Err(_) => {
                    panic!("diagnose panicked on a file cut at byte {c} (allow_incomplete {allow})")
                }
                Ok(Err(e)) => {
                    refused += 1;
                    assert!(!e.to_string().is_empty());
                }
                Ok(Ok(d)) => {
                    analysed += 1;
                    assert!(
                        allow,
                        "a file cut at {c} was analysed without --allow-incomplete"
                    );
                    assert!(
                        d.notes.iter().any(|n| n.contains("incomplete")),
                        "cut at {c}: {:?}",
                        d.notes
                    );
                }
            }
        }
    }
    assert!(
        refused > 0 && analysed > 0,
        "refused {refused}, analysed {analysed}"
    );
    // Flipped bytes inside the chunks: an error or a result, never a panic.
    for k in 0..30 {
        let mut b = bytes.clone();
        let at = 200 + (k * 7919) % (b.len() - 400);
        b[at] ^= 0xff;
        std::fs::write(&p, &b).unwrap();
        let r =
            std::panic::catch_unwind(|| diagnose::diagnose(&p, &Options::default()).map(|_| ()));
        assert!(r.is_ok(), "diagnose panicked on a byte flipped at {at}");
    }
}

/// A run of the bundled run-up scenario with `sets` applied.
fn runup_with(dir: &Path, name: &str, sets: &[(&str, String)]) -> PathBuf {
    let o: Vec<(String, String)> = sets
        .iter()
        .map(|(k, v)| (k.to_string(), v.clone()))
        .collect();
    let s = Scenario::from_file(Path::new("scenarios/gfc-40pct-6mm-runup.toml"), &o).unwrap();
    let out = dir.join(format!("{name}.mcap"));
    simulate(&s, &out, &quiet()).unwrap();
    out
}

#[test]
fn a_noise_free_uncracked_run_up_is_never_cracked() {
    // The run a new user met: 58.5 -> 62.5 Hz at 0.02 Hz/s, 5 kHz, an
    // imbalance, no noise and no ADC. Its 2X (about 6e-10 rad) is the f32
    // volts' rounding and the order tracker's straight angle on a ramp,
    // both locked to the shaft angle; it was called a crack (statistic
    // 55.7 against 17.1). Also with the 16-bit ADC, whose rounding is just
    // as coherent without noise, and with no imbalance (then the f64
    // arithmetic's 1e-20 rad was the only "noise").
    let dir = tempfile::tempdir().unwrap();
    let cases = [("1e-5", "0"), ("1e-5", "16"), ("0", "0")];
    cases
        .par_iter()
        .enumerate()
        .for_each(|(k, (imbalance, bits))| {
            let f = runup_with(
                dir.path(),
                &format!("clean-{k}"),
                &[
                    ("crack.model", "none".into()),
                    ("speed.start_hz", "58.5".into()),
                    ("speed.end_hz", "62.5".into()),
                    ("speed.rate_hz_per_s", "0.02".into()),
                    ("daq.sample_rate_hz", "5000".into()),
                    ("imbalance.mass_eccentricity_kg_m", imbalance.to_string()),
                    ("imbalance.phase_deg", "30".into()),
                    ("noise.tilt_rad_rms", "0".into()),
                    ("noise.adc_bits", bits.to_string()),
                ],
            );
            let (d, _) = diagnose::diagnose(&f, &Options::default()).unwrap();
            assert!(
                !d.detected && d.estimate.is_none(),
                "imbalance {imbalance}, ADC bits {bits}: {:?}",
                d.detection
            );
        });
}

#[test]
fn warnings_name_a_peak_off_the_record_and_a_model_that_does_not_fit() {
    let dir = tempfile::tempdir().unwrap();
    // The 40 % / 6.35 mm crack peaks at 53.99 Hz; a run-up that stops at
    // 53.9 Hz has its largest 2X at its last revolution.
    let cut = ramp_run(
        dir.path(),
        "cut",
        &[
            ("crack.location_mm", "6.35"),
            ("speed.start_hz", "50"),
            ("speed.end_hz", "53.9"),
        ],
    );
    let (d, _) = diagnose::diagnose(&cut, &Options::default()).unwrap();
    assert!(d.detected);
    assert!(
        d.warnings.iter().any(|w| w.kind == WarningKind::PeakAtEdge),
        "{:?}",
        d.warnings
    );
    // A gaping crack fitted as a notch: the curve's shape cannot be matched
    // at 1e-5 rad of noise, and the fit must say so instead of stating a
    // small uncertainty silently.
    let full = ramp_run(
        dir.path(),
        "full",
        &[
            ("crack.location_mm", "6.35"),
            ("noise.tilt_rad_rms", "1e-5"),
        ],
    );
    let (d, _) = diagnose::diagnose(&full, &opts(Method::Fit, CrackModel::Notch)).unwrap();
    let f = d.fit.as_ref().unwrap();
    assert!(f.chi2_reduced > 10.0, "{}", f.chi2_reduced);
    let w = d
        .warnings
        .iter()
        .find(|w| w.kind == WarningKind::PoorFit)
        .unwrap_or_else(|| panic!("{:?}", d.warnings));
    assert!(w.message.contains("inflated"), "{}", w.message);
    // The same run fitted with the right model warns of nothing.
    let (d, _) = diagnose::diagnose(&full, &Options::default()).unwrap();
    assert!(d.warnings.is_empty(), "{:?}", d.warnings);
    // And the JSON carries the list, kind and message.
    let out = common::run_command(
        Command::new(CRACKDIAG)
            .args(["diagnose", "--json", "--assume", "notch"])
            .arg(&full),
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(
        v["warnings"]
            .as_array()
            .unwrap()
            .iter()
            .any(|w| w["kind"] == "poor_fit" && w["message"].is_string()),
        "{}",
        v["warnings"]
    );
}

#[test]
fn the_stated_95_percent_region_covers_the_truth() {
    // Five cracks away from the bundled ones, single run-ups at 0.05 Hz/s
    // and 5 kHz from 2.5 Hz below to 1.5 Hz above each 2X resonance, five
    // seeds per noise level (one noise-free run per crack). The truth must
    // lie inside the fit's 95 % region, the ellipse of `depth_std_pp`,
    // `location_std_mm` and `correlation`, in at least 85 % of the runs at
    // every noise level. And the region must not be bought by blowing it up:
    // the mean squared Mahalanobis distance of the truth must stay near its
    // expectation of 2 (chi2 with 2 degrees of freedom), here within [0.7, 4].
    let cracks = [
        (25.0, 15.0),
        (33.0, 40.0),
        (45.0, 10.0),
        (18.0, 60.0),
        (30.0, 25.0),
    ];
    let rig = Rig::paper();
    let mut cases = Vec::new();
    for (c, &(depth, loc)) in cracks.iter().enumerate() {
        let crack = Crack::new(CrackModel::Gfc, depth, loc, C45Convention::Full, &rig).unwrap();
        let f = Rotor::new(&rig, &crack)
            .unwrap()
            .peak_2x()
            .unwrap()
            .speed_hz;
        for (n, noise) in [0.0, 5e-5, 1e-4, 3e-4].into_iter().enumerate() {
            let seeds = if noise == 0.0 { 1 } else { 5 };
            for seed in 1..=seeds {
                cases.push((c, depth, loc, f, n, noise, seed));
            }
        }
    }
    let dir = tempfile::tempdir().unwrap();
    let results: Vec<(usize, f64)> = cases
        .par_iter()
        .map(|&(c, depth, loc, f, n, noise, seed)| {
            let file = runup_with(
                dir.path(),
                &format!("c{c}-n{n}-s{seed}"),
                &[
                    ("crack.depth_pct", depth.to_string()),
                    ("crack.location_mm", loc.to_string()),
                    ("speed.start_hz", format!("{:.2}", f - 2.5)),
                    ("speed.end_hz", format!("{:.2}", f + 1.5)),
                    ("speed.rate_hz_per_s", "0.05".into()),
                    ("daq.sample_rate_hz", "5000".into()),
                    ("noise.tilt_rad_rms", noise.to_string()),
                    ("seed", seed.to_string()),
                ],
            );
            let (d, _) = diagnose::diagnose(&file, &Options::default()).unwrap();
            std::fs::remove_file(&file).unwrap();
            let fit = d
                .fit
                .as_ref()
                .unwrap_or_else(|| panic!("no fit: {:?}", d.notes));
            let (dd, dl) = (fit.depth_pct - depth, fit.location_mm - loc);
            let (z1, z2, r) = (
                dd / fit.depth_std_pp,
                dl / fit.location_std_mm,
                fit.correlation,
            );
            (n, (z1 * z1 - 2.0 * r * z1 * z2 + z2 * z2) / (1.0 - r * r))
        })
        .collect();
    for n in 0..4 {
        let m2: Vec<f64> = results.iter().filter(|r| r.0 == n).map(|r| r.1).collect();
        let inside = m2
            .iter()
            .filter(|&&x| x < diagnose::fit::CHI2_2DOF_95)
            .count();
        let mean = m2.iter().sum::<f64>() / m2.len() as f64;
        assert!(
            inside as f64 >= 0.85 * m2.len() as f64,
            "noise level {n}: {inside} of {} inside the 95 % region: {m2:?}",
            m2.len()
        );
        assert!(
            (0.7..4.0).contains(&mean),
            "noise level {n}: mean m2 {mean}: {m2:?}"
        );
    }
}
