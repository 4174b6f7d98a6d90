//! Properties of the model and of scenario files over their whole valid
//! range, checked with proptest on random inputs (tests/physics/model.rs checks the
//! same physics at hand-picked points):
//!
//! * the compliance at the CoM is symmetric, and positive definite for every
//!   rig, model, depth and location (the `table` c45 convention only where
//!   its local bending block is definite: it is documented as indefinite
//!   from about 30 % depth);
//! * the 2X resonance speed never exceeds the undamaged rig's, falls as the
//!   crack deepens and rises as it moves away from the support (on the
//!   `paper` rig, over the whole depth range); the peak 2X tilt grows with
//!   depth only below 35 % (see the test for where and why it does not);
//! * harmonic balance and RK4 time integration agree at random speeds where
//!   the rotor is stable;
//! * scenario files survive `to_toml`/`from_toml`, and every out-of-range
//!   value is rejected with an error that names its field.
//!
//! Case counts are chosen so that the whole file runs in a few seconds with
//! `cargo test --release`; a failure prints the shrunk input, and
//! `PROPTEST_CASES=N` runs more of every property.

use crackrig::crack::{C45Convention, Crack, CrackModel};
use crackrig::dynamics::Rotor;
use crackrig::dynamics::integrate::Imbalance;
use crackrig::rig::Rig;
use crackrig::scenario::Scenario;
use nalgebra::{Complex, Matrix4, Vector4};
use proptest::prelude::*;
use proptest::test_runner::Config;

use crate::common::steady_reference::integrate;

type C64 = Complex<f64>;

/// `PROPTEST_CASES` if set, else `n`.
fn cases(n: u32) -> Config {
    let n = std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(n);
    Config {
        cases: n,
        // Failures are printed with their shrunk input; no files are kept
        // beside the tests (the rest of the suite keeps none either).
        failure_persistence: None,
        ..Config::default()
    }
}

/// A value log-uniform between `lo` and `hi` (> 0): rig parameters span
/// decades, and uniform sampling would almost never visit the small end.
fn log_uniform(lo: f64, hi: f64) -> impl Strategy<Value = f64> {
    // Clamped: exp(ln hi) may round to just above hi.
    (0.0..=1.0f64).prop_map(move |u| (lo.ln() + u * (hi.ln() - lo.ln())).exp().clamp(lo, hi))
}

/// Any rig that `Rig::validate` accepts (src/rig.rs), covering every
/// parameter's range: diameter up to 1 m, length from twice the diameter
/// to 10 m, E 1 to 1000 GPa, nu 0 to 0.49, notch width up to half the
/// length, mass to 1e4 kg, inertias to 1e3 kg m^2 with Jp <= 2 Jt, the CoM
/// within one length of the shaft end, beta 0 to 1, g 0 to 100. The bounds
/// that validation checks after a unit conversion (notch width, CoM
/// offset, E) stay 0.1 % inside, so that the conversion's rounding cannot
/// push a generated value across them.
fn any_rig() -> impl Strategy<Value = Rig> {
    (
        log_uniform(1e-3, 1.0),
        0.0..=1.0f64,
        log_uniform(1.001e9, 0.999e12),
        0.0..=0.49f64,
        0.0..=0.499f64,
        log_uniform(1e-3, 1e4),
        log_uniform(1e-7, 1e3),
        0.0..=1.0f64,
        -0.999..=0.999f64,
        0.0..=1.0f64,
        0.0..=100.0f64,
    )
        .prop_map(|(d, lf, e, nu, nw, m, jt, jpf, off, beta, g)| {
            let lo = (2.0 * d).ln();
            let length = (lo + lf * (10.0f64.ln() - lo)).exp().clamp(2.0 * d, 10.0);
            Rig {
                preset: "random".into(),
                shaft_diameter: d,
                shaft_length: length,
                youngs_modulus: e,
                poisson_ratio: nu,
                notch_width: nw * length,
                rotor_mass: m,
                transverse_inertia: jt,
                polar_inertia: ((2.0 * jt).min(1e3) * jpf).max(1e-300),
                com_offset: off * length,
                damping_beta: beta,
                gravity: g,
                support_stiffness: f64::INFINITY,
                support_tilt_stiffness: f64::INFINITY,
                ..Rig::paper()
            }
        })
}

