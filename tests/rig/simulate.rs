//! The virtual rig end to end: scenario -> simulation -> MCAP -> reader.
//! Checks against independent numbers: harmonic balance for the steady 2X,
//! the requested noise RMS, the simulated tilts behind the probe voltages,
//! byte-identical reruns, and clear refusals of bad input.

use std::f64::consts::PI;
use std::path::Path;

use crate::common::{crackrig, python3};
use crackrig::Rotor;
use crackrig::daq::ProbeArray;
use crackrig::record::{Decoded, Recording};
use crackrig::scenario::Scenario;
use crackrig::simulate::{Options, simulate};
use nalgebra::Complex;

type C64 = Complex<f64>;

fn scenario(overrides: &[(&str, &str)]) -> Scenario {
    let o: Vec<(String, String)> = overrides
        .iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect();
    Scenario::from_file(Path::new("fixtures/tiny-gfc.toml"), &o).unwrap()
}

/// Probe volts of a recording, in sample order.
fn volts(path: &Path) -> Vec<[f32; 3]> {
    let rec = Recording::open(path).unwrap();
    let mut out = Vec::new();
    for m in rec.messages() {
        if let Decoded::Probes(b) = m.unwrap().decode().unwrap() {
            assert_eq!(b.first_sample as usize, out.len());
            for i in 0..b.probe_a.len() {
                out.push([b.probe_a[i], b.probe_b[i], b.probe_c[i]]);
            }
        }
    }
    out
}

fn probes(s: &Scenario) -> ProbeArray {
    let p = &s.probes;
    ProbeArray::new(p.radius, p.angles, p.gap, p.sensitivity, p.linear_range).unwrap()
}

/// Tilts rebuilt from recorded volts.
fn tilts(s: &Scenario, v: &[[f32; 3]]) -> Vec<[f64; 2]> {
    let p = probes(s);
    v.iter()
        .map(|x| {
            p.tilts_from_gaps(x.map(|v| p.gap_from_voltage(f64::from(v))), [true; 3])
                .unwrap()
        })
        .collect()
}

#[test]
fn constant_speed_2x_from_the_probes_matches_harmonic_balance() {
    let dir = tempfile::tempdir().unwrap();
    let s = scenario(&[
        ("noise.tilt_rad_rms", "0"),
        ("noise.adc_bits", "0"),
        ("speed.duration_s", "4.0"),
    ]);
    let path = dir.path().join("run.mcap");
    simulate(&s, &path, &Options::default()).unwrap();
    let tl = tilts(&s, &volts(&path));
    let fs = s.daq.sample_rate;
    let n: f64 = 53.9;
    // Whole revolutions at the end of the run (the run starts steady).
    let revs = (3.0 * n).floor();
    let count = (revs / n * fs).round() as usize;
    let start = tl.len() - 1 - count;
    let mut f2 = C64::ZERO;
    for (j, t) in tl[start..start + count].iter().enumerate() {
        let time = (start + j) as f64 / fs;
        let z = C64::new(t[0], t[1]);
        f2 += z * C64::from_polar(1.0, -2.0 * 2.0 * PI * n * time);
    }
    f2 /= count as f64;
    let rotor = Rotor::new(&s.rig, &s.crack).unwrap();
    let hb = rotor.steady_state(n).tilt_2x.forward();
    let err = (f2 - hb).norm() / hb.norm();
    // Issue 3 asks for 0.1 %; the exact stepper and single-precision volts
    // give far better, but the sampled DFT over a revolution count that is
    // whole only to 1/fs leaves ~1e-4.
    assert!(
        err < 1e-3,
        "2X from the probes {f2} vs harmonic balance {hb}: {err:e}"
    );
}

