//! Diagnosis on a rig the monitoring system calibrated itself
//! (`crackdiag diagnose --rig rig-calibrated.toml`): the recording's
//! nominal rig is replaced by the calibrated one, the slow-roll runout
//! vectors are subtracted from every revolution's 1X and 2X, and what the
//! calibration does not know exactly (its parameters' covariance, the
//! runout vectors' standard errors) becomes [`Perturbation`]s that the fit
//! carries into the estimate's uncertainty. Nothing here reads the truth:
//! the calibrated rig came from recordings of the healthy machine.

use nalgebra::Complex;

use super::fit::Perturbation;
use super::model::FitPoint;
use crate::analysis::Signals;
use crate::calibrate::rig_file::CalibratedRig;
use crate::calibrate::runout::{RunoutTerm, RunoutVectors};
use crate::daq::ProbeArray;
use crate::error::{Error, Result};
use crate::rig::Rig;

/// Puts the calibrated rig in place of the recording's nominal one and
/// compensates the runout, after checking that the calibration can be of
/// the recorded machine.
pub fn apply(rig: &CalibratedRig, signals: &mut Signals, file: &str) -> Result<()> {
    rig.check_against(&signals.calibration, file)?;
    signals.calibration.rig = rig.rig.clone();
    if let Some(r) = &rig.runout {
        r.compensate(&signals.calibration.probes, &mut signals.revolutions);
    }
    Ok(())
}

/// The calibration's uncertainty as one-sigma perturbations of the fit:
/// the rig moved along each eigenvector of the parameters' covariance (so
/// correlated parameters move together), and the data moved by each
/// probe's 2X runout standard error, in phase and in quadrature. A
/// perturbed rig the model cannot take (a stiffness pushed negative) is
/// left out and named in the returned notes.
pub fn perturbations(
    rig: &CalibratedRig,
    probes: &ProbeArray,
    points: &[FitPoint],
) -> Result<(Vec<Perturbation>, Vec<String>)> {
    let mut out = Vec::new();
    let mut notes = Vec::new();
    let (keys, cov) = rig.uncertainty.covariance();
    if !keys.is_empty() {
        let eig = nalgebra::SymmetricEigen::new(cov);
        for (j, &lambda) in eig.eigenvalues.iter().enumerate() {
            if lambda.is_nan() || lambda <= 0.0 {
                continue;
            }
            let step = eig.eigenvectors.column(j) * lambda.sqrt();
            let moved = |sign: f64| -> Result<Rig> {
                let mut t = rig.table.clone();
                for (i, key) in keys.iter().enumerate() {
                    let base = rig.table.value(key).ok_or_else(|| {
                        Error::Model(format!("calibrated key {key} has no value in [rig]"))
                    })?;
                    t = t.with_value(key, base + sign * step[i])?;
                }
                t.to_rig()
            };
            match (moved(1.0), moved(-1.0)) {
                (Ok(plus), Ok(minus)) => out.push(Perturbation::Rig {
                    plus: Box::new(plus),
                    minus: Box::new(minus),
                }),
                (Err(e), _) | (_, Err(e)) => notes.push(format!(
                    "one direction of the calibration's uncertainty was left out of the estimate's: {e}"
                )),
            }
        }
    }
    if let Some(r) = &rig.runout {
        for k in 0..3 {
            let Some(t) = r.probes[k].iter().find(|t| t.order == 2) else {
                continue;
            };
            for unit in [Complex::new(1.0, 0.0), Complex::new(0.0, 1.0)] {
                let mut one = RunoutVectors {
                    probes: Default::default(),
                    ..r.clone()
                };
                one.probes[k] = vec![RunoutTerm {
                    order: 2,
                    gap_m: unit * t.std_m,
                    std_m: 0.0,
                }];
                let h = one.tilt_harmonic(probes, 2);
                let shifted = |sign: f64| -> Vec<FitPoint> {
                    points
                        .iter()
                        .map(|p| {
                            let mut q = *p;
                            q.x2.xi -= h.xi * sign;
                            q.x2.eta -= h.eta * sign;
                            q
                        })
                        .collect()
                };
                out.push(Perturbation::Data {
                    plus: shifted(1.0),
                    minus: shifted(-1.0),
                });
            }
        }
    }
    Ok((out, notes))
}