/// A crack model with its c45 convention.
fn any_model() -> impl Strategy<Value = (CrackModel, C45Convention)> {
    prop_oneof![
        Just((CrackModel::Notch, C45Convention::Full)),
        Just((CrackModel::Gfc, C45Convention::Full)),
        Just((CrackModel::Gfc, C45Convention::Table)),
    ]
}

fn crack_on(
    rig: &Rig,
    model: CrackModel,
    conv: C45Convention,
    depth_pct: f64,
    loc_frac: f64,
) -> Crack {
    let loc_mm = loc_frac * model.max_location(rig) * 1e3;
    Crack::new(model, depth_pct, loc_mm, conv, rig)
        .unwrap_or_else(|e| panic!("a crack inside the valid range is refused: {e}"))
}

/// Positive definite by Cholesky after scaling to unit diagonal: the
/// entries span many decades (m/N beside 1/(N m)), and the scaling makes the
/// test independent of units while Cholesky is exact about definiteness up
/// to round-off of the scaled matrix.
fn positive_definite(c: &Matrix4<f64>) -> bool {
    if (0..4).any(|i| c[(i, i)].is_nan() || c[(i, i)] <= 0.0) {
        return false;
    }
    let s = Matrix4::from_diagonal(&Vector4::from_fn(|i, _| 1.0 / c[(i, i)].sqrt()));
    let scaled = s * c * s;
    nalgebra::Cholesky::new(0.5 * (scaled + scaled.transpose())).is_some()
}

fn resonance(rig: &Rig, crack: &Crack) -> f64 {
    Rotor::new(rig, crack).unwrap().resonance_2x_hz()
}

proptest! {
    #![proptest_config(cases(300))]

    #[test]
    fn compliance_is_symmetric_and_positive_definite(
        rig in any_rig(),
        (model, conv) in any_model(),
        depth in 0.0..=60.0f64,
        loc in 0.0..=1.0f64,
    ) {
        prop_assert!(rig.validate().is_ok(), "{:?}", rig.validate());
        let crack = crack_on(&rig, model, conv, depth, loc);
        let c = crack.compliance(&rig);
        // Symmetric to round-off: C = T C_end T^T is built symmetric, and
        // the two triple products of (i, j) and (j, i) differ by a few ulps
        // of the diagonal terms they are made of.
        for i in 0..4 {
            for j in 0..i {
                let scale = (c[(i, i)] * c[(j, j)]).sqrt();
                prop_assert!(
                    (c[(i, j)] - c[(j, i)]).abs() <= 1e-12 * scale,
                    "C[{i}][{j}] = {} but C[{j}][{i}] = {}", c[(i, j)], c[(j, i)]
                );
            }
        }
        let definite_local = match crack.section(&rig) {
            crackrig::crack::CrackSection::Gfc(l) => l.bending_block_is_definite(),
            _ => true,
        };
        if conv == C45Convention::Full || definite_local {
            // The beam's compliance plus a positive semidefinite crack term.
            prop_assert!(positive_definite(&c), "not positive definite: {c}");
        } else {
            // Documented exception (src/crack/lefm.rs, docs/paper-figures.md):
            // the table convention's local bending block is indefinite,
            // which for this test only says that the exception is real.
            prop_assert!(conv == C45Convention::Table && depth > 0.0);
        }
    }

    #[test]
    fn a_crack_never_raises_the_2x_resonance(
        rig in any_rig(),
        (model, conv) in any_model(),
        depth in 0.0..=60.0f64,
        loc in 0.0..=1.0f64,
    ) {
        // The 2X resonance depends on the forward-circular projection of
        // the compliance (src/dynamics/modal.rs), to which a crack adds a
        // positive semidefinite term for every model and convention (c45
        // drops out of that projection), so it can only fall. 1e-12
        // relative is round-off of the closed form.
        let undamaged = Rotor::undamaged(&rig).unwrap().resonance_2x_hz();
        let r = resonance(&rig, &crack_on(&rig, model, conv, depth, loc));
        prop_assert!(undamaged.is_finite() && r.is_finite(), "{undamaged} {r}");
        prop_assert!(r <= undamaged * (1.0 + 1e-12), "{r} Hz > undamaged {undamaged} Hz");
    }
}

