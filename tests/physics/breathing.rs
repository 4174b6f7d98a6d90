//! The breathing crack (`[crack] breathing`, docs/design.md, convention 17),
//! each part against a number computed here independently: the partial
//! crack's strip integration against a direct quadrature of Tada's
//! functions; the cosine model fully open against the gaping crack's exact
//! stepper; the response model under a sag far larger than the vibration
//! against the closure line of gravity's moment; the open fraction near the
//! 2X resonance against far from it; and the harmonics breathing adds.

use std::f64::consts::PI;

use crackrig::crack::breathing::{BreathingLoad, cosine_openness};
use crackrig::crack::lefm::{Dimensionless, half_width};
use crackrig::crack::{Breathing, C45Convention, Crack, CrackModel};
use crackrig::dynamics::Rotor;
use crackrig::dynamics::integrate::{
    ConstantSpeed, Imbalance, Kinematics, LinearRamp, SpeedProfile, StateVector, to_inertial,
};
use crackrig::dynamics::loads::Load;
use crackrig::dynamics::stepper::{Stepper, steady_initial_state};
use crackrig::dynamics::substep::SubStepper;
use crackrig::rig::Rig;

/// The example's crack: a GFC 30 % of the diameter deep at 20 mm.
fn rotor(breathing: Breathing) -> Rotor {
    let rig = Rig::paper();
    let crack = Crack::new(CrackModel::Gfc, 30.0, 20.0, C45Convention::Full, &rig)
        .unwrap()
        .with_breathing(breathing)
        .unwrap();
    Rotor::new(&rig, &crack).unwrap()
}

fn load(r: &Rotor, top_hz: f64) -> BreathingLoad {
    BreathingLoad::new(r, top_hz).unwrap().unwrap()
}

// Tada's geometry functions, written out again from the handbook's forms
// (docs/design.md, convention 4), so that the quadrature below shares
// nothing with src/crack/lefm.rs.
fn tada_f1(s: f64) -> f64 {
    let t = PI * s / 2.0;
    (t.tan() / t).sqrt() * (0.752 + 2.02 * s + 0.37 * (1.0 - t.sin()).powi(3)) / t.cos()
}

fn tada_f2(s: f64) -> f64 {
    let t = PI * s / 2.0;
    (t.tan() / t).sqrt() * (0.923 + 0.199 * (1.0 - t.sin()).powi(4)) / t.cos()
}

/// `-(32/pi)` times the integral over x in [lo, hi] of `x w h^2` times the
/// integral of `s F1 F2` up to the strip's depth: the partial crack's c45
/// (crack mouth on +Y), by the midpoint rule in both variables (no cap:
/// below 50 % depth no strip is deeper than half its height).
fn c45_by_midpoints(depth_ratio: f64, lo: f64, hi: f64) -> f64 {
    let a = 2.0 * depth_ratio;
    let (nx, ns) = (4000, 400);
    let dx = (hi - lo) / nx as f64;
    let mut sum = 0.0;
    for i in 0..nx {
        let x = lo + (i as f64 + 0.5) * dx;
        let w = (1.0 - x * x).sqrt();
        let h = 2.0 * w;
        let s_top = (w - (1.0 - a)) / h;
        if s_top <= 0.0 {
            continue;
        }
        let ds = s_top / ns as f64;
        let inner: f64 = (0..ns)
            .map(|j| {
                let s = (j as f64 + 0.5) * ds;
                s * tada_f1(s) * tada_f2(s) * ds
            })
            .sum();
        sum += x * w * h * h * inner * dx;
    }
    -32.0 / PI * sum
}

