//! Deterministic sample recordings for the record module's tests.

use std::collections::BTreeMap;
use std::path::Path;

use super::proto::{self, KeyphasorPulse, ProbeBlock, Revolution, TruthCrack, TruthState};
use super::reader::Decoded;
use super::writer::{RecordWriter, WriteSummary, block_log_time};
use crate::error::Result;

pub const SAMPLE_RATE_HZ: f64 = 10_000.0;
pub const BLOCK: u64 = 100;
pub const SCENARIO_TOML: &str = "# sample scenario\n[rig]\npreset = \"paper\"\n\n[crack]\nmodel = \"gfc\"\ndepth_pct = 40.0\nlocation_mm = 6.35\n";
pub const TRUTH_JSON: &str =
    "{\"model\":\"gfc\",\"depth_pct\":40.0,\"location_mm\":6.35,\"resonance_2x_hz\":58.21}";

/// Every message and record of a sample recording, in write order per kind.
#[derive(Debug, Clone, Default)]
pub struct Sample {
    pub probes: Vec<ProbeBlock>,
    pub keyphasor: Vec<KeyphasorPulse>,
    pub revolutions: Vec<Revolution>,
    pub states: Vec<TruthState>,
    pub crack: TruthCrack,
    pub metadata: Vec<(String, BTreeMap<String, String>)>,
    pub attachments: Vec<(String, String, Vec<u8>)>,
}

pub fn probe_blocks(n: usize) -> Vec<ProbeBlock> {
    (0..n as u64)
        .map(|k| {
            let first = k * BLOCK;
            let wave = |phase: f64| -> Vec<f32> {
                (0..BLOCK)
                    .map(|i| {
                        let t = (first + i) as f64 / SAMPLE_RATE_HZ;
                        (-10.0 + 0.5 * (2.0 * std::f64::consts::PI * 37.0 * t + phase).sin()) as f32
                    })
                    .collect()
            };
            ProbeBlock {
                timestamp: Some(proto::timestamp_from_s(first as f64 / SAMPLE_RATE_HZ)),
                first_sample: first,
                sample_rate_hz: SAMPLE_RATE_HZ,
                probe_a: wave(0.0),
                probe_b: wave(2.094),
                probe_c: wave(4.189),
                clipped_samples: (k % 7) as u32,
            }
        })
        .collect()
}

pub fn sample(n: usize) -> Sample {
    let probes = probe_blocks(n);
    let period = 1.0 / 37.0;
    let keyphasor = (0..n as u64)
        .map(|r| {
            let t = r as f64 * period + 1.0e-4;
            KeyphasorPulse {
                timestamp: Some(proto::timestamp_from_s(t)),
                revolution: r,
                time_s: t,
            }
        })
        .collect();
    let revolutions = (0..n as u64)
        .map(|r| {
            let t = (r + 1) as f64 * period + 1.0e-4;
            let x = r as f64;
            Revolution {
                timestamp: Some(proto::timestamp_from_s(t)),
                revolution: r,
                speed_hz: 37.0 + 1e-3 * x,
                tilt_1x_rad: 1e-5 * (1.0 + x.sin()),
                tilt_1x_phase_deg: (x * 7.0) % 360.0,
                tilt_2x_rad: 3e-5 + 1e-7 * x,
                tilt_2x_phase_deg: (x * 13.0) % 360.0,
                tilt_2x_forward_rad: 2e-5,
                tilt_2x_backward_rad: 1e-5 + 1e-9 * x,
                tilt_xi_mean_rad: -4.2e-4,
                tilt_eta_mean_rad: 1.0e-6 * x,
            }
        })
        .collect();
    let states = (0..n as u64)
        .map(|k| {
            let t = k as f64 * 0.005;
            TruthState {
                timestamp: Some(proto::timestamp_from_s(t)),
                speed_hz: 37.0 + 0.01 * t,
                angle_rad: 2.0 * std::f64::consts::PI * 37.0 * t,
                tilt_xi_rad: -4.2e-4 + 1e-5 * (k as f64).cos(),
                tilt_eta_rad: 1e-5 * (k as f64).sin(),
                tilt_2x_steady_rad: 3e-5,
                stable: k % 11 != 10,
            }
        })
        .collect();
    let crack = TruthCrack {
        timestamp: Some(proto::timestamp_from_ns(0)),
        model: "gfc".into(),
        depth_pct: 40.0,
        location_mm: 6.35,
        location_pct: 5.0,
        c45: "full".into(),
        resonance_2x_hz: 58.21,
        peak_2x_rad: 1.3e-4,
        peak_2x_speed_hz: 58.2,
    };
    let scenario: BTreeMap<String, String> = [
        ("name", "sample"),
        ("seed", "42"),
        ("crack.model", "gfc"),
        ("crack.depth_pct", "40"),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v.to_string()))
    .collect();
    let rig: BTreeMap<String, String> = [("preset", "paper"), ("probe_radius_mm", "30")]
        .into_iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect();
    Sample {
        probes,
        keyphasor,
        revolutions,
        states,
        crack,
        metadata: vec![("scenario".into(), scenario), ("rig".into(), rig)],
        attachments: vec![
            (
                super::ATTACHMENT_SCENARIO.into(),
                "application/toml".into(),
                SCENARIO_TOML.as_bytes().to_vec(),
            ),
            (
                super::ATTACHMENT_TRUTH.into(),
                "application/json".into(),
                TRUTH_JSON.as_bytes().to_vec(),
            ),
        ],
    }
}

