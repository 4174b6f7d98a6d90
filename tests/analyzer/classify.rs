//! The analyzer tells the faults that make 2X apart, on cases of the
//! bundled labelled dataset (scenarios/faults.toml): a healthy misaligned
//! rotor, a rotor rubbing on its seal and an uncracked rotor are never
//! given a crack depth; a breathing crack of 30 % at 20 mm is a crack, its
//! depth within 5 pp and the gaping-model mismatch stated; a crack with a
//! misalignment is still a crack; and `score` tabulates the classes.

use std::path::Path;

use crate::common::fault_runs::fault_case;
use crate::common::{FAILURE, crackdiag};
use crackrig::diagnose::{self, Diagnosis, Options, WarningKind};
use crackrig::faults::FaultClass;
use rayon::prelude::*;

fn diagnosed(p: &Path) -> Diagnosis {
    diagnose::diagnose(p, &Options::default()).unwrap().0
}

#[test]
fn healthy_misaligned_rubbing_and_uncracked_rotors_get_no_crack_depth() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        ("none", FaultClass::None),
        ("misaligned-10um", FaultClass::Misalignment),
        ("misaligned-20um", FaultClass::Misalignment),
        ("rub-11um", FaultClass::Rub),
        ("rub-12um", FaultClass::Rub),
    ];
    let runs: Vec<(&str, FaultClass, f64, Diagnosis)> = cases
        .par_iter()
        .flat_map_iter(|&(v, class)| [1e-5, 3e-4].map(move |n| (v, class, n)))
        .map(|(v, class, noise)| {
            let d = diagnosed(&fault_case(dir.path(), v, noise, 0));
            (v, class, noise, d)
        })
        .collect();
    for (v, class, noise, d) in &runs {
        let what = format!("{v} at {noise}: {:?} ({})", d.fault.class, d.fault.reason);
        assert_ne!(d.fault.class, FaultClass::Crack, "{what}");
        assert!(!d.detected, "{what}");
        assert!(d.estimate.is_none() && d.candidates.is_empty(), "{what}");
        assert!(d.no_estimate_reason.is_some(), "{what}");
        assert_eq!(d.truth.as_ref().unwrap().fault_class, *class, "{what}");
        if *noise == 1e-5 {
            assert_eq!(d.fault.class, *class, "{what}");
            assert!(d.fault.confidence > 0.9, "{what}: {}", d.fault.confidence);
        }
    }
    // The class that was given is stated with its reason, in the text too.
    let (v, _, _, d) = &runs[2];
    let text = crackrig::diagnose::text::summary(d);
    assert!(
        text.contains("fault:       misalignment")
            && text.contains("estimate:    none: the 2X is classed as misalignment"),
        "{v}: {text}"
    );
}

#[test]
fn a_breathing_crack_of_30_pct_at_20_mm_is_a_crack_within_5_pp() {
    let dir = tempfile::tempdir().unwrap();
    let runs: Vec<(&str, f64, Diagnosis)> = [
        "breathing-cosine-30pct-20mm",
        "breathing-response-30pct-20mm",
    ]
    .par_iter()
    .flat_map_iter(|&v| [1e-5, 1e-4].map(move |n| (v, n)))
    .map(|(v, noise)| (v, noise, diagnosed(&fault_case(dir.path(), v, noise, 0))))
    .collect();
    for (v, noise, d) in &runs {
        let what = format!("{v} at {noise}: {:?} ({})", d.fault.class, d.fault.reason);
        assert_eq!(d.fault.class, FaultClass::Crack, "{what}");
        let e = d.estimate.unwrap_or_else(|| panic!("{what}: no estimate"));
        assert!((e.depth_pct - 30.0).abs() <= 5.0, "{what}: {e:?}");
        // Where the 3X is above the noise the mismatch with the gaping
        // model the estimate assumes is stated.
        if *noise == 1e-5 {
            assert!(
                d.fault.breathing_suspected,
                "{what}: {:?}",
                d.fault.evidence
            );
            let w = d
                .warnings
                .iter()
                .find(|w| w.kind == WarningKind::BreathingSuspected)
                .unwrap_or_else(|| panic!("{what}: {:?}", d.warnings));
            assert!(
                w.message
                    .contains("the depth is that of the gaping crack with the same 2X"),
                "{}",
                w.message
            );
        }
    }
}

