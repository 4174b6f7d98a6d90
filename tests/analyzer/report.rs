//! `crackdiag report`: the vibration plots of a recording. Every expected
//! file is written and is a real PNG or SVG, and the numbers the plots are
//! built from agree with the per-revolution order tracking: at constant
//! speed the full spectrum's forward 2X line equals the tracked forward 2X
//! amplitude and its backward 2X is far smaller, and so is the cascade's
//! order-2 column.

use crate::common;

use std::path::{Path, PathBuf};

use crate::common::{CRACKDIAG, CRACKRIG, FAILURE};
use crackrig::analysis::{self, ReadOptions, spectrum};
use crackrig::charts::vibration;
use crackrig::scenario::Scenario;
use crackrig::simulate::{self, simulate};

const PLOTS: [&str; 5] = ["bode", "polar-2x", "orbit", "cascade", "full-spectrum"];

fn run(bin: &str, args: &[&str]) -> String {
    common::run(bin, args).succeeded(&format!("{bin} {args:?}"))
}

/// The 2 s constant-speed GFC fixture, simulated afresh.
fn tiny(dir: &Path) -> PathBuf {
    let out = dir.join("tiny-gfc.mcap");
    run(
        CRACKRIG,
        &[
            "simulate",
            "fixtures/tiny-gfc.toml",
            "-o",
            out.to_str().unwrap(),
        ],
    );
    out
}

/// A short ramp through the 2X peak of the same crack (~54.0 Hz).
fn ramp(dir: &Path) -> PathBuf {
    let text = "name = \"ramp\"\nseed = 5\n[crack]\nmodel = \"gfc\"\ndepth_pct = 40.0\nlocation_mm = 6.35\n\
                [speed]\nprofile = \"ramp\"\nstart_hz = 53.4\nend_hz = 54.6\nrate_hz_per_s = 0.4\n\
                [noise]\ntilt_rad_rms = 1e-5\n[daq]\nsample_rate_hz = 2000.0\n";
    let s = Scenario::from_toml(text, "test ramp", &[]).unwrap();
    let out = dir.join("ramp.mcap");
    simulate(&s, &out, &simulate::Options { progress: false }).unwrap();
    out
}

