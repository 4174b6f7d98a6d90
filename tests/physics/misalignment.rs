//! A misaligned drive coupling on the virtual rig, against independent
//! numbers: at a slow speed the tilt is the support's static compliance
//! times the coupling's force, harmonic by harmonic; near the 2X resonance
//! the sub-stepped run is the harmonic-balance response of the linear rotor
//! to the same harmonic loads; a zero misalignment is byte for byte the run
//! without one; a rigid support and bad keys are refused by name; the
//! truth names the misalignment.

use crate::common;

use std::f64::consts::PI;
use std::path::Path;

use crackrig::Rotor;
use crackrig::dynamics::hz_to_rad;
use crackrig::dynamics::integrate::{ConstantSpeed, Imbalance, SpeedProfile, StateVector};
use crackrig::dynamics::stepper::steady_initial_state;
use crackrig::dynamics::substep::SubStepper;
use crackrig::faults::misalignment::{Misalignment, MisalignmentLoad, coupling_force};
use crackrig::rig::Rig;
use crackrig::scenario::Scenario;
use nalgebra::{Complex, Matrix4, Vector4};

type C64 = Complex<f64>;

/// The bundled example's support: a 3e6 N/m and a 2e4 N m/rad spring.
fn flexible() -> Rig {
    Rig {
        support_stiffness: 3.0e6,
        support_tilt_stiffness: 2.0e4,
        ..Rig::paper()
    }
}

fn misalignment() -> Misalignment {
    Misalignment {
        offset: 0.02e-3,
        angle: 1.0f64.to_radians(),
        direction: 30f64.to_radians(),
    }
}

/// Harmonic orders compared: backward and forward 1X, 2X and 3X.
const ORDERS: [i32; 6] = [-3, -2, -1, 1, 2, 3];

/// c_k of a complex signal sampled over whole revolutions at angles
/// `theta`: z = sum_k c_k e^{i k theta}.
fn dft(z: &[C64], theta: &[f64], k: i32) -> C64 {
    let sum: C64 = z
        .iter()
        .zip(theta)
        .map(|(z, th)| z * C64::from_polar(1.0, -(k as f64) * th))
        .sum();
    sum / z.len() as f64
}

/// The coupling force's harmonics in the inertial frame, k = -4..=4.
fn force_harmonics(m: &Misalignment, rig: &Rig) -> Vec<(i32, C64)> {
    let n = 4096;
    let theta: Vec<f64> = (0..n).map(|i| 2.0 * PI * i as f64 / n as f64).collect();
    let z: Vec<C64> = theta
        .iter()
        .map(|&th| {
            let f = coupling_force(m, rig, th);
            C64::new(f.x, f.y)
        })
        .collect();
    (-4..=4).map(|k| (k, dft(&z, &theta, k))).collect()
}

/// Runs the rotor with the misaligned coupling at a constant speed for
/// `settle_revs` revolutions, then returns the inertial tilt
/// (gamma_xi + i gamma_eta) and the shaft angle over `record_revs` more,
/// sampled `per_rev` times a revolution.
fn run(
    rotor: &Rotor,
    m: &Misalignment,
    speed_hz: f64,
    per_rev: u32,
    settle_revs: u32,
    record_revs: u32,
) -> (Vec<C64>, Vec<f64>) {
    let fs = speed_hz * f64::from(per_rev);
    let profile = ConstantSpeed {
        speed_hz,
        angle0: 0.0,
    };
    let imb = Imbalance::default();
    let load = MisalignmentLoad::new(m, rotor);
    let mut stepper = SubStepper::new(rotor, imb, vec![Box::new(load)], fs, speed_hz);
    let mut y: StateVector = steady_initial_state(rotor, imb, speed_hz, 0.0);
    let (mut z, mut theta) = (Vec::new(), Vec::new());
    let total = u64::from(per_rev * (settle_revs + record_revs));
    for k in 0..total {
        if k >= u64::from(per_rev * settle_revs) {
            let th = profile.at(k as f64 / fs).angle;
            let rot = C64::new(y[2], y[3]);
            z.push(C64::from_polar(1.0, th) * rot);
            theta.push(th);
        }
        y = stepper.step(&profile, k, &y);
    }
    (z, theta)
}