proptest! {
    #![proptest_config(cases(300))]

    /// On the default `paper` rig, over the whole depth range: the
    /// resonance speed, unlike the 2X magnitude, does not see the c44/c55
    /// crossing near 55 % depth of the full convention (docs/paper-figures.md),
    /// because c44 and c55 both grow with depth and the resonance depends on
    /// their sum; so it falls strictly everywhere.
    #[test]
    fn deeper_cracks_lower_the_2x_resonance_on_the_paper_rig(
        (model, conv) in any_model(),
        d1 in 0.0..=59.5f64,
        gap in 0.5..=60.0f64,
        loc in 0.0..=1.0f64,
    ) {
        let rig = Rig::paper();
        let d2 = (d1 + gap).min(60.0);
        prop_assume!(d2 - d1 >= 0.5);
        let shallow = resonance(&rig, &crack_on(&rig, model, conv, d1, loc));
        let deep = resonance(&rig, &crack_on(&rig, model, conv, d2, loc));
        prop_assert!(deep < shallow, "{d2} %: {deep} Hz, {d1} %: {shallow} Hz at {loc} of L");
    }

    /// On the `paper` rig (CoM 10.4 mm beyond the shaft end), moving a crack
    /// of any depth away from the support raises the resonance: the bending
    /// moment at the crack, and with it the crack's share of the compliance,
    /// falls with the lever arm L - L1 + offset, which stays positive. On
    /// `paper-inboard` (negative offset) that arm changes sign 10.4 mm before
    /// the shaft end, so there the statement holds only short of it and is
    /// not tested here.
    #[test]
    fn cracks_further_from_the_support_lower_the_2x_resonance_less_on_the_paper_rig(
        (model, conv) in any_model(),
        depth in 1.0..=60.0f64,
        l1 in 0.0..=0.99f64,
        gap in 0.01..=1.0f64,
    ) {
        let rig = Rig::paper();
        let l2 = (l1 + gap).min(1.0);
        prop_assume!(l2 - l1 >= 0.01);
        let near = resonance(&rig, &crack_on(&rig, model, conv, depth, l1));
        let far = resonance(&rig, &crack_on(&rig, model, conv, depth, l2));
        prop_assert!(far > near, "{depth} %: {far} Hz at {l2} of L, {near} Hz at {l1} of L");
    }
}

proptest! {
    #![proptest_config(cases(200))]

    /// The peak 2X tilt, unlike the resonance speed, is not monotone over
    /// the whole range: with the full convention c44 overtakes c55 near
    /// 55 % depth and the 2X falls into a valley there
    /// (docs/paper-figures.md), and it already turns over between about
    /// 40 % (near the support) and 45 % (mid-shaft). Below 35 % it rises
    /// with depth at every location, which is what is checked.
    #[test]
    fn the_peak_2x_tilt_grows_with_depth_below_35_pct(
        d1 in 1.0..=34.0f64,
        gap in 0.5..=34.0f64,
        loc in 0.0..=1.0f64,
    ) {
        let rig = Rig::paper();
        let d2 = (d1 + gap).min(35.0);
        prop_assume!(d2 - d1 >= 0.5);
        let peak = |d: f64| {
            Rotor::new(&rig, &crack_on(&rig, CrackModel::Gfc, C45Convention::Full, d, loc))
                .unwrap()
                .peak_2x()
                .unwrap()
                .magnitude_rad
        };
        let (shallow, deep) = (peak(d1), peak(d2));
        prop_assert!(deep > shallow, "{d2} %: {deep} rad, {d1} %: {shallow} rad at {loc} of L");
    }
}

