//! A run-up from scenario to recording: what the data-acquisition system on
//! the real rig would have recorded, with exact ground truth beside it.
//!
//! The rotor's state is stepped at the sample rate by the exact-exponential
//! [`Stepper`] through the scenario's speed profile. By default the run
//! starts from the harmonic-balance steady state at the first speed, so
//! that no start-up transient (which decays over seconds at this damping)
//! pollutes the record. Each sample is then passed through the instrument
//! chain: the inertial tilts (Eq. (23)), the three probe gaps, the linear
//! range, the volts, the noise and the ADC, and the keyphasor. The
//! monitoring side, as a real system would, rebuilds the tilts from the
//! recorded volts and tracks 1X and 2X once per revolution. Everything
//! streams into the MCAP writer, so memory does not grow with the run's
//! length.
//!
//! Before the run, the damped rotor's stability is checked over the
//! profile's speeds. Rotating damping destabilises forward whirl above the
//! forward critical speed. The run then stops with a message naming the
//! speed, or, if the scenario says `run.on_unstable = "record"`, goes on and
//! marks the truth as unstable, ending early if the response leaves the
//! probes' range.

use std::collections::BTreeMap;
use std::io::IsTerminal;
use std::path::Path;

use serde::Serialize;

use crate::crack::CrackModel;
use crate::daq::{
    Adc, BlockBuilder, Keyphasor, NoiseFigures, NoiseSource, ProbeArray, ProbeChain,
    RevolutionTracker,
};
use crate::dynamics::Rotor;
use crate::dynamics::integrate::{SpeedProfile, StateVector};
use crate::dynamics::rest::RingDown;
use crate::dynamics::rotation::Rotation;
use crate::dynamics::stepper::{Stepper, steady_initial_state};
use crate::dynamics::substep::SubStepper;
use crate::error::{Error, Result};
use crate::record::proto::{self, KeyphasorPulse, ProbeBlock, Revolution, TruthCrack, TruthState};
use crate::record::{RecordWriter, WriteSummary};
use crate::rig::round_edge;
use crate::scenario::{OnUnstable, Scenario, StartFrom};

/// How a run reports progress.
#[derive(Debug, Clone, Copy, Default)]
pub struct Options {
    /// Show a progress bar on stderr when it is a terminal.
    pub progress: bool,
}

/// What a finished run wrote.
#[derive(Debug, Clone, Serialize)]
pub struct RunSummary {
    pub path: String,
    pub samples: u64,
    pub duration_s: f64,
    pub revolutions: u64,
    /// Samples with at least one probe outside its linear range or the ADC range.
    pub clipped_samples: u64,
    /// First speed of the profile at which the damped rotor is unstable [Hz].
    pub unstable_from_hz: Option<f64>,
    /// Time at which an unstable run was cut short because the tilt left any
    /// physical range [s].
    pub ended_early_s: Option<f64>,
    pub messages: u64,
    pub bytes: u64,
}

/// The ground truth of a scenario that does not need the simulation.
#[derive(Debug, Clone, Serialize)]
pub struct Truth {
    pub crack_model: CrackModel,
    pub depth_pct: f64,
    pub location_mm: f64,
    pub location_pct: f64,
    pub c45: String,
    pub resonance_2x_hz: f64,
    pub peak_2x_rad: f64,
    pub peak_2x_speed_hz: f64,
    pub tilt_rad_rms: f64,
    pub gap_um_rms: f64,
    pub voltage_mv_rms: f64,
    pub seed: u64,
}

fn probe_array(s: &Scenario) -> Result<ProbeArray> {
    ProbeArray::new(
        s.probes.radius,
        s.probes.angles,
        s.probes.gap,
        s.probes.sensitivity,
        s.probes.linear_range,
    )
}

/// The noise figures of a scenario, in all three units.
pub fn noise_figures(s: &Scenario) -> Result<NoiseFigures> {
    Ok(NoiseFigures::new(s.noise.level, &probe_array(s)?))
}

