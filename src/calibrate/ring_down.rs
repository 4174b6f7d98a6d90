//! Ring-down identification: the modes of a tap test read off its recorded
//! tilts. After the strike each tilt channel is a constant (the static sag)
//! plus a sum of damped sinusoids, `b_c + sum_j exp(-sigma_j t) (a_cj cos
//! omega_j t + s_cj sin omega_j t)`, with the decay rates sigma_j and
//! frequencies omega_j shared by both channels (they are the rotor's) and
//! the amplitudes per channel (they depend on the strike and the mode
//! shapes). An uncracked rotor's two bending planes ring at the same
//! frequencies, so each pair of modes is one term here.
//!
//! The fit is variable projection (Golub and Pereyra 1973, with Kaufman's
//! Jacobian): for given (sigma, omega) the amplitudes are a linear least
//! squares solve (normal equations of unit-scaled columns, Cholesky), and
//! Levenberg-Marquardt moves (sigma, omega) on the projected residual.
//! Modes enter one at a time, strongest first: the
//! highest peak (over its spectrum's median) of zero-padded FFT power
//! spectra of both channels, over windows of decreasing length from the
//! strike (a fast-decaying mode stands out in a short window), with the
//! decay rate from the ratio of the Hann-windowed Fourier sums of two
//! adjacent windows at the peak; then the highest peak of the residual of
//! the fit so far, whose strong modes and their leakage are gone from it.
//! A mode is dropped when its amplitudes are not significant against the
//! noise (chi-square of both channels' amplitudes below
//! [`SIGNIFICANCE_CHI2`]) and not tried again; at most [`MAX_MODES`].
//!
//! Uncertainties are 1-sigma, from the Jacobian scaled by the residual
//! variance: the (sigma, omega) block of the full problem's covariance
//! equals Kaufman's `(J^T J)^-1` exactly, and the delta method carries it
//! to the natural frequency and damping ratio. Each channel is weighted by
//! the inverse of its own residual RMS (the three-probe geometry can give
//! the two tilts different noise); the noise is taken white and the
//! channels uncorrelated.

use nalgebra::{DMatrix, DVector, Matrix2};
use rustfft::FftPlanner;
use rustfft::num_complex::Complex;
use serde::Serialize;
use std::f64::consts::PI;

use crate::error::{Error, Result, check_positive};

/// Most modes fitted: the four of the rotor at rest.
pub const MAX_MODES: usize = 4;

/// A mode is kept when the chi-square of its amplitudes (two per channel)
/// reaches this. Pure noise gives chi-square(4), whose largest value over
/// the thousands of frequencies a fit could settle on stays below about 30.
pub const SIGNIFICANCE_CHI2: f64 = 50.0;

/// A spectral peak is a mode candidate when its power (both channels)
/// exceeds this many times the median of the spectrum; white noise exceeds
/// 30 times its median with a probability of 1e-20 per bin.
const PEAK_OVER_MEDIAN: f64 = 30.0;

/// Samples after the strike the fit needs at least.
pub const MIN_SAMPLES: usize = 64;

/// The fit uses the record up to this many time constants of its slowest
/// mode (amplitude exp(-20) = 2e-9 of the start: nothing left to fit).
const TIME_CONSTANTS_USED: f64 = 20.0;

/// A strike is the first sample this many noise sigmas away from the
/// record end's baseline.
const STRIKE_SIGMAS: f64 = 8.0;

/// One fitted mode.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FittedMode {
    /// Undamped natural frequency `sqrt(sigma^2 + omega^2) / (2 pi)` [Hz]
    /// (as [`crate::dynamics::rest::RestMode::natural_frequency_hz`]).
    pub frequency_hz: f64,
    pub frequency_std_hz: f64,
    /// Damping ratio `sigma / sqrt(sigma^2 + omega^2)`.
    pub damping_ratio: f64,
    pub damping_ratio_std: f64,
    /// Semi-major axis of the mode's tilt orbit at the strike [rad].
    pub amplitude_rad: f64,
}

/// The modes of one ring-down, ascending in frequency.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RingDownFit {
    pub modes: Vec<FittedMode>,
    /// RMS of the residual over both channels [rad].
    pub noise_rad_rms: f64,
    /// Samples (per channel) the fit used, from the strike on.
    pub samples_used: usize,
}

