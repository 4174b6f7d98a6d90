//! Physics checks of the rotor model against numbers derived independently:
//! the design's reference values, closed forms, published LEFM tables, limit
//! cases, and time integration against harmonic balance.

use crackrig::crack::{
    C45Convention, Crack, CrackModel, CrackSection, Dimensionless, LocalCompliance, com_compliance,
};
use crackrig::dynamics::integrate::Imbalance;
use crackrig::dynamics::{Rotor, Whirl};
use crackrig::rig::Rig;
use nalgebra::Complex;

use crate::common::steady_reference::integrate_steady;

type C64 = Complex<f64>;

fn gfc(depth: f64, loc: f64) -> Rotor {
    let rig = Rig::paper();
    Rotor::new(
        &rig,
        &Crack::new(CrackModel::Gfc, depth, loc, C45Convention::Full, &rig).unwrap(),
    )
    .unwrap()
}

fn notch(depth: f64, loc: f64) -> Rotor {
    let rig = Rig::paper();
    Rotor::new(
        &rig,
        &Crack::new(CrackModel::Notch, depth, loc, C45Convention::Full, &rig).unwrap(),
    )
    .unwrap()
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

#[test]
fn undamaged_rig_has_the_design_reference_frequencies() {
    // docs/design.md, convention 2: 117.02 Hz at rest, 2X resonance 60.69 Hz; without the CoM
    // offset 136.34 Hz and 71.44 Hz.
    for (offset, rest, res) in [(10.4e-3, 117.02, 60.69), (0.0, 136.34, 71.44)] {
        let rig = Rig {
            com_offset: offset,
            ..Rig::paper()
        };
        let r = Rotor::undamaged(&rig).unwrap();
        let f = r.natural_frequencies_at_rest();
        assert!(
            (f[0] - rest).abs() < 0.005 && (f[1] - rest).abs() < 0.005,
            "{f:?}"
        );
        assert!(
            (r.resonance_2x_hz() - res).abs() < 0.005,
            "{}",
            r.resonance_2x_hz()
        );
    }
}

#[test]
fn natural_frequency_at_rest_matches_the_planar_closed_form() {
    // One bending plane (uX, gammaY) is a 2-DOF system: m Jt w^4 -
    // (k11 Jt + k22 m) w^2 + det K = 0.
    let r = gfc(35.0, 20.0);
    let k = r.stiffness;
    let (m, jt) = (r.rig.rotor_mass, r.rig.transverse_inertia);
    let mut roots = Vec::new();
    for (i, j) in [(0, 3), (1, 2)] {
        let (k11, k22, k12) = (k[(i, i)], k[(j, j)], k[(i, j)]);
        let (a, b, c) = (m * jt, -(k11 * jt + k22 * m), k11 * k22 - k12 * k12);
        let d = (b * b - 4.0 * a * c).sqrt();
        for w2 in [(-b - d) / (2.0 * a), (-b + d) / (2.0 * a)] {
            roots.push(w2.sqrt() / (2.0 * std::f64::consts::PI));
        }
    }
    roots.sort_by(f64::total_cmp);
    let f = r.natural_frequencies_at_rest();
    for (a, b) in f.iter().zip(&roots) {
        assert!(rel(*a, *b) < 1e-10, "{f:?} {roots:?}");
    }
}

#[test]
fn closed_form_2x_resonance_lies_on_the_campbell_forward_branch() {
    // Two methods: the rank-2 closed form, and the 8x8 state-space
    // eigenvalues with whirl labelling; at the resonance 2n must equal the
    // first forward inertial natural frequency.
    for r in [
        Rotor::undamaged(&Rig::paper()).unwrap(),
        gfc(40.0, 6.35),
        notch(40.0, 6.35),
        gfc(55.0, 30.0),
    ] {
        let n = r.resonance_2x_hz();
        let modes = r.modes(n);
        let f1 = modes.forward[0].freq_hz;
        assert!(
            rel(f1, 2.0 * n) < 1e-8,
            "2n = {} but first forward = {f1}",
            2.0 * n
        );
        // The forward branch crosses 2n only once below the second family.
        let below = r.modes(0.99 * n).forward[0].freq_hz;
        let above = r.modes(1.01 * n).forward[0].freq_hz;
        assert!(below > 2.0 * 0.99 * n && above < 2.0 * 1.01 * n);
    }
}

#[test]
fn zero_cracks_reduce_to_the_uncracked_shaft() {
    let rig = Rig::paper();
    let c0 = com_compliance(&rig, &CrackSection::None, 0.0);
    let close = |c: nalgebra::Matrix4<f64>| (c - c0).abs().max() <= 1e-12 * c0.abs().max();
    // Notch of zero depth, anywhere.
    for loc in [0.0, 30.0, 87.9] {
        let c = Crack::new(CrackModel::Notch, 0.0, loc, C45Convention::Full, &rig).unwrap();
        assert!(close(c.compliance(&rig)));
    }
    // Notch of zero width at 40 % depth.
    let thin = Rig {
        notch_width: 0.0,
        ..Rig::paper()
    };
    let c = Crack::new(CrackModel::Notch, 40.0, 6.35, C45Convention::Full, &thin).unwrap();
    let c_thin = c.compliance(&thin);
    assert!((c_thin - c0).abs().max() <= 1e-12 * c0.abs().max());
    // GFC with the local compliances negated (Section 2.3's own check).
    let zero = CrackSection::Gfc(LocalCompliance::default());
    for loc in [0.0, 6.35e-3, 50e-3] {
        assert!(close(com_compliance(&rig, &zero, loc)));
    }
    // GFC of zero depth.
    let c = Crack::new(CrackModel::Gfc, 0.0, 6.35, C45Convention::Full, &rig).unwrap();
    assert!(close(c.compliance(&rig)));
}

#[test]
fn compliance_matrices_are_symmetric_and_positive_definite() {
    let rig = Rig::paper();
    for model in [CrackModel::Notch, CrackModel::Gfc] {
        for depth in [5.0, 20.0, 40.0, 50.0, 60.0] {
            for loc in [0.0, 6.35, 44.0, 85.0] {
                let c = Crack::new(model, depth, loc, C45Convention::Full, &rig)
                    .unwrap()
                    .compliance(&rig);
                assert!(
                    (c - c.transpose()).abs().max() <= 1e-15 * c.abs().max(),
                    "{model:?} {depth} {loc}"
                );
                let e = c.symmetric_eigenvalues();
                assert!(e.iter().all(|v| *v > 0.0), "{model:?} {depth} {loc}: {e}");
            }
        }
    }
}

#[test]
fn local_compliances_match_the_published_table() {
    // Papadopoulos & Dimarogonas' dimensionless compliances, as tabulated in
    // ROSS (ross/faults/data/PAPADOPOULOS.csv), indexed by a/R. The table
    // uses the `table` c45 convention (one-sided c45, half c44).
    // a/R, c22, c33, c44, c45, c55
    let table = [
        (
            0.1,
            0.00150325,
            0.00189168,
            0.000425851,
            0.00399911,
            0.0277722,
        ),
        (0.4, 0.0471005, 0.0589709, 0.0545213, 0.225899, 0.72488),
        (0.6, 0.129208, 0.160881, 0.247011, 0.761595, 1.8922),
        (0.8, 0.266911, 0.330455, 0.827564, 1.97266, 3.97355),
        (1.0, 0.476908, 0.588365, 2.63318, 4.75993, 7.79039),
    ];
    for (ar, c22, c33, c44, c45, c55) in table {
        let t = Dimensionless::at(ar / 2.0, C45Convention::Table);
        for (name, got, want) in [
            ("c22", t.c22, c22),
            ("c33", t.c33, c33),
            ("c44", t.c44, c44),
            ("c45", t.c45, c45),
            ("c55", t.c55, c55),
        ] {
            // The table prints six significant figures.
            assert!(
                rel(got, want) < 2e-5,
                "a/R = {ar}: {name} = {got}, table {want}"
            );
        }
        let f = Dimensionless::at(ar / 2.0, C45Convention::Full);
        assert!(rel(f.c44, 2.0 * t.c44) < 1e-12 && f.c45 == 0.0 && f.c55 == t.c55);
    }
    // docs/design.md, convention 4: the opening-mode moment compliance at a/D = 40 % is ~3.97.
    assert!((Dimensionless::at(0.4, C45Convention::Full).c55 - 3.97).abs() < 0.01);
}

#[test]
fn table_convention_bending_block_turns_indefinite() {
    let rig = Rig::paper();
    let shallow = Dimensionless::at(0.1, C45Convention::Table).to_si(rig.radius(), 207e9, 0.33);
    let deep = Dimensionless::at(0.4, C45Convention::Table).to_si(rig.radius(), 207e9, 0.33);
    assert!(!deep.bending_block_is_definite());
    assert!(
        !shallow.bending_block_is_definite()
            || shallow.c45 * shallow.c45 > 0.5 * shallow.c44 * shallow.c55
    );
    let full = Dimensionless::at(0.4, C45Convention::Full).to_si(rig.radius(), 207e9, 0.33);
    assert!(full.bending_block_is_definite());
}

#[test]
fn deep_cracks_stay_finite_and_monotone_through_the_regularisation() {
    let mut prev = Dimensionless::default();
    for k in 1..=60 {
        let d = Dimensionless::at(k as f64 / 100.0, C45Convention::Full);
        for (a, b) in [
            (d.c22, prev.c22),
            (d.c33, prev.c33),
            (d.c44, prev.c44),
            (d.c55, prev.c55),
        ] {
            assert!(a.is_finite() && a > b, "depth {k} %");
        }
        prev = d;
    }
}

#[test]
fn time_integration_agrees_with_harmonic_balance_including_near_resonance() {
    for r in [gfc(40.0, 6.35), notch(40.0, 6.35)] {
        let peak = r.peak_2x().unwrap().speed_hz;
        for n in [0.8 * peak, peak - 0.1, peak, peak + 0.15, 1.1 * peak] {
            let hb = r.steady_state(n);
            let m = integrate_steady(&r, n, Imbalance::default());
            let want = hb.tilt_2x.forward();
            let err = (m.fwd2 - want).norm() / want.norm();
            assert!(
                err < 1e-4,
                "{:?} at {n:.4} Hz: 2X {} vs HB {}, rel {err:e}",
                r.crack.model,
                m.fwd2,
                want
            );
            // Static sag agrees too, and the 2X is forward only.
            let st = C64::new(hb.tilt_static[0], hb.tilt_static[1]);
            assert!((m.static_tilt - st).norm() / st.norm() < 1e-4);
            assert!(
                m.bwd2.norm() < 1e-6 * want.norm(),
                "backward 2X {}",
                m.bwd2.norm()
            );
        }
    }
}

#[test]
fn uncracked_rotor_has_no_2x_and_imbalance_leaves_the_2x_alone() {
    let r0 = Rotor::undamaged(&Rig::paper()).unwrap();
    let m = integrate_steady(&r0, 55.0, Imbalance::default());
    // Numerical floor of RK4 at 256 steps per revolution against the static
    // sag: 1e-9 of it is 2.5e-13 rad, eight decades below the paper's 0.5e-4.
    assert!(
        m.fwd2.norm() < 1e-9 * m.static_tilt.norm(),
        "{} vs {}",
        m.fwd2.norm(),
        m.static_tilt.norm()
    );
    assert!(r0.tilt_2x_amplitude(55.0) < 1e-12 * r0.steady_state(55.0).tilt_static[0].abs());

    let r = gfc(40.0, 6.35);
    let n = 52.0;
    let imb = Imbalance {
        mass_eccentricity: 2e-5,
        phase: 0.7,
    };
    let with = integrate_steady(&r, n, imb);
    let without = integrate_steady(&r, n, Imbalance::default());
    assert!((with.fwd2 - without.fwd2).norm() < 1e-6 * without.fwd2.norm());
    // And the 1X it does add is the harmonic-balance imbalance response.
    let h = r.imbalance_tilt(n, imb.mass_eccentricity, imb.phase.to_degrees());
    assert!(
        (with.fwd1 - h.forward()).norm() < 1e-4 * h.forward().norm(),
        "{} vs {}",
        with.fwd1,
        h.forward()
    );
    assert!(h.backward().norm() < 1e-15);
}

#[test]
fn the_2x_peak_is_the_maximum_of_a_dense_scan_and_is_sharp() {
    let r = gfc(40.0, 6.35);
    let peak = r.peak_2x().unwrap();
    let n0 = r.resonance_2x_hz();
    let (mut best_n, mut best) = (0.0, 0.0);
    for k in 0..=40_000 {
        let n = n0 - 1.0 + 2.0 * k as f64 / 40_000.0;
        let a = r.tilt_2x_amplitude(n);
        if a > best {
            (best_n, best) = (n, a);
        }
    }
    assert!(
        (best_n - peak.speed_hz).abs() < 1e-4,
        "{best_n} {}",
        peak.speed_hz
    );
    assert!(peak.magnitude_rad >= best && rel(peak.magnitude_rad, best) < 1e-8);
    // docs/design.md, convention 9: half-power width about 0.3 Hz of shaft speed.
    let half = peak.magnitude_rad / 2f64.sqrt();
    let lo = crackrig::solve::find_root(
        |n| r.tilt_2x_amplitude(n) - half,
        n0 - 2.0,
        peak.speed_hz,
        1e-9,
    )
    .unwrap();
    let hi = crackrig::solve::find_root(
        |n| r.tilt_2x_amplitude(n) - half,
        peak.speed_hz,
        n0 + 2.0,
        1e-9,
    )
    .unwrap();
    assert!(
        (0.25..0.45).contains(&(hi - lo)),
        "half-power width {}",
        hi - lo
    );
}

#[test]
fn campbell_branches_are_continuous_and_complete() {
    let speeds: Vec<f64> = (0..=400).map(|k| 0.5 * k as f64).collect();
    for r in [
        Rotor::undamaged(&Rig::paper()).unwrap(),
        gfc(40.0, 6.35),
        notch(50.0, 6.35),
        gfc(20.0, 60.0),
    ] {
        let c = r.campbell(&speeds);
        for m in &c.modes {
            assert_eq!((m.forward.len(), m.backward.len()), (2, 2), "{:?}", r.crack);
        }
        // Each branch is continuous in inertial frequency (steep but
        // continuous near the asymmetric shaft's divergence zone around the
        // forward critical speed, where the rotating-frame frequency goes to
        // zero like a square root).
        for whirl in [Whirl::Forward, Whirl::Backward] {
            for k in 0..2 {
                let b = c.branch(whirl, k);
                for i in 1..b.len() {
                    let step = (b[i] - b[i - 1]).abs();
                    assert!(
                        step < 2.5,
                        "{:?} {whirl:?}{k} moves {step} Hz at {} Hz",
                        r.crack.model,
                        speeds[i]
                    );
                }
            }
        }
        // No label jumps: inertial branches may cross (1F and 1B of a
        // cracked shaft do), but a branch's signed rotating-frame frequency
        // stays nearer its own previous value than any other branch's.
        let rot: Vec<Vec<f64>> = [Whirl::Forward, Whirl::Backward]
            .iter()
            .flat_map(|&w| (0..2).map(move |k| (w, k)))
            .map(|(w, k)| {
                c.modes
                    .iter()
                    .map(|m| {
                        if w == Whirl::Forward {
                            m.forward[k].rotating_hz
                        } else {
                            m.backward[k].rotating_hz
                        }
                    })
                    .collect()
            })
            .collect();
        for (b, own) in rot.iter().enumerate() {
            for i in 1..speeds.len() {
                let step = (own[i] - own[i - 1]).abs();
                for (o, other) in rot.iter().enumerate() {
                    assert!(
                        o == b || step < (own[i] - other[i - 1]).abs(),
                        "{:?}: branch {b} at {} Hz is nearer branch {o}",
                        r.crack.model,
                        speeds[i]
                    );
                }
            }
        }
        // Forward whirl stiffens, backward softens with speed.
        assert!(c.branch(Whirl::Forward, 0)[300] > c.branch(Whirl::Forward, 0)[0]);
        assert!(c.branch(Whirl::Backward, 0)[300] < c.branch(Whirl::Backward, 0)[0]);
    }
}

#[test]
fn rotating_damping_destabilises_deep_cracks_above_the_forward_critical() {
    let r = gfc(40.0, 6.35);
    assert!(r.stability(50.0).stable);
    assert!(r.stability(r.resonance_2x_hz()).stable);
    // Above the forward critical speed (first forward = n, ~110 Hz here).
    assert!(!r.stability(130.0).stable);
    // Without damping the rotor is marginally stable below the critical.
    let rig = Rig {
        damping_beta: 0.0,
        ..Rig::paper()
    };
    let r = Rotor::new(
        &rig,
        &Crack::new(CrackModel::Gfc, 40.0, 6.35, C45Convention::Full, &rig).unwrap(),
    )
    .unwrap();
    assert!(r.stability(50.0).max_growth_rate.abs() < 1e-6);
}

#[test]
fn gfc_is_more_compliant_than_a_notch_of_the_same_depth() {
    // Section 1 / Fig. 6: the GFC lowers the 2X resonance more.
    for depth in [20.0, 40.0, 60.0] {
        assert!(gfc(depth, 6.35).resonance_2x_hz() < notch(depth, 6.35).resonance_2x_hz());
    }
}

#[test]
fn invalid_cracks_are_rejected_by_name() {
    let rig = Rig::paper();
    let e = Crack::new(CrackModel::Gfc, 70.0, 6.35, C45Convention::Full, &rig)
        .unwrap_err()
        .to_string();
    // The library names its own parameter; the scenario loader and the
    // binaries rename it to a TOML key or a flag.
    assert!(e.starts_with("depth_pct = 70") && e.contains("60"), "{e}");
    let e = Crack::new(CrackModel::Notch, 40.0, 88.5, C45Convention::Full, &rig)
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("location_mm = 88.5") && e.contains("87.9"),
        "{e}"
    );
}