proptest! {
    // Each case integrates a few hundred revolutions at 256 steps each.
    #![proptest_config(cases(16))]

    #[test]
    fn harmonic_balance_agrees_with_time_integration(
        (model, conv) in prop_oneof![
            Just((CrackModel::Notch, C45Convention::Full)),
            Just((CrackModel::Gfc, C45Convention::Full)),
        ],
        depth in 5.0..=60.0f64,
        loc in 0.0..=1.0f64,
        speed_frac in 0.2..=1.6f64,
        me in 0.0..=3e-5f64,
        phase in -180.0..=180.0f64,
    ) {
        let rig = Rig::paper();
        let rotor = Rotor::new(&rig, &crack_on(&rig, model, conv, depth, loc)).unwrap();
        let n = speed_frac * rotor.resonance_2x_hz();
        // Away from instability: a transient that decays at less than
        // 0.5 1/s would need minutes of simulated time to settle.
        let decay = rotor.stability(n).slowest_decay_rate;
        prop_assume!(rotor.stability(n).stable && decay > 0.5);
        let imbalance = Imbalance { mass_eccentricity: me, phase: phase.to_radians() };
        let m = integrate(&rotor, n, imbalance, decay);
        let hb = rotor.steady_state(n);
        let st = C64::new(hb.tilt_static[0], hb.tilt_static[1]);
        // Tolerances: tests/physics/model.rs finds RK4 at 256 steps per revolution
        // within 1e-4 of harmonic balance on the 2X near resonance, and its
        // floor about 1e-9 of the static sag (a shallow crack far from the
        // support has a 2X that small); 1e-8 of the sag leaves a decade.
        let floor = 1e-8 * st.norm();
        let want2 = hb.tilt_2x.forward();
        prop_assert!(
            (m.fwd2 - want2).norm() <= 1e-4 * want2.norm() + floor,
            "2X at {n:.4} Hz: RK4 {} vs HB {}", m.fwd2, want2
        );
        prop_assert!((m.static_tilt - st).norm() <= 1e-4 * st.norm(), "{} vs {st}", m.static_tilt);
        let want1 = rotor.imbalance_tilt(n, me, phase).forward();
        prop_assert!(
            (m.fwd1 - want1).norm() <= 1e-4 * want1.norm() + floor,
            "1X at {n:.4} Hz: RK4 {} vs HB {}", m.fwd1, want1
        );
    }
}

// ---------------------------------------------------------------------------
// Scenario files.

/// One scenario file as key = value text per table, every value in range
/// (the ranges of src/scenario/, src/rig.rs and src/crack).
#[derive(Debug, Clone)]
struct ScenarioText {
    tables: Vec<(&'static str, Vec<(&'static str, String)>)>,
}

impl ScenarioText {
    fn render(&self) -> String {
        let mut s = String::from("name = \"prop\"\nseed = 11\n");
        for (table, keys) in &self.tables {
            s.push_str(&format!("\n[{table}]\n"));
            for (k, v) in keys {
                s.push_str(&format!("{k} = {v}\n"));
            }
        }
        s
    }

    /// Replaces (or adds) `table.key`.
    fn set(&mut self, table: &str, key: &'static str, value: String) {
        let t = self
            .tables
            .iter_mut()
            .find(|(t, _)| *t == table)
            .expect("table");
        match t.1.iter_mut().find(|(k, _)| *k == key) {
            Some(entry) => entry.1 = value,
            None => t.1.push((key, value)),
        }
    }
}

/// A float as TOML text that reads back as the same double.
fn f(v: f64) -> String {
    let s = format!("{v:?}");
    if s.contains(['.', 'e', 'E', 'n', 'i']) {
        s
    } else {
        format!("{s}.0")
    }
}