/// The first sample at which the tilts leave the noise around their
/// baseline: at or a few samples after the strike, never before it (the
/// fit needs only that). Baseline and noise come from the record's last
/// eighth (median and MAD per channel), where the ring-down has died out
/// and the rotor rests on the same sag as before the strike.
pub fn strike_index(xi: &[f32], eta: &[f32]) -> Result<usize> {
    check_lengths(xi, eta)?;
    if xi.len() < 16 {
        return Err(Error::range(
            "ring-down samples",
            xi.len(),
            "a strike needs at least 16 samples to be found",
        ));
    }
    let tail = xi.len() - (xi.len() / 8).max(8);
    let mut limit = [0.0; 2];
    let mut base = [0.0; 2];
    for (c, ch) in [xi, eta].into_iter().enumerate() {
        let t: Vec<f64> = ch[tail..]
            .iter()
            .filter(|v| v.is_finite())
            .map(|&v| v as f64)
            .collect();
        if t.is_empty() {
            return Err(Error::Model(
                "the end of the ring-down has no finite tilt samples".into(),
            ));
        }
        base[c] = median(&t);
        let mad: Vec<f64> = t.iter().map(|v| (v - base[c]).abs()).collect();
        let sigma = 1.4826 * median(&mad);
        let peak = ch
            .iter()
            .filter(|v| v.is_finite())
            .map(|&v| (v as f64 - base[c]).abs())
            .fold(0.0, f64::max);
        // A noise-free record: any departure beyond rounding counts.
        limit[c] = (STRIKE_SIGMAS * sigma).max(1e-6 * peak);
    }
    (0..xi.len())
        .find(|&k| {
            [xi[k], eta[k]]
                .iter()
                .enumerate()
                .any(|(c, &v)| v.is_finite() && (v as f64 - base[c]).abs() > limit[c])
        })
        .ok_or_else(|| {
            Error::Model(format!(
                "no strike: the tilts never leave the noise of the record's end \
                 ({:.3e}, {:.3e} rad)",
                limit[0], limit[1]
            ))
        })
}

/// Fits the free decay that starts at sample `strike` of the tilt series
/// (`xi`, `eta` [rad], NaN where a sample has no tilt).
pub fn fit_ring_down(
    xi: &[f32],
    eta: &[f32],
    sample_rate_hz: f64,
    strike: usize,
) -> Result<RingDownFit> {
    check_lengths(xi, eta)?;
    check_positive("sample_rate_hz", sample_rate_hz, 1e7, "Hz")?;
    if strike + MIN_SAMPLES > xi.len() {
        return Err(Error::range(
            "strike",
            strike,
            format!(
                "must leave at least {MIN_SAMPLES} samples of the {} recorded",
                xi.len()
            ),
        ));
    }
    let full = Record::new(&xi[strike..], &eta[strike..], sample_rate_hz)?;
    let mut data = full.clone();
    let mut guesses = data.peaks(&[], 1);
    // Candidates found insignificant, not to be tried again.
    let mut rejected: Vec<[f64; 2]> = Vec::new();
    let mut weights = [1.0, 1.0];
    let mut weighted = false;
    let mut truncated = false;
    let mut last_good: Option<Solution> = None;
    // Each round refits after one change: the channel weights from the
    // residual, the weakest mode dropped if insignificant, the strongest
    // peak of the residual added (its fit removes its leakage before the
    // next is sought), or the window cut to the slowest mode's
    // [`TIME_CONSTANTS_USED`] time constants.
    for _round in 0..6 * MAX_MODES {
        if guesses.is_empty() {
            break;
        }
        let Some(sol) = data.fit(&guesses, weights) else {
            // A singular basis: a new guess on a known mode.
            if let Some(g) = guesses.pop() {
                rejected.push(g);
            }
            continue;
        };
        if !weighted {
            weights = sol.channel_weights();
            weighted = true;
            guesses = sol.modes_except(usize::MAX);
            continue;
        }
        let chi2 = sol.significance();
        let weakest = (0..chi2.len()).min_by(|&a, &b| chi2[a].total_cmp(&chi2[b]));
        if let Some(w) = weakest.filter(|&w| chi2[w] < SIGNIFICANCE_CHI2) {
            rejected.push([sol.theta[2 * w], sol.theta[2 * w + 1]]);
            guesses = sol.modes_except(w);
            continue;
        }
        guesses = sol.modes_except(usize::MAX);
        let resid = data.residual_record(&sol);
        last_good = Some(sol);
        if guesses.len() < MAX_MODES {
            let known: Vec<[f64; 2]> = guesses.iter().chain(&rejected).copied().collect();
            let new = resid.peaks(&known, 1);
            if !new.is_empty() {
                guesses.extend(new);
                continue;
            }
        }
        let slowest = guesses.iter().map(|g| g[0]).fold(f64::INFINITY, f64::min);
        let keep = (TIME_CONSTANTS_USED / slowest * sample_rate_hz).ceil();
        if !truncated && keep < full.len as f64 {
            truncated = true;
            data = full.truncated((keep as usize).max(MIN_SAMPLES));
            last_good = None;
            continue;
        }
        break;
    }
    last_good.map(|sol| sol.report(&data)).ok_or_else(|| {
        Error::Model(format!(
            "no mode of the ring-down is significant above the noise \
             (chi-square of the amplitudes below {SIGNIFICANCE_CHI2})"
        ))
    })
}

