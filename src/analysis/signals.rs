//! From the recorded probe voltages and keyphasor pulses to what a
//! condition-monitoring system tracks: the two inertial tilts at every sample
//! (voltages to gaps by the recorded calibration, then least squares over the
//! three probes), with samples outside a probe's linear range excluded and
//! counted, and the per-revolution speed, 1X and 2X phasors from keyphasor
//! order tracking ([`crate::daq::RevolutionTracker`], the same tracker the
//! rig runs live).
//!
//! Only `/rig/probes`, `/rig/keyphasor` and the `crackrig` metadata record
//! are read, in one streaming pass: each probe block is turned into tilts
//! once the pulses that fall inside it are in hand ([`tracking`]), so the
//! memory is that of the results (a few hundred bytes a revolution), not of
//! the samples, unless [`ReadOptions::keep_tilts`] asks for every tilt.

mod tracking;

use std::path::Path;

use crate::daq::RevolutionSummary;
use crate::error::{Error, Result};
use crate::record::proto::{KeyphasorPulse, ProbeBlock};
use crate::record::{Decoded, RecordMessage, Recording};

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
        let calibration = Calibration::from_recording(rec)?;
        let t = tracking::track(rec, &calibration, opts.keep_tilts)?;
        check_channels(rec, t.blocks_seen, !t.pulses.is_empty())?;
        Ok(Signals {
            samples: t.samples,
            clipped_samples: t.clipped_samples,
            unusable_samples: t.unusable_samples,
            missing_samples: t.missing_samples,
            pulses: t.pulses,
            revolutions: t.revolutions,
            tilts: t.tilts,
            complete: rec.is_complete(),
            problem: rec.problem().map(str::to_string),
            calibration,
        })
    }

    /// Duration covered by the probe samples [s].
    pub fn duration_s(&self) -> f64 {
        (self.samples + self.missing_samples) as f64 / self.calibration.sample_rate_hz
    }
}

/// Every probe block and keyphasor pulse, each in time order; an error
/// names what is missing when a file has neither. For short records that
/// are analysed whole (a slow roll); [`Signals`] streams instead.
pub(crate) fn collect(rec: &Recording) -> Result<(Vec<ProbeBlock>, Vec<KeyphasorPulse>)> {
    let mut blocks = Vec::new();
    let mut pulses = Vec::new();
    for m in rec.messages() {
        match probe_or_pulse(rec, &m?)? {
            Some(Decoded::Probes(b)) => blocks.push(b),
            Some(Decoded::Keyphasor(p)) => pulses.push(p),
            _ => {}
        }
    }
    check_channels(rec, !blocks.is_empty(), !pulses.is_empty())?;
    blocks.sort_by_key(|b| b.first_sample);
    pulses.sort_by(|a, b| a.time_s.total_cmp(&b.time_s));
    Ok((blocks, pulses))
}

/// The decoded probe block or pulse of a message on their topics, `None`
/// for a message on another topic, an error naming the channel for another
/// schema on those topics.
fn probe_or_pulse(rec: &Recording, m: &RecordMessage) -> Result<Option<Decoded>> {
    if m.topic != TOPIC_PROBES && m.topic != TOPIC_KEYPHASOR {
        return Ok(None);
    }
    match m.decode()? {
        d @ (Decoded::Probes(_) | Decoded::Keyphasor(_)) => Ok(Some(d)),
        _ => Err(Error::Unsuitable {
            path: rec.path().display().to_string(),
            problem: format!(
                "channel {} has schema {}, expected crackrig.v1.ProbeBlock or crackrig.v1.KeyphasorPulse",
                m.topic, m.schema_name
            ),
        }),
    }
}

/// The error for a file without probe blocks, or without pulses and
/// without a keyphasor channel, naming what is missing and what is there.
fn check_channels(rec: &Recording, have_blocks: bool, have_pulses: bool) -> Result<()> {
    // A keyphasor channel without pulses is a record at rest (a tap test);
    // a file without the channel is not a rig recording.
    let keyphasor_channel = rec.channels().iter().any(|c| c.topic == TOPIC_KEYPHASOR);
    let missing: Vec<&str> = [
        (!have_blocks, TOPIC_PROBES),
        (!have_pulses && !keyphasor_channel, TOPIC_KEYPHASOR),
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
        return Err(Error::Unsuitable {
            path: rec.path().display().to_string(),
            problem: format!(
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
    Ok(())
}