fn any_speed() -> impl Strategy<Value = (Vec<(&'static str, String)>, f64)> {
    // Returns the [speed] keys and the highest speed, for the sample rate.
    prop_oneof![
        (1.0..=500.0f64, 1.0..=500.0f64, 0.0..=1.0f64).prop_filter_map(
            "a ramp needs two speeds",
            |(a, b, r)| {
                if (a - b).abs() < 1e-3 {
                    return None;
                }
                // At least the rate that keeps the ramp within 3600 s
                // (0.1 % above it, for the rounding of the division).
                let lo = (a - b).abs() / 3600.0 * 1.001;
                let rate = lo + r * (1000.0 - lo);
                Some((
                    vec![
                        ("profile", "\"ramp\"".to_string()),
                        ("start_hz", f(a)),
                        ("end_hz", f(b)),
                        ("rate_hz_per_s", f(rate)),
                    ],
                    a.max(b),
                ))
            }
        ),
        (1.0..=500.0f64, 0.001..=3600.0f64).prop_map(|(s, d)| (
            vec![
                ("profile", "\"constant\"".to_string()),
                ("start_hz", f(s)),
                ("duration_s", f(d)),
            ],
            s
        )),
        (
            prop::collection::vec(1.0..=500.0f64, 1..6),
            0.0..=100.0f64,
            0.1..=100.0f64,
            // At least 1 Hz/s: four transitions of up to 500 Hz and five
            // levels of up to 200 s stay within the 3600 s limit.
            1.0..=1000.0f64
        )
            .prop_map(|(levels, settle, record, tr)| {
                let max = levels.iter().copied().fold(0.0, f64::max);
                let list = levels.iter().map(|v| f(*v)).collect::<Vec<_>>().join(", ");
                (
                    vec![
                        ("profile", "\"dwell\"".to_string()),
                        ("speeds_hz", format!("[{list}]")),
                        ("settle_s", f(settle)),
                        ("record_s", f(record)),
                        ("transition_rate_hz_per_s", f(tr)),
                    ],
                    max,
                )
            }),
    ]
}

fn any_scenario() -> impl Strategy<Value = ScenarioText> {
    let rig = (
        prop_oneof![Just("paper"), Just("paper-inboard")],
        prop::option::of(5.0..=20.0f64),
        prop::option::of(0.0..=0.49f64),
        prop::option::of(-10.0..=10.0f64),
    );
    let crack = (
        prop_oneof![Just("none"), Just("notch"), Just("gfc")],
        0.0..=60.0f64,
        0.0..=1.0f64,
        prop_oneof![Just("full"), Just("table")],
    );
    let probes = (
        0.1..=200.0f64,
        0.0..=120.0f64,
        (0.0..=50.0f64, 0.1..=50.0f64, 0.0..=1.0f64),
        0.1..=100.0f64,
    );
    let noise = (
        0usize..3,
        0.0..=1.0f64,
        prop_oneof![Just(0u32), 8u32..=24],
        0.0..=1.0f64,
    );
    let daq = (10usize..=100_000, 1u32..=20, 10.0..=20.0f64);
    let misc = (
        0.0..=1e-2f64,
        -360.0..=360.0f64,
        any::<bool>(),
        any::<bool>(),
    );
    (rig, crack, any_speed(), probes, noise, daq, misc).prop_map(
        |(rig, crack, (speed, max_hz), probes, noise, daq, misc)| {
            let (preset, shaft_d, nu, offset) = rig;
            let mut rig_keys = vec![("preset", format!("\"{preset}\""))];
            if let Some(d) = shaft_d {
                rig_keys.push(("shaft_diameter_mm", f(d)));
            }
            if let Some(nu) = nu {
                rig_keys.push(("poisson_ratio", f(nu)));
            }
            if let Some(o) = offset {
                rig_keys.push(("com_offset_mm", f(o)));
            }
            let (model, depth, loc, c45) = crack;
            // Within the shaft of the paper rigs (88.9 mm), leaving the
            // notch's 1 mm width.
            let crack_keys = if model == "none" {
                vec![("model", "\"none\"".to_string())]
            } else {
                vec![
                    ("model", format!("\"{model}\"")),
                    ("depth_pct", f(depth)),
                    ("location_mm", f(loc * 87.9)),
                    ("c45", format!("\"{c45}\"")),
                ]
            };
            let (radius, a0, (lo, width, g), sens) = probes;
            let (hi, gap) = (lo + width, lo + g * width);
            // The static output -S x gap must fit an ADC range within
            // +-1000 V.
            let sens = sens.min(900.0 / gap.max(1e-3));
            let probe_keys = vec![
                ("radius_mm", f(radius)),
                (
                    "angles_deg",
                    format!("[{}, {}, {}]", f(a0), f(a0 + 120.0), f(a0 + 240.0)),
                ),
                ("gap_mm", f(gap)),
                ("sensitivity_v_per_mm", f(sens)),
                ("linear_range_mm", format!("[{}, {}]", f(lo), f(hi))),
            ];
            let (which, level, bits, margin) = noise;
            let mut noise_keys = vec![match which {
                0 => ("tilt_rad_rms", f(level * 1e-2)),
                1 => ("gap_um_rms", f(level * 1000.0)),
                _ => ("voltage_mv_rms", f(level * 10_000.0)),
            }];
            noise_keys.push(("adc_bits", bits.to_string()));
            // The ADC range must hold the static output -S x gap.
            let static_v = -sens * gap;
            let adc_lo = (static_v * (1.0 + margin) - 1.0).max(-1000.0);
            noise_keys.push(("adc_range_v", format!("[{}, 0.0]", f(adc_lo))));
            let (block, decimation, per_rev) = daq;
            // A whole number of Hz, at least 10 x the highest speed and
            // divisible by the decimation, so that the truth rate divides it.
            let rate = ((per_rev * max_hz).ceil() as u64).div_ceil(u64::from(decimation))
                * u64::from(decimation);
            let daq_keys = vec![
                ("sample_rate_hz", f(rate as f64)),
                ("block_size", block.to_string()),
                ("truth_rate_hz", f((rate / u64::from(decimation)) as f64)),
            ];
            let (me, phase, rest, record) = misc;
            let mut speed = speed;
            speed.push((
                "start_from",
                if rest { "\"rest\"" } else { "\"steady\"" }.to_string(),
            ));
            ScenarioText {
                tables: vec![
                    ("rig", rig_keys),
                    ("crack", crack_keys),
                    (
                        "imbalance",
                        vec![("mass_eccentricity_kg_m", f(me)), ("phase_deg", f(phase))],
                    ),
                    ("speed", speed),
                    ("probes", probe_keys),
                    ("noise", noise_keys),
                    ("daq", daq_keys),
                    (
                        "run",
                        vec![(
                            "on_unstable",
                            if record { "\"record\"" } else { "\"error\"" }.to_string(),
                        )],
                    ),
                ],
            }
        },
    )
}

/// Out-of-range values for a field whose valid range is [lo, hi]: just
/// outside either end, far outside, and the non-finite TOML floats.
fn outside(lo: f64, hi: f64) -> impl Strategy<Value = String> {
    let span = (hi - lo).max(1.0);
    prop_oneof![
        (1e-6..=1.0f64).prop_map(move |e| f(lo - e * span)),
        (1e-6..=1e3f64).prop_map(move |e| f(hi + e * span)),
        Just("nan".to_string()),
        Just("inf".to_string()),
        Just("-inf".to_string()),
    ]
}

/// Every numeric field with its valid range on the base scenario (the
/// paper rig, a constant 53.9 Hz run at 10 kHz). A field whose lower bound
/// is exclusive (`check_positive`) gets 0 as one of its bad values.
fn bad_field() -> impl Strategy<Value = (&'static str, &'static str, String)> {
    let fields: Vec<(&'static str, &'static str, f64, f64, bool)> = vec![
        ("rig", "shaft_diameter_mm", 0.0, 1000.0, true),
        ("rig", "shaft_length_mm", 0.0, 10_000.0, true),
        ("rig", "youngs_modulus_gpa", 1.0, 1000.0, false),
        ("rig", "poisson_ratio", 0.0, 0.49, false),
        ("rig", "notch_width_mm", 0.0, 44.45, false),
        ("rig", "rotor_mass_kg", 0.0, 1e4, true),
        ("rig", "polar_inertia_kg_m2", 0.0, 1e3, true),
        ("rig", "transverse_inertia_kg_m2", 0.0, 1e3, true),
        ("rig", "com_offset_mm", -88.9, 88.9, false),
        ("rig", "damping_beta", 0.0, 1.0, false),
        ("rig", "gravity_m_s2", 0.0, 100.0, false),
        ("crack", "depth_pct", 0.0, 60.0, false),
        ("crack", "location_mm", 0.0, 88.9, false),
        ("imbalance", "mass_eccentricity_kg_m", 0.0, 1e-2, false),
        ("imbalance", "phase_deg", -360.0, 360.0, false),
        ("speed", "start_hz", 0.0, 500.0, true),
        ("speed", "duration_s", 0.0, 3600.0, true),
        ("probes", "radius_mm", 0.0, 200.0, true),
        ("probes", "gap_mm", 0.25, 2.29, false),
        ("probes", "sensitivity_v_per_mm", 0.0, 100.0, true),
        ("noise", "tilt_rad_rms", 0.0, 1e-2, false),
        ("daq", "sample_rate_hz", 0.0, 1e6, true),
        ("daq", "truth_rate_hz", 0.0, 10_000.0, true),
    ];
    let n = fields.len();
    (0..n + 2, any::<prop::sample::Index>()).prop_flat_map(move |(i, pick)| {
        if i == n {
            // Integers: block size 10 to 100000, ADC bits 0 or 8 to 24.
            let v = [0usize, 9, 100_001, 1 << 40][pick.index(4)];
            return Just(("daq", "block_size", v.to_string())).boxed();
        }
        if i == n + 1 {
            let v = [1u32, 7, 25, 64][pick.index(4)];
            return Just(("noise", "adc_bits", v.to_string())).boxed();
        }
        let (table, key, lo, hi, exclusive) = fields[i];
        let bad = if exclusive && pick.index(3) == 0 {
            Just(f(lo)).boxed()
        } else {
            outside(lo, hi).boxed()
        };
        bad.prop_map(move |v| (table, key, v)).boxed()
    })
}

fn base_scenario() -> ScenarioText {
    let s = |v: &str| v.to_string();
    ScenarioText {
        tables: vec![
            ("rig", vec![("preset", s("\"paper\""))]),
            (
                "crack",
                vec![
                    ("model", s("\"gfc\"")),
                    ("depth_pct", s("40.0")),
                    ("location_mm", s("6.35")),
                ],
            ),
            ("imbalance", vec![("mass_eccentricity_kg_m", s("1e-5"))]),
            (
                "speed",
                vec![
                    ("profile", s("\"constant\"")),
                    ("start_hz", s("53.9")),
                    ("duration_s", s("2.0")),
                ],
            ),
            ("probes", vec![("radius_mm", s("30.0"))]),
            ("noise", vec![("tilt_rad_rms", s("1e-5"))]),
            ("daq", vec![("sample_rate_hz", s("10000.0"))]),
        ],
    }
}

proptest! {
    #![proptest_config(cases(300))]

    #[test]
    fn scenarios_survive_the_toml_round_trip(text in any_scenario()) {
        let text = text.render();
        let s = Scenario::from_toml(&text, "prop.toml", &[])
            .unwrap_or_else(|e| panic!("a valid scenario is refused: {e}\n{text}"));
        let effective = s.to_toml();
        let mut back = Scenario::from_toml(&effective, "round trip", &[])
            .unwrap_or_else(|e| panic!("to_toml does not read back: {e}\n{effective}"));
        // `text` and `overrides` record where a scenario came from, not
        // what it is.
        back.text = s.text.clone();
        back.overrides = s.overrides.clone();
        prop_assert_eq!(&back, &s, "{}", effective);
        prop_assert_eq!(back.to_toml(), effective);
    }

    #[test]
    fn out_of_range_values_are_rejected_by_name((table, key, value) in bad_field()) {
        let base = base_scenario();
        prop_assert!(Scenario::from_toml(&base.render(), "base.toml", &[]).is_ok());
        let mut bad = base.clone();
        bad.set(table, key, value.clone());
        let text = bad.render();
        let field = format!("{table}.{key}");
        match Scenario::from_toml(&text, "prop.toml", &[]) {
            Ok(_) => prop_assert!(false, "{field} = {value} was accepted"),
            Err(e) => {
                let msg = e.to_string();
                prop_assert!(msg.contains(&field), "{field} = {value}: {msg}");
            }
        }
    }
}