fn check_lengths(xi: &[f32], eta: &[f32]) -> Result<()> {
    if xi.len() != eta.len() {
        return Err(Error::range(
            "tilt series",
            format!("{} xi and {} eta samples", xi.len(), eta.len()),
            "both channels must have the same length",
        ));
    }
    Ok(())
}

fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let n = s.len();
    if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    }
}

/// The post-strike record: the finite samples with their times, and the
/// uniform series (NaN set to the channel's mean) for the spectra.
#[derive(Debug, Clone)]
struct Record {
    rate: f64,
    /// Samples (per channel, uniform).
    len: usize,
    uniform: [Vec<f64>; 2],
    /// Sample offsets from the strike of the samples with both tilts.
    index: Vec<usize>,
    t: DVector<f64>,
    y: [DVector<f64>; 2],
}

impl Record {
    fn new(xi: &[f32], eta: &[f32], rate: f64) -> Result<Record> {
        let index: Vec<usize> = (0..xi.len())
            .filter(|&k| xi[k].is_finite() && eta[k].is_finite())
            .collect();
        if index.len() < MIN_SAMPLES {
            return Err(Error::Model(format!(
                "the ring-down has {} samples with a tilt; the fit needs {MIN_SAMPLES}",
                index.len()
            )));
        }
        let y = [xi, eta]
            .map(|ch| DVector::from_iterator(index.len(), index.iter().map(|&k| ch[k] as f64)));
        let uniform = [0, 1].map(|c| {
            let mean = y[c].mean();
            let ch = if c == 0 { xi } else { eta };
            ch.iter()
                .map(|&v| if v.is_finite() { v as f64 } else { mean })
                .collect()
        });
        Ok(Record {
            rate,
            len: xi.len(),
            uniform,
            t: DVector::from_iterator(index.len(), index.iter().map(|&k| k as f64 / rate)),
            index,
            y,
        })
    }

    /// The first `n` samples.
    fn truncated(&self, n: usize) -> Record {
        let m = self.index.partition_point(|&k| k < n);
        Record {
            rate: self.rate,
            len: n,
            uniform: self.uniform.clone().map(|mut u| {
                u.truncate(n);
                u
            }),
            index: self.index[..m].to_vec(),
            t: self.t.rows(0, m).into_owned(),
            y: self.y.clone().map(|v| v.rows(0, m).into_owned()),
        }
    }

    /// The record of the residual of `sol` (zero where no tilt).
    fn residual_record(&self, sol: &Solution) -> Record {
        let mut uniform = [vec![0.0; self.len], vec![0.0; self.len]];
        for (u, r) in uniform.iter_mut().zip(&sol.resid) {
            for (j, &k) in self.index.iter().enumerate() {
                u[k] = r[j];
            }
        }
        Record {
            uniform,
            ..self.clone()
        }
    }

