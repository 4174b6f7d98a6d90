//! `crackdiag calibrate`: the rig as the healthy machine shows it, from
//! whatever recordings of it the engineer has. Each recording is sorted by
//! what its signals are (never by its name or its truth): a record without
//! keyphasor pulses is a tap test at rest, which gives the modulus, the
//! damping and, where the two modes tell it apart, the support
//! ([`super::rest_fit`]); a constant low speed is a slow roll, which gives
//! the runout vectors ([`super::runout`]); a run-up is checked for health
//! (a 2X resonance means a crack, or another 2X fault, and a calibration on
//! it would absorb the fault into the rig). What no recording could
//! identify is said, with the reason, and stays nominal.

use std::path::Path;

use serde::Serialize;

use super::rest_fit::{self, RestIdentification};
use super::rig_file::{CalibratedRig, Uncertainty};
use super::ring_down::{self, RingDownFit};
use super::runout::{self, RunoutVectors};
use crate::analysis::{self, Calibration, ProfileKind, ReadOptions, Signals};
use crate::error::{Error, Result};
use crate::record::Recording;

/// Highest speed [Hz] at which a constant-speed record counts as a slow
/// roll: the quasi-static response then is under 0.1 % of the static one
/// at the paper rig's first natural frequency (117 Hz).
pub const SLOW_ROLL_MAX_HZ: f64 = 4.0;

/// What one recording was used for.
#[derive(Debug, Clone, Serialize)]
pub struct Source {
    pub file: String,
    /// `tap`, `slow_roll`, `run_up` or `unused`.
    pub role: &'static str,
    /// What it gave, in a phrase.
    pub gave: String,
}

/// The outcome of a calibration: the rig file's content and what went into it.
#[derive(Debug, Clone)]
pub struct Outcome {
    pub rig: CalibratedRig,
    pub sources: Vec<Source>,
    pub ring_down: Option<RingDownFit>,
    pub at_rest: Option<RestIdentification>,
    /// The nominal rig of the recordings, as a `[rig]` table.
    pub nominal: crate::rig::RigTable,
}

