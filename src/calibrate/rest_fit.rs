//! Identification of the rig at rest: the rig parameters that the modes of
//! a tap test ([`super::ring_down`]) determine, by weighted Gauss-Newton on
//! the model's damped modes at rest ([`crate::dynamics::rest::modes_at_rest`]),
//! starting from the nominal rig.
//!
//! What the data can tell. An uncracked rotor at rest has two natural
//! frequencies, each a pair (one mode per bending plane), and a damping
//! ratio for each. The damping ratios are beta / 2 whatever the stiffness,
//! so they give the loss factor beta alone. The two frequencies are two
//! stiffness-to-inertia numbers. The modulus scales the shaft's stiffness
//! and moves both frequencies by the same ratio (sqrt(E) on a rigid
//! support); a support spring adds a compliance that weighs differently on
//! the two modes and changes their ratio. So two frequencies tell the
//! modulus and one support compliance, not two: a translational and a tilt
//! spring cannot both be separated from the modulus with two numbers.
//!
//! The rule. Young's modulus and beta are always fitted. With both
//! frequencies, the tilt compliance `1/k_t` of the support is fitted too,
//! and the translational stiffness `k_s` is held at its nominal value and
//! reported as not identified. If the fitted tilt compliance is not above
//! zero by two standard deviations, the support is kept rigid (the paper's
//! clamp), E and beta are refitted with it, and the report gives the
//! one-sided 97.7 % lower bound `k_t > 1 / (max(c, 0) + 2 s)`. With one
//! frequency only the support is held at nominal. The masses and inertias
//! are held at nominal: the frequencies depend on stiffness over inertia,
//! so an error in the rotor's mass appears in the fitted modulus.
//!
//! Uncertainties: `(J^T W J)^-1` of the weighted problem, in which the
//! weights are the fitted modes' stated variances (the ring-down fit has
//! already scaled them by its residual variance), carried to the edge
//! units of the `[rig]` table by the delta method.

use nalgebra::{DMatrix, DVector};
use serde::Serialize;

use super::ring_down::FittedMode;
use crate::dynamics::Rotor;
use crate::dynamics::rest::modes_at_rest;
use crate::error::{Error, Result};
use crate::rig::Rig;

/// `[rig]` keys of the parameters this module identifies or names.
pub const KEY_MODULUS: &str = "youngs_modulus_gpa";
pub const KEY_BETA: &str = "damping_beta";
pub const KEY_TILT: &str = "support_tilt_stiffness_n_m_per_rad";
pub const KEY_TRANSLATION: &str = "support_stiffness_n_per_m";
pub const KEY_MASS: &str = "rotor_mass_kg";
pub const KEY_INERTIA: &str = "transverse_inertia_kg_m2";

/// A fitted mode belongs to a model mode when their frequencies differ by
/// less than this factor; further off, the nominal rig is not this rotor.
pub const MATCH_RATIO: f64 = 1.5;

/// One identified parameter, in the edge units of its `[rig]` key.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Identified {
    pub key: &'static str,
    pub value: f64,
    pub std: f64,
}

/// A parameter the data could not determine, and why.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NotIdentified {
    pub key: &'static str,
    pub why: String,
}

/// The rig as identified at rest.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RestIdentification {
    /// The nominal rig with the identified parameters.
    pub rig: Rig,
    pub params: Vec<Identified>,
    /// Covariance of `params`, in their order and edge units.
    pub covariance: Vec<Vec<f64>>,
    pub not_identified: Vec<NotIdentified>,
    /// Fitted modes left unused [Hz]: two near one model mode (the rotor is
    /// not symmetric: cracked?) or near none.
    pub unmatched_modes_hz: Vec<f64>,
}

/// One fitted mode matched to a model mode (an index into the model's
/// ascending list of four).
#[derive(Debug, Clone, Copy)]
struct Datum {
    model_index: usize,
    mode: FittedMode,
}

/// Parameters of the fit, scaled to order one: E / E_nominal, beta, and
/// the tilt compliance over the shaft's own tilt compliance L / EI.
#[derive(Debug, Clone, Copy)]
struct Scales {
    modulus: f64,
    compliance: f64,
}

