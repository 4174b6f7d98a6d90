//! The rig file's tests: an exact round trip, and each refusal (another
//! machine's geometry or probe count, unknown keys, bad values,
//! correlations no covariance has) naming what it refuses.

use nalgebra::{Complex, DMatrix};

use super::uncertainty::numeric_rig_keys;
use super::*;
use crate::calibrate::runout::RunoutTerm;
use crate::calibrate::runout::tests::scenario;

/// A calibrated rig with every part filled in, strings that need
/// escaping included.
fn sample() -> CalibratedRig {
    let mut rig = Rig::paper();
    rig.youngs_modulus = 204.93e9;
    rig.damping_beta = 0.0123;
    let mut c = CalibratedRig::new(&rig).unwrap();
    let cov = DMatrix::from_row_slice(2, 2, &[0.16, -0.3 * 0.4 * 2e-4, -0.3 * 0.4 * 2e-4, 4e-8]);
    c.uncertainty =
        Uncertainty::from_covariance(&["youngs_modulus_gpa", "damping_beta"], &cov).unwrap();
    let term = |order, z: Complex<f64>, s| {
        RunoutTerm {
            order,
            gap_m: z,
            std_m: s,
        }
        .canonical()
    };
    c.runout = Some(RunoutVectors {
        probes: [
            vec![
                term(1, Complex::from_polar(3.0123456789e-6, 0.35), 2.1e-8),
                term(2, Complex::from_polar(0.98e-6, 1.3), 2e-8),
            ],
            vec![
                term(1, Complex::new(-1e-6, -1e-7), 1e-9),
                term(2, Complex::ZERO, 3e-9),
            ],
            vec![],
        ],
        speed_hz: 3.0000000001,
        revolutions: 33,
        first_natural_hz: 90.123456789,
    });
    c.sources = vec!["tap.mcap".into(), "runs/slow roll \"3 Hz\".mcap".into()];
    c.identified = vec![
        "youngs_modulus_gpa".into(),
        "damping_beta".into(),
        "runout_compensation".into(),
    ];
    c.not_identified = vec![(
        "support_stiffness_n_per_m".into(),
        "no tap test\nwas given".into(),
    )];
    c.warnings = vec!["µ-level runout on probe_c: ünïcode".into()];
    c
}

#[test]
fn round_trip_is_exact() {
    let c = sample();
    let text = c.to_toml();
    let back = CalibratedRig::from_toml(&text, "rig.toml").unwrap();
    assert_eq!(back, c, "{text}");
    assert_eq!(back.to_toml(), text);
    for line in [
        "youngs_modulus_gpa = 204.93",
        "damping_beta = 0.0123",
        "[rig_uncertainty]\ndamping_beta = 0.0002\nyoungs_modulus_gpa = 0.4\n",
        "\"damping_beta:youngs_modulus_gpa\" = -0.3",
        "probe_a = [{ order = 1, um = 3.0123456789, phase_deg = 20.0535228296, um_std = 0.021 }, ",
        "# written by crackdiag calibrate from: \"tap.mcap\", \"runs/slow roll \\\"3 Hz\\\".mcap\"\n",
        "probe_c = []",
        "revolutions = 33",
    ] {
        assert!(text.contains(line), "{line} not in:\n{text}");
    }
    // Every [rig] key is written.
    for k in numeric_rig_keys() {
        if serde_json::to_value(&c.table).unwrap()[&k].is_number() {
            assert!(text.contains(&format!("\n{k} = ")), "{k}");
        }
    }
    // The covariance comes back.
    let (keys, cov) = back.uncertainty.covariance();
    assert_eq!(keys, ["damping_beta", "youngs_modulus_gpa"]);
    assert!((cov[(0, 1)] - -0.3 * 0.4 * 2e-4).abs() < 1e-18);
    assert!((cov[(1, 1)] - 0.16).abs() < 1e-15);
    // Without runout the table is left out, and that round-trips too.
    let mut none = c.clone();
    none.runout = None;
    let text = none.to_toml();
    assert!(!text.contains("\n[runout_compensation]\n"));
    assert_eq!(CalibratedRig::from_toml(&text, "t").unwrap(), none);
}