#[test]
fn uncracked_run_has_no_2x_above_the_single_precision_floor() {
    let dir = tempfile::tempdir().unwrap();
    // 50 Hz at 2 kHz: exactly 40 samples per revolution, so the DFT over
    // whole revolutions leaks nothing of the static sag or the 1X into 2X.
    let s = scenario(&[
        ("crack.model", "none"),
        ("noise.tilt_rad_rms", "0"),
        ("noise.adc_bits", "0"),
        ("speed.start_hz", "50.0"),
    ]);
    let path = dir.path().join("run.mcap");
    simulate(&s, &path, &Options::default()).unwrap();
    let tl = tilts(&s, &volts(&path));
    let n = 50.0;
    let fs = s.daq.sample_rate;
    let count = (95.0 / n * fs).round() as usize;
    let mut f2 = C64::ZERO;
    for (j, t) in tl[..count].iter().enumerate() {
        f2 += C64::new(t[0], t[1]) * C64::from_polar(1.0, -4.0 * PI * n * j as f64 / fs);
    }
    f2 /= count as f64;
    // f32 volts near -10 V resolve ~1e-6 V, i.e. ~4e-9 rad of tilt; the 2X
    // of the cracked rotor here is 3.5e-3 rad.
    assert!(f2.norm() < 1e-8, "2X of an uncracked rotor: {}", f2.norm());
}

#[test]
fn noise_free_voltages_give_back_the_simulated_tilts() {
    let dir = tempfile::tempdir().unwrap();
    let s = scenario(&[("noise.tilt_rad_rms", "0"), ("noise.adc_bits", "0")]);
    let path = dir.path().join("run.mcap");
    simulate(&s, &path, &Options::default()).unwrap();
    let tl = tilts(&s, &volts(&path));
    let rec = Recording::open(&path).unwrap();
    let mut worst: f64 = 0.0;
    let mut checked = 0;
    for m in rec.messages() {
        if let Decoded::TruthState(ts) = m.unwrap().decode().unwrap() {
            let t = crackrig::record::proto::timestamp_ns(ts.timestamp.as_ref().unwrap()).unwrap()
                as f64
                * 1e-9;
            let k = (t * s.daq.sample_rate).round() as usize;
            worst = worst
                .max((tl[k][0] - ts.tilt_xi_rad).abs())
                .max((tl[k][1] - ts.tilt_eta_rad).abs());
            checked += 1;
        }
    }
    assert!(checked > 300);
    // Bound: half an f32 ulp at 10 V is 4.8e-7 V = 6e-11 m of gap; through
    // the least squares (sqrt(2/3)/r per probe, three probes) a few nrad.
    assert!(worst < 5e-9, "worst tilt difference {worst:e} rad");
}

fn noise_rms(noisy: &Path, clean: &Path) -> f64 {
    let (a, b) = (volts(noisy), volts(clean));
    let mut sum = 0.0;
    for (x, y) in a.iter().zip(&b) {
        for k in 0..3 {
            sum += (f64::from(x[k]) - f64::from(y[k])).powi(2);
        }
    }
    (sum / (3 * a.len()) as f64).sqrt()
}

#[test]
fn measured_noise_matches_each_way_of_stating_it() {
    let dir = tempfile::tempdir().unwrap();
    let base = [("noise.adc_bits", "0"), ("speed.duration_s", "5.0")];
    let clean_s = scenario(&[base[0], base[1], ("noise.tilt_rad_rms", "0")]);
    let clean = dir.path().join("clean.mcap");
    simulate(&clean_s, &clean, &Options::default()).unwrap();
    let p = probes(&clean_s);
    for (key, value, volts_rms) in [
        (
            "noise.tilt_rad_rms",
            "2e-5",
            2e-5 / p.tilt_noise_per_gap_noise() * p.sensitivity,
        ),
        ("noise.gap_um_rms", "0.5", 0.5e-6 * p.sensitivity),
        ("noise.voltage_mv_rms", "3.0", 3e-3),
    ] {
        // tiny-gfc states tilt_rad_rms; swap in the way of stating noise under test.
        let text = std::fs::read_to_string("fixtures/tiny-gfc.toml")
            .unwrap()
            .replace(
                "tilt_rad_rms = 1e-5",
                &format!("{} = {value}", key.trim_start_matches("noise.")),
            );
        let s = Scenario::from_toml(
            &text,
            "tiny",
            &base.map(|(k, v)| (k.to_string(), v.to_string())),
        )
        .unwrap();
        let noisy = dir.path().join("noisy.mcap");
        simulate(&s, &noisy, &Options::default()).unwrap();
        let got = noise_rms(&noisy, &clean);
        // 30000 draws: the RMS estimate's own spread is 0.4 %.
        assert!(
            (got / volts_rms - 1.0).abs() < 0.02,
            "{key} = {value}: measured {got} V, asked {volts_rms} V"
        );
    }
}

