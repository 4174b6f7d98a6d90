//! A rub at the seal face (`[rub]`, `src/faults/rub.rs`) and the sub-stepped,
//! event-aware integrator under it (`src/dynamics/substep.rs`): convergence
//! against fine-step references, a static closed form, friction's backward
//! whirl against a crack's forward 2X, an unreachable clearance, and the
//! edges (scenario errors, truth).

use std::path::Path;

use crate::common::{FAILURE, crackrig};
use crackrig::analysis::signals::TiltSeries;
use crackrig::analysis::spectrum::full_spectrum;
use crackrig::dynamics::integrate::{ConstantSpeed, Imbalance, SpeedProfile, StateVector};
use crackrig::dynamics::loads::Load;
use crackrig::dynamics::stepper::{Stepper, steady_initial_state};
use crackrig::dynamics::substep::{Resolution, SubStepper};
use crackrig::faults::rub::{RubSpec, SealRub};
use crackrig::record::Recording;
use crackrig::scenario::Scenario;
use crackrig::{C45Convention, Crack, CrackModel, Rig, Rotor};

const FS: f64 = 10_000.0;

/// The largest state difference, relative to the largest state of the run,
/// that the production resolution may leave against a fine-step reference:
/// the order of the exact stepper's own bound (2e-5,
/// `src/dynamics/stepper.rs`), and on the bundled example (tilts of 3e-4
/// rad) 1e-8 rad, a hundredth of its noise and of a 16-bit ADC's step.
const TOLERANCE: f64 = 5e-5;

const IMBALANCE: Imbalance = Imbalance {
    mass_eccentricity: 1e-5,
    phase: 0.0,
};

/// The bundled example's rub (scenarios/rub-runup.toml) with its clearance,
/// stiffness and friction replaced.
fn spec(clearance_um: f64, stiffness: f64, friction: f64) -> RubSpec {
    RubSpec {
        clearance: clearance_um * 1e-6,
        contact_stiffness: stiffness,
        friction,
        radius: 0.035,
        stator_tilt: 0.0,
        stator_angle: 0.0,
    }
}

fn uncracked() -> Rotor {
    Rotor::undamaged(&Rig::paper()).unwrap()
}

fn rub_loads(spec: RubSpec, rotor: &Rotor) -> Vec<Box<dyn Load>> {
    vec![Box::new(SealRub::new(spec, rotor))]
}

/// The states after each of `samples` steps from `y0`.
fn trajectory(
    st: &mut SubStepper,
    profile: &impl SpeedProfile,
    y0: StateVector,
    samples: u64,
) -> Vec<StateVector> {
    let mut y = y0;
    (0..samples)
        .map(|k| {
            y = st.step(profile, k, &y);
            y
        })
        .collect()
}

/// The largest state difference over a run, relative to the largest
/// displacement and tilt of the reference.
fn worst_relative(a: &[StateVector], reference: &[StateVector]) -> f64 {
    let scale = reference
        .iter()
        .map(|y| y.fixed_rows::<4>(0).norm())
        .fold(0.0, f64::max);
    let worst = a
        .iter()
        .zip(reference)
        .map(|(x, y)| (x - y).fixed_rows::<4>(0).norm())
        .fold(0.0, f64::max);
    worst / scale
}

