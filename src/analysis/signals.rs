//! From the recorded probe voltages and keyphasor pulses to what a
//! condition-monitoring system tracks: the two inertial tilts at every sample
//! (voltages to gaps by the recorded calibration, then least squares over the
//! three probes), with samples outside a probe's linear range excluded and
//! counted, and the per-revolution speed, 1X and 2X phasors from keyphasor
//! order tracking ([`crate::daq::RevolutionTracker`], the same tracker the
//! rig runs live).
//!
//! Only `/rig/probes`, `/rig/keyphasor` and the `crackrig` metadata record
//! are read. The whole recording is read in one pass; blocks are buffered
//! because a keyphasor pulse is written before the block that holds its
//! samples is complete, and pulses must be applied in time order.

use std::path::Path;

use crate::daq::{RevolutionSummary, RevolutionTracker};
use crate::error::{Error, Result};
use crate::record::proto::{KeyphasorPulse, ProbeBlock};
use crate::record::{Decoded, Recording};

use super::calibration::Calibration;

pub const TOPIC_PROBES: &str = "/rig/probes";
pub const TOPIC_KEYPHASOR: &str = "/rig/keyphasor";

/// How to read a recording.
#[derive(Debug, Clone, Copy, Default)]
pub struct ReadOptions {
    /// Analyse the intact prefix of a file that was cut short (and say so).
    pub allow_incomplete: bool,
    /// Keep every tilt sample (for spectra and orbits; 16 bytes a sample).
    pub keep_tilts: bool,
}

/// The reconstructed tilts at the sample rate, NaN where a sample had fewer
/// than two probes in range.
#[derive(Debug, Clone, Default)]
pub struct TiltSeries {
    /// Time of the first sample [s] and the sample rate [Hz].
    pub t0: f64,
    pub sample_rate_hz: f64,
    pub xi: Vec<f32>,
    pub eta: Vec<f32>,
}

/// What the analyzer reads off one recording.
#[derive(Debug, Clone)]
pub struct Signals {
    pub calibration: Calibration,
    /// Samples read, samples with at least one probe outside its linear
    /// range (excluded from that probe's solve), and samples with fewer than
    /// two probes left (no tilt), and samples missing between blocks.
    pub samples: u64,
    pub clipped_samples: u64,
    pub unusable_samples: u64,
    pub missing_samples: u64,
    /// Keyphasor pulse times [s].
    pub pulses: Vec<f64>,
    pub revolutions: Vec<RevolutionSummary>,
    pub tilts: Option<TiltSeries>,
    /// Whether the file was complete, and if not what was cut off.
    pub complete: bool,
    pub problem: Option<String>,
}

impl Signals {
    /// Reads and order-tracks the recording at `path`.
    pub fn read(path: &Path, opts: ReadOptions) -> Result<Signals> {
        let rec = if opts.allow_incomplete {
            Recording::open_prefix(path)?
        } else {
            Recording::open(path)?
        };
        Signals::from_recording(&rec, opts)
    }

    /// [`read`](Self::read) for a recording already open.
    pub fn from_recording(rec: &Recording, opts: ReadOptions) -> Result<Signals> {
        let cal = Calibration::from_recording(rec)?;
        let (blocks, pulses) = collect(rec)?;
        let mut s = Signals {
            samples: 0,
            clipped_samples: 0,
            unusable_samples: 0,
            missing_samples: 0,
            pulses: pulses.iter().map(|p| p.time_s).collect(),
            revolutions: Vec::new(),
            tilts: None,
            complete: rec.is_complete(),
            problem: rec.problem().map(str::to_string),
            calibration: cal,
        };
        s.track(&blocks, &pulses, opts.keep_tilts);
        Ok(s)
    }