/// Calibrates from `files`: recordings of one machine (the same nominal
/// rig and probes in every file's calibration record).
pub fn calibrate(files: &[&Path]) -> Result<Outcome> {
    if files.is_empty() {
        return Err(Error::range(
            "FILE",
            "none",
            "give at least one recording of the healthy machine (a tap test, a slow roll, a run-up)",
        ));
    }
    let mut nominal: Option<(Calibration, String)> = None;
    let mut sources = Vec::new();
    let mut warnings = Vec::new();
    let mut ring: Option<RingDownFit> = None;
    let mut at_rest: Option<RestIdentification> = None;
    let mut runout: Option<RunoutVectors> = None;
    let mut run_ups = Vec::new();
    for path in files {
        let file = path.display().to_string();
        let rec = Recording::open(path)?;
        let signals = Signals::from_recording(
            &rec,
            ReadOptions {
                allow_incomplete: false,
                keep_tilts: true,
            },
        )?;
        // The calibration record as the signals were read with it.
        let cal = signals.calibration.clone();
        match &nominal {
            None => nominal = Some((cal.clone(), file.clone())),
            Some((first, first_file)) => {
                if first.rig != cal.rig || first.probes != cal.probes {
                    return Err(Error::range(
                        &format!("{file}: calibration record"),
                        "a different nominal rig or probe array",
                        format!(
                            "must describe the same machine as {first_file}: calibrate one machine at a time"
                        ),
                    ));
                }
            }
        }
        if signals.pulses.len() < 2 {
            if ring.is_some() {
                sources.push(Source {
                    file,
                    role: "unused",
                    gave: "a second tap test (the first one is used)".into(),
                });
                continue;
            }
            let fit = tap_fit(&signals, &file)?;
            let id = rest_fit::identify_at_rest(&fit.modes, &cal.rig)?;
            if !id.unmatched_modes_hz.is_empty() {
                warnings.push(format!(
                    "{file}: the ring-down has modes the symmetric healthy rotor does not ({}): \
                     a split mode means a rotor asymmetric in stiffness, as a crack makes it; \
                     the machine may not be healthy",
                    id.unmatched_modes_hz
                        .iter()
                        .map(|f| format!("{f:.2} Hz"))
                        .collect::<Vec<_>>()
                        .join(", ")
                ));
            }
            sources.push(Source {
                file,
                role: "tap",
                gave: format!(
                    "{} modes at rest ({}): {}",
                    fit.modes.len(),
                    fit.modes
                        .iter()
                        .map(|m| format!("{:.3} Hz, zeta {:.5}", m.frequency_hz, m.damping_ratio))
                        .collect::<Vec<_>>()
                        .join("; "),
                    id.params
                        .iter()
                        .map(|p| p.key)
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            });
            ring = Some(fit);
            at_rest = Some(id);
            continue;
        }
        let profile = analysis::speed::classify(&signals.revolutions);
        if profile.kind == ProfileKind::Constant && profile.max_hz <= SLOW_ROLL_MAX_HZ {
            let r = runout::slow_roll(&rec, &cal)?;
            let rev = r.revolutions;
            let speed = r.speed_hz;
            // The lowest slow roll is the cleanest.
            if runout.as_ref().is_none_or(|old| r.speed_hz < old.speed_hz) {
                runout = Some(r);
            }
            sources.push(Source {
                file,
                role: "slow_roll",
                gave: format!("runout vectors from {rev} revolutions at {speed:.2} Hz"),
            });
            continue;
        }
        run_ups.push((file, signals));
    }
    // Health checks on the run-ups, with the runout taken out first (a
    // constant 2X vector is runout, not a resonance).
    for (file, mut signals) in run_ups {
        if let Some(r) = &runout {
            r.compensate(&signals.calibration.probes, &mut signals.revolutions);
        }
        let a = analysis::analyse_signals(signals, analysis::bode::DEFAULT_FALSE_ALARM_RATE)?;
        let gave = match (a.detection.detected, a.peak) {
            (true, Some(p)) => {
                warnings.push(format!(
                    "{file}: the machine is not healthy: a 2X resonance of {:.3e} rad at {:.3} Hz \
                     stands above the noise{}; a crack (or another 2X fault) makes it, and a \
                     calibration on this machine would absorb the fault into the rig",
                    p.forward_2x_rad,
                    p.speed_hz,
                    if runout.is_some() {
                        " after runout compensation"
                    } else {
                        " (no slow roll was given, so a runout 2X could also be the cause)"
                    }
                ));
                format!(
                    "health check: a 2X resonance at {:.3} Hz (NOT healthy)",
                    p.speed_hz
                )
            }
            _ => "health check: no 2X resonance above the noise".to_string(),
        };
        sources.push(Source {
            file,
            role: "run_up",
            gave,
        });
    }
    let (cal, _) = nominal.expect("at least one file was read");
    let mut rig = CalibratedRig::new(&cal.rig)?;
    rig.sources = sources.iter().map(|s| s.file.clone()).collect();
    rig.warnings = warnings;
    match &at_rest {
        Some(id) => {
            // The rig is what the file will hold (edge values rounded to
            // 12 digits), so that a rig read back compares equal.
            rig.table = id.rig.table();
            rig.rig = rig.table.to_rig()?;
            let keys: Vec<&str> = id.params.iter().map(|p| p.key).collect();
            let n = keys.len();
            let cov = nalgebra::DMatrix::from_fn(n, n, |i, j| id.covariance[i][j]);
            rig.uncertainty = Uncertainty::from_covariance(&keys, &cov)?;
            rig.identified = keys.iter().map(|k| k.to_string()).collect();
            rig.not_identified.extend(
                id.not_identified
                    .iter()
                    .map(|n| (n.key.to_string(), n.why.clone())),
            );
        }
        None => {
            for key in ["youngs_modulus_gpa", "damping_beta"] {
                rig.not_identified.push((
                    key.to_string(),
                    "no tap test was given (a recording at rest, struck once)".to_string(),
                ));
            }
        }
    }
    match &runout {
        Some(_) => rig.identified.push("runout_compensation".to_string()),
        None => rig.not_identified.push((
            "runout_compensation".to_string(),
            format!("no slow roll was given (a constant speed of at most {SLOW_ROLL_MAX_HZ} Hz)"),
        )),
    }
    rig.not_identified.push((
        "probes.sensitivity_v_per_mm".to_string(),
        "a probe's gain error scales its share of the tilts like a change of the rotor's response \
         would; the machine's own signals cannot separate them (calibrate the probes on a \
         micrometer fixture)"
            .to_string(),
    ));
    rig.runout = runout;
    Ok(Outcome {
        rig,
        sources,
        ring_down: ring,
        at_rest,
        nominal: cal.rig.table(),
    })
}

/// The ring-down of a tap test, fitted from the strike on.
fn tap_fit(signals: &Signals, file: &str) -> Result<RingDownFit> {
    let tilts = signals
        .tilts
        .as_ref()
        .ok_or_else(|| Error::Model(format!("{file}: no tilt series was kept")))?;
    let strike = ring_down::strike_index(&tilts.xi, &tilts.eta).map_err(|e| Error::Unsuitable {
        path: file.to_string(),
        problem: format!("a recording at rest, but no tap test in it: {e}"),
    })?;
    ring_down::fit_ring_down(&tilts.xi, &tilts.eta, tilts.sample_rate_hz, strike)
}

/// One calibrated value with its uncertainty, edge units.
#[derive(Debug, Clone, Serialize)]
pub struct Value {
    pub key: String,
    pub nominal: Option<f64>,
    pub value: Option<f64>,
    pub std: f64,
}

/// One probe's runout vector at one order, edge units.
#[derive(Debug, Clone, Serialize)]
pub struct RunoutValue {
    pub probe: &'static str,
    pub order: u32,
    pub um: f64,
    pub phase_deg: f64,
    pub um_std: f64,
}

/// What `crackdiag calibrate --json` prints.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    pub sources: Vec<Source>,
    pub calibrated: Vec<Value>,
    pub runout: Vec<RunoutValue>,
    pub modes_at_rest: Vec<super::ring_down::FittedMode>,
    pub not_identified: Vec<(String, String)>,
    pub warnings: Vec<String>,
}