/// The truth of a scenario from the model alone (for manifests and scoring).
pub fn truth(s: &Scenario) -> Result<Truth> {
    truth_of(s, &machine(s)?)
}

/// The rotor the simulation runs: the crack in the rig as built.
pub fn machine(s: &Scenario) -> Result<Rotor> {
    Rotor::new(&s.as_built.rig, &s.crack)
}

/// [`truth`] for a scenario whose rotor is already built.
fn truth_of(s: &Scenario, rotor: &Rotor) -> Result<Truth> {
    let peak = rotor.peak_2x();
    let nf = noise_figures(s)?;
    let c = &s.crack;
    Ok(Truth {
        crack_model: c.model,
        depth_pct: c.depth_pct(),
        location_mm: c.location_mm(),
        location_pct: 100.0 * c.location / rotor.rig.shaft_length,
        c45: c.convention.name().to_string(),
        resonance_2x_hz: rotor.resonance_2x_hz(),
        peak_2x_rad: peak.map_or(f64::NAN, |p| p.magnitude_rad),
        peak_2x_speed_hz: peak.map_or(f64::NAN, |p| p.speed_hz),
        tilt_rad_rms: nf.tilt_rad_rms,
        gap_um_rms: nf.gap_m_rms * 1e6,
        voltage_mv_rms: nf.voltage_v_rms * 1e3,
        seed: s.seed,
    })
}

/// First speed of the profile [Hz] at which the damped rotor is unstable
/// (never, for a rotor at rest).
pub fn first_unstable_speed(rotor: &Rotor, s: &Scenario) -> Option<f64> {
    if s.tap.is_some() {
        return None;
    }
    let profile = s.profile();
    let (lo, hi) = (profile.min_speed_hz(), profile.max_speed_hz());
    let mut speeds: Vec<f64> = (0..=200)
        .map(|i| lo + (hi - lo) * i as f64 / 200.0)
        .collect();
    speeds.extend(
        profile
            .segments()
            .iter()
            .flat_map(|g| [g.speed_hz_start, g.speed_hz_end]),
    );
    speeds.sort_by(f64::total_cmp);
    speeds.into_iter().find(|&n| !rotor.stability(n).stable)
}

/// A number for a metadata value: rounded to 12 significant digits, so that
/// unit conversions print as the values the user wrote (10.2, not
/// 10.200000000000001).
fn edge(x: f64) -> String {
    round_edge(x).to_string()
}

/// Every key of `rig`'s `[rig]` table as a metadata entry under `prefix`,
/// numbers in edge units rounded as the user wrote them.
fn rig_entries(rig: &crate::rig::Rig, prefix: &str) -> Result<BTreeMap<String, String>> {
    let table = serde_json::to_value(rig.table()).map_err(|e| Error::Model(e.to_string()))?;
    let mut m = BTreeMap::new();
    if let serde_json::Value::Object(o) = table {
        for (k, v) in o {
            let text = match (&v, v.as_f64()) {
                (serde_json::Value::String(t), _) => t.clone(),
                (_, Some(x)) => edge(x),
                _ => v.to_string(),
            };
            m.insert(format!("{prefix}{k}"), text);
        }
    }
    Ok(m)
}

