//! The rig as built and its calibration, end to end: a machine that differs
//! from its drawing, simulated; a tap test and a slow roll of it, healthy,
//! calibrated by `crackdiag calibrate` from the signals alone; and the
//! cracked run-up diagnosed with the drawing and with the calibrated rig.
//! Each check compares with a number the calibration never saw: the
//! model's natural frequencies at rest of the machine as built, the
//! as-built modulus and damping, the runout put into the scenario.

use crate::common;

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use crate::common::{FAILURE, crackdiag};
use crackrig::calibrate::rig_file::CalibratedRig;
use crackrig::calibrate::session::{self, Outcome};
use crackrig::diagnose::{self, Options};
use crackrig::dynamics::Rotor;
use crackrig::dynamics::rest::modes_at_rest;
use crackrig::scenario::Scenario;

const AS_BUILT: &str = "scenarios/as-built-gfc-22pct-55mm-runup.toml";
const TAP: (&str, &str) = ("speed", "{ profile = \"tap\" }");
const SLOW_ROLL: (&str, &str) = (
    "speed",
    "{ profile = \"constant\", start_hz = 3.0, duration_s = 20.0 }",
);
const HEALTHY: (&str, &str) = ("crack.model", "none");

fn dir() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join("calibrate");
        std::fs::create_dir_all(&d).unwrap();
        d
    })
}

fn scenario(file: &str, overrides: &[(&str, &str)]) -> Scenario {
    let o: Vec<(String, String)> = overrides
        .iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect();
    Scenario::from_file(Path::new(file), &o).unwrap()
}

/// Simulates `file` with `overrides` into the test directory as `name`.
fn record(name: &str, file: &str, overrides: &[(&str, &str)]) -> PathBuf {
    let out = dir().join(name);
    let s = scenario(file, overrides);
    crackrig::simulate::simulate(&s, &out, &Default::default()).unwrap();
    out
}

/// The example machine's tap test, slow roll and cracked run-up, and the
/// calibration on the first two (made once per test binary).
struct Machine {
    tap: PathBuf,
    slow_roll: PathBuf,
    run_up: PathBuf,
    outcome: Outcome,
}

fn machine() -> &'static Machine {
    static M: OnceLock<Machine> = OnceLock::new();
    M.get_or_init(|| {
        let tap = record("tap.mcap", AS_BUILT, &[HEALTHY, TAP]);
        let slow_roll = record("slow-roll.mcap", AS_BUILT, &[HEALTHY, SLOW_ROLL]);
        let run_up = record("run-up.mcap", AS_BUILT, &[]);
        let outcome = session::calibrate(&[&tap, &slow_roll]).unwrap();
        Machine {
            tap,
            slow_roll,
            run_up,
            outcome,
        }
    })
}

fn std_of(o: &Outcome, key: &str) -> f64 {
    o.rig.uncertainty.std_of(key).unwrap()
}

#[test]
fn the_tap_tests_ring_down_has_the_machines_natural_frequencies_at_rest() {
    let m = machine();
    let s = scenario(AS_BUILT, &[HEALTHY, TAP]);
    let truth = modes_at_rest(&Rotor::new(&s.as_built.rig, &s.crack).unwrap());
    let fit = m.outcome.ring_down.as_ref().unwrap();
    // The uncracked rotor at rest has two distinct frequencies, each a
    // degenerate pair (one per bending plane): both must be found.
    assert_eq!(fit.modes.len(), 2, "{:?}", fit.modes);
    for (f, t) in fit.modes.iter().zip([&truth[0], &truth[2]]) {
        let z = (f.frequency_hz - t.natural_frequency_hz) / f.frequency_std_hz;
        assert!(
            z.abs() < 4.0,
            "{} Hz vs {} Hz: {z} sigma",
            f.frequency_hz,
            t.natural_frequency_hz
        );
        // And the drawing's frequency is far away: the 1 % softer shaft
        // moves the first mode by 0.5 % (0.6 Hz), many sigma.
        let zd = (f.damping_ratio - t.damping_ratio) / f.damping_ratio_std;
        assert!(
            zd.abs() < 4.0,
            "damping ratio {} vs {}",
            f.damping_ratio,
            t.damping_ratio
        );
    }
    let nominal = modes_at_rest(&Rotor::new(&s.rig, &s.crack).unwrap());
    let f1 = &fit.modes[0];
    assert!((f1.frequency_hz - nominal[0].natural_frequency_hz).abs() > 20.0 * f1.frequency_std_hz);
}