fn calibration() -> Calibration {
    let s = scenario(3.0, 1.0, 0.0, 0);
    Calibration::from_metadata(&crate::simulate::rig_metadata(&s).unwrap(), "rec.mcap").unwrap()
}

#[test]
fn geometry_of_another_machine_is_refused_by_name() {
    let cal = calibration();
    let c = sample();
    c.check_against(&cal, "rig.toml").unwrap();
    let mut rig = c.rig.clone();
    rig.shaft_diameter *= 1.001;
    CalibratedRig::new(&rig)
        .unwrap()
        .check_against(&cal, "rig.toml")
        .unwrap();

    rig.shaft_diameter = c.rig.shaft_diameter * 1.1;
    let e = CalibratedRig::new(&rig)
        .unwrap()
        .check_against(&cal, "rig.toml")
        .unwrap_err();
    let Error::RigMismatch {
        ref field,
        ref recorded,
        ref given,
        ref allowed,
        ..
    } = e
    else {
        panic!("{e:?}");
    };
    assert_eq!(field, "rig.shaft_diameter_mm");
    assert_eq!(recorded, "10.2 mm");
    assert_eq!(given, "11.22 mm");
    assert!(allowed.contains("10.1745 to 10.2255 mm"), "{allowed}");
    let msg = e.to_string();
    assert!(
        msg.starts_with("rig.toml: rig.shaft_diameter_mm = 11.22 mm"),
        "{msg}"
    );

    let mut rig = c.rig.clone();
    rig.com_offset = -rig.com_offset;
    let msg = CalibratedRig::new(&rig)
        .unwrap()
        .check_against(&cal, "r")
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("rig.com_offset_mm = -10.4 mm") && msg.contains("10.4 mm"),
        "{msg}"
    );
}

#[test]
fn a_runout_table_for_another_probe_count_is_refused_by_name() {
    let text = sample().to_toml();
    let two: String = text
        .lines()
        .filter(|l| !l.starts_with("probe_c"))
        .map(|l| format!("{l}\n"))
        .collect();
    let e = CalibratedRig::from_toml(&two, "rig.toml").unwrap_err();
    assert!(matches!(e, Error::RigMismatch { .. }), "{e:?}");
    let msg = e.to_string();
    assert!(
        msg.contains("runout_compensation")
            && msg.contains("2 probes (probe_a, probe_b)")
            && msg.contains("probe_c is missing")
            && msg.contains("3 probes"),
        "{msg}"
    );
    let four = text.replace("probe_c = []", "probe_c = []\nprobe_d = []");
    let msg = CalibratedRig::from_toml(&four, "rig.toml")
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("probe_d is not a probe of the recording"),
        "{msg}"
    );
}