#[test]
fn the_partial_crack_integrates_the_open_strips_alone() {
    for pct in [10.0, 30.0, 45.0, 55.0] {
        let d = pct / 100.0;
        let b = half_width(d);
        let full = Dimensionless::at(d, C45Convention::Full);
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs();
        // Open over every strip: the gaping crack, all five coefficients.
        let all = Dimensionless::open_over(d, -b, b);
        for (got, want) in [
            (all.c22, full.c22),
            (all.c33, full.c33),
            (all.c44, full.c44),
            (all.c55, full.c55),
        ] {
            assert!(close(got, want), "{pct} %: {all:?} vs {full:?}");
        }
        assert!(all.c45.abs() <= 1e-12 * full.c55, "{pct} %: {all:?}");
        // Ranges beyond the crack are cut to it.
        assert_eq!(Dimensionless::open_over(d, -2.0, 2.0), all);
        // Open over none.
        for (lo, hi) in [(0.3, 0.3), (b, b), (0.2, -0.2), (-b, -b)] {
            assert_eq!(
                Dimensionless::open_over(d, lo, hi),
                Dimensionless::default()
            );
        }
        // Open over [0, b]: half of each even coefficient.
        let half = Dimensionless::open_over(d, 0.0, b);
        for (got, want) in [
            (half.c22, full.c22),
            (half.c33, full.c33),
            (half.c44, full.c44),
            (half.c55, full.c55),
        ] {
            assert!(close(got, 0.5 * want), "{pct} %: {half:?} vs {full:?}");
        }
        // The odd integrand's c45 is the literature tables' one-sided c45
        // (tested against the published values in tests/physics/model.rs), halved
        // and of the sign of the crack mouth on +Y: the tables integrate
        // |x| over the whole crack, twice the integral over [0, b].
        let table = Dimensionless::at(d, C45Convention::Table);
        assert!(
            close(half.c45, -0.5 * table.c45),
            "{pct} %: {half:?} vs {table:?}"
        );
        // The other half has the opposite c45 and the same rest.
        let other = Dimensionless::open_over(d, -b, 0.0);
        assert!(close(other.c45, -half.c45) && close(other.c55, half.c55));
        if pct < 50.0 {
            // And against a direct quadrature written here, over [0, b] and
            // over a range the closure line cuts inside the crack.
            for (lo, hi) in [(0.0, b), (-0.3 * b, 0.8 * b)] {
                let got = Dimensionless::open_over(d, lo, hi).c45;
                let want = c45_by_midpoints(d, lo, hi);
                assert!(
                    (got - want).abs() <= 2e-5 * want.abs(),
                    "{pct} % over [{lo}, {hi}]: {got} vs {want}"
                );
            }
        }
    }
}

/// The worst relative difference of the tilts of the sub-stepped run with
/// `load` from the gaping crack's exact stepper over 2 s of a ramp through
/// the open crack's 2X resonance (58.35 Hz).
fn worst_against_the_exact_stepper(r: &Rotor, load: BreathingLoad) -> f64 {
    let imb = Imbalance {
        mass_eccentricity: 1e-5,
        phase: 1.0,
    };
    let profile = LinearRamp {
        start: crackrig::dynamics::hz_to_rad(57.8),
        accel: crackrig::dynamics::hz_to_rad(0.5),
    };
    let fs = 10_000.0;
    let mut sub = SubStepper::new(r, imb, vec![Box::new(load)], fs, 59.0);
    let mut exact = Stepper::new(r, imb, fs, &profile);
    let y0 = steady_initial_state(r, imb, 57.8, 0.0);
    let (mut ya, mut yb) = (y0, y0);
    let mut worst: f64 = 0.0;
    for k in 0..(2.0 * fs) as u64 {
        ya = sub.step(&profile, k, &ya);
        yb = exact.step(&profile, k, &yb);
        let scale = yb.fixed_rows::<4>(0).norm();
        worst = worst.max((ya - yb).fixed_rows::<4>(0).norm() / scale);
    }
    worst
}

#[test]
fn cosine_fully_open_over_the_whole_turn_is_the_gaping_crack() {
    let open = rotor(Breathing::Cosine { open_rad: 2.0 * PI });
    let l = load(&open, 59.0);
    // Open at every angle, the load is nothing at all.
    let y = steady_initial_state(&open, Imbalance::default(), 58.0, 0.0);
    for k in 0..360 {
        let kin = Kinematics {
            angle: (k as f64).to_radians(),
            speed: 300.0,
            accel: 0.0,
        };
        assert_eq!(cosine_openness(2.0 * PI, kin.angle), 1.0);
        assert_eq!(l.force(&kin, &y), nalgebra::Vector4::zeros());
    }
    // So the sub-stepped run is the gaping crack's within the integrators'
    // agreement: the exact stepper's own bound through this ramp is 2e-5
    // (its knot blend), and RK4 at the chosen sub-steps adds less
    // (src/dynamics/substep.rs, the same bound with no load).
    let worst = worst_against_the_exact_stepper(&open, l);
    assert!(worst < 2e-5, "fully open: {worst:e}");
    // The same check fails for a crack that does breathe: the comparison
    // sees the load.
    let breathing = rotor(Breathing::Cosine { open_rad: 0.0 });
    let worst = worst_against_the_exact_stepper(&breathing, load(&breathing, 59.0));
    assert!(worst > 0.05, "breathing: {worst:e}");
}