/// The calibration and rig scalars a monitoring system knows: everything
/// the analyzer may read. The crack is not here (see [`truth_metadata`]).
pub fn rig_metadata(s: &Scenario) -> Result<BTreeMap<String, String>> {
    let mut m = rig_entries(&s.rig, "rig.")?;
    let mut put = |k: &str, v: String| {
        m.insert(k.to_string(), v);
    };
    put(
        "software",
        format!("crackrig {}", env!("CARGO_PKG_VERSION")),
    );
    put("scenario.name", s.name.clone());
    put("seed", s.seed.to_string());
    let p = &s.probes;
    put("probes.radius_mm", edge(p.radius * 1e3));
    put(
        "probes.angles_deg",
        p.angles
            .iter()
            .map(|a| edge(a.to_degrees()))
            .collect::<Vec<_>>()
            .join(","),
    );
    put("probes.gap_mm", edge(p.gap * 1e3));
    put("probes.sensitivity_v_per_mm", edge(p.sensitivity * 1e-3));
    put(
        "probes.linear_range_mm",
        format!(
            "{},{}",
            edge(p.linear_range.0 * 1e3),
            edge(p.linear_range.1 * 1e3)
        ),
    );
    put("adc.bits", s.noise.adc_bits.to_string());
    put(
        "adc.range_v",
        format!("{},{}", s.noise.adc_range.0, s.noise.adc_range.1),
    );
    put("daq.sample_rate_hz", s.daq.sample_rate.to_string());
    put("daq.block_size", s.daq.block_size.to_string());
    let nf = noise_figures(s)?;
    put("noise.tilt_rad_rms", edge(nf.tilt_rad_rms));
    put("noise.gap_um_rms", edge(nf.gap_m_rms * 1e6));
    put("noise.voltage_mv_rms", edge(nf.voltage_v_rms * 1e3));
    put("speed.profile", s.speed.name().to_string());
    put("start_from", s.start_from.name().to_string());
    Ok(m)
}

/// The truth as metadata scalars (deleted by tests that check the analyzer
/// does not look at it).
pub fn truth_metadata(t: &Truth, s: &Scenario) -> BTreeMap<String, String> {
    let mut m = as_built_metadata(s);
    m.extend(s.faults().truth_entries(&s.as_built.rig));
    for (k, v) in [
        ("crack.model", t.crack_model.name().to_string()),
        ("crack.depth_pct", edge(t.depth_pct)),
        ("crack.location_mm", edge(t.location_mm)),
        ("crack.location_pct", t.location_pct.to_string()),
        ("crack.c45", t.c45.clone()),
        ("resonance_2x_hz", t.resonance_2x_hz.to_string()),
        ("peak_2x_rad", t.peak_2x_rad.to_string()),
        ("peak_2x_speed_hz", t.peak_2x_speed_hz.to_string()),
        (
            "imbalance.mass_eccentricity_kg_m",
            s.imbalance.mass_eccentricity.to_string(),
        ),
        ("imbalance.phase_deg", edge(s.imbalance.phase.to_degrees())),
    ] {
        m.insert(k.to_string(), v);
    }
    m
}

/// The machine as built as metadata scalars: the rig (`as_built.rig.*`,
/// the keys of `[rig]`), each probe as mounted and its runout. Truth only:
/// the monitoring system believes the nominal values of [`rig_metadata`].
fn as_built_metadata(s: &Scenario) -> BTreeMap<String, String> {
    // A rig's table always serializes (plain numbers and a string).
    let mut m = rig_entries(&s.as_built.rig, "as_built.rig.").unwrap_or_default();
    let p = &s.as_built.probes;
    let list = |xs: [f64; 3], scale: f64| {
        xs.iter()
            .map(|x| edge(x * scale))
            .collect::<Vec<_>>()
            .join(",")
    };
    m.insert(
        "as_built.probes.sensitivity_v_per_mm".into(),
        list(p.sensitivities, 1e-3),
    );
    m.insert(
        "as_built.probes.angles_deg".into(),
        list(p.angles.map(f64::to_degrees), 1.0),
    );
    m.insert("as_built.probes.gap_mm".into(), list(p.gaps, 1e3));
    for (k, name) in crate::scenario::runout::PROBE_KEYS.iter().enumerate() {
        if p.runout[k].is_empty() {
            continue;
        }
        // order:um:phase_deg per term, comma-separated.
        let terms: Vec<String> = p.runout[k]
            .iter()
            .map(|r| {
                format!(
                    "{}:{}:{}",
                    r.order,
                    edge(r.amplitude * 1e6),
                    edge(r.phase.to_degrees())
                )
            })
            .collect();
        m.insert(format!("runout.{name}"), terms.join(","));
    }
    m
}