    /// Mode candidates `[sigma, omega]` from the spectra: at most `limit`,
    /// strongest (over the median of its spectrum) first, none near a mode
    /// of `known`.
    fn peaks(&self, known: &[[f64; 2]], limit: usize) -> Vec<[f64; 2]> {
        let mut planner = FftPlanner::new();
        // (sigma, omega, power over median, half-width of exclusion [rad/s])
        let mut found: Vec<([f64; 2], f64, f64)> = Vec::new();
        let near = |omega: f64, zone: f64, found: &[([f64; 2], f64, f64)]| {
            known
                .iter()
                .any(|g| (g[1] - omega).abs() < zone.max(2.0 * g[0]))
                || found
                    .iter()
                    .any(|(g, _, z)| (g[1] - omega).abs() < zone.max(*z).max(2.0 * g[0]))
        };
        let mut len = self.len;
        while len >= MIN_SAMPLES {
            let size = (4 * len).next_power_of_two();
            let fft = planner.plan_fft_forward(size);
            let mut power = vec![0.0; size / 2];
            for u in &self.uniform {
                let mean = u[..len].iter().sum::<f64>() / len as f64;
                // Flat, then a cosine taper over the last quarter: the
                // ring-down's strongest part keeps its weight and the cut
                // end leaves no sidelobes.
                let mut buf: Vec<Complex<f64>> = (0..size)
                    .map(|k| {
                        if k >= len {
                            return Complex::new(0.0, 0.0);
                        }
                        let x = (k as f64 - 0.75 * len as f64) / (0.25 * len as f64);
                        let w = if x <= 0.0 {
                            1.0
                        } else {
                            0.5 + 0.5 * (PI * x).cos()
                        };
                        Complex::new(w * (u[k] - mean), 0.0)
                    })
                    .collect();
                fft.process(&mut buf);
                for (p, b) in power.iter_mut().zip(&buf) {
                    *p += b.norm_sqr();
                }
            }
            let df = self.rate / size as f64;
            let resolution = self.rate / len as f64;
            // Skip the bins next to DC (the sag and any drift) and Nyquist.
            let lo = ((3.0 * resolution / df).ceil() as usize).max(2);
            let hi = power.len().saturating_sub(4);
            if hi > lo + 8 {
                let floor = median(&power[lo..hi]);
                for k in lo..hi {
                    let p = power[k];
                    if !(p > PEAK_OVER_MEDIAN * floor && p > power[k - 1] && p >= power[k + 1]) {
                        continue;
                    }
                    // Parabolic interpolation of the peak in log power.
                    let (a, b, c) = (power[k - 1].ln(), p.ln(), power[k + 1].ln());
                    let den = a - 2.0 * b + c;
                    let shift = if den < 0.0 { 0.5 * (a - c) / den } else { 0.0 };
                    let omega = 2.0 * PI * (k as f64 + shift.clamp(-0.5, 0.5)) * df;
                    let zone = 2.0 * PI * 3.0 * resolution;
                    if near(omega, zone, &found) {
                        continue;
                    }
                    let sigma = self.decay_guess(omega, len);
                    found.push(([sigma, omega], p / floor, zone));
                }
            }
            len /= 4;
        }
        // Strongest first; the loop above already kept the first of each
        // cluster, longest window first.
        found.sort_by(|a, b| b.1.total_cmp(&a.1));
        let mut out: Vec<[f64; 2]> = Vec::new();
        for (g, _, zone) in found {
            if out.len() >= limit {
                break;
            }
            if out
                .iter()
                .any(|o| (o[1] - g[1]).abs() < zone.max(2.0 * o[0]))
            {
                continue;
            }
            out.push(g);
        }
        out
    }

    /// Decay rate at `omega` from two adjacent Hann windows of half of
    /// `len` each: one damped sinusoid shrinks by exp(-sigma len / 2)
    /// between them. Falls back to the window's own width.
    fn decay_guess(&self, omega: f64, len: usize) -> f64 {
        let half = len / 2;
        let dt = half as f64 / self.rate;
        let sum = |k0: usize| -> f64 {
            let step = omega / self.rate;
            (0..2)
                .map(|c| {
                    let u = &self.uniform[c];
                    let mean = u[k0..k0 + half].iter().sum::<f64>() / half as f64;
                    (0..half)
                        .map(|j| {
                            let w = 0.5 - 0.5 * (2.0 * PI * j as f64 / half as f64).cos();
                            Complex::from_polar(w * (u[k0 + j] - mean), -step * j as f64)
                        })
                        .sum::<Complex<f64>>()
                        .norm_sqr()
                })
                .sum::<f64>()
                .sqrt()
        };
        let (a, b) = (sum(0), sum(half));
        let sigma = if b > 0.0 && a > b {
            (a / b).ln() / dt
        } else {
            1.0 / dt
        };
        sigma.clamp(1e-4 * omega, 0.5 * omega)
    }

    /// Variable projection with Levenberg-Marquardt from `guesses`
    /// (`[sigma, omega]` per mode). None if the basis is singular at the
    /// start.
    fn fit(&self, guesses: &[[f64; 2]], weights: [f64; 2]) -> Option<Solution> {
        let mut theta: Vec<f64> = guesses.iter().flat_map(|g| [g[0], g[1]]).collect();
        let mut sol = self.solve(&theta, weights)?;
        let (mut h, mut g) = sol.normal_equations(&self.jacobian(&sol));
        let mut lambda = 1e-3;
        for _ in 0..200 {
            let mut a = h.clone();
            for i in 0..a.nrows() {
                a[(i, i)] += lambda * h[(i, i)].max(1e-300);
            }
            let Some(step) = a.cholesky().map(|c| c.solve(&(-&g))) else {
                lambda *= 10.0;
                continue;
            };
            let trial: Vec<f64> = theta.iter().zip(step.iter()).map(|(t, s)| t + s).collect();
            match self.solve(&trial, weights) {
                Some(next) if next.cost < sol.cost => {
                    let gain = sol.cost - next.cost;
                    theta = trial;
                    sol = next;
                    (h, g) = sol.normal_equations(&self.jacobian(&sol));
                    lambda = (lambda * 0.1).max(1e-12);
                    // A gain of 1e-9 of the misfit is far below one unit
                    // of chi-square: the parameters have settled well
                    // within their standard deviations.
                    if gain <= 1e-9 * sol.cost {
                        break;
                    }
                }
                _ => {
                    lambda *= 10.0;
                    if lambda > 1e8 {
                        break;
                    }
                }
            }
        }
        Some(sol)
    }