#[test]
fn same_scenario_and_seed_give_identical_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a.mcap"), dir.path().join("b.mcap"));
    let s = scenario(&[]);
    simulate(&s, &a, &Options::default()).unwrap();
    simulate(&s, &b, &Options::default()).unwrap();
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    let c = dir.path().join("c.mcap");
    simulate(&scenario(&[("seed", "8")]), &c, &Options::default()).unwrap();
    assert_ne!(std::fs::read(&a).unwrap(), std::fs::read(&c).unwrap());
}

#[test]
fn the_fixture_recording_is_reproduced_exactly() {
    // fixtures/tiny-gfc.mcap is what `crackrig simulate fixtures/tiny-gfc.toml`
    // wrote; regenerate it (and fixtures/tiny-gfc.info.txt) when the output is
    // meant to change: CRACKRIG_BLESS=1 cargo test --release --test rig simulate::
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("tiny-gfc.mcap");
    simulate(&scenario(&[]), &path, &Options::default()).unwrap();
    let info = crackrig::record::info(&path)
        .unwrap()
        .text(&Default::default())
        .replace(&path.display().to_string(), "tiny-gfc.mcap");
    if std::env::var_os("CRACKRIG_BLESS").is_some() {
        std::fs::copy(&path, "fixtures/tiny-gfc.mcap").unwrap();
        std::fs::write("fixtures/tiny-gfc.info.txt", &info).unwrap();
    }
    let want = std::fs::read("fixtures/tiny-gfc.mcap").unwrap();
    assert!(want.len() < 1_000_000);
    assert!(
        std::fs::read(&path).unwrap() == want,
        "the recording changed: see the comment above"
    );
    assert_eq!(
        info,
        std::fs::read_to_string("fixtures/tiny-gfc.info.txt").unwrap()
    );
    assert_doctor_clean(Path::new("fixtures/tiny-gfc.mcap"));
}

/// Asserts that the recording at `path` is clean under the doctor, that no
/// two chunks share a log time (`mcap info` counts that as an overlap) and
/// that every probe block is logged at its last sample.
fn assert_doctor_clean(path: &Path) {
    let d = crackrig::record::doctor::doctor_file(path).unwrap();
    assert!(d.clean, "{}: {:#?}", path.display(), d.problems);
    let bytes = std::fs::read(path).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let chunks: Vec<_> = summary
        .chunk_indexes
        .iter()
        .map(|c| (c.message_start_time, c.message_end_time))
        .collect();
    assert!(
        chunks.windows(2).all(|w| w[0].1 < w[1].0),
        "{}: chunks overlap: {chunks:?}",
        path.display()
    );
    let rec = Recording::open(path).unwrap();
    let mut blocks = 0;
    for m in rec.messages() {
        let m = m.unwrap();
        if let Decoded::Probes(b) = m.decode().unwrap() {
            let last = b.first_sample + b.probe_a.len() as u64 - 1;
            let want = crackrig::record::proto::ns_from_s(last as f64 / b.sample_rate_hz);
            assert_eq!(
                m.log_time_ns,
                want,
                "{}: block {}",
                path.display(),
                m.sequence
            );
            assert_eq!(m.publish_time_ns, want);
            blocks += 1;
        }
    }
    assert!(blocks > 0, "{}", path.display());
}