/// The machine as built for the truth document.
fn as_built_json(s: &Scenario, rotor: &Rotor) -> serde_json::Value {
    let p = &s.as_built.probes;
    let rest = crate::dynamics::rest::modes_at_rest(rotor);
    serde_json::json!({
        "rig": s.as_built.rig.table(),
        "probes": {
            "sensitivity_v_per_mm": p.sensitivities.map(|x| round_edge(x * 1e-3)),
            "angles_deg": p.angles.map(|a| round_edge(a.to_degrees())),
            "gap_mm": p.gaps.map(|g| round_edge(g * 1e3)),
        },
        "runout": crate::scenario::runout::PROBE_KEYS.iter().zip(&p.runout).map(|(name, terms)| {
            (name.to_string(), serde_json::json!(terms.iter().map(|r| serde_json::json!({
                "order": r.order,
                "um": round_edge(r.amplitude * 1e6),
                "phase_deg": round_edge(r.phase.to_degrees()),
            })).collect::<Vec<_>>()))
        }).collect::<serde_json::Map<_, _>>(),
        "modes_at_rest": rest.iter().map(|m| serde_json::json!({
            "natural_frequency_hz": m.natural_frequency_hz,
            "damped_frequency_hz": m.damped_frequency_hz,
            "damping_ratio": m.damping_ratio,
        })).collect::<Vec<_>>(),
    })
}