    /// The basis at `theta`: a constant and each mode's decaying cosine
    /// and sine. The samples are on a uniform grid (with gaps), so each
    /// mode is the complex power `z^k` of `z = exp((-sigma + i omega) h)`,
    /// restarted exactly every 1024 samples to keep the round-off at 1e-13.
    fn basis(&self, theta: &[f64]) -> DMatrix<f64> {
        let m = theta.len() / 2;
        let n = self.index.len();
        let mut phi = DMatrix::<f64>::zeros(n, 1 + 2 * m);
        phi.column_mut(0).fill(1.0);
        let h = 1.0 / self.rate;
        for j in 0..m {
            let s = Complex::new(-theta[2 * j], theta[2 * j + 1]);
            let z = (s * h).exp();
            let mut p = Complex::new(1.0, 0.0);
            let mut next = 0usize;
            for (i, &k) in self.index.iter().enumerate() {
                while next < k {
                    next += 1;
                    p = if next % 1024 == 0 {
                        (s * (next as f64 * h)).exp()
                    } else {
                        p * z
                    };
                }
                phi[(i, 1 + 2 * j)] = p.re;
                phi[(i, 2 + 2 * j)] = p.im;
            }
        }
        phi
    }

    /// The linear solve at `theta`: amplitudes and residuals. None if a
    /// parameter is out of bounds or the basis singular.
    fn solve(&self, theta: &[f64], weights: [f64; 2]) -> Option<Solution> {
        let m = theta.len() / 2;
        let nyquist = PI * self.rate;
        for j in 0..m {
            let (s, w) = (theta[2 * j], theta[2 * j + 1]);
            if !(s > 0.0 && s.is_finite() && w > 0.0 && w < nyquist) {
                return None;
            }
        }
        let phi = self.basis(theta);
        // Normal equations with the columns scaled to unit norm; the
        // decaying sinusoids of distinct modes are far from parallel, and
        // a Cholesky pivot below 1e-10 means two guesses on one mode.
        let gram = phi.tr_mul(&phi);
        let scale =
            DVector::from_iterator(gram.nrows(), gram.diagonal().iter().map(|d| 1.0 / d.sqrt()));
        let scaled = DMatrix::from_fn(gram.nrows(), gram.ncols(), |i, j| {
            gram[(i, j)] * scale[i] * scale[j]
        });
        let chol = scaled.cholesky()?;
        if chol
            .l_dirty()
            .diagonal()
            .iter()
            .any(|d| !d.is_finite() || d * d <= 1e-10)
        {
            return None;
        }
        let mut alpha = [DVector::zeros(0), DVector::zeros(0)];
        let mut resid = [DVector::zeros(0), DVector::zeros(0)];
        let mut cost = 0.0;
        for c in 0..2 {
            let rhs = phi.tr_mul(&self.y[c]).component_mul(&scale);
            alpha[c] = chol.solve(&rhs).component_mul(&scale);
            resid[c] = &self.y[c] - &phi * &alpha[c];
            cost += weights[c] * weights[c] * resid[c].norm_squared();
        }
        Some(Solution {
            theta: theta.to_vec(),
            weights,
            phi,
            scale,
            chol,
            alpha,
            resid,
            cost,
        })
    }

    /// Kaufman's Jacobian of the weighted residual per channel,
    /// `-w P_perp (dPhi/dtheta) alpha`, N x 2m.
    fn jacobian(&self, sol: &Solution) -> [DMatrix<f64>; 2] {
        let m = sol.modes();
        let n = self.t.len();
        [0, 1].map(|c| {
            let mut jac = DMatrix::zeros(n, 2 * m);
            for j in 0..m {
                let (a, b) = (sol.alpha[c][1 + 2 * j], sol.alpha[c][2 + 2 * j]);
                for (i, &t) in self.t.iter().enumerate() {
                    let (cs, sn) = (sol.phi[(i, 1 + 2 * j)], sol.phi[(i, 2 + 2 * j)]);
                    // d(Phi alpha)/d sigma = -t (a cs + b sn) and
                    // d/d omega = t (b cs - a sn): these are their negatives.
                    jac[(i, 2 * j)] = t * (a * cs + b * sn);
                    jac[(i, 2 * j + 1)] = t * (a * sn - b * cs);
                }
            }
            let proj = &sol.phi * sol.project(&sol.phi.tr_mul(&jac));
            (jac - proj) * sol.weights[c]
        })
    }
}

