//! The analyzer's streaming read of a recording (`Signals`) against the
//! collect-sort-track reference (tests/common/signals_reference.rs): the
//! same revolutions, counts, pulses and tilts, bit for bit, on the bundled
//! run-up, on a run that clips, and on copies of the run-up whose messages
//! are in another valid log-time order (pulses after their block, pulses
//! logged late, a block missing); a copy whose pulses are later than the
//! reorder window allows is refused, not misread.

use crate::common;

use std::path::{Path, PathBuf};

use crate::common::signals_reference::{Reference, collect_sort_track};
use crackrig::analysis::{ReadOptions, Signals};
use crackrig::scenario::Scenario;
use crackrig::simulate::{self, simulate};

const WITH_TILTS: ReadOptions = ReadOptions {
    allow_incomplete: false,
    keep_tilts: true,
};

fn simulated(dir: &Path, scenario: &str, sets: &[(&str, &str)]) -> PathBuf {
    let o: Vec<(String, String)> = sets
        .iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect();
    let s = Scenario::from_file(Path::new(scenario), &o).unwrap();
    let out = dir.join(format!("{}.mcap", s.name));
    simulate(&s, &out, &simulate::Options { progress: false }).unwrap();
    out
}

fn assert_same(s: &Signals, r: &Reference, what: &str) {
    let counts = |a: [u64; 4]| a;
    assert_eq!(
        counts([
            s.samples,
            s.clipped_samples,
            s.unusable_samples,
            s.missing_samples
        ]),
        counts([
            r.samples,
            r.clipped_samples,
            r.unusable_samples,
            r.missing_samples
        ]),
        "{what}: samples, clipped, unusable, missing"
    );
    assert_eq!(s.pulses, r.pulses, "{what}: pulses");
    assert_eq!(s.revolutions.len(), r.revolutions.len(), "{what}");
    if let Some(k) = (0..r.revolutions.len()).find(|&k| s.revolutions[k] != r.revolutions[k]) {
        panic!(
            "{what}: revolution {k}: {:?} against {:?}",
            s.revolutions[k], r.revolutions[k]
        );
    }
    let ts = s.tilts.as_ref().expect("tilts were asked for");
    assert_eq!(ts.t0, r.t0, "{what}: t0");
    let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert!(
        bits(&ts.xi) == bits(&r.xi) && bits(&ts.eta) == bits(&r.eta),
        "{what}: tilts differ"
    );
}

#[test]
fn streaming_signals_equal_the_collect_sort_track_reference() {
    let dir = tempfile::tempdir().unwrap();
    let runup = simulated(dir.path(), "scenarios/gfc-40pct-6mm-runup.toml", &[]);
    let s = Signals::read(&runup, WITH_TILTS).unwrap();
    let r = collect_sort_track(&runup);
    assert_same(&s, &r, "bundled run-up");
    // README: 1000001 samples, 5748 revolutions from 5750 pulses.
    assert_eq!((s.samples, s.revolutions.len()), (1_000_001, 5748));
    assert_eq!(s.pulses.len(), 5750);
    // Without the tilts the tracking is the same.
    let lean = Signals::read(&runup, ReadOptions::default()).unwrap();
    assert!(lean.tilts.is_none());
    assert_eq!(lean.revolutions, s.revolutions);

    // A linear range the 2X drives the probes out of (tests/analyzer/diagnose.rs).
    let clipped = simulated(
        dir.path(),
        "fixtures/noise-ramp.toml",
        &[
            ("crack.location_mm", "6.35"),
            ("probes.linear_range_mm", "[1.20, 1.34]"),
        ],
    );
    let s = Signals::read(&clipped, WITH_TILTS).unwrap();
    let r = collect_sort_track(&clipped);
    assert!(r.clipped_samples > 100, "{} clipped", r.clipped_samples);
    assert_same(&s, &r, "clipped run-up");
}

/// The bundled run-up samples at 10 kHz in blocks of 1000.
const SAMPLE_NS: u64 = 100_000;
const BLOCK: u64 = 1000;

fn is_pulse(m: &mcap::Message) -> bool {
    m.channel.topic == "/rig/keyphasor"
}

#[test]
fn other_valid_message_orders_give_the_same_signals() {
    let dir = tempfile::tempdir().unwrap();
    let runup = simulated(dir.path(), "scenarios/gfc-40pct-6mm-runup.toml", &[]);
    let bytes = std::fs::read(&runup).unwrap();
    let original = Signals::read(&runup, WITH_TILTS).unwrap();

    // Each pulse logged at the end of the block whose sample it precedes,
    // and written after that block: the block must wait for it.
    let after = dir.path().join("after.mcap");
    common::rewrite_recording_sorted(&bytes, &after, |m| {
        Some(if is_pulse(m) {
            let k = m.log_time.div_ceil(SAMPLE_NS);
            ((k / BLOCK * BLOCK + BLOCK - 1) * SAMPLE_NS, 1)
        } else {
            (m.log_time, 0)
        })
    });
    let s = Signals::read(&after, WITH_TILTS).unwrap();
    assert_same(&s, &collect_sort_track(&after), "pulses after their block");
    assert_eq!(s.revolutions, original.revolutions);

    // Pulses logged 0.9 s late, and block 500 missing (a gap of 1000
    // samples, which the tilts mark with NaN).
    let late = dir.path().join("late.mcap");
    common::rewrite_recording_sorted(&bytes, &late, |m| {
        let dropped = m.channel.topic == "/rig/probes" && m.log_time == 500_999 * SAMPLE_NS;
        (!dropped).then(|| {
            if is_pulse(m) {
                (m.log_time + 900_000_000, 1)
            } else {
                (m.log_time, 0)
            }
        })
    });
    let s = Signals::read(&late, WITH_TILTS).unwrap();
    let r = collect_sort_track(&late);
    assert_eq!(r.missing_samples, BLOCK);
    assert_same(&s, &r, "pulses 0.9 s late, one block missing");

    // Pulses 1.5 s late are beyond the reorder window: refused, naming why.
    let too_late = dir.path().join("too-late.mcap");
    common::rewrite_recording_sorted(&bytes, &too_late, |m| {
        Some(if is_pulse(m) {
            (m.log_time + 1_500_000_000, 1)
        } else {
            (m.log_time, 0)
        })
    });
    let e = Signals::read(&too_late, WITH_TILTS)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("too-late.mcap")
            && e.contains("keyphasor pulse")
            && e.contains("out of log-time order"),
        "{e}"
    );
}