/// Simulates `scenario` and writes the recording to `out` (under a
/// temporary name until complete).
pub fn simulate(scenario: &Scenario, out: &Path, opts: &Options) -> Result<RunSummary> {
    let s = scenario;
    let rotor = machine(s)?;
    let unstable_from = first_unstable_speed(&rotor, s);
    if let (Some(n), OnUnstable::Error) = (unstable_from, s.on_unstable) {
        let rate = rotor.stability(n).max_growth_rate;
        return Err(Error::Model(format!(
            "the rotor is unstable from {n:.2} Hz on (a forward mode grows at {rate:.3} 1/s: rotating damping above \
             the forward critical speed); keep the profile below {n:.2} Hz or set run.on_unstable = \"record\""
        )));
    }
    let profile = s.profile();
    let fs = s.daq.sample_rate;
    let total = (profile.duration_s() * fs).floor() as u64 + 1;
    let probes = probe_array(s)?;
    // The volts come from the probes as mounted; the monitoring side reads
    // them back with the nominal calibration (`probes`).
    let chain = ProbeChain::new(
        s.as_built.probes.clone(),
        Adc::new(s.noise.adc_bits, s.noise.adc_range)?,
    );
    let nf = noise_figures(s)?;
    let mut noise = NoiseSource::new(s.seed, nf.voltage_v_rms);
    let truth = truth_of(s, &rotor)?;

    let mut w = RecordWriter::create(out)?;
    w.metadata("crackrig", &rig_metadata(s)?)?;
    w.metadata("truth", &truth_metadata(&truth, s))?;
    w.truth_crack(&TruthCrack {
        timestamp: Some(proto::timestamp_from_ns(0)),
        model: truth.crack_model.name().to_string(),
        depth_pct: truth.depth_pct,
        location_mm: truth.location_mm,
        location_pct: truth.location_pct,
        c45: truth.c45.clone(),
        resonance_2x_hz: truth.resonance_2x_hz,
        peak_2x_rad: truth.peak_2x_rad,
        peak_2x_speed_hz: truth.peak_2x_speed_hz,
    })?;

    let n0 = profile.speed_hz_at(0.0);
    // A tap test rings down at rest; everything else turns.
    let mut ring = match &s.tap {
        Some(tap) => Some(RingDown::new(&rotor, tap, fs)?),
        None => None,
    };
    let loads = s.faults().loads(&rotor, profile.max_speed_hz())?;
    let mut advance = match (&ring, loads.is_empty()) {
        (Some(_), _) => Advance::AtRest,
        (None, true) => Advance::Exact(Box::new(Stepper::new(&rotor, s.imbalance, fs, &profile))),
        (None, false) => Advance::Loaded(Box::new(SubStepper::new(
            &rotor,
            s.imbalance,
            loads,
            fs,
            profile.max_speed_hz(),
        ))),
    };
    let mut y = match (s.start_from, &ring) {
        (_, Some(_)) => StateVector::zeros(),
        (StartFrom::Steady, None) => steady_initial_state(&rotor, s.imbalance, n0, 0.0),
        (StartFrom::Rest, None) => StateVector::zeros(),
    };
    let mut blocks = BlockBuilder::new(s.daq.block_size, 0);
    let mut keyphasor = Keyphasor::new();
    let mut tracker = RevolutionTracker::with_capacity((fs / n0.max(1.0)) as usize + 8);
    let decimation = s.daq.truth_decimation().max(1) as u64;
    let bar = progress_bar(opts, total);
    let (mut clipped_total, mut revolutions) = (0u64, 0u64);
    let (mut t_prev, mut theta_prev) = (0.0, 0.0);
    let mut ended_early = None;
    let mut samples = 0u64;
    let mut rotation = Rotation::new(profile.at(0.0).angle);
    for k in 0..total {
        let t = k as f64 / fs;
        let kin = profile.at(t);
        let (sn, cs) = rotation.to(kin.angle);
        let tilt = match ring.as_mut() {
            Some(r) => r.next_tilt(),
            None => [cs * y[2] - sn * y[3], sn * y[2] + cs * y[3]],
        };
        let r2 = tilt[0] * tilt[0] + tilt[1] * tilt[1];
        if r2.is_nan() || r2 > 0.01 {
            // Only an unstable run recorded on purpose gets here (NaN too):
            // 0.1 rad is far outside the probes' range; the run is cut, and
            // says so.
            ended_early = Some(t);
            break;
        }
        // Instruments.
        let sample = chain.acquire(tilt, 0.0, kin.angle, noise.sample());
        let clipped = sample.clipped;
        if clipped.iter().any(|&c| c) {
            clipped_total += 1;
        }
        // Monitoring side: tilts back from the recorded volts.
        let gaps = sample.volts.map(|v| probes.gap_from_voltage(f64::from(v)));
        if let Some(rec) = probes.tilts_from_gaps(gaps, clipped.map(|c| !c)) {
            tracker.push(t, rec);
        }
        if k > 0
            && let Some((rev, t_pulse)) = keyphasor.push(t_prev, theta_prev, t, kin.angle)
        {
            w.keyphasor(&KeyphasorPulse {
                timestamp: Some(proto::timestamp_from_s(t_pulse)),
                revolution: rev,
                time_s: t_pulse,
            })?;
            if let Some(r) = tracker.pulse(rev, t_pulse) {
                revolutions += 1;
                w.revolution(&Revolution {
                    timestamp: Some(proto::timestamp_from_s(r.end_s)),
                    revolution: r.revolution,
                    speed_hz: r.speed_hz,
                    tilt_1x_rad: r.x1.amplitude(),
                    tilt_1x_phase_deg: r.x1.phase_lag_deg(),
                    tilt_2x_rad: r.x2.amplitude(),
                    tilt_2x_phase_deg: r.x2.phase_lag_deg(),
                    tilt_2x_forward_rad: r.x2.forward().norm(),
                    tilt_2x_backward_rad: r.x2.backward().norm(),
                    tilt_xi_mean_rad: r.mean_tilt[0],
                    tilt_eta_mean_rad: r.mean_tilt[1],
                })?;
            }
        }
        if let Some(mut b) = blocks.push(sample.volts, clipped) {
            write_block(&mut w, &mut b, fs)?;
            blocks.recycle(b);
            bar.set_position(k);
        }
        if k % decimation == 0 {
            let speed_hz = crate::dynamics::rad_to_hz(kin.speed);
            w.truth_state(&TruthState {
                timestamp: Some(proto::timestamp_from_s(t)),
                speed_hz,
                angle_rad: kin.angle,
                tilt_xi_rad: tilt[0],
                tilt_eta_rad: tilt[1],
                tilt_2x_steady_rad: rotor.tilt_2x_amplitude(speed_hz),
                stable: unstable_from.is_none_or(|n| speed_hz < n),
            })?;
        }
        match &mut advance {
            Advance::Exact(stepper) => y = stepper.step_at(&profile, k, &y, cs, sn),
            Advance::Loaded(stepper) => y = stepper.step(&profile, k, &y),
            Advance::AtRest => {}
        }
        t_prev = t;
        theta_prev = kin.angle;
        samples += 1;
    }
    if let Some(mut b) = blocks.flush() {
        write_block(&mut w, &mut b, fs)?;
    }
    bar.finish_and_clear();
    let duration_s = samples.saturating_sub(1) as f64 / fs;
    let mut faults_doc = s.faults().truth_json(&s.as_built.rig);
    if let Advance::Loaded(stepper) = &advance {
        crate::faults::record_measured(
            &mut faults_doc,
            stepper,
            // The stepper has integrated one sample interval per sample.
            samples as f64 / fs,
        );
    }
    let truth_doc = serde_json::json!({
        "truth": truth,
        "as_built": as_built_json(s, &rotor),
        "faults": faults_doc,
        "scenario": s.name,
        "software": format!("crackrig {}", env!("CARGO_PKG_VERSION")),
        "samples": samples,
        "duration_s": duration_s,
        "clipped_samples": clipped_total,
        "unstable_from_hz": unstable_from,
        "ended_early_s": ended_early,
        "segments": profile.segments().iter().map(|g| serde_json::json!({
            "kind": format!("{:?}", g.kind).to_lowercase(),
            "start_s": g.start_s,
            "end_s": g.end_s,
            "speed_hz_start": g.speed_hz_start,
            "speed_hz_end": g.speed_hz_end,
        })).collect::<Vec<_>>(),
    });
    let truth_text =
        serde_json::to_string_pretty(&truth_doc).map_err(|e| Error::Model(e.to_string()))?;
    w.attachment("scenario.toml", "application/toml", s.text.as_bytes())?;
    w.attachment(
        crate::record::ATTACHMENT_EFFECTIVE,
        "application/toml",
        s.to_toml().as_bytes(),
    )?;
    w.attachment("truth.json", "application/json", truth_text.as_bytes())?;
    let summary: WriteSummary = w.finish()?;
    Ok(RunSummary {
        path: out.display().to_string(),
        samples,
        duration_s,
        revolutions,
        clipped_samples: clipped_total,
        unstable_from_hz: unstable_from,
        ended_early_s: ended_early,
        messages: summary.total_messages(),
        bytes: summary.bytes,
    })
}

