//! The straightforward way to read a recording's signals, which the
//! analyzer's streaming pass ([`crackrig::analysis::Signals`]) must agree
//! with bit for bit: collect every probe block and keyphasor pulse, sort
//! blocks by first sample and pulses by time, then solve the tilts and
//! order-track them sample by sample, applying each pulse before the first
//! sample at or after it. Nothing here depends on the order of the file.

use std::path::Path;

use crackrig::analysis::Calibration;
use crackrig::daq::{RevolutionSummary, RevolutionTracker};
use crackrig::record::{Decoded, Recording};

/// What the reference reads off a recording.
#[derive(Debug, Default)]
pub struct Reference {
    pub samples: u64,
    pub clipped_samples: u64,
    pub unusable_samples: u64,
    pub missing_samples: u64,
    pub pulses: Vec<f64>,
    pub revolutions: Vec<RevolutionSummary>,
    /// The first sample's time [s] and every tilt, NaN where there is none.
    pub t0: f64,
    pub xi: Vec<f32>,
    pub eta: Vec<f32>,
}

pub fn collect_sort_track(path: &Path) -> Reference {
    let rec = Recording::open(path).unwrap();
    let cal = Calibration::from_recording(&rec).unwrap();
    let (probes, fs) = (&cal.probes, cal.sample_rate_hz);
    let (mut blocks, mut pulses) = (Vec::new(), Vec::new());
    for m in rec.messages() {
        let m = m.unwrap();
        if m.topic != "/rig/probes" && m.topic != "/rig/keyphasor" {
            continue;
        }
        match m.decode().unwrap() {
            Decoded::Probes(b) => blocks.push(b),
            Decoded::Keyphasor(p) => pulses.push(p),
            other => panic!("{}: {other:?}", m.topic),
        }
    }
    blocks.sort_by_key(|b| b.first_sample);
    pulses.sort_by(|a, b| a.time_s.total_cmp(&b.time_s));
    let first = blocks.first().map_or(0, |b| b.first_sample);
    let mut r = Reference {
        pulses: pulses.iter().map(|p| p.time_s).collect(),
        t0: first as f64 / fs,
        ..Reference::default()
    };
    let mut tracker = RevolutionTracker::new();
    let (mut next, mut expected) = (0, first);
    for b in &blocks {
        if b.first_sample > expected {
            let gap = b.first_sample - expected;
            r.missing_samples += gap;
            r.xi.extend(std::iter::repeat_n(f32::NAN, gap as usize));
            r.eta.extend(std::iter::repeat_n(f32::NAN, gap as usize));
        }
        let n = b.probe_a.len().min(b.probe_b.len()).min(b.probe_c.len());
        for i in 0..n {
            let t = (b.first_sample + i as u64) as f64 / fs;
            while next < pulses.len() && pulses[next].time_s <= t {
                if let Some(s) = tracker.pulse(pulses[next].revolution, pulses[next].time_s) {
                    r.revolutions.push(s);
                }
                next += 1;
            }
            let gaps = [b.probe_a[i], b.probe_b[i], b.probe_c[i]]
                .map(|v| probes.gap_from_voltage(f64::from(v)));
            let valid = gaps.map(|g| probes.in_linear_range(g));
            r.samples += 1;
            r.clipped_samples += u64::from(valid.contains(&false));
            let tilt = probes.tilts_from_gaps(gaps, valid);
            match tilt {
                Some(tilt) => tracker.push(t, tilt),
                None => r.unusable_samples += 1,
            }
            let [x, e] = tilt.unwrap_or([f64::NAN; 2]);
            r.xi.push(x as f32);
            r.eta.push(e as f32);
        }
        expected = expected.max(b.first_sample + n as u64);
    }
    r
}