/// Far below the first mode (104.6 Hz at rest on this support) the rotor
/// follows the support rigidly: the coupling's force F at b behind the
/// support turns it by b F / k_t, so the inertial tilt is
/// `(b / k_t) (F_eta, -F_xi)`, i.e. `-i b F / k_t` harmonic by harmonic.
#[test]
fn at_a_slow_speed_the_tilt_is_the_support_compliance_times_the_coupling_force() {
    let rig = flexible();
    let rotor = Rotor::undamaged(&rig).unwrap();
    let m = misalignment();
    let (z, theta) = run(&rotor, &m, 2.0, 1000, 2, 2);
    let scale = rig.coupling_distance / rig.support_tilt_stiffness;
    let forces = force_harmonics(&m, &rig);
    let two = dft(&z, &theta, 2).norm();
    for k in ORDERS {
        let f = forces.iter().find(|(j, _)| *j == k).unwrap().1;
        let want = C64::new(0.0, -scale) * f;
        let got = dft(&z, &theta, k);
        // The rotor is not quite massless or undamped at 2 Hz: Eq. (7)'s
        // damping beta K0 / (2n) resists a response turning at |k - 1| n in
        // the rotating frame by about beta |k - 1| / 2 of its stiffness, and
        // the inertia adds about (2 |k - 1| Hz / 100 Hz)^2; twice the first
        // is allowed.
        let r = f64::from((k - 1).abs());
        let tol = (0.01 * r + (0.02 * r).powi(2) + 2e-3) * want.norm() + 1e-6 * two;
        assert!(
            (got - want).norm() <= tol,
            "{k}X: simulated {got:e} vs quasi-static {want:e} (tol {tol:e})"
        );
    }
    // The check is not empty: 2X is the coupling's largest harmonic.
    assert!(two > 1e-6, "{two:e}");
}

/// The linear rotor's steady response to the coupling's harmonic loads by
/// harmonic balance: the inertial force harmonic c_k e^{i k theta} is
/// c_k e^{i (k-1) theta} in the rotating frame, the real load
/// `G Re((c, -i c) e^{i Omega t})` with Omega = (k - 1) n and G the
/// transfer to the CoM; `H(Omega) Q = G (c, -i c)` with
/// `H = K - E + i Omega (D + G1 n) - Omega^2 M`; the inertial tilt gains
/// `(Q_2 + i Q_3) / 2` at order k and `(conj Q_2 + i conj Q_3) / 2` at 2 - k.
fn harmonic_balance(rotor: &Rotor, m: &Misalignment, speed_hz: f64) -> Vec<(i32, C64)> {
    let rig = &rotor.rig;
    let n = hz_to_rad(speed_hz);
    let mx = rotor.matrices(speed_hz);
    let gain = crackrig::faults::misalignment::transfer(rotor);
    let mut out: Vec<(i32, C64)> = (-6..=6).map(|k| (k, C64::new(0.0, 0.0))).collect();
    for (k, c) in force_harmonics(m, rig) {
        let omega = f64::from(k - 1) * n;
        let to_c = |a: &Matrix4<f64>| a.map(|v| C64::new(v, 0.0));
        let h = to_c(&(mx.k - mx.e)) + to_c(&(mx.d + mx.g)) * C64::new(0.0, omega)
            - to_c(&mx.m) * C64::new(omega * omega, 0.0);
        let f = gain.map(|v| C64::new(v, 0.0)) * nalgebra::Vector2::new(c, C64::new(0.0, -1.0) * c);
        let q: Vector4<C64> = h.lu().solve(&f).unwrap();
        let i = C64::new(0.0, 1.0);
        for (order, amp) in [
            (k, (q[2] + i * q[3]) * 0.5),
            (2 - k, (q[2].conj() + i * q[3].conj()) * 0.5),
        ] {
            if let Some(slot) = out.iter_mut().find(|(j, _)| *j == order) {
                slot.1 += amp;
            }
        }
    }
    out
}

/// Just below the 2X resonance (53.78 Hz on this support), where the 2X
/// response is amplified some 30 times, the sub-stepped simulation settles
/// on the harmonic-balance response; its 2X orbit is a forward circle:
/// the coupling's 2X force turns with the shaft (backward 2X of order
/// eps^3), and the uncracked rotor is isotropic.
#[test]
fn near_the_2x_resonance_the_simulation_is_the_harmonic_balance_response() {
    let rig = flexible();
    let rotor = Rotor::undamaged(&rig).unwrap();
    let m = misalignment();
    let speed = 53.0;
    // Modal damping ratio beta / 2 at resonance: 1 / (zeta w) = 0.3 s;
    // settle 6 s (20 time constants: the start's transient, of the size of
    // the 2X, falls below 1e-8 of it), then record 50 revolutions.
    let (z, theta) = run(&rotor, &m, speed, 200, 318, 50);
    let hb = harmonic_balance(&rotor, &m, speed);
    let at = |k: i32| hb.iter().find(|(j, _)| *j == k).unwrap().1;
    let two = at(2).norm();
    for k in ORDERS {
        let got = dft(&z, &theta, k);
        let want = at(k);
        let tol = 2e-6 * two + 2e-3 * want.norm();
        assert!(
            (got - want).norm() <= tol,
            "{k}X: simulated {got:e} vs harmonic balance {want:e} (tol {tol:e})"
        );
    }
    let quasi_static =
        rig.coupling_distance / rig.support_tilt_stiffness * force_harmonics(&m, &rig)[6].1.norm();
    assert!(two > 10.0 * quasi_static, "{two:e} vs {quasi_static:e}");
    // What the analyzer sees of the orbit: forward 2X, no backward.
    let backward = dft(&z, &theta, -2).norm();
    assert!(
        backward < 1e-3 * two,
        "backward {backward:e} forward {two:e}"
    );
}

fn base_toml() -> String {
    std::fs::read_to_string("scenarios/misaligned-runup.toml").unwrap()
}