#[test]
fn unknown_keys_and_bad_values_are_refused_by_name() {
    // One line per key, for the line edits below.
    let mut c = sample();
    c.not_identified[0].1 = "no tap test was given".into();
    let text = c.to_toml();
    // (prefix of the line to replace, its replacement, what the error says)
    let term = |order, um_std: &str| {
        format!("{{ order = {order}, um = 1.0, phase_deg = 0.0, um_std = {um_std} }}")
    };
    let probe_a = |a: String, b: String| format!("probe_a = [{a}, {b}]");
    let cases: Vec<(&str, String, Vec<&str>)> = vec![
        (
            "[rig]",
            "[rig]\nshaft_lenght_mm = 80.0".into(),
            vec!["shaft_lenght_mm"],
        ),
        (
            "[calibration]",
            "[calibrated]\nx = 1\n[calibration]".into(),
            vec!["calibrated"],
        ),
        (
            "[calibration]",
            "[calibration]\nsauce = []".into(),
            vec!["sauce"],
        ),
        (
            "speed_hz",
            "speeds_hz = 1.0\nspeed_hz = 3.0".into(),
            vec!["speeds_hz", "use speed_hz, revolutions"],
        ),
        (
            "[rig_uncertainty]",
            "[rig_uncertainty]\nyoungs_modulus = 1.0".into(),
            vec![
                "rig_uncertainty: unknown key `youngs_modulus`",
                "youngs_modulus_gpa",
            ],
        ),
        (
            "damping_beta = 0.0002",
            "damping_beta = -0.0002".into(),
            vec!["rig_uncertainty.damping_beta = -0.0002", "at least 0"],
        ),
        (
            "\"damping_beta:",
            "\"damping_beta:youngs_modulus_gpa\" = -1.5".into(),
            vec![
                "rig_correlation.\"damping_beta:youngs_modulus_gpa\" = -1.5",
                "between -1 and 1",
            ],
        ),
        (
            "\"damping_beta:",
            "\"damping_beta:rotor_mass_kg\" = 0.5".into(),
            vec!["rotor_mass_kg` has no 1-sigma"],
        ),
        (
            "probe_a",
            probe_a(term(1, "0.0"), term(7, "0.0")),
            vec!["runout_compensation.probe_a[1].order = 7", "1 to 4"],
        ),
        (
            "probe_a",
            probe_a(term(1, "0.0"), term(1, "0.0")),
            vec!["runout_compensation.probe_a[1].order = 1", "at most once"],
        ),
        (
            "probe_a",
            probe_a(term(1, "-1.0"), term(2, "0.0")),
            vec![
                "runout_compensation.probe_a[0].um_std = -1",
                "between 0 and 1000 um",
            ],
        ),
        (
            "probe_a",
            "probe_a = [{ order = 1, um = 1.0, phase_deg = 400.0, um_std = 0.0 }]".into(),
            vec![
                "runout_compensation.probe_a[0].phase_deg = 400",
                "between -360 and 360 deg",
            ],
        ),
        (
            "probe_a",
            "probe_a = [{ order = 1, um = 1.0, phase_deg = 0.0, um_std = 0.0, sigma = 1.0 }]"
                .into(),
            vec!["runout_compensation.probe_a", "sigma"],
        ),
        (
            "revolutions",
            "revolutions = 0".into(),
            vec!["runout_compensation.revolutions = 0", "at least 1"],
        ),
        (
            "youngs_modulus_gpa = 204.93",
            "youngs_modulus_gpa = 2000.0".into(),
            vec!["rig.youngs_modulus_gpa = 2000", "1000"],
        ),
        (
            "not_identified",
            "not_identified = [{ key = \"damping_beta\", why = \"x\" }]".into(),
            vec!["`damping_beta` is in both identified and not_identified"],
        ),
        (
            "identified",
            "identified = [\"damping_beta\"]".into(),
            vec![
                "rig_uncertainty.youngs_modulus_gpa",
                "not in calibration.identified",
            ],
        ),
    ];
    for (prefix, to, needles) in &cases {
        let mut done = false;
        let bad: String = text
            .lines()
            .map(|l| {
                if !done && l.starts_with(prefix) {
                    done = true;
                    format!("{to}\n")
                } else {
                    format!("{l}\n")
                }
            })
            .collect();
        assert!(done, "no line starts with {prefix}");
        let msg = match CalibratedRig::from_toml(&bad, "rig.toml") {
            Ok(_) => panic!("accepted {to:?}"),
            Err(e) => e.to_string(),
        };
        for n in needles {
            assert!(msg.contains(n), "{to:?}: {n:?} not in {msg}");
        }
    }
}

#[test]
fn inconsistent_correlations_are_refused() {
    let mut u = Uncertainty {
        std: vec![
            ("damping_beta".into(), 1.0),
            ("rotor_mass_kg".into(), 1.0),
            ("youngs_modulus_gpa".into(), 1.0),
        ],
        correlation: vec![
            ("damping_beta".into(), "rotor_mass_kg".into(), 0.9),
            ("damping_beta".into(), "youngs_modulus_gpa".into(), 0.9),
            ("rotor_mass_kg".into(), "youngs_modulus_gpa".into(), -0.9),
        ],
    };
    let msg = u.validate().unwrap_err().to_string();
    assert!(msg.contains("positive semi-definite"), "{msg}");
    u.correlation[2].2 = 0.9;
    u.validate().unwrap();
}