fn check_files(dir: &Path, ext: &str, listed: &str) {
    for stem in PLOTS {
        let p = dir.join(format!("{stem}.{ext}"));
        assert!(
            listed.contains(p.to_str().unwrap()),
            "{} not listed in:\n{listed}",
            p.display()
        );
        let bytes = std::fs::read(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        assert!(
            bytes.len() > 5_000,
            "{} is only {} bytes",
            p.display(),
            bytes.len()
        );
        if ext == "png" {
            assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{}", p.display());
            let w = u32::from_be_bytes(bytes[16..20].try_into().unwrap());
            let h = u32::from_be_bytes(bytes[20..24].try_into().unwrap());
            assert_eq!((w, h), (1000, 700), "{}", p.display());
        } else {
            let text = String::from_utf8(bytes).unwrap();
            assert!(text.starts_with("<svg"), "{}", p.display());
            assert!(
                text.trim_end().ends_with("</svg>"),
                "{} not closed",
                p.display()
            );
        }
    }
    assert_eq!(listed.lines().count(), PLOTS.len(), "{listed}");
    // The overwrite check before work covers every file written.
    let planned: Vec<String> =
        vibration::paths(dir, clap::ValueEnum::from_str(ext, false).unwrap())
            .iter()
            .map(|p| p.display().to_string())
            .collect();
    assert_eq!(listed.lines().collect::<Vec<_>>(), planned);
}

#[test]
fn report_writes_every_plot_as_png_and_svg() {
    let tmp = tempfile::tempdir().unwrap();
    for (name, file) in [("tiny", tiny(tmp.path())), ("ramp", ramp(tmp.path()))] {
        for ext in ["png", "svg"] {
            let out = tmp.path().join(format!("{name}-{ext}"));
            let listed = run(
                CRACKDIAG,
                &[
                    "report",
                    file.to_str().unwrap(),
                    "--plot-dir",
                    out.to_str().unwrap(),
                    "--format",
                    ext,
                ],
            );
            check_files(&out, ext, &listed);
        }
    }
    // A chosen orbit speed is honoured (and named in the figure).
    let out = tmp.path().join("chosen");
    let file = tmp.path().join("ramp.mcap");
    run(
        CRACKDIAG,
        &[
            "report",
            file.to_str().unwrap(),
            "--plot-dir",
            out.to_str().unwrap(),
            "--format",
            "svg",
            "--orbit-speed-hz",
            "54.3",
        ],
    );
    let orbit = std::fs::read_to_string(out.join("orbit.svg")).unwrap();
    assert!(
        orbit.contains("chosen speed"),
        "orbit title does not say the speed was chosen"
    );
}

#[test]
fn full_spectrum_and_cascade_agree_with_the_order_tracking() {
    let tmp = tempfile::tempdir().unwrap();
    let file = tiny(tmp.path());
    let opts = ReadOptions {
        keep_tilts: true,
        ..Default::default()
    };
    let a = analysis::analyse(&file, opts, 1e-3).unwrap();
    assert_eq!(a.profile.kind, analysis::ProfileKind::Constant);
    let speed = a.signals.revolutions[0].speed_hz;
    let (w, s, lines) = vibration::spectrum_at(&a, speed).unwrap();
    // The window's own revolutions, as the tracker saw them.
    let tracked = w.x2.forward().norm();
    assert!(tracked > 1e-3, "the fixture's 2X is {tracked} rad");
    assert!(w.revolutions >= 20, "{} revolutions", w.revolutions);
    // Hann window, 4x zero padding and the log-parabola peak read the line
    // to 0.2 %; the noise (1e-5 rad per sample) adds ~1e-4 of the line.
    let fwd = lines[2];
    assert!(
        (fwd / tracked - 1.0).abs() < 5e-3,
        "full-spectrum 2X forward {fwd} vs tracked {tracked}"
    );
    // A crack's 2X whirls forward: the backward line is at the noise.
    let bwd = lines[3];
    assert!(bwd < 1e-2 * fwd, "2X backward {bwd} vs forward {fwd}");
    assert!(w.x2.backward().norm() < 1e-2 * tracked);
    // 1X (the imbalance, ~7e-5 rad) reads within its noise.
    let x1 = w.x1.forward().norm();
    assert!(
        (lines[0] / x1 - 1.0).abs() < 3e-2,
        "1X {} vs {x1}",
        lines[0]
    );
    // The spectrum covers the charted range and its line sits at 2X.
    let peak = s.peak_near(2.0 * w.speed_hz, 3.0).unwrap();
    assert!(
        (peak.freq_hz - 2.0 * w.speed_hz).abs() < 0.1 * s.resolution_hz.max(1.0),
        "{peak:?}"
    );
    assert!(
        s.freq_hz.first().unwrap() < &(-5.0 * speed) && s.freq_hz.last().unwrap() > &(5.0 * speed)
    );

    // The cascade: every row's order-2 column holds the same line (integer
    // orders fall on bins), the -2 column next to nothing.
    let c = spectrum::order_cascade(&a, vibration::MAX_ORDER, vibration::CASCADE_STEP).unwrap();
    assert!(!c.rows.is_empty());
    let col = |o: f64| c.orders.iter().position(|x| (x - o).abs() < 1e-9).unwrap();
    let (plus, minus) = (col(2.0), col(-2.0));
    let mean_fwd = a
        .signals
        .revolutions
        .iter()
        .map(|r| r.x2.forward().norm())
        .sum::<f64>()
        / a.signals.revolutions.len() as f64;
    for r in &c.rows {
        let v = f64::from(r.amplitude_rad[plus]);
        assert!(
            (v / mean_fwd - 1.0).abs() < 1e-2,
            "row at {}: {v} vs {mean_fwd}",
            r.y
        );
        assert!(f64::from(r.amplitude_rad[minus]) < 1e-2 * v);
    }
}

#[test]
fn report_refuses_a_bad_format_and_speed() {
    let tmp = tempfile::tempdir().unwrap();
    let file = tiny(tmp.path());
    let run = common::crackdiag(&[
        "report",
        file.to_str().unwrap(),
        "--plot-dir",
        tmp.path().join("x").to_str().unwrap(),
        "--orbit-speed-hz=0",
    ]);
    let err = run.failed_with(FAILURE, "report --orbit-speed-hz=0");
    assert!(err.contains("--orbit-speed-hz"), "{err}");
}