/// A fit at one set of (sigma, omega).
#[derive(Debug, Clone)]
struct Solution {
    /// `[sigma_0, omega_0, sigma_1, ...]` [1/s, rad/s].
    theta: Vec<f64>,
    weights: [f64; 2],
    phi: DMatrix<f64>,
    /// Column scaling of the normal equations and their Cholesky factor.
    scale: DVector<f64>,
    chol: nalgebra::Cholesky<f64, nalgebra::Dyn>,
    /// Linear parameters per channel (1 + 2 m).
    alpha: [DVector<f64>; 2],
    resid: [DVector<f64>; 2],
    /// Weighted residual sum of squares.
    cost: f64,
}

impl Solution {
    fn modes(&self) -> usize {
        self.theta.len() / 2
    }

    fn samples(&self) -> usize {
        self.resid[0].len()
    }

    /// Linear parameters per channel.
    fn linear(&self) -> usize {
        self.scale.len()
    }

    /// `(Phi^T Phi)^-1 b` for the columns of `b`.
    fn project(&self, b: &DMatrix<f64>) -> DMatrix<f64> {
        let mut x = b.clone();
        for mut col in x.column_iter_mut() {
            col.component_mul_assign(&self.scale);
        }
        let mut x = self.chol.solve(&x);
        for mut col in x.column_iter_mut() {
            col.component_mul_assign(&self.scale);
        }
        x
    }

    /// J^T J and J^T r of the weighted problem.
    fn normal_equations(&self, jac: &[DMatrix<f64>; 2]) -> (DMatrix<f64>, DVector<f64>) {
        let k = self.theta.len();
        let mut h = DMatrix::zeros(k, k);
        let mut g = DVector::zeros(k);
        for ((j, r), w) in jac.iter().zip(&self.resid).zip(self.weights) {
            h += j.tr_mul(j);
            g += j.tr_mul(r) * w;
        }
        (h, g)
    }

    /// Residual variance per channel, with the channel's share of the
    /// degrees of freedom.
    fn channel_variance(&self) -> [f64; 2] {
        let n = self.samples() as f64;
        let dof = (n - self.linear() as f64 - self.modes() as f64).max(1.0);
        [0, 1].map(|c| self.resid[c].norm_squared() / dof)
    }

    /// Weights for the next fit: the inverse residual RMS per channel.
    fn channel_weights(&self) -> [f64; 2] {
        let v = self.channel_variance().map(f64::sqrt);
        let top = v[0].max(v[1]);
        if !top.is_finite() || top <= 0.0 {
            return [1.0, 1.0];
        }
        // Relative to the larger, so that a noise-free channel does not
        // take an infinite weight.
        v.map(|s| top / s.max(1e-3 * top))
    }

    /// Chi-square of each mode's amplitudes (both channels).
    fn significance(&self) -> Vec<f64> {
        let var = self.channel_variance();
        let cov = self.project(&DMatrix::identity(self.linear(), self.linear()));
        (0..self.modes())
            .map(|j| {
                let (i0, i1) = (1 + 2 * j, 2 + 2 * j);
                let block =
                    Matrix2::new(cov[(i0, i0)], cov[(i0, i1)], cov[(i1, i0)], cov[(i1, i1)]);
                let inv = block.try_inverse().unwrap_or_else(Matrix2::zeros);
                (0..2)
                    .map(|c| {
                        let v = nalgebra::Vector2::new(self.alpha[c][i0], self.alpha[c][i1]);
                        (v.transpose() * inv * v)[0] / var[c].max(1e-300)
                    })
                    .sum()
            })
            .collect()
    }

    /// The modes as guesses, without mode `skip`.
    fn modes_except(&self, skip: usize) -> Vec<[f64; 2]> {
        (0..self.modes())
            .filter(|&j| j != skip)
            .map(|j| [self.theta[2 * j], self.theta[2 * j + 1]])
            .collect()
    }