/// At 60 Hz with the bundled example's rub the face touches once a
/// revolution (two switches a turn). With the switches located, the state
/// converges to a fine-step reference at RK4's fourth order; stepped over
/// blindly, the kinks cost it two orders. The production resolution is
/// within [`TOLERANCE`] of the reference.
#[test]
fn rub_integration_converges_at_fourth_order_with_its_switches_located() {
    let rotor = uncracked();
    let sp = spec(11.0, 3e5, 0.2);
    let profile = ConstantSpeed {
        speed_hz: 60.0,
        angle0: 0.0,
    };
    let y0 = steady_initial_state(&rotor, IMBALANCE, 60.0, 0.0);
    let samples = 5_000;
    let uniform = |m: u32, events: bool| {
        let mut st = SubStepper::with_substeps(&rotor, IMBALANCE, rub_loads(sp, &rotor), FS, m)
            .with_events(events);
        let out = trajectory(&mut st, &profile, y0, samples);
        (out, st.events_located(), st.engaged_s()[0])
    };
    let (reference, events, engaged) = uniform(128, true);
    // Once a revolution: contact made and lost at 60 Hz over 0.5 s.
    assert!((55..=65).contains(&events), "{events} switches");
    let fraction = engaged / 0.5;
    assert!((0.1..0.3).contains(&fraction), "in contact {fraction}");

    let errors = |events: bool| -> Vec<f64> {
        [2, 4, 8]
            .map(|m| worst_relative(&uniform(m, events).0, &reference))
            .to_vec()
    };
    let (located, blind) = (errors(true), errors(false));
    for w in located.windows(2) {
        // Halving the step divides the error by 2^4 = 16 at fourth order.
        assert!(w[0] / w[1] > 11.0, "located: {located:?}");
    }
    for w in blind.windows(2) {
        assert!(w[0] / w[1] < 6.0, "blind: {blind:?}");
    }
    assert!(blind[2] > 10.0 * located[2], "{blind:?} vs {located:?}");

    let mut st = SubStepper::new(&rotor, IMBALANCE, rub_loads(sp, &rotor), FS, 60.0);
    assert_eq!(
        st.resolution(),
        Resolution {
            substeps: 2,
            contact_split: 1
        }
    );
    let production = trajectory(&mut st, &profile, y0, samples);
    let err = worst_relative(&production, &reference);
    assert!(err < TOLERANCE, "production resolution: {err:e}");
    let engaged_err = (st.engaged_s()[0] - engaged).abs();
    assert!(
        engaged_err < 1e-6,
        "time in contact off by {engaged_err:e} s"
    );
}

/// A stiffer contact (2e6 N/m) is cut into pieces while engaged; through a
/// short stretch of the bundled run-up the production resolution stays
/// within [`TOLERANCE`] of a uniformly fine reference. There the error is
/// the free flight's (2.3e-5 at the production's two sub-steps a sample,
/// 1.8e-6 at four), not the contact's.
#[test]
fn a_run_up_with_a_stiffer_rub_matches_the_fine_step_reference() {
    let s = Scenario::from_file(
        Path::new("scenarios/rub-runup.toml"),
        &[
            ("speed.start_hz".into(), "57.5".into()),
            ("speed.end_hz".into(), "58.5".into()),
            ("rub.contact_stiffness_n_per_m".into(), "2e6".into()),
            ("rub.friction_coefficient".into(), "0.1".into()),
        ],
    )
    .unwrap();
    let rotor = crackrig::simulate::machine(&s).unwrap();
    let profile = s.profile();
    let samples = (profile.duration_s() * FS) as u64;
    let y0 = steady_initial_state(&rotor, s.imbalance, profile.speed_hz_at(0.0), 0.0);
    let loads = || s.faults().loads(&rotor, profile.max_speed_hz()).unwrap();
    let mut fine = SubStepper::with_substeps(&rotor, s.imbalance, loads(), FS, 48);
    let reference = trajectory(&mut fine, &profile, y0, samples);
    let mut st = SubStepper::new(&rotor, s.imbalance, loads(), FS, profile.max_speed_hz());
    assert!(st.resolution().contact_split > 1, "{:?}", st.resolution());
    let production = trajectory(&mut st, &profile, y0, samples);
    assert!(st.events_located() > 100, "{}", st.events_located());
    let err = worst_relative(&production, &reference);
    assert!(err < TOLERANCE, "{err:e}");
    let duration = samples as f64 / FS;
    let (a, b) = (st.engaged_s()[0] / duration, fine.engaged_s()[0] / duration);
    assert!(
        a > 0.02 && (a - b).abs() < 1e-5,
        "contact fraction {a} vs {b}"
    );
}