/// How the rotor's state goes from one sample to the next.
enum Advance {
    /// A linear run: the exact exponential. (Both steppers are boxed:
    /// they hold matrices, and differ in size.)
    Exact(Box<Stepper>),
    /// A run with the loads of other faults: sub-stepped RK4.
    Loaded(Box<SubStepper>),
    /// A tap test, whose ring-down carries its own state.
    AtRest,
}

/// Writes a block; its sample buffers are lent to the message and handed
/// back, so that the builder can recycle them without a copy.
fn write_block(w: &mut RecordWriter, b: &mut crate::daq::Block, fs: f64) -> Result<()> {
    let mut msg = ProbeBlock {
        timestamp: Some(proto::timestamp_from_s(b.first_sample as f64 / fs)),
        first_sample: b.first_sample,
        sample_rate_hz: fs,
        probe_a: std::mem::take(&mut b.probe_a),
        probe_b: std::mem::take(&mut b.probe_b),
        probe_c: std::mem::take(&mut b.probe_c),
        clipped_samples: b.clipped,
    };
    let written = w.probes(&msg);
    b.probe_a = std::mem::take(&mut msg.probe_a);
    b.probe_b = std::mem::take(&mut msg.probe_b);
    b.probe_c = std::mem::take(&mut msg.probe_c);
    written
}

fn progress_bar(opts: &Options, total: u64) -> indicatif::ProgressBar {
    if opts.progress && std::io::stderr().is_terminal() {
        let bar = indicatif::ProgressBar::new(total);
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "{spinner} simulating [{bar:40}] {percent:>3}% eta {eta}",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        bar
    } else {
        indicatif::ProgressBar::hidden()
    }
}