#[test]
fn gaping_cracks_alone_or_with_a_misalignment_are_cracks_and_do_not_breathe() {
    let dir = tempfile::tempdir().unwrap();
    for v in [
        "crack-30pct-20mm",
        "crack-40pct-6mm",
        "crack-30pct-20mm-misaligned-20um",
    ] {
        let d = diagnosed(&fault_case(dir.path(), v, 1e-5, 0));
        let what = format!("{v}: {:?} ({})", d.fault.class, d.fault.reason);
        assert_eq!(d.fault.class, FaultClass::Crack, "{what}");
        assert!(d.detected && d.estimate.is_some(), "{what}");
        assert!(
            !d.fault.breathing_suspected,
            "{what}: {:?}",
            d.fault.evidence
        );
        let t = d.truth.as_ref().unwrap();
        assert_eq!(t.fault_class, FaultClass::Crack);
        assert_eq!(
            t.faults.contains(&FaultClass::Misalignment),
            v.contains("misaligned")
        );
        // The evidence that decided: a resonance below the uncracked rig's
        // by many standard deviations.
        let e = &d.fault.evidence;
        let (shift, sd) = (
            e.resonance_shift_hz.unwrap(),
            e.resonance_shift_std_hz.unwrap(),
        );
        assert!(shift < -10.0 * sd && shift < -0.5, "{what}: {e:?}");
    }
}

#[test]
fn score_gives_a_confusion_matrix_and_the_crack_errors_with_another_fault_apart() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    std::fs::create_dir(&data).unwrap();
    let files: Vec<_> = [
        "none",
        "crack-40pct-6mm",
        "misaligned-20um",
        "rub-11um",
        "crack-30pct-20mm-misaligned-20um",
    ]
    .par_iter()
    .map(|v| fault_case(&data, v, 5e-5, 0))
    .collect();
    let out = dir.path().join("report");
    let (data_s, out_s) = (data.to_str().unwrap(), out.to_str().unwrap());
    let md = crackdiag(&["score", data_s, "-o", out_s]).succeeded("score the cases");
    assert!(md.contains("## Fault classes by noise level"), "{md}");
    assert!(
        md.contains("5e-5 rad RMS: 100 % of 5 files given their true class"),
        "{md}"
    );
    assert!(
        md.contains("## Cracks sharing the rotor with another fault"),
        "{md}"
    );
    assert!(
        md.contains("| gfc 30% at 20 mm with misalignment | 5e-5 | 1 |"),
        "{md}"
    );
    let confusion: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("confusion.json")).unwrap())
            .unwrap();
    let c = &confusion[0];
    assert_eq!(c["classes"][1], "crack");
    // Rows: truth none, crack, misalignment, rub; the diagonal holds 1, 2, 1, 1.
    for (t, n) in [(0, 1), (1, 2), (2, 1), (3, 1)] {
        assert_eq!(c["counts"][t][t], n, "{c}");
    }
    let results = std::fs::read_to_string(out.join("results.csv")).unwrap();
    assert!(
        results
            .lines()
            .next()
            .unwrap()
            .contains("truth_fault_class")
            && results.contains(",misalignment,"),
        "{results}"
    );

    // Someone else's estimates with a fault class: one wrong class (a rub
    // called a crack) is counted as such; a line without one is a crack
    // when detected.
    let ext = dir.path().join("est.jsonl");
    let id = |p: &Path| p.file_stem().unwrap().to_string_lossy().into_owned();
    let lines = [
        format!(
            "{{\"case_id\": \"{}\", \"detected\": false}}",
            id(&files[0])
        ),
        format!(
            "{{\"case_id\": \"{}\", \"est_depth_pct\": 40, \"est_location_mm\": 6.35}}",
            id(&files[1])
        ),
        format!(
            "{{\"case_id\": \"{}\", \"fault\": \"misalignment\"}}",
            id(&files[2])
        ),
        format!(
            "{{\"case_id\": \"{}\", \"fault\": \"crack\", \"est_depth_pct\": 10, \"est_location_mm\": 5}}",
            id(&files[3])
        ),
        format!(
            "{{\"case_id\": \"{}\", \"fault\": \"bogus\"}}",
            id(&files[4])
        ),
    ];
    std::fs::write(&ext, lines.join("\n")).unwrap();
    let ext_s = ext.to_str().unwrap();
    let r = crackdiag(&["score", data_s, "--estimates", ext_s]);
    let err = r.failed_with(FAILURE, "a bad class is refused");
    assert!(err.contains("line 5") && err.contains("bogus"), "{err}");
    std::fs::write(&ext, lines[..4].join("\n")).unwrap();
    let md = crackdiag(&["score", data_s, "--estimates", ext_s]).succeeded("score estimates");
    assert!(
        md.contains("5e-5 rad RMS: 60 % of 5 files given their true class"),
        "{md}"
    );
    assert!(md.contains("| rub | 0 | 1 | 0 | 0 | 0 | 0 |"), "{md}");
    assert!(md.contains("| crack | 0 | 1 | 0 | 0 | 0 | 1 |"), "{md}");
}