/// Every message of `s` with its log time, in the order [`write`] writes
/// them: by log time (a block at its last sample), ties in index order with
/// the crack first, then probes, pulses, revolutions and states.
pub fn in_log_time_order(s: &Sample) -> Vec<(u64, Decoded)> {
    let ns = |t: &Option<proto::Timestamp>| proto::timestamp_ns(t.as_ref().unwrap()).unwrap();
    let mut out = vec![(ns(&s.crack.timestamp), Decoded::TruthCrack(s.crack.clone()))];
    let n = s
        .probes
        .len()
        .max(s.keyphasor.len())
        .max(s.revolutions.len())
        .max(s.states.len());
    for i in 0..n {
        if let Some(m) = s.probes.get(i) {
            out.push((block_log_time(m).unwrap(), Decoded::Probes(m.clone())));
        }
        if let Some(m) = s.keyphasor.get(i) {
            out.push((ns(&m.timestamp), Decoded::Keyphasor(*m)));
        }
        if let Some(m) = s.revolutions.get(i) {
            out.push((ns(&m.timestamp), Decoded::Revolution(*m)));
        }
        if let Some(m) = s.states.get(i) {
            out.push((ns(&m.timestamp), Decoded::TruthState(*m)));
        }
    }
    // Stable: ties keep the order above.
    out.sort_by_key(|(t, _)| *t);
    out
}

/// Writes `s`: metadata and attachments first, then every message in log
/// time order ([`in_log_time_order`]).
pub fn write(path: &Path, s: &Sample) -> Result<WriteSummary> {
    let mut w = RecordWriter::create(path)?;
    for (name, entries) in &s.metadata {
        w.metadata(name, entries)?;
    }
    for (name, media, data) in &s.attachments {
        w.attachment(name, media, data)?;
    }
    for (_, m) in in_log_time_order(s) {
        match &m {
            Decoded::Probes(b) => w.probes(b)?,
            Decoded::Keyphasor(p) => w.keyphasor(p)?,
            Decoded::Revolution(r) => w.revolution(r)?,
            Decoded::TruthState(t) => w.truth_state(t)?,
            Decoded::TruthCrack(c) => w.truth_crack(c)?,
            Decoded::Other => unreachable!("a sample holds only crackrig messages"),
        }
    }
    w.finish()
}

pub fn write_sample(path: &Path, n: usize) -> Result<WriteSummary> {
    write(path, &sample(n))
}