#[test]
fn calibration_finds_the_as_built_modulus_and_damping_not_the_drawings() {
    let o = &machine().outcome;
    let s = scenario(AS_BUILT, &[]);
    let e_true = s.as_built.rig.youngs_modulus * 1e-9;
    let e = o.rig.rig.youngs_modulus * 1e-9;
    let se = std_of(o, "youngs_modulus_gpa");
    assert!((e - e_true).abs() < 4.0 * se, "E {e} +- {se} vs {e_true}");
    assert!((e - 207.0).abs() > 20.0 * se, "E {e} is the drawing's");
    let beta = o.rig.rig.damping_beta;
    let sb = std_of(o, "damping_beta");
    let b_true = s.as_built.rig.damping_beta;
    assert!(
        (beta - b_true).abs() < 4.0 * sb,
        "beta {beta} +- {sb} vs {b_true}"
    );
    assert!((beta - 0.010).abs() > 10.0 * sb);
    // What it cannot know is said, not guessed.
    let not: Vec<&str> = o
        .rig
        .not_identified
        .iter()
        .map(|(k, _)| k.as_str())
        .collect();
    assert!(not.contains(&"support_stiffness_n_per_m"), "{not:?}");
    assert!(not.contains(&"probes.sensitivity_v_per_mm"), "{not:?}");
    assert!(o.rig.warnings.is_empty(), "{:?}", o.rig.warnings);
}

#[test]
fn a_flexible_support_is_found_where_the_drawing_has_none() {
    // The same machine on a tilt spring of 3e4 N m/rad at the clamp: the
    // two modes move by different factors, which the modulus alone cannot.
    let k_t = 3e4;
    let set = ("as_built.support_tilt_stiffness_n_m_per_rad", "3e4");
    let tap = record("tap-flexible.mcap", AS_BUILT, &[HEALTHY, TAP, set]);
    let o = session::calibrate(&[&tap]).unwrap();
    let k = o.rig.rig.support_tilt_stiffness;
    assert!(
        k.is_finite(),
        "support kept rigid: {:?}",
        o.rig.not_identified
    );
    // The key's 1-sigma is of the stiffness itself, in N m/rad.
    let sk = std_of(&o, "support_tilt_stiffness_n_m_per_rad");
    assert!((k - k_t).abs() < 4.0 * sk, "k_t {k} +- {sk} vs {k_t}");
    let e = o.rig.rig.youngs_modulus * 1e-9;
    let se = std_of(&o, "youngs_modulus_gpa");
    assert!((e - 204.93).abs() < 4.0 * se, "E {e} +- {se}");
}

#[test]
fn the_slow_roll_measures_the_runout_that_was_put_in() {
    let o = &machine().outcome;
    let r = o.rig.runout.as_ref().unwrap();
    let s = scenario(AS_BUILT, &[]);
    for (k, put) in s.as_built.probes.runout.iter().enumerate() {
        for order in [1u32, 2] {
            let term = r.probes[k].iter().find(|t| t.order == order).unwrap();
            let want = put
                .iter()
                .find(|t| t.order == order)
                .map_or(num_complex::Complex::new(0.0, 0.0), |t| {
                    num_complex::Complex::from_polar(t.amplitude, t.phase)
                });
            // The monitoring side reads gaps through the nominal
            // sensitivity, so a probe S % hot shows its runout S % large.
            let gain = s.as_built.probes.sensitivities[k] / s.probes.sensitivity;
            // 1X also holds the imbalance's quasi-static response at
            // 3 Hz, (3 / 117)^2 of its static deflection: well under 1 nm.
            let err = (term.gap_m - want * gain).norm();
            assert!(
                err < 4.0 * term.std_m * std::f64::consts::SQRT_2,
                "probe {k} {order}X: {:?} vs {:?} ({err:e} m, sigma {:e})",
                term.gap_m,
                want * gain,
                term.std_m
            );
        }
    }
}

#[test]
fn runout_compensation_leaves_a_healthy_run_up_without_2x() {
    let m = machine();
    let healthy = record("healthy-run-up.mcap", AS_BUILT, &[HEALTHY]);
    let opts = Options::default();
    // The drawing alone: the probe's 2X runout is a 2X far above the
    // noise, but one that does not resonate below the uncracked rig's
    // resonance, so it is not called a crack.
    let (nominal, _) = diagnose::diagnose(&healthy, &opts).unwrap();
    assert!(
        nominal.detection.detected,
        "a 1 um 2X runout is far above 5e-5 rad of noise"
    );
    assert!(
        !nominal.detected && nominal.estimate.is_none(),
        "{:?}",
        nominal.fault
    );
    // Compensated: nothing left to detect.
    let rig = &m.outcome.rig;
    let (cal, _) = diagnose::diagnose_with(&healthy, &opts, Some((rig, "rig"))).unwrap();
    assert!(!cal.detected, "{:?}", cal.detection);
    assert!(cal.rig.runout_compensated);
}