/// One sample's step of a run: from sample k's state to the next.
type StepFn = dyn FnMut(u64, &StateVector) -> StateVector;

/// The steady motion at constant `speed_hz`: the samples of `revs` whole
/// revolutions after `settle_s`, 200 samples per revolution, sub-stepped
/// with `load` or, without one, by the exact stepper.
fn steady_run(
    r: &Rotor,
    load: Option<BreathingLoad>,
    imb: Imbalance,
    speed_hz: f64,
    settle_s: f64,
    revs: usize,
) -> Vec<(Kinematics, StateVector)> {
    let per_rev = 200;
    let fs = speed_hz * per_rev as f64;
    let profile = ConstantSpeed {
        speed_hz,
        angle0: 0.0,
    };
    let settle = (settle_s * speed_hz).ceil() as u64 * per_rev as u64;
    let total = settle + (revs * per_rev) as u64;
    let mut y = steady_initial_state(r, imb, speed_hz, 0.0);
    let mut out = Vec::with_capacity(revs * per_rev);
    let mut step: Box<StepFn> = match load {
        Some(l) => {
            let mut sub = SubStepper::new(r, imb, vec![Box::new(l)], fs, speed_hz);
            Box::new(move |k, y| sub.step(&profile, k, y))
        }
        None => {
            let mut exact = Stepper::new(r, imb, fs, &profile);
            Box::new(move |k, y| exact.step(&profile, k, y))
        }
    };
    for k in 0..total {
        if k >= settle {
            out.push((profile.at(k as f64 / fs), y));
        }
        y = step(k, &y);
    }
    out
}

/// Semi-major axis of the inertial tilt orbit's order `k` over whole
/// revolutions: |forward| + |backward| of gamma_xi + i gamma_eta.
fn order(samples: &[(Kinematics, StateVector)], k: f64) -> f64 {
    let n = samples.len() as f64;
    let (mut f, mut b) = (
        nalgebra::Complex::new(0.0, 0.0),
        nalgebra::Complex::new(0.0, 0.0),
    );
    for (kin, y) in samples {
        let g = to_inertial(&y.fixed_rows::<4>(0).into_owned(), kin.angle);
        let z = nalgebra::Complex::new(g[2], g[3]);
        f += z * nalgebra::Complex::from_polar(1.0, -k * kin.angle);
        b += z * nalgebra::Complex::from_polar(1.0, k * kin.angle);
    }
    (f.norm() + b.norm()) / n
}

/// The open share of the crack's bending compliance (c44 + c55) with the
/// section moment (M_X, M_Y): the strips whose mode-I stress intensity,
/// `M_X w F2(s) - M_Y x F1(s)` with Tada's functions written out here, is
/// positive are open.
fn open_share_under(depth_ratio: f64, mx: f64, my: f64) -> f64 {
    let a = 2.0 * depth_ratio;
    let b = half_width(depth_ratio);
    let k_i = |x: f64| {
        let w = (1.0 - x * x).sqrt();
        let s = ((w - (1.0 - a)) / (2.0 * w)).max(1e-12);
        mx * w * tada_f2(s) - my * x * tada_f1(s)
    };
    let (lo_open, hi_open) = (k_i(-b) > 0.0, k_i(b) > 0.0);
    let (lo, hi) = match (lo_open, hi_open) {
        (true, true) => (-b, b),
        (false, false) => return 0.0,
        _ => {
            let (mut l, mut h) = (-b, b);
            for _ in 0..100 {
                let m = 0.5 * (l + h);
                if (k_i(m) > 0.0) == lo_open {
                    l = m
                } else {
                    h = m
                }
            }
            if lo_open { (-b, l) } else { (l, b) }
        }
    };
    let part = Dimensionless::open_over(depth_ratio, lo, hi);
    let full = Dimensionless::at(depth_ratio, C45Convention::Full);
    (part.c44 + part.c55) / (full.c44 + full.c55)
}