#[test]
fn every_bundled_scenario_records_in_log_time_order_and_doctor_clean() {
    let dir = tempfile::tempdir().unwrap();
    let mut recorded = Vec::new();
    let mut entries: Vec<_> = std::fs::read_dir("scenarios")
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    entries.sort();
    for file in entries {
        let text = std::fs::read_to_string(&file).unwrap();
        // Rig files (no name) and sweeps are not scenarios.
        let is_scenario = text.lines().any(|l| l.starts_with("name"))
            && !text.lines().any(|l| l.trim() == "[sweep]");
        if !is_scenario {
            continue;
        }
        let s = Scenario::from_file(&file, &[]).unwrap();
        let out = dir.path().join(format!("{}.mcap", s.name));
        simulate(&s, &out, &Options::default()).unwrap();
        assert_doctor_clean(&out);
        recorded.push(s.name);
    }
    assert!(recorded.len() >= 5, "{recorded:?}");
}

#[test]
fn a_sweeps_recordings_are_doctor_clean() {
    let dir = tempfile::tempdir().unwrap();
    let out = crackrig(&[
        "sweep",
        "fixtures/tiny-sweep.toml",
        "--out",
        dir.path().to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", out.stderr);
    let mut n = 0;
    for e in std::fs::read_dir(dir.path()).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "mcap") {
            assert_doctor_clean(&p);
            n += 1;
        }
    }
    assert_eq!(n, 4);
}

#[test]
fn bad_scenarios_fail_by_name_and_leave_nothing_behind() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.mcap");
    let o = out.to_str().unwrap();
    let cases: &[(&[&str], &[&str])] = &[
        (&["--set", "crack.dept_pct=30"], &["dept_pct"]),
        (
            &["--set", "crack.depth_pct=75"],
            &["crack.depth_pct", "75", "60"],
        ),
        (
            &["--set", "crack.location_mm=95"],
            &["crack.location_mm", "95", "88.9"],
        ),
        (
            &["--set", "daq.sample_rate_hz=400"],
            &["daq.sample_rate_hz", "400", "539"],
        ),
        (
            &["--set", "noise.tilt_rad_rms=-1e-5"],
            &["noise.tilt_rad_rms", "-0.00001"],
        ),
        (&["--set", "depth"], &["--set", "depth"]),
    ];
    for (extra, needles) in cases {
        let mut args = vec!["simulate", "fixtures/tiny-gfc.toml", "-o", o];
        args.extend_from_slice(extra);
        let r = crackrig(&args);
        let err = &r.stderr;
        assert!(!r.status.success(), "{extra:?} should fail");
        for n in *needles {
            assert!(err.contains(n), "{extra:?}: {err:?} lacks {n:?}");
        }
        assert_eq!(
            std::fs::read_dir(dir.path()).unwrap().count(),
            0,
            "{extra:?} left a file"
        );
    }
    let r = crackrig(&["simulate", "fixtures/no-such.toml", "-o", o]);
    assert!(!r.status.success() && r.stderr.contains("no-such.toml"));
    // An existing output is refused unless --force.
    std::fs::write(&out, "keep").unwrap();
    let r = crackrig(&["simulate", "fixtures/tiny-gfc.toml", "-o", o]);
    assert!(!r.status.success() && r.stderr.contains("--force"));
    assert_eq!(std::fs::read(&out).unwrap(), b"keep");
}