    fn track(&mut self, blocks: &[ProbeBlock], pulses: &[KeyphasorPulse], keep: bool) {
        let probes = &self.calibration.probes;
        let fs = self.calibration.sample_rate_hz;
        let slowest = self
            .pulses
            .windows(2)
            .map(|w| w[1] - w[0])
            .fold(0.0f64, f64::max);
        let mut tracker = RevolutionTracker::with_capacity((fs * slowest.min(10.0)) as usize + 8);
        let first = blocks.first().map_or(0, |b| b.first_sample);
        let mut tilts = keep.then(|| TiltSeries {
            t0: first as f64 / fs,
            sample_rate_hz: fs,
            xi: Vec::new(),
            eta: Vec::new(),
        });
        let mut next_pulse = 0usize;
        let mut expected = first;
        for b in blocks {
            if b.first_sample > expected {
                self.missing_samples += b.first_sample - expected;
                if let Some(ts) = tilts.as_mut() {
                    let gap = (b.first_sample - expected) as usize;
                    ts.xi.extend(std::iter::repeat_n(f32::NAN, gap));
                    ts.eta.extend(std::iter::repeat_n(f32::NAN, gap));
                }
            }
            let n = b.probe_a.len().min(b.probe_b.len()).min(b.probe_c.len());
            for i in 0..n {
                let k = b.first_sample + i as u64;
                let t = k as f64 / fs;
                while next_pulse < pulses.len() && pulses[next_pulse].time_s <= t {
                    let p = &pulses[next_pulse];
                    if let Some(r) = tracker.pulse(p.revolution, p.time_s) {
                        self.revolutions.push(r);
                    }
                    next_pulse += 1;
                }
                let volts = [b.probe_a[i], b.probe_b[i], b.probe_c[i]];
                let gaps = volts.map(|v| probes.gap_from_voltage(f64::from(v)));
                let valid = gaps.map(|g| probes.in_linear_range(g));
                self.samples += 1;
                if valid.iter().any(|v| !v) {
                    self.clipped_samples += 1;
                }
                let tilt = probes.tilts_from_gaps(gaps, valid);
                match tilt {
                    Some(tilt) => tracker.push(t, tilt),
                    None => self.unusable_samples += 1,
                }
                if let Some(ts) = tilts.as_mut() {
                    let [x, e] = tilt.unwrap_or([f64::NAN; 2]);
                    ts.xi.push(x as f32);
                    ts.eta.push(e as f32);
                }
            }
            expected = expected.max(b.first_sample + n as u64);
        }
        self.tilts = tilts;
    }

    /// Duration covered by the probe samples [s].
    pub fn duration_s(&self) -> f64 {
        (self.samples + self.missing_samples) as f64 / self.calibration.sample_rate_hz
    }
}

/// Probe blocks and keyphasor pulses in time order; an error names what is
/// missing when a file has neither.
pub(crate) fn collect(rec: &Recording) -> Result<(Vec<ProbeBlock>, Vec<KeyphasorPulse>)> {
    let mut blocks = Vec::new();
    let mut pulses = Vec::new();
    for m in rec.messages() {
        let m = m?;
        match m.topic.as_str() {
            TOPIC_PROBES | TOPIC_KEYPHASOR => {}
            _ => continue,
        }
        match m.decode()? {
            Decoded::Probes(b) => blocks.push(b),
            Decoded::Keyphasor(p) => pulses.push(p),
            _ => {
                return Err(Error::Parse {
                    context: rec.path().display().to_string(),
                    message: format!(
                        "channel {} has schema {}, expected crackrig.v1.ProbeBlock or crackrig.v1.KeyphasorPulse",
                        m.topic, m.schema_name
                    ),
                });
            }
        }
    }
    // A keyphasor channel without pulses is a record at rest (a tap test);
    // a file without the channel is not a rig recording.
    let keyphasor_channel = rec.channels().iter().any(|c| c.topic == TOPIC_KEYPHASOR);
    let missing: Vec<&str> = [
        (blocks.is_empty(), TOPIC_PROBES),
        (pulses.is_empty() && !keyphasor_channel, TOPIC_KEYPHASOR),
    ]
    .iter()
    .filter(|(empty, _)| *empty)
    .map(|(_, t)| *t)
    .collect();
    if !missing.is_empty() {
        let have: Vec<String> = rec.channels().into_iter().map(|c| c.topic).collect();
        let cut = if rec.is_complete() {
            String::new()
        } else {
            format!(
                " in the intact prefix of this incomplete file ({})",
                rec.problem().unwrap_or("cut short")
            )
        };
        return Err(Error::Parse {
            context: rec.path().display().to_string(),
            message: format!(
                "no messages on {}{cut} (channels in the file: {}); the analyzer needs the probe voltages \
                 and the keyphasor",
                missing.join(" and "),
                if have.is_empty() {
                    "none".to_string()
                } else {
                    have.join(", ")
                }
            ),
        });
    }
    blocks.sort_by_key(|b| b.first_sample);
    pulses.sort_by(|a, b| a.time_s.total_cmp(&b.time_s));
    Ok((blocks, pulses))
}