impl Outcome {
    /// The calibration in edge units.
    pub fn summary(&self) -> Summary {
        let calibrated = self
            .rig
            .uncertainty
            .std
            .iter()
            .map(|(k, s)| Value {
                key: k.clone(),
                nominal: self.nominal.value(k),
                value: self.rig.table.value(k),
                std: *s,
            })
            .collect();
        let runout = self
            .rig
            .runout
            .iter()
            .flat_map(|r| {
                crate::scenario::runout::PROBE_KEYS
                    .iter()
                    .zip(&r.probes)
                    .flat_map(|(name, terms)| {
                        terms.iter().map(move |t| {
                            let (um, phase_deg, um_std) = t.edge();
                            RunoutValue {
                                probe: name,
                                order: t.order,
                                um,
                                phase_deg,
                                um_std,
                            }
                        })
                    })
            })
            .collect();
        Summary {
            sources: self.sources.clone(),
            calibrated,
            runout,
            modes_at_rest: self
                .ring_down
                .as_ref()
                .map(|f| f.modes.clone())
                .unwrap_or_default(),
            not_identified: self.rig.not_identified.clone(),
            warnings: self.rig.warnings.clone(),
        }
    }

    /// The calibration as the terminal shows it.
    pub fn text(&self) -> String {
        use std::fmt::Write;
        let s = self.summary();
        let mut o = String::new();
        for src in &s.sources {
            let _ = writeln!(o, "{:<10} {}: {}", src.role, src.file, src.gave);
        }
        for v in &s.calibrated {
            let _ = writeln!(
                o,
                "calibrated {} = {} +- {:.3e} (1 sigma; nominal {})",
                v.key,
                v.value.map_or("-".into(), |x| format!("{x}")),
                v.std,
                v.nominal.map_or("-".into(), |x| format!("{x}"))
            );
        }
        for r in &s.runout {
            let _ = writeln!(
                o,
                "runout     {} {}X: {:.4} um at {:.1} deg (+- {:.4} um)",
                r.probe, r.order, r.um, r.phase_deg, r.um_std
            );
        }
        for (k, why) in &s.not_identified {
            let _ = writeln!(o, "not identified {k}: {why}");
        }
        for w in &s.warnings {
            let _ = writeln!(o, "warning:   {w}");
        }
        o
    }
}