impl Scales {
    fn rig(&self, nominal: &Rig, x: &[f64; 3]) -> Rig {
        let c = x[2] * self.compliance;
        Rig {
            youngs_modulus: x[0] * self.modulus,
            damping_beta: x[1],
            support_tilt_stiffness: if c == 0.0 { f64::INFINITY } else { 1.0 / c },
            ..nominal.clone()
        }
    }
}

/// Identifies the rig from the modes of a tap test of the healthy machine.
pub fn identify_at_rest(modes: &[FittedMode], nominal: &Rig) -> Result<RestIdentification> {
    nominal.validate()?;
    for m in modes {
        let ok = |v: f64| v.is_finite() && v > 0.0;
        if !(ok(m.frequency_hz)
            && ok(m.frequency_std_hz)
            && ok(m.damping_ratio_std)
            && m.damping_ratio.is_finite())
        {
            return Err(Error::range(
                "ring-down mode",
                format!("{m:?}"),
                "frequency and both standard deviations must be positive and finite",
            ));
        }
    }
    let model = modes_at_rest(&Rotor::undamaged(nominal)?);
    // The distinct model modes: an uncracked rotor's come in equal pairs.
    let mut distinct: Vec<usize> = Vec::new();
    for (i, m) in model.iter().enumerate() {
        let same = distinct.last().is_some_and(|&j| {
            (m.natural_frequency_hz / model[j].natural_frequency_hz - 1.0).abs() < 1e-6
        });
        if !same {
            distinct.push(i);
        }
    }
    let mut best: Vec<Option<FittedMode>> = vec![None; distinct.len()];
    let mut unmatched: Vec<f64> = Vec::new();
    for m in modes {
        let near = distinct
            .iter()
            .enumerate()
            .map(|(g, &i)| {
                (
                    g,
                    (m.frequency_hz / model[i].natural_frequency_hz).ln().abs(),
                )
            })
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .filter(|(_, d)| *d < MATCH_RATIO.ln());
        match near {
            Some((g, _)) => match best[g] {
                Some(b) if b.frequency_std_hz <= m.frequency_std_hz => {
                    unmatched.push(m.frequency_hz)
                }
                Some(b) => {
                    unmatched.push(b.frequency_hz);
                    best[g] = Some(*m);
                }
                None => best[g] = Some(*m),
            },
            None => unmatched.push(m.frequency_hz),
        }
    }
    let data: Vec<Datum> = best
        .iter()
        .zip(&distinct)
        .filter_map(|(b, &i)| {
            b.map(|mode| Datum {
                model_index: i,
                mode,
            })
        })
        .collect();
    if data.is_empty() {
        return Err(Error::Model(format!(
            "no fitted mode is within a factor {MATCH_RATIO} of a natural frequency at rest \
             of the nominal rig ({})",
            distinct
                .iter()
                .map(|&i| format!("{:.2} Hz", model[i].natural_frequency_hz))
                .collect::<Vec<_>>()
                .join(", ")
        )));
    }
    unmatched.sort_by(f64::total_cmp);

    let scales = Scales {
        modulus: nominal.youngs_modulus,
        compliance: nominal.shaft_length / nominal.bending_stiffness(),
    };
    let c_nominal = 1.0 / nominal.support_tilt_stiffness / scales.compliance;
    let x0 = [1.0, nominal.damping_beta, c_nominal];
    let mut not_identified = Vec::new();
    let two = data.len() >= 2;
    let support_fixed = if nominal.support_stiffness.is_finite() {
        format!("held at the nominal {:e} N/m", nominal.support_stiffness)
    } else {
        "held rigid, as nominal".to_string()
    };
    let (x, cov, free) = if two {
        let (x, cov) = gauss_newton(&data, nominal, &scales, x0, &[0, 1, 2])?;
        let (c, s) = (x[2], cov[(2, 2)].sqrt());
        if c > 2.0 * s {
            not_identified.push(NotIdentified {
                key: KEY_TRANSLATION,
                why: format!(
                    "two natural frequencies give two stiffness numbers, taken by the modulus and \
                     the tilt spring; {support_fixed}"
                ),
            });
            (x, cov, vec![0, 1, 2])
        } else {
            let bound = 1.0 / ((c.max(0.0) + 2.0 * s) * scales.compliance);
            // Below zero by more than 2 sigma is no support at all: the two
            // modes do not fit the nominal rotor with any spring.
            let why = if c < -2.0 * s {
                format!(
                    "stiffer than rigid: the tilt compliance is {:.3e} +- {:.3e} rad/(N m), \
                     {:.0} sigma below zero, which no support can be: the two modes at rest \
                     disagree with the nominal rotor's masses, inertias or dimensions, and the \
                     modulus fitted to both takes that error; the support is kept rigid",
                    c * scales.compliance,
                    s * scales.compliance,
                    -c / s
                )
            } else {
                format!(
                    "not significantly flexible: the tilt compliance is {:.3e} +- {:.3e} rad/(N m), \
                     within 2 sigma of rigid; the support is kept rigid (k_t > {:.3e} N m/rad, \
                     97.7 % one-sided)",
                    c * scales.compliance,
                    s * scales.compliance,
                    bound
                )
            };
            not_identified.push(NotIdentified { key: KEY_TILT, why });
            not_identified.push(NotIdentified {
                key: KEY_TRANSLATION,
                why: format!(
                    "two natural frequencies cannot tell a translational spring from the modulus \
                     and a tilt spring; {support_fixed}"
                ),
            });
            let (x, cov) = gauss_newton(&data, nominal, &scales, [1.0, x0[1], 0.0], &[0, 1])?;
            (x, cov, vec![0, 1])
        }
    } else {
        for key in [KEY_TILT, KEY_TRANSLATION] {
            not_identified.push(NotIdentified {
                key,
                why: "one natural frequency gives one stiffness number, taken by the modulus; \
                      held at nominal"
                    .into(),
            });
        }
        let (x, cov) = gauss_newton(&data, nominal, &scales, x0, &[0, 1])?;
        (x, cov, vec![0, 1])
    };
    for key in [KEY_MASS, KEY_INERTIA] {
        not_identified.push(NotIdentified {
            key,
            why: "the frequencies at rest depend on stiffness over inertia: held at nominal, \
                  so an error here appears in the modulus"
                .into(),
        });
    }

    // Edge units: E in GPa, beta, k_t = 1 / (x2 c_ref) in N m/rad.
    let jac_edge = |k: usize| -> f64 {
        match k {
            0 => scales.modulus * 1e-9,
            1 => 1.0,
            _ => -1.0 / (x[2] * x[2] * scales.compliance),
        }
    };
    let keys = [KEY_MODULUS, KEY_BETA, KEY_TILT];
    let value = |k: usize| -> f64 {
        match k {
            0 => x[0] * scales.modulus * 1e-9,
            1 => x[1],
            _ => 1.0 / (x[2] * scales.compliance),
        }
    };
    let covariance: Vec<Vec<f64>> = free
        .iter()
        .map(|&a| {
            free.iter()
                .map(|&b| jac_edge(a) * cov[(a, b)] * jac_edge(b))
                .collect()
        })
        .collect();
    let params = free
        .iter()
        .enumerate()
        .map(|(i, &k)| Identified {
            key: keys[k],
            value: value(k),
            std: covariance[i][i].sqrt(),
        })
        .collect();
    let rig = scales.rig(nominal, &x);
    rig.validate()?;
    Ok(RestIdentification {
        rig,
        params,
        covariance,
        not_identified,
        unmatched_modes_hz: unmatched,
    })
}