#[test]
fn the_calibrated_rig_diagnoses_what_the_drawing_cannot() {
    let m = machine();
    let opts = Options::default();
    let (nominal, _) = diagnose::diagnose(&m.run_up, &opts).unwrap();
    let en = nominal.error.unwrap();
    // The physics demands a large error on the drawing: a 1 % modulus
    // error moves the 2X resonance almost as far as the crack does.
    assert!(en.depth_pp.abs() > 3.0, "nominal error {en:?}: a leak?");
    let rig = &m.outcome.rig;
    let (d, _) = diagnose::diagnose_with(&m.run_up, &opts, Some((rig, "rig"))).unwrap();
    let e = d.error.unwrap();
    assert!(e.depth_pp.abs() < 2.0, "{e:?}");
    assert!(e.location_mm.abs() < 4.45, "{e:?}");
    let f = d.fit.as_ref().unwrap();
    // The stated 95 % region covers the truth.
    let (sd, sl, rho) = (f.depth_std_pp, f.location_std_mm, f.correlation);
    let (x, y) = (e.depth_pp / sd, e.location_mm / sl);
    let m2 = (x * x - 2.0 * rho * x * y + y * y) / (1.0 - rho * rho);
    assert!(
        m2 < 5.991,
        "Mahalanobis^2 {m2} ({e:?}, {sd} pp, {sl} mm, rho {rho})"
    );
    // The calibration's own uncertainty is part of what is stated.
    assert!(f.calibration_depth_std_pp > 0.0 && f.calibration_depth_std_pp <= sd);
}

#[test]
fn calibrating_on_a_cracked_machine_warns_that_it_is_not_healthy() {
    let m = machine();
    let o = session::calibrate(&[&m.tap, &m.slow_roll, &m.run_up]).unwrap();
    assert!(
        o.rig
            .warnings
            .iter()
            .any(|w| w.contains("not healthy") && w.contains("2X resonance")),
        "{:?}",
        o.rig.warnings
    );
}

/// `crackdiag diagnose` of the cracked run-up on a rig file with `text`.
fn diagnose_on(name: &str, text: &str) -> common::Run {
    let path = dir().join(name);
    std::fs::write(&path, text).unwrap();
    crackdiag(&[
        "diagnose",
        machine().run_up.to_str().unwrap(),
        "--rig",
        path.to_str().unwrap(),
    ])
}

#[test]
fn a_rig_that_cannot_be_the_recorded_machine_is_refused_by_name() {
    let m = machine();
    let mut wrong: CalibratedRig = m.outcome.rig.clone();
    wrong.table.shaft_diameter_mm = Some(11.22);
    wrong.rig = wrong.table.to_rig().unwrap();
    let run = diagnose_on("wrong-diameter.toml", &wrong.to_toml());
    let err = run.failed_with(FAILURE, "diagnose with a rig of another diameter");
    assert!(
        err.contains("shaft_diameter_mm") && err.contains("11.22"),
        "{err}"
    );
    assert!(run.stdout_text().is_empty());
    // Runout for two probes cannot be of a three-probe recording.
    let two: String = m
        .outcome
        .rig
        .to_toml()
        .lines()
        .filter(|l| !l.starts_with("probe_c"))
        .map(|l| format!("{l}\n"))
        .collect();
    let run = diagnose_on("two-probes.toml", &two);
    let err = run.failed_with(FAILURE, "diagnose with runout for two probes");
    assert!(
        err.contains("runout_compensation") && err.contains("probe_c"),
        "{err}"
    );
    // A tap test is not something to diagnose; it says what it is for.
    let run = crackdiag(&["diagnose", m.tap.to_str().unwrap()]);
    let err = run.failed_with(FAILURE, "diagnose a tap test");
    assert!(err.contains("crackdiag calibrate"), "{err}");
}

#[test]
fn calibrate_writes_a_rig_file_that_diagnose_reads_back() {
    let m = machine();
    let out = dir().join("rig-calibrated.toml");
    let _ = std::fs::remove_file(&out);
    let run = crackdiag(&[
        "calibrate",
        m.tap.to_str().unwrap(),
        m.slow_roll.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    let text = run.succeeded("calibrate");
    assert!(
        text.contains("youngs_modulus_gpa") && text.contains("runout"),
        "{text}"
    );
    let back = CalibratedRig::read(&out).unwrap();
    assert_eq!(back.rig, m.outcome.rig.rig);
    // Refuses to replace it without --force, and writes nothing.
    let again = crackdiag(&[
        "calibrate",
        m.tap.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    again.failed_with(FAILURE, "calibrate over an existing file");
    assert_eq!(CalibratedRig::read(&out).unwrap().rig, back.rig);
    let d = crackdiag(&[
        "diagnose",
        m.run_up.to_str().unwrap(),
        "--rig",
        out.to_str().unwrap(),
        "--json",
    ])
    .succeeded("diagnose --rig");
    let v: serde_json::Value = serde_json::from_str(&d).unwrap();
    assert_eq!(v["rig"]["source"], "calibrated");
    assert_eq!(v["rig"]["runout_compensated"], true);
}

#[test]
fn calibration_does_not_look_at_the_truth() {
    let m = machine();
    // The slow roll without /truth/..., the truth record and the
    // attachments (which hold the scenario and its [as_built]).
    let bytes = std::fs::read(&m.slow_roll).unwrap();
    let bare = dir().join("slow-roll-no-truth.mcap");
    common::rewrite_recording(
        &bytes,
        &bare,
        |msg| (!msg.channel.topic.starts_with("/truth")).then_some(msg.log_time),
        |name| name == "crackrig",
    );
    let with = session::calibrate(&[&m.slow_roll]).unwrap();
    let without = session::calibrate(&[&bare]).unwrap();
    assert_eq!(with.rig.runout, without.rig.runout);
}