/// The worst difference over two revolutions at `speed_hz` between the
/// response model's open fraction and the one gravity's moment alone
/// gives, and the two means.
fn against_gravity_alone(r: &Rotor, speed_hz: f64) -> (f64, f64, f64) {
    let l = load(r, speed_hz);
    let samples = steady_run(r, Some(l.clone()), Imbalance::default(), speed_hz, 3.0, 2);
    let lever = r.rig.shaft_length - r.crack.location + r.rig.com_offset;
    let weight = r.rig.rotor_mass * r.rig.gravity;
    let (mut worst, mut mean, mut want_mean) = (0.0f64, 0.0, 0.0);
    for (kin, y) in &samples {
        let got = l.open_fraction(kin, y);
        // Gravity m g (cos theta, -sin theta) at the CoM in the rotating
        // frame (docs/design.md, convention 1), carried to the crack over
        // the lever: M_X = -d Fy, M_Y = d Fx.
        let (fx, fy) = (weight * kin.angle.cos(), -weight * kin.angle.sin());
        let want = open_share_under(r.crack.depth_ratio, -lever * fy, lever * fx);
        worst = worst.max((got - want).abs());
        mean += got / samples.len() as f64;
        want_mean += want / samples.len() as f64;
    }
    (worst, mean, want_mean)
}

#[test]
fn a_sag_far_larger_than_the_vibration_opens_the_crack_as_gravity_alone_does() {
    // Far below every resonance, with no imbalance, the rotor barely
    // vibrates: the shaft's load (elastic and damping) is the weight,
    // turning backwards in the rotor once per revolution. What is left of
    // the vibration, the inertial and gyroscopic loads of following the sag
    // around, is of order (n / f1)^2 of the weight (f1 = 110 Hz): 0.8 % at
    // 10 Hz, of which the part across the weight turns the moment; the open
    // fraction changes by less than one per radian of the moment's
    // direction. A third of the speed must leave a ninth of the difference.
    // (A moment of the elastic load alone lags the weight by beta / 2 at
    // every speed, and fails the second check: 3.4e-3 at 10 Hz, 3.1e-3 at
    // 3.3 Hz.)
    let r = rotor(Breathing::Response);
    let (worst_10, mean, want_mean) = against_gravity_alone(&r, 10.0);
    let (worst_3, _, _) = against_gravity_alone(&r, 10.0 / 3.0);
    println!(
        "sag: worst {worst_10:e} at 10 Hz, {worst_3:e} at 3.3 Hz; mean {mean} (gravity alone {want_mean})"
    );
    assert!(worst_10 < 1e-3, "worst {worst_10}");
    assert!(worst_3 < 0.2 * worst_10, "{worst_3} vs {worst_10}");
    // Gravity's moment turns evenly: the crack is open half the time.
    assert!((want_mean - 0.5).abs() < 1e-9);
    assert!((mean - want_mean).abs() < 1e-3, "{mean} vs {want_mean}");
}

/// The steady 2X amplitude of the response model at `speed_hz`.
fn breathing_2x(r: &Rotor, speed_hz: f64) -> f64 {
    order(
        &steady_run(
            r,
            Some(load(r, 62.0)),
            Imbalance::default(),
            speed_hz,
            3.0,
            20,
        ),
        2.0,
    )
}