#[test]
fn unstable_profiles_stop_or_are_recorded_as_truth() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("u.mcap");
    // Above the forward critical speed (~108 Hz for this crack).
    let s = scenario(&[("speed.start_hz", "130.0"), ("daq.sample_rate_hz", "2000")]);
    let e = simulate(&s, &out, &Options::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("unstable") && e.contains("on_unstable"), "{e}");
    assert!(!out.exists());
    let s = scenario(&[
        ("speed.start_hz", "130.0"),
        ("daq.sample_rate_hz", "2000"),
        ("run.on_unstable", "record"),
    ]);
    let summary = simulate(&s, &out, &Options::default()).unwrap();
    assert!(summary.unstable_from_hz.is_some());
    let rec = Recording::open(&out).unwrap();
    let unstable = rec
        .messages()
        .filter_map(|m| match m.unwrap().decode().unwrap() {
            Decoded::TruthState(t) => Some(!t.stable),
            _ => None,
        })
        .all(|u| u);
    assert!(unstable);
}

#[test]
fn python_mcap_reader_decodes_every_channel_metadata_and_attachment() {
    // A reader nobody here wrote: the `mcap` package with
    // `mcap-protobuf-support`, which .ci/run installs with pip.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.mcap");
    simulate(&scenario(&[]), &path, &Options::default()).unwrap();
    let stdout = python3(&[
        Path::new("tests/python/check_mcap.py").as_os_str(),
        path.as_os_str(),
    ]);
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    let rec = Recording::open(&path).unwrap();
    for ch in rec.channels() {
        assert_eq!(
            v["messages"][&ch.topic].as_u64(),
            Some(ch.message_count),
            "{}",
            ch.topic
        );
    }
    let names: Vec<&str> = v["attachments"]
        .as_array()
        .unwrap()
        .iter()
        .map(|a| a["name"].as_str().unwrap())
        .collect();
    assert!(
        names.contains(&"scenario.toml") && names.contains(&"truth.json"),
        "{names:?}"
    );
    let meta: Vec<&str> = v["metadata"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m.as_str().unwrap())
        .collect();
    assert!(
        meta.contains(&"crackrig") && meta.contains(&"truth"),
        "{meta:?}"
    );
}

#[test]
fn dwell_steps_reproduce_the_harmonic_balance_bode_on_the_revolution_channel() {
    // What a monitoring system computes (/rig/revolution, from noisy
    // recorded volts) against the model's steady state at each dwell level.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("dwell.mcap");
    let text = std::fs::read_to_string("fixtures/tiny-gfc.toml")
        .unwrap()
        .replace(
            "profile = \"constant\"\nstart_hz = 53.9\nduration_s = 2.0",
            "profile = \"dwell\"\nspeeds_hz = [53.8, 54.0, 54.2]\nsettle_s = 4.0\nrecord_s = 1.0",
        );
    let s = Scenario::from_toml(&text, "dwell", &[]).unwrap();
    simulate(&s, &path, &Options::default()).unwrap();
    let rotor = Rotor::new(&s.rig, &s.crack).unwrap();
    let rec = Recording::open(&path).unwrap();
    let revs: Vec<(f64, f64)> = rec
        .messages()
        .filter_map(|m| {
            let m = m.unwrap();
            match m.decode().unwrap() {
                Decoded::Revolution(r) => Some((m.log_time_ns as f64 * 1e-9, r.tilt_2x_rad)),
                _ => None,
            }
        })
        .collect();
    let windows: Vec<_> = s.profile().record_windows().cloned().collect();
    assert_eq!(windows.len(), 3);
    for w in windows {
        let inside: Vec<f64> = revs
            .iter()
            .filter(|r| r.0 > w.start_s && r.0 <= w.end_s)
            .map(|r| r.1)
            .collect();
        let mean = inside.iter().sum::<f64>() / inside.len() as f64;
        let hb = rotor.steady_state(w.speed_hz_start).tilt_2x.amplitude();
        // 1e-5 rad of tilt noise over ~50 revolutions, and 4 s of settling
        // (e^-8 of the step's transient): within 0.5 %.
        assert!(
            (mean / hb - 1.0).abs() < 5e-3,
            "{} Hz: {mean:e} vs {hb:e}",
            w.speed_hz_start
        );
    }
}