/// Nearly at rest, gravity sags the rotor so that its face presses on the
/// seal at the bottom. Without friction, the tilt in the plane of gravity
/// solves, by hand for the clamped shaft with the rotor beyond its end,
/// `gamma = C_gu m g + C_gg M` with `M = -k R (R gamma - c)` the contact's
/// moment: the shaft's tilt stiffness and the contact's `k R^2` in
/// parallel, `gamma = (C_gu m g + C_gg k R c) / (1 + C_gg k R^2)`, where
/// `C_gg = L / EI` and `C_gu = (L^2 / 2 + e L) / EI`.
#[test]
fn the_static_sag_on_the_seal_is_the_parallel_stiffness_closed_form() {
    let rig = Rig::paper();
    let rotor = uncracked();
    let (l, e) = (rig.shaft_length, rig.com_offset);
    let ei = rig.youngs_modulus * std::f64::consts::PI * rig.shaft_diameter.powi(4) / 64.0;
    let (c_gg, c_gu) = (l / ei, (0.5 * l * l + e * l) / ei);
    let weight = rig.rotor_mass * rig.gravity;
    let (k, r, c) = (1e6, 0.035, 5e-6);
    let free_sag = c_gu * weight;
    assert!(r * free_sag > 1.5 * c, "the sag must close the clearance");
    let want = (c_gu * weight + c_gg * k * r * c) / (1.0 + c_gg * k * r * r);

    let speed = 2.0;
    let profile = ConstantSpeed {
        speed_hz: speed,
        angle0: 0.0,
    };
    let none = Imbalance::default();
    let settle = |sp: RubSpec| {
        let mut st = SubStepper::new(&rotor, none, rub_loads(sp, &rotor), FS, speed);
        let y0 = steady_initial_state(&rotor, none, speed, 0.0);
        let samples = 10_000;
        let y = *trajectory(&mut st, &profile, y0, samples).last().unwrap();
        let theta = profile.at(samples as f64 / FS).angle;
        let (s, co) = theta.sin_cos();
        (co * y[2] - s * y[3], s * y[2] + co * y[3])
    };
    let (g_xi, g_eta) = settle(RubSpec {
        clearance: c,
        contact_stiffness: k,
        friction: 0.0,
        radius: r,
        stator_tilt: 0.0,
        stator_angle: 0.0,
    });
    // The tilt that swings the face's bottom (+xi) towards the stator.
    let err = (g_eta - want).abs() / want;
    assert!(
        err < 1e-3,
        "tilt {g_eta:e} vs closed form {want:e} ({err:e})"
    );
    assert!(g_xi.abs() < 1e-2 * want, "out of plane {g_xi:e}");
    // The same run with a clearance it cannot reach sags freely.
    let (_, free) = settle(spec(2000.0, k, 0.0));
    assert!(
        (free - free_sag).abs() < 1e-3 * free_sag,
        "{free:e} vs {free_sag:e}"
    );
}