#[test]
fn near_the_2x_resonance_the_crack_is_not_mostly_open_but_half_open_as_far_from_it() {
    let r = rotor(Breathing::Response);
    // The breathing crack's 2X resonance, above the open crack's 58.35 Hz
    // (a breathing crack is stiffer on average): a scan, then its best point.
    let speeds: Vec<f64> = (0..=24).map(|i| 58.4 + 0.1 * i as f64).collect();
    let amps: Vec<f64> = speeds.iter().map(|&n| breathing_2x(&r, n)).collect();
    let (i_peak, _) = amps
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(b.1))
        .unwrap();
    assert!(
        i_peak > 0 && i_peak < speeds.len() - 1,
        "peak at the scan's edge"
    );
    let peak_hz = speeds[i_peak];
    // Mean open fraction, and the shares of the time more than half open,
    // fully open and fully closed; the 2X, and the static tilt (the sag).
    let stats = |n: f64| {
        let l = load(&r, 62.0);
        let s = steady_run(&r, Some(l.clone()), Imbalance::default(), n, 3.0, 20);
        let open: Vec<f64> = s.iter().map(|(k, y)| l.open_fraction(k, y)).collect();
        let share = |p: &dyn Fn(f64) -> bool| {
            open.iter().filter(|&&o| p(o)).count() as f64 / open.len() as f64
        };
        let mean = open.iter().sum::<f64>() / open.len() as f64;
        let sag = s
            .iter()
            .map(|(k, y)| {
                let g = to_inertial(&y.fixed_rows::<4>(0).into_owned(), k.angle);
                nalgebra::Vector2::new(g[2], g[3])
            })
            .sum::<nalgebra::Vector2<f64>>()
            .norm()
            / s.len() as f64;
        (
            mean,
            share(&|o| o > 0.5),
            share(&|o| o > 0.999),
            share(&|o| o < 0.001),
            order(&s, 2.0),
            sag,
        )
    };
    let near = stats(peak_hz);
    let far = stats(45.0);
    println!(
        "near {peak_hz} Hz: mean {:.4}, > half {:.3}, open {:.3}, closed {:.3}, 2X {:.3e}, sag {:.3e}",
        near.0, near.1, near.2, near.3, near.4, near.5
    );
    println!(
        "far 45 Hz: mean {:.4}, > half {:.3}, open {:.3}, closed {:.3}, 2X {:.3e}, sag {:.3e}",
        far.0, far.1, far.2, far.3, far.4, far.5
    );
    // Near the resonance the vibration, not the sag, bends the crack...
    assert!(near.4 > 3.0 * near.5 && far.4 < 0.2 * far.5);
    // ...yet the crack opens and closes every revolution as it does far
    // from it, open about half the time: the forward 2X whirl turns in the
    // rotor at 1X as gravity does (forwards, where gravity turns
    // backwards), so the moment still sweeps every direction once per
    // revolution. This is not the observation the paper quotes from Darpe
    // et al. (docs/design.md, convention 17, says why).
    for (what, st) in [("near", near), ("far", far)] {
        assert!((st.0 - 0.5).abs() < 0.03, "{what}: mean open {}", st.0);
        assert!(
            (st.1 - 0.5).abs() < 0.05,
            "{what}: more than half open {}",
            st.1
        );
        assert!(st.2 > 0.05 && st.3 > 0.05, "{what}: {st:?}");
    }
}

#[test]
fn a_breathing_crack_adds_1x_and_3x_beside_the_2x_and_a_gaping_one_does_not() {
    let speed = 50.0;
    let gaping = rotor(Breathing::Gaping);
    let g = steady_run(&gaping, None, Imbalance::default(), speed, 3.0, 20);
    let (g1, g2, g3, g4) = (
        order(&g, 1.0),
        order(&g, 2.0),
        order(&g, 3.0),
        order(&g, 4.0),
    );
    println!("gaping: 1X {g1:e} 2X {g2:e} 3X {g3:e} 4X {g4:e}");
    // No imbalance: the gaping crack's 1X, 3X and 4X are rounding.
    for (k, gk) in [(1, g1), (3, g3), (4, g4)] {
        assert!(gk < 1e-12 * g2, "gaping {k}X {gk:e} vs 2X {g2:e}");
    }
    for b in [Breathing::Cosine { open_rad: 0.0 }, Breathing::Response] {
        let r = rotor(b);
        let s = steady_run(
            &r,
            Some(load(&r, speed)),
            Imbalance::default(),
            speed,
            3.0,
            20,
        );
        let (b1, b2, b3, b4) = (
            order(&s, 1.0),
            order(&s, 2.0),
            order(&s, 3.0),
            order(&s, 4.0),
        );
        println!("{}: 1X {b1:e} 2X {b2:e} 3X {b3:e} 4X {b4:e}", b.name());
        // The closing crack is a stiffness that changes at 1X and its
        // harmonics in the rotor: gravity through it gives 1X, 3X, 4X...
        assert!(
            b1 > 0.1 * b2 && b3 > 0.05 * b2 && b4 > 1e-3 * b2,
            "{}",
            b.name()
        );
        // And less 2X than the open crack: its asymmetry is smaller.
        assert!(b2 < 0.7 * g2 && b2 > 0.2 * g2, "{}", b.name());
    }
}