#[test]
fn zero_offset_and_angle_record_exactly_the_run_without_misalignment() {
    let dir = tempfile::tempdir().unwrap();
    let plain = dir.path().join("plain.toml");
    // The bundled example without its [misalignment] table, short.
    let text: String = base_toml()
        .replace("offset_mm = 0.02", "")
        .replace("angle_deg = 0.5", "")
        .replace("direction_deg = 30.0", "")
        .replace("[misalignment]", "")
        .replace("end_hz = 62.0", "end_hz = 46.0");
    std::fs::write(&plain, &text).unwrap();
    let p = plain.to_str().unwrap();
    let a = dir.path().join("a.mcap");
    let b = dir.path().join("b.mcap");
    common::crackrig(&["simulate", p, "-o", a.to_str().unwrap()]).succeeded("plain");
    common::crackrig(&[
        "simulate",
        p,
        "-o",
        b.to_str().unwrap(),
        "--set",
        "misalignment.offset_mm=0",
        "--set",
        "misalignment.angle_deg=0",
        "--set",
        "misalignment.direction_deg=80",
    ])
    .succeeded("zero misalignment");
    assert!(std::fs::read(&a).unwrap() == std::fs::read(&b).unwrap());
    // And a real one does differ, with its truth.
    let c = dir.path().join("c.mcap");
    common::crackrig(&[
        "simulate",
        p,
        "-o",
        c.to_str().unwrap(),
        "--set",
        "misalignment.offset_mm=0.02",
    ])
    .succeeded("misaligned");
    assert!(std::fs::read(&a).unwrap() != std::fs::read(&c).unwrap());
}

#[test]
fn a_rigid_support_and_bad_keys_are_refused_by_name_and_nothing_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.mcap");
    let o = out.to_str().unwrap();
    let cases: &[(&[&str], &[&str])] = &[
        (
            &[
                "--set",
                "as_built.support_stiffness_n_per_m=inf",
                "--set",
                "as_built.support_tilt_stiffness_n_m_per_rad=inf",
            ],
            &[
                "misalignment",
                "rigid",
                "as_built.support_stiffness_n_per_m",
                "rig.support_",
            ],
        ),
        (
            &["--set", "misalignment.offset_mm=2"],
            &["misalignment.offset_mm", "2", "between 0 and 1 mm"],
        ),
        (
            &["--set", "misalignment.angle_deg=-1"],
            &["misalignment.angle_deg", "-1", "between 0 and 5 degrees"],
        ),
        (
            &["--set", "misalignment.direction_deg=720"],
            &["misalignment.direction_deg", "720", "360"],
        ),
        (&["--set", "misalignment.angle=1"], &["angle"]),
        (
            &["--set", "as_built.coupling_radial_stiffness_n_per_m=1"],
            &["as_built.coupling_radial_stiffness_n_per_m", "1", "100"],
        ),
    ];
    for (extra, needles) in cases {
        let mut args = vec!["simulate", "scenarios/misaligned-runup.toml", "-o", o];
        args.extend_from_slice(extra);
        let r = common::crackrig(&args);
        let err = r.failed_with(common::FAILURE, &format!("{extra:?}"));
        for n in *needles {
            assert!(err.contains(n), "{extra:?}: {err:?} should mention {n:?}");
        }
        assert!(!out.exists(), "{extra:?} left a file");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    }
}

#[test]
fn the_truth_names_the_misalignment_and_its_coupling_only_when_present() {
    let s = Scenario::from_file(Path::new("scenarios/misaligned-runup.toml"), &[]).unwrap();
    let t = crackrig::simulate::truth(&s).unwrap();
    let meta = crackrig::simulate::truth_metadata(&t, &s);
    for (k, v) in [
        ("faults", "misalignment"),
        ("fault_class", "misalignment"),
        ("misalignment.offset_mm", "0.02"),
        ("misalignment.angle_deg", "0.5"),
        ("misalignment.direction_deg", "30"),
        ("misalignment.coupling_radial_stiffness_n_per_m", "100000"),
        ("misalignment.coupling_angular_stiffness_n_per_m", "100000"),
        ("misalignment.coupling_distance_mm", "25"),
    ] {
        assert_eq!(meta.get(k).map(String::as_str), Some(v), "{k}");
    }
    let doc = s.faults().truth_json(&s.as_built.rig);
    assert_eq!(doc["class"], "misalignment");
    assert_eq!(doc["misalignment"]["offset_mm"], 0.02);
    assert_eq!(doc["misalignment"]["coupling_distance_mm"], 25.0);
    // The monitoring side is not told.
    let rig = crackrig::simulate::rig_metadata(&s).unwrap();
    assert!(rig.keys().all(|k| !k.contains("misalignment")), "{rig:?}");

    let plain = Scenario::from_file(Path::new("fixtures/tiny-gfc.toml"), &[]).unwrap();
    let t = crackrig::simulate::truth(&plain).unwrap();
    let meta = crackrig::simulate::truth_metadata(&t, &plain);
    assert!(meta.keys().all(|k| !k.starts_with("misalignment")));
    assert!(
        plain
            .faults()
            .truth_json(&plain.as_built.rig)
            .get("misalignment")
            .is_none()
    );
}