/// Model frequencies and damping ratios of the matched modes at `x`.
fn predict(data: &[Datum], nominal: &Rig, scales: &Scales, x: &[f64; 3]) -> Result<Vec<f64>> {
    let modes = modes_at_rest(&Rotor::undamaged(&scales.rig(nominal, x))?);
    let mut out = Vec::with_capacity(2 * data.len());
    for d in data {
        out.push(modes[d.model_index].natural_frequency_hz);
    }
    for d in data {
        out.push(modes[d.model_index].damping_ratio);
    }
    Ok(out)
}

/// Weighted Gauss-Newton over the parameters `free` (the others stay at
/// `x0`). Returns the estimate and the covariance (3 x 3, zero outside
/// `free`) in the scaled parameters.
fn gauss_newton(
    data: &[Datum],
    nominal: &Rig,
    scales: &Scales,
    x0: [f64; 3],
    free: &[usize],
) -> Result<([f64; 3], DMatrix<f64>)> {
    let obs: Vec<f64> = data
        .iter()
        .map(|d| d.mode.frequency_hz)
        .chain(data.iter().map(|d| d.mode.damping_ratio))
        .collect();
    let sd: Vec<f64> = data
        .iter()
        .map(|d| d.mode.frequency_std_hz)
        .chain(data.iter().map(|d| d.mode.damping_ratio_std))
        .collect();
    let residual = |x: &[f64; 3]| -> Result<DVector<f64>> {
        let p = predict(data, nominal, scales, x)?;
        Ok(DVector::from_iterator(
            obs.len(),
            (0..obs.len()).map(|i| (obs[i] - p[i]) / sd[i]),
        ))
    };
    // Central differences; the steps are 1e-6 of each parameter's scale.
    let jacobian = |x: &[f64; 3]| -> Result<DMatrix<f64>> {
        let mut j = DMatrix::zeros(obs.len(), free.len());
        for (col, &k) in free.iter().enumerate() {
            let h = 1e-6 * if k == 1 { x[1].abs().max(1e-3) } else { 1.0 };
            let (mut a, mut b) = (*x, *x);
            a[k] += h;
            b[k] -= h;
            let d = (residual(&a)? - residual(&b)?) / (2.0 * h);
            j.set_column(col, &d);
        }
        Ok(j)
    };
    let mut x = x0;
    let mut r = residual(&x)?;
    for _ in 0..50 {
        let j = jacobian(&x)?;
        let h = j.tr_mul(&j);
        let Some(step) = h.clone().cholesky().map(|c| c.solve(&(-j.tr_mul(&r)))) else {
            return Err(Error::Model(
                "the modes at rest do not determine the rig's parameters (singular normal \
                 equations)"
                    .into(),
            ));
        };
        // Halve the step until the misfit falls (the model is smooth and
        // nearly linear here, so this rarely triggers).
        let mut t = 1.0;
        let mut accepted = false;
        for _ in 0..30 {
            let mut trial = x;
            for (col, &k) in free.iter().enumerate() {
                trial[k] += t * step[col];
            }
            if let Ok(rt) = residual(&trial) {
                if rt.norm_squared() <= r.norm_squared() {
                    x = trial;
                    r = rt;
                    accepted = true;
                    break;
                }
            }
            t *= 0.5;
        }
        // Converged when the step is a millionth of the standard deviations.
        let cov = h
            .try_inverse()
            .unwrap_or_else(|| DMatrix::zeros(free.len(), free.len()));
        let small = free
            .iter()
            .enumerate()
            .all(|(col, _)| (t * step[col]).abs() <= 1e-6 * cov[(col, col)].sqrt());
        if !accepted || small {
            break;
        }
    }
    let j = jacobian(&x)?;
    let h = j.tr_mul(&j);
    let inv = h.try_inverse().ok_or_else(|| {
        Error::Model("the modes at rest do not determine the rig's parameters".into())
    })?;
    let mut cov = DMatrix::zeros(3, 3);
    for (a, &ka) in free.iter().enumerate() {
        for (b, &kb) in free.iter().enumerate() {
            cov[(ka, kb)] = inv[(a, b)];
        }
    }
    Ok((x, cov))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calibrate::ring_down::{fit_ring_down, strike_index};
    use crate::dynamics::rest::{RingDown, Tap};
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use rand_distr::StandardNormal;

    /// Stated sigmas of a tap test's modes (frequency [Hz], zeta), about
    /// those the ring-down fit gives at 5e-5 rad of noise.
    const SIGMAS: [(f64, f64); 2] = [(2e-3, 2e-5), (0.05, 1e-4)];

    /// The as-built rig's distinct modes at rest, perturbed by their sigmas.
    fn observed(as_built: &Rig, rng: &mut ChaCha8Rng) -> Vec<FittedMode> {
        let m = modes_at_rest(&Rotor::undamaged(as_built).unwrap());
        [m[0], m[2]]
            .iter()
            .zip(SIGMAS)
            .map(|(m, (sf, sz))| FittedMode {
                frequency_hz: m.natural_frequency_hz + sf * rng.sample::<f64, _>(StandardNormal),
                frequency_std_hz: sf,
                damping_ratio: m.damping_ratio + sz * rng.sample::<f64, _>(StandardNormal),
                damping_ratio_std: sz,
                amplitude_rad: 1e-3,
            })
            .collect()
    }

    fn param(id: &RestIdentification, key: &str) -> Option<Identified> {
        id.params.iter().copied().find(|p| p.key == key)
    }

    /// z-scores over seeds: RMS within 0.7 to 1.4 (40 draws).
    fn assert_calibrated(z: &[f64], what: &str) {
        let n = z.len() as f64;
        let rms = (z.iter().map(|v| v * v).sum::<f64>() / n).sqrt();
        let mean = z.iter().sum::<f64>() / n;
        assert!(
            (0.7..1.4).contains(&rms) && mean.abs() < 3.0 / n.sqrt(),
            "{what}: z mean {mean}, rms {rms}"
        );
    }

    #[test]
    fn a_softer_more_damped_rigid_rig_is_identified_back_within_its_sigmas() {
        let nominal = Rig::paper();
        let as_built = Rig {
            youngs_modulus: 0.99 * nominal.youngs_modulus,
            damping_beta: 1.2 * nominal.damping_beta,
            ..nominal.clone()
        };
        let (mut ze, mut zb, mut rigid) = (Vec::new(), Vec::new(), 0);
        for seed in 0..40 {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let id = identify_at_rest(&observed(&as_built, &mut rng), &nominal).unwrap();
            let e = param(&id, KEY_MODULUS).unwrap();
            let b = param(&id, KEY_BETA).unwrap();
            ze.push((e.value - as_built.youngs_modulus * 1e-9) / e.std);
            zb.push((b.value - as_built.damping_beta) / b.std);
            if let Some(n) = id.not_identified.iter().find(|n| n.key == KEY_TILT) {
                assert!(n.why.contains("rigid") && n.why.contains("k_t >"), "{n:?}");
                assert_eq!(id.rig.support_tilt_stiffness, f64::INFINITY);
                assert!(param(&id, KEY_TILT).is_none());
                rigid += 1;
            }
            assert!(id.not_identified.iter().any(|n| n.key == KEY_TRANSLATION));
            assert_eq!(id.rig.support_stiffness, f64::INFINITY);
            assert!((id.rig.youngs_modulus / (e.value * 1e9) - 1.0).abs() < 1e-15);
        }
        assert_calibrated(&ze, "E");
        assert_calibrated(&zb, "beta");
        // A 2-sigma one-sided test calls 2.3 % of rigid supports flexible.
        assert!(rigid >= 36, "rigid in {rigid} of 40");
    }

    /// A disk with 2 % more tilt inertia than drawn shifts the two modes at
    /// rest in a way no support spring does: the fitted compliance falls
    /// far below zero, and the note says so instead of calling it rigid.
    #[test]
    fn modes_stiffer_than_a_rigid_support_are_not_called_within_2_sigma_of_rigid() {
        let nominal = Rig::paper();
        let as_built = Rig {
            transverse_inertia: 1.02 * nominal.transverse_inertia,
            ..nominal.clone()
        };
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let id = identify_at_rest(&observed(&as_built, &mut rng), &nominal).unwrap();
        let n = id
            .not_identified
            .iter()
            .find(|n| n.key == KEY_TILT)
            .unwrap();
        assert!(
            n.why.starts_with("stiffer than rigid") && !n.why.contains("within 2 sigma"),
            "{n:?}"
        );
        assert_eq!(id.rig.support_tilt_stiffness, f64::INFINITY);
    }

    #[test]
    fn a_flexible_tilt_support_is_identified_with_the_modulus() {
        let nominal = Rig::paper();
        let as_built = Rig {
            youngs_modulus: 0.99 * nominal.youngs_modulus,
            support_tilt_stiffness: 5e4,
            ..nominal.clone()
        };
        let (mut ze, mut zk) = (Vec::new(), Vec::new());
        for seed in 0..40 {
            let mut rng = ChaCha8Rng::seed_from_u64(100 + seed);
            let id = identify_at_rest(&observed(&as_built, &mut rng), &nominal).unwrap();
            let e = param(&id, KEY_MODULUS).unwrap();
            let k = param(&id, KEY_TILT).expect("the tilt spring is identified");
            ze.push((e.value - as_built.youngs_modulus * 1e-9) / e.std);
            zk.push((k.value - as_built.support_tilt_stiffness) / k.std);
            assert_eq!(id.rig.support_tilt_stiffness, k.value);
            assert_eq!(id.covariance.len(), 3);
            // E and the compliance trade off: their covariance is not zero.
            assert!(id.covariance[0][2].abs() > 0.0);
        }
        assert_calibrated(&ze, "E");
        assert_calibrated(&zk, "k_t");
    }

    #[test]
    fn one_frequency_fits_the_modulus_only_and_far_modes_are_refused() {
        let nominal = Rig::paper();
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let mut modes = observed(&nominal, &mut rng);
        modes.truncate(1);
        let id = identify_at_rest(&modes, &nominal).unwrap();
        assert_eq!(id.params.len(), 2);
        assert!(
            id.not_identified
                .iter()
                .any(|n| n.key == KEY_TILT && n.why.contains("one natural"))
        );
        // A split pair: one of the two is left unused.
        let mut split = observed(&nominal, &mut rng);
        split.push(FittedMode {
            frequency_hz: split[0].frequency_hz + 1.5,
            ..split[0]
        });
        let id = identify_at_rest(&split, &nominal).unwrap();
        assert_eq!(id.unmatched_modes_hz.len(), 1);
        let far = [FittedMode {
            frequency_hz: 40.0,
            ..modes[0]
        }];
        let e = identify_at_rest(&far, &nominal).unwrap_err().to_string();
        assert!(e.contains("117.02") && e.contains("897.80"), "{e}");
    }

    /// The check end to end: a tap test simulated on an as-built rig
    /// (E -1 %, beta +20 %), with probe-like noise, is fitted and
    /// identified against the nominal rig; the modulus and beta come back
    /// within 4 sigma of the as-built truth and the support stays rigid.
    #[test]
    fn a_simulated_tap_test_identifies_the_as_built_modulus_and_damping() {
        let nominal = Rig::paper();
        let as_built = Rig {
            youngs_modulus: 0.99 * nominal.youngs_modulus,
            damping_beta: 1.2 * nominal.damping_beta,
            ..nominal.clone()
        };
        let rotor = Rotor::undamaged(&as_built).unwrap();
        let tap = Tap {
            impulse_n_s: 0.02,
            location: as_built.shaft_length + as_built.com_offset - 12e-3,
            direction: 0.4,
        };
        let rate = 5e3;
        let mut rd = RingDown::new(&rotor, &tap, rate).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(21);
        let mut noise = || 5e-5 * rng.sample::<f64, _>(StandardNormal);
        let sag = rd.static_tilt();
        let (mut xi, mut eta) = (Vec::new(), Vec::new());
        for k in 0..15_000 {
            let g = if k < 250 { sag } else { rd.next_tilt() };
            xi.push((g[0] + noise()) as f32);
            eta.push((g[1] + noise()) as f32);
        }
        let k = strike_index(&xi, &eta).unwrap();
        let fit = fit_ring_down(&xi, &eta, rate, k).unwrap();
        assert_eq!(fit.modes.len(), 2, "{fit:?}");
        let id = identify_at_rest(&fit.modes, &nominal).unwrap();
        let e = param(&id, KEY_MODULUS).unwrap();
        let b = param(&id, KEY_BETA).unwrap();
        assert!(
            (e.value - 0.99 * 207.0).abs() < 4.0 * e.std,
            "{id:?} {fit:?}"
        );
        assert!((b.value - 0.012).abs() < 4.0 * b.std, "{id:?} {fit:?}");
        // The support is rigid: either found so, or (for this record, whose
        // 898 Hz frequency reads 2.5 sigma high) a tilt compliance within
        // 3 sigma of zero, with the modulus' sigma widened by the trade-off.
        match param(&id, KEY_TILT) {
            None => assert!(e.std < 0.05, "{e:?}"),
            Some(k) => assert!(1.0 / k.value < 3.0 * k.std / (k.value * k.value), "{k:?}"),
        }
    }
}