    fn report(&self, data: &Record) -> RingDownFit {
        let m = self.modes();
        let n = self.samples() as f64;
        let dof = (2.0 * n - (2 * m + 2 * self.linear()) as f64).max(1.0);
        let scale = self.cost / dof;
        let (h, _) = self.normal_equations(&data.jacobian(self));
        let cov = h
            .try_inverse()
            .unwrap_or_else(|| DMatrix::from_element(2 * m, 2 * m, f64::NAN))
            * scale;
        let mut modes: Vec<FittedMode> = (0..m)
            .map(|j| {
                let (s, w) = (self.theta[2 * j], self.theta[2 * j + 1]);
                let wn = s.hypot(w);
                let c = Matrix2::new(
                    cov[(2 * j, 2 * j)],
                    cov[(2 * j, 2 * j + 1)],
                    cov[(2 * j + 1, 2 * j)],
                    cov[(2 * j + 1, 2 * j + 1)],
                );
                let gf = nalgebra::Vector2::new(s / wn, w / wn) / (2.0 * PI);
                let gz = nalgebra::Vector2::new(w * w, -s * w) / wn.powi(3);
                let orbit = Matrix2::new(
                    self.alpha[0][1 + 2 * j],
                    self.alpha[0][2 + 2 * j],
                    self.alpha[1][1 + 2 * j],
                    self.alpha[1][2 + 2 * j],
                );
                FittedMode {
                    frequency_hz: wn / (2.0 * PI),
                    frequency_std_hz: (gf.transpose() * c * gf)[0].max(0.0).sqrt(),
                    damping_ratio: s / wn,
                    damping_ratio_std: (gz.transpose() * c * gz)[0].max(0.0).sqrt(),
                    amplitude_rad: orbit.singular_values().max(),
                }
            })
            .collect();
        modes.sort_by(|a, b| a.frequency_hz.total_cmp(&b.frequency_hz));
        let rss = self.resid[0].norm_squared() + self.resid[1].norm_squared();
        RingDownFit {
            modes,
            noise_rad_rms: (rss / dof).sqrt(),
            samples_used: data.len,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::Rotor;
    use crate::dynamics::rest::{RingDown, Tap, modes_at_rest};
    use crate::rig::Rig;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use rand_distr::StandardNormal;

    /// (natural frequency [Hz], zeta, amplitudes and phases per channel)
    struct Truth {
        f: f64,
        zeta: f64,
        amp: [f64; 2],
        phase: [f64; 2],
    }

    fn synthetic(
        modes: &[Truth],
        rate: f64,
        n: usize,
        pre: usize,
        noise: f64,
        rng: &mut ChaCha8Rng,
    ) -> (Vec<f32>, Vec<f32>) {
        let base = [1e-4, -3e-4];
        let mut ch = [Vec::with_capacity(n), Vec::with_capacity(n)];
        for k in 0..n {
            let t = (k as f64 - pre as f64) / rate;
            for c in 0..2 {
                let mut v = base[c];
                if t >= 0.0 {
                    for m in modes {
                        let wn = 2.0 * PI * m.f;
                        let wd = wn * (1.0 - m.zeta * m.zeta).sqrt();
                        v += m.amp[c] * (-m.zeta * wn * t).exp() * (wd * t + m.phase[c]).cos();
                    }
                }
                v += noise * rng.sample::<f64, _>(StandardNormal);
                ch[c].push(v as f32);
            }
        }
        let [xi, eta] = ch;
        (xi, eta)
    }

    /// Over 40 noisy records of two known modes, the estimates are unbiased
    /// and their stated sigmas are the spread: each z-score's RMS is within
    /// 0.7 to 1.4 (the RMS of 40 standard normals is within 0.78 to 1.2
    /// with 99 % probability) and its mean within 3 / sqrt(40) of zero.
    #[test]
    fn synthetic_decays_are_fitted_without_bias_and_with_the_right_sigmas() {
        let rate = 5e3;
        let mut z: Vec<[f64; 4]> = Vec::new();
        for seed in 0..40u64 {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let mut ph = || rng.random_range(0.0..2.0 * PI);
            let modes = [
                Truth {
                    f: 117.0,
                    zeta: 0.005,
                    amp: [8e-4, 5e-4],
                    phase: [ph(), ph()],
                },
                Truth {
                    f: 897.8,
                    zeta: 0.006,
                    amp: [1.5e-4, 2e-4],
                    phase: [ph(), ph()],
                },
            ];
            let mut rng = ChaCha8Rng::seed_from_u64(1000 + seed);
            let (xi, eta) = synthetic(&modes, rate, 7500, 0, 5e-5, &mut rng);
            let fit = fit_ring_down(&xi, &eta, rate, 0).unwrap();
            assert_eq!(fit.modes.len(), 2, "seed {seed}: {fit:?}");
            assert!((fit.noise_rad_rms / 5e-5 - 1.0).abs() < 0.05, "{fit:?}");
            let mut row = [0.0; 4];
            for (i, (m, t)) in fit.modes.iter().zip(&modes).enumerate() {
                row[2 * i] = (m.frequency_hz - t.f) / m.frequency_std_hz;
                row[2 * i + 1] = (m.damping_ratio - t.zeta) / m.damping_ratio_std;
                // The orbit at t = 0: (A cos(wt + p), ...) = (A cos p, -A sin p) cos, sin.
                let orbit = Matrix2::new(
                    t.amp[0] * t.phase[0].cos(),
                    -t.amp[0] * t.phase[0].sin(),
                    t.amp[1] * t.phase[1].cos(),
                    -t.amp[1] * t.phase[1].sin(),
                );
                let amp = orbit.singular_values().max();
                assert!((m.amplitude_rad / amp - 1.0).abs() < 0.2, "{m:?} vs {amp}");
            }
            z.push(row);
        }
        for q in 0..4 {
            let n = z.len() as f64;
            let mean = z.iter().map(|r| r[q]).sum::<f64>() / n;
            let rms = (z.iter().map(|r| r[q] * r[q]).sum::<f64>() / n).sqrt();
            assert!(
                (0.7..1.4).contains(&rms) && mean.abs() < 3.0 / n.sqrt(),
                "quantity {q}: z mean {mean}, rms {rms}"
            );
        }
    }

    fn noisy_ring_down(
        rotor: &Rotor,
        rate: f64,
        n: usize,
        pre: usize,
        noise: f64,
    ) -> (Vec<f32>, Vec<f32>) {
        let rig = &rotor.rig;
        let tap = Tap {
            impulse_n_s: 0.02,
            // Inboard of the CoM: the 898 Hz mode's tilt has a node 6 mm
            // beyond it.
            location: rig.shaft_length + rig.com_offset - 12e-3,
            direction: 30f64.to_radians(),
        };
        let mut rd = RingDown::new(rotor, &tap, rate).unwrap();
        let sag = rd.static_tilt();
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let mut xi = Vec::with_capacity(n);
        let mut eta = Vec::with_capacity(n);
        for k in 0..n {
            let g = if k < pre { sag } else { rd.next_tilt() };
            xi.push((g[0] + noise * rng.sample::<f64, _>(StandardNormal)) as f32);
            eta.push((g[1] + noise * rng.sample::<f64, _>(StandardNormal)) as f32);
        }
        (xi, eta)
    }

    /// A simulated tap test with probe-like noise: the strike is found, and
    /// the fitted modes are the model's at rest within their sigmas, for
    /// the uncracked rotor (two pairs) and a notched one (four modes).
    #[test]
    fn a_simulated_tap_test_gives_back_the_modes_at_rest() {
        use crate::crack::{C45Convention, Crack, CrackModel};
        let rig = Rig::paper();
        let notch = Crack::new(CrackModel::Notch, 40.0, 6.35, C45Convention::Full, &rig).unwrap();
        for (rotor, distinct) in [
            (Rotor::undamaged(&rig).unwrap(), vec![0, 2]),
            (Rotor::new(&rig, &notch).unwrap(), vec![0, 1, 2, 3]),
        ] {
            let rate = 10e3;
            let pre = 700;
            let (xi, eta) = noisy_ring_down(&rotor, rate, 30_000, pre, 2e-5);
            let k = strike_index(&xi, &eta).unwrap();
            assert!((pre..=pre + 8).contains(&k), "strike at {k}");
            let fit = fit_ring_down(&xi, &eta, rate, k).unwrap();
            let want = modes_at_rest(&rotor);
            assert_eq!(fit.modes.len(), distinct.len(), "{fit:?}");
            for (m, &i) in fit.modes.iter().zip(&distinct) {
                let w = want[i];
                let zf = (m.frequency_hz - w.natural_frequency_hz) / m.frequency_std_hz;
                let zz = (m.damping_ratio - w.damping_ratio) / m.damping_ratio_std;
                assert!(zf.abs() < 4.0 && zz.abs() < 4.0, "{m:?} vs {w:?}");
                // Sigmas that can tell a 1 % modulus error (0.5 % in frequency).
                assert!(
                    m.frequency_std_hz < 1e-3 * m.frequency_hz && m.damping_ratio_std < 1e-3,
                    "{m:?}"
                );
            }
            assert!((fit.noise_rad_rms / 2e-5 - 1.0).abs() < 0.05, "{fit:?}");
        }
    }

    #[test]
    fn noise_alone_has_no_strike_and_no_modes() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let (xi, eta) = synthetic(&[], 5e3, 5000, 0, 5e-5, &mut rng);
        let e = strike_index(&xi, &eta).unwrap_err().to_string();
        assert!(e.contains("no strike"), "{e}");
        let e = fit_ring_down(&xi, &eta, 5e3, 0).unwrap_err().to_string();
        assert!(e.contains("significant"), "{e}");
        let e = fit_ring_down(&xi, &eta[..10], 5e3, 0)
            .unwrap_err()
            .to_string();
        assert!(e.contains("same length"), "{e}");
        let e = fit_ring_down(&xi, &eta, 5e3, 4990).unwrap_err().to_string();
        assert!(e.contains("strike") && e.contains("4990"), "{e}");
    }
}