/// Backward share of a run at constant speed after one second: of the 2X
/// line and of the whole full spectrum (the sag removed); and the largest
/// tilt [rad].
fn whirl(rotor: &Rotor, loads: Vec<Box<dyn Load>>, speed_hz: f64) -> (f64, f64, f64) {
    let profile = ConstantSpeed {
        speed_hz,
        angle0: 0.0,
    };
    let mut y = steady_initial_state(rotor, IMBALANCE, speed_hz, 0.0);
    let (settle, window) = (10_000u64, 20_000u64);
    let mut ts = TiltSeries {
        t0: 0.0,
        sample_rate_hz: FS,
        xi: Vec::new(),
        eta: Vec::new(),
    };
    let mut largest: f64 = 0.0;
    let mut exact = Stepper::new(rotor, IMBALANCE, FS, &profile);
    let mut sub =
        (!loads.is_empty()).then(|| SubStepper::new(rotor, IMBALANCE, loads, FS, speed_hz));
    for k in 0..settle + window {
        if k >= settle {
            let (s, c) = profile.at(k as f64 / FS).angle.sin_cos();
            let (xi, eta) = (c * y[2] - s * y[3], s * y[2] + c * y[3]);
            ts.xi.push(xi as f32);
            ts.eta.push(eta as f32);
            largest = largest.max(xi.hypot(eta));
        }
        y = match sub.as_mut() {
            Some(st) => st.step(&profile, k, &y),
            None => exact.step(&profile, k, &y),
        };
    }
    let spectrum = full_spectrum(&ts, 0.0, window as f64 / FS, 2000.0).unwrap();
    let line = |f: f64| spectrum.peak_near(f, 1.0).unwrap().amplitude_rad;
    let (f2, b2) = (line(2.0 * speed_hz), line(-2.0 * speed_hz));
    let (mut back, mut all) = (0.0, 0.0);
    for (f, a) in spectrum.freq_hz.iter().zip(&spectrum.amplitude_rad) {
        if f.abs() > 1.0 {
            all += a * a;
            if *f < 0.0 {
                back += a * a;
            }
        }
    }
    (b2 / (f2 + b2), back / all, largest)
}

/// Friction at the face opposes the spin at the contact point; through the
/// shaft's compliance its push turns the tilt backwards, against the spin.
/// A rub's 2X is a train of contact pulses at a nearly fixed point of the
/// face, which whirls both ways, while a crack's 2X is forward. With
/// friction the backward share of the whole spectrum grows, and where the
/// contact is heavier, friction drives the rotor into backward whirl.
#[test]
fn friction_drives_backward_whirl_and_a_crack_whirls_forward() {
    let rotor = uncracked();
    let speed = 58.0;
    let (dry, dry_all, dry_max) = whirl(&rotor, rub_loads(spec(11.0, 2e6, 0.0), &rotor), speed);
    let (wet, wet_all, _) = whirl(&rotor, rub_loads(spec(11.0, 2e6, 0.1), &rotor), speed);
    let rig = Rig::paper();
    let cracked = Rotor::new(
        &rig,
        &Crack::new(CrackModel::Gfc, 30.0, 20.0, C45Convention::Full, &rig).unwrap(),
    )
    .unwrap();
    let (crack, crack_all, _) = whirl(&cracked, Vec::new(), speed);
    assert!(
        crack < 1e-3 && crack_all < 1e-3,
        "crack {crack} {crack_all}"
    );
    assert!(dry > 0.3 && wet > 0.3, "2X backward share {dry} {wet}");
    assert!(
        wet_all > 2.0 * dry_all,
        "whole spectrum {wet_all} vs {dry_all}"
    );
    assert!(dry_max < 1e-3, "{dry_max}");

    // Heavier contact: bounded and forward without friction; with it, the
    // whirl is backward and grows far beyond the sag.
    let (_, still, still_max) = whirl(&rotor, rub_loads(spec(10.0, 3e5, 0.0), &rotor), 60.0);
    let (_, driven, driven_max) = whirl(&rotor, rub_loads(spec(10.0, 3e5, 0.3), &rotor), 60.0);
    assert!(still < 0.05 && still_max < 1e-3, "{still} {still_max}");
    assert!(driven > 0.99 && driven_max > 1e-2, "{driven} {driven_max}");
}

/// A clearance no tilt reaches leaves the state bit for bit as the same
/// stepper without the load: the contact's force is exactly zero out of
/// contact, and the steps do not depend on the switch. The recording is not
/// the same file as the run without `[rub]`: the truth names the rub, and
/// a run with a load takes RK4 rather than the exact exponential (which it
/// matches to the exact stepper's own error bound).
#[test]
fn an_unreachable_clearance_is_the_run_without_rub() {
    let rig = Rig::paper();
    let rotor = Rotor::new(
        &rig,
        &Crack::new(CrackModel::Gfc, 40.0, 6.35, C45Convention::Full, &rig).unwrap(),
    )
    .unwrap();
    let profile = ConstantSpeed {
        speed_hz: 53.9,
        angle0: 0.0,
    };
    let y0 = steady_initial_state(&rotor, IMBALANCE, 53.9, 0.0);
    let mut with = SubStepper::new(
        &rotor,
        IMBALANCE,
        rub_loads(spec(2000.0, 1e7, 0.3), &rotor),
        FS,
        53.9,
    );
    let mut without =
        SubStepper::with_resolution(&rotor, IMBALANCE, Vec::new(), FS, with.resolution());
    let a = trajectory(&mut with, &profile, y0, 10_000);
    let b = trajectory(&mut without, &profile, y0, 10_000);
    assert!(a == b, "the states differ");
    assert_eq!((with.events_located(), with.engaged_s()[0]), (0, 0.0));
    let mut exact = Stepper::new(&rotor, IMBALANCE, FS, &profile);
    let mut y = y0;
    let c: Vec<StateVector> = (0..10_000u64)
        .map(|k| {
            y = exact.step(&profile, k, &y);
            y
        })
        .collect();
    let err = worst_relative(&a, &c);
    assert!(err < 2e-5, "{err:e}");
}

/// The `[rub]` keys at the command line: a bad value names the field, the
/// value and the range and writes nothing; a run records the rub in the
/// truth metadata and its time in contact in truth.json.
#[test]
fn the_command_line_names_bad_keys_and_the_truth_records_the_rub() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("rub.mcap");
    let out_s = out.to_str().unwrap();
    for (set, parts) in [
        (
            "rub.friction_coefficient=2",
            &["rub.friction_coefficient", "2", "between 0 and 1"][..],
        ),
        (
            "rub.clearance_um=0",
            &["rub.clearance_um", "0", "greater than 0"],
        ),
        (
            "rub.radius_mm=50",
            &["rub.radius_mm", "50", "the rotor's face radius"],
        ),
    ] {
        let run = crackrig(&[
            "simulate",
            "scenarios/rub-runup.toml",
            "-o",
            out_s,
            "--set",
            set,
        ]);
        let err = run.failed_with(FAILURE, set);
        for p in parts {
            assert!(err.contains(p), "{set}: {err:?} should mention {p:?}");
        }
        assert!(!out.exists(), "{set}: a file was written");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    }
    crackrig(&[
        "simulate",
        "scenarios/rub-runup.toml",
        "-o",
        out_s,
        "--set",
        "speed.start_hz=58",
        "--set",
        "speed.end_hz=59",
    ])
    .succeeded("simulate");
    let rec = Recording::open(&out).unwrap();
    let meta = rec.metadata().unwrap();
    let truth = &meta.iter().find(|(n, _)| n == "truth").unwrap().1;
    assert_eq!(truth["faults"], "rub");
    assert_eq!(truth["fault_class"], "rub");
    assert_eq!(truth["rub.clearance_um"], "11");
    assert_eq!(truth["rub.contact_stiffness_n_per_m"], "300000");
    assert_eq!(truth["rub.friction_coefficient"], "0.2");
    let calibration = &meta.iter().find(|(n, _)| n == "crackrig").unwrap().1;
    assert!(!calibration.keys().any(|k| k.starts_with("rub")));
    let doc = rec
        .attachments()
        .unwrap()
        .into_iter()
        .find(|a| a.name == "truth.json")
        .unwrap();
    let doc: serde_json::Value = serde_json::from_slice(&doc.data).unwrap();
    let rub = &doc["faults"]["rub"];
    assert_eq!(doc["faults"]["present"], serde_json::json!(["rub"]));
    assert_eq!(rub["radius_mm"], 35.0);
    let fraction = rub["contact_fraction"].as_f64().unwrap();
    assert!(fraction > 0.05 && fraction < 0.5, "{fraction}");
}
