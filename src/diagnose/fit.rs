//! `--method fit`: the crack (depth, location) whose model 2X curve fits the
//! whole measured 2X Bode curve, amplitude and phase, in weighted least
//! squares, with an uncertainty region from the measured noise.
//!
//! The residual of a point is `d - e^{i phi} m` on both tilt components,
//! weighted by the point's noise variance. The common phase `phi` is free
//! because the crack's angular position relative to the keyphasor mark is
//! not known on a real rotor (turning the crack by alpha multiplies every
//! 2X phasor by `e^{2 i alpha}`); for fixed (depth, location) it has the
//! closed form `e^{i phi} = S / |S|`, `S = sum w d conj(m)`. The phase
//! *shape* across the resonance, the magnitude and the level far from
//! resonance all constrain (depth, location).
//!
//! Search: a grid over the crack space with the steady model on binned
//! points finds the basins (a fold of the identifiers can make two), each
//! basin's minimum is refined by Levenberg-Marquardt on the full model
//! (transient where the ramp needs it, see [`super::model`]), and the best
//! is the estimate. With real-valued residuals scaled to unit variance,
//! `chi2 = sum rho^2`, the covariance of (depth, location) is `(J^T J)^-1`,
//! inflated by the reduced chi2 when the model does not fit to the noise.
//! Another basin within the 95 % level (`delta chi2 < 5.99`) makes the
//! result ambiguous.

use std::sync::atomic::{AtomicUsize, Ordering};

use nalgebra::{Complex, Matrix2, Vector2};
use rayon::prelude::*;
use serde::Serialize;

use crate::dynamics::harmonic::Harmonic;

use super::model::{CrackSpace, FitData, FitPoint, model_curve};

/// chi2 quantile of 2 degrees of freedom at 95 %.
pub const CHI2_2DOF_95: f64 = 5.991_464_547_107_98;
const GRID_DEPTHS: usize = 30;
const GRID_LOCATIONS: usize = 24;
const MAX_ITERATIONS: usize = 40;

/// The fitted crack with its uncertainty.
#[derive(Debug, Clone, Serialize)]
pub struct FitResult {
    pub depth_pct: f64,
    pub location_mm: f64,
    /// One standard deviation of depth [pp] and location [mm], and their correlation.
    pub depth_std_pp: f64,
    pub location_std_mm: f64,
    pub correlation: f64,
    pub chi2: f64,
    pub dof: usize,
    pub chi2_reduced: f64,
    /// The fitted crack orientation term: phase of the model 2X that matches the data [deg].
    pub phase_deg: f64,
    /// Other basins: (depth_pct, location_mm, delta chi2 to the best).
    pub alternatives: Vec<Alternative>,
    pub ambiguous: bool,
    pub evaluations: usize,
    /// The part of the standard deviations that comes from what the fit
    /// holds fixed (a calibrated rig's uncertainty, its runout vectors);
    /// 0 on the nominal rig, which states none.
    pub calibration_depth_std_pp: f64,
    pub calibration_location_std_mm: f64,
    /// The 95 % region as an ellipse outline (depth_pct, location_mm).
    #[serde(skip)]
    pub region: Vec<(f64, f64)>,
}

#[derive(Debug, Clone, Copy, Serialize)]
pub struct Alternative {
    pub depth_pct: f64,
    pub location_mm: f64,
    pub delta_chi2: f64,
}

struct Objective<'a> {
    space: &'a CrackSpace,
    data: &'a FitData,
    evaluations: AtomicUsize,
}

impl Objective<'_> {
    /// Unit-variance real residuals (4 per point) and the fitted phase,
    /// or `None` outside the model's range.
    fn residuals(&self, d: f64, l: f64) -> Option<(Vec<f64>, f64)> {
        let rotor = self.space.rotor(d, l)?;
        self.evaluations.fetch_add(1, Ordering::Relaxed);
        let m = model_curve(&rotor, self.data);
        Some(residuals(&self.data.points, &m))
    }

    fn chi2(&self, d: f64, l: f64) -> f64 {
        self.residuals(d, l)
            .map_or(f64::INFINITY, |(r, _)| r.iter().map(|x| x * x).sum())
    }
}

/// Residuals with the optimal common phase.
pub fn residuals(points: &[FitPoint], model: &[Harmonic]) -> (Vec<f64>, f64) {
    let s: Complex<f64> = points
        .iter()
        .zip(model)
        .map(|(p, m)| (p.x2.xi * m.xi.conj() + p.x2.eta * m.eta.conj()) * p.weight)
        .sum();
    let e = if s.norm() > 0.0 {
        s / s.norm()
    } else {
        Complex::new(1.0, 0.0)
    };
    let mut r = Vec::with_capacity(points.len() * 4);
    for (p, m) in points.iter().zip(model) {
        let w = (2.0 * p.weight).sqrt();
        for z in [p.x2.xi - e * m.xi, p.x2.eta - e * m.eta] {
            r.push(w * z.re);
            r.push(w * z.im);
        }
    }
    (r, e.arg().to_degrees())
}

/// One standard deviation of something the fit holds fixed but does not
/// know exactly (a calibrated rig parameter, a runout vector), as the two
/// versions of the problem it makes: the model's rig moved by plus and
/// minus one sigma along one independent direction of the calibration's
/// covariance, or the data moved by it.
#[derive(Debug, Clone)]
pub enum Perturbation {
    Rig {
        plus: Box<crate::rig::Rig>,
        minus: Box<crate::rig::Rig>,
    },
    Data {
        plus: Vec<FitPoint>,
        minus: Vec<FitPoint>,
    },
}

/// Fits `data` over `space`; `seed` is a cheaper version of the data (binned,
/// steady model only) for the grid search.
pub fn fit(space: &CrackSpace, data: &FitData, seed: &FitData) -> Option<FitResult> {
    fit_with(space, data, seed, &[])
}

/// [`fit`], with the uncertainty of what the fit holds fixed carried into
/// the estimate's: for each one-sigma perturbation the estimate moves, to
/// first order, by `G = -(J^T J)^-1 J^T dr` (dr the residuals' change at the
/// estimate, by central difference), and the covariance gains `G G^T`.
/// The stated region then covers a calibrated rig's own error.
pub fn fit_with(
    space: &CrackSpace,
    data: &FitData,
    seed: &FitData,
    perturbations: &[Perturbation],
) -> Option<FitResult> {
    if data.points.is_empty() {
        return None;
    }
    // Grid on the seed data.
    let coarse = Objective {
        space,
        data: seed,
        evaluations: AtomicUsize::new(0),
    };
    let depths: Vec<f64> = (0..GRID_DEPTHS)
        .map(|i| 1.0 + (space.max_depth_pct - 1.0) * i as f64 / (GRID_DEPTHS - 1) as f64)
        .collect();
    let locs: Vec<f64> = (0..GRID_LOCATIONS)
        .map(|j| space.max_location_mm * j as f64 / (GRID_LOCATIONS - 1) as f64)
        .collect();
    let cells: Vec<(f64, f64)> = depths
        .iter()
        .flat_map(|&d| locs.iter().map(move |&l| (d, l)))
        .collect();
    let grid: Vec<f64> = cells.par_iter().map(|&(d, l)| coarse.chi2(d, l)).collect();
    let at = |i: usize, j: usize| grid[i * GRID_LOCATIONS + j];
    let mut minima: Vec<(f64, usize, usize)> = Vec::new();
    for i in 0..GRID_DEPTHS {
        for j in 0..GRID_LOCATIONS {
            let v = at(i, j);
            if !v.is_finite() {
                continue;
            }
            let mut lowest = true;
            for di in -1i64..=1 {
                for dj in -1i64..=1 {
                    let (ii, jj) = (i as i64 + di, j as i64 + dj);
                    if (di, dj) == (0, 0)
                        || ii < 0
                        || jj < 0
                        || ii >= GRID_DEPTHS as i64
                        || jj >= GRID_LOCATIONS as i64
                    {
                        continue;
                    }
                    if at(ii as usize, jj as usize) < v {
                        lowest = false;
                    }
                }
            }
            if lowest {
                minima.push((v, i, j));
            }
        }
    }
    minima.sort_by(|a, b| a.0.total_cmp(&b.0));
    minima.truncate(3);
    // Refine each basin on the seed data (cheap), then the best two on the
    // full data.
    let mut starts: Vec<(f64, f64, f64)> = minima
        .iter()
        .map(|&(_, i, j)| {
            let m = levenberg_marquardt(&coarse, depths[i], locs[j]);
            (m.chi2, m.depth_pct, m.location_mm)
        })
        .collect();
    starts.sort_by(|a, b| a.0.total_cmp(&b.0));
    starts.dedup_by(|a, b| (a.1 - b.1).abs() < 0.5 && (a.2 - b.2).abs() < 1.0);
    // A second basin is worth the full model only if the cheap model does
    // not already rule it out; the cheap chi2 is biased on a ramp (no
    // transient), hence the factor of two.
    if let Some(&(best, _, _)) = starts.first() {
        starts.retain(|s| s.0 <= 2.0 * best + 50.0);
    }
    starts.truncate(2);
    let full = Objective {
        space,
        data,
        evaluations: AtomicUsize::new(coarse.evaluations.load(Ordering::Relaxed)),
    };
    let mut refined: Vec<Minimum> = starts
        .iter()
        .map(|&(_, d, l)| levenberg_marquardt(&full, d, l))
        .collect();
    refined.sort_by(|a, b| a.chi2.total_cmp(&b.chi2));
    let best = refined.first()?.clone();
    let (chi2, d, l) = (best.chi2, best.depth_pct, best.location_mm);
    let (r, phase_deg) = full.residuals(d, l)?;
    let dof = r.len().saturating_sub(3).max(1);
    let chi2_reduced = chi2 / dof as f64;
    let inflate = chi2_reduced.max(1.0);
    let mut nuisance = Matrix2::zeros();
    let cov = best
        .jacobian
        .as_deref()
        .and_then(|j| {
            let h_inv = normal_matrix(j).try_inverse()?;
            let numerical =
                numerical_error(j, &h_inv, &r, data, &full, d, l).unwrap_or_else(Vector2::zeros);
            nuisance = nuisance_covariance(j, &h_inv, space, data, d, l, perturbations);
            Some(
                covariance(j, &h_inv, &r, inflate)
                    + numerical * numerical.transpose() * 2.0
                    + nuisance,
            )
        })
        .unwrap_or_else(|| Matrix2::from_diagonal_element(f64::INFINITY));
    let (sd, sl) = (cov[(0, 0)].max(0.0).sqrt(), cov[(1, 1)].max(0.0).sqrt());
    let alternatives: Vec<Alternative> = refined
        .iter()
        .skip(1)
        .filter(|a| (a.depth_pct - d).abs() > 0.5 || (a.location_mm - l).abs() > 1.0)
        .map(|a| Alternative {
            depth_pct: a.depth_pct,
            location_mm: a.location_mm,
            delta_chi2: a.chi2 - chi2,
        })
        .collect();
    let ambiguous = alternatives
        .iter()
        .any(|a| a.delta_chi2 < CHI2_2DOF_95 * inflate);
    Some(FitResult {
        depth_pct: d,
        location_mm: l,
        depth_std_pp: sd,
        location_std_mm: sl,
        correlation: if sd > 0.0 && sl > 0.0 && sd.is_finite() && sl.is_finite() {
            cov[(0, 1)] / (sd * sl)
        } else {
            0.0
        },
        chi2,
        dof,
        chi2_reduced,
        phase_deg,
        alternatives,
        ambiguous,
        evaluations: full.evaluations.load(Ordering::Relaxed),
        calibration_depth_std_pp: nuisance[(0, 0)].max(0.0).sqrt(),
        calibration_location_std_mm: nuisance[(1, 1)].max(0.0).sqrt(),
        region: ellipse(d, l, &cov, CHI2_2DOF_95),
    })
}

/// A local minimum of chi2 and the Jacobian of the residuals there.
#[derive(Debug, Clone)]
struct Minimum {
    depth_pct: f64,
    location_mm: f64,
    chi2: f64,
    /// d residual / d (depth, location), one row per residual.
    jacobian: Option<Vec<[f64; 2]>>,
}

/// Levenberg-Marquardt from (d, l) with central-difference Jacobians,
/// whose four model evaluations run in parallel.
fn levenberg_marquardt(obj: &Objective, d0: f64, l0: f64) -> Minimum {
    let space = obj.space;
    let (mut d, mut l) = space.clamp(d0, l0);
    let Some((mut r, _)) = obj.residuals(d, l) else {
        return Minimum {
            depth_pct: d,
            location_mm: l,
            chi2: f64::INFINITY,
            jacobian: None,
        };
    };
    let mut chi2: f64 = r.iter().map(|x| x * x).sum();
    let mut lambda = 1e-3;
    let mut jacobian = None;
    for _ in 0..MAX_ITERATIONS {
        // Central differences: depth and location are ~0.999 correlated
        // along the fit's valley, so the Jacobian's small singular
        // direction needs the O(h^2) error of central differences (forward
        // differences made Gauss-Newton crawl along the valley). Steps are
        // small against the features (a 0.35 Hz resonance moves by ~0.05 Hz
        // per pp of depth) and far above the rounding. At a bound of the
        // crack space the difference is one-sided.
        let (d_lo, d_hi) = ((d - 0.01).max(0.5), (d + 0.01).min(space.max_depth_pct));
        let (l_lo, l_hi) = ((l - 0.02).max(0.0), (l + 0.02).min(space.max_location_mm));
        let at = |dd: f64, ll: f64| -> Option<Vec<f64>> {
            if dd == d && ll == l {
                Some(r.clone())
            } else {
                obj.residuals(dd, ll).map(|x| x.0)
            }
        };
        let ((rd1, rd0), (rl1, rl0)) = rayon::join(
            || rayon::join(|| at(d_hi, l), || at(d_lo, l)),
            || rayon::join(|| at(d, l_hi), || at(d, l_lo)),
        );
        let (Some(rd1), Some(rd0), Some(rl1), Some(rl0)) = (rd1, rd0, rl1, rl0) else {
            break;
        };
        let (hd2, hl2) = (d_hi - d_lo, l_hi - l_lo);
        let rows: Vec<[f64; 2]> = (0..r.len())
            .map(|k| [(rd1[k] - rd0[k]) / hd2, (rl1[k] - rl0[k]) / hl2])
            .collect();
        let mut jtj = Matrix2::zeros();
        let mut jtr = Vector2::zeros();
        for (row, &rk) in rows.iter().zip(&r) {
            let j = Vector2::new(row[0], row[1]);
            jtj += j * j.transpose();
            jtr += j * rk;
        }
        jacobian = Some(rows);
        let mut improved = false;
        for _ in 0..8 {
            let a = jtj + Matrix2::from_diagonal(&jtj.diagonal()) * lambda;
            let Some(step) = a.lu().solve(&(-jtr)) else {
                lambda *= 10.0;
                continue;
            };
            let (nd, nl) = space.clamp(d + step[0], l + step[1]);
            match obj.residuals(nd, nl) {
                Some((nr, _)) => {
                    let nc: f64 = nr.iter().map(|x| x * x).sum();
                    if nc < chi2 {
                        // Converged when the step moves chi2 by far less
                        // than one standard deviation does (1e-4 of it, in
                        // the metric of J^T J), or chi2 no longer moves
                        // (relative 1e-7). A fixed step size (1e-3 pp) was
                        // coarser than the noise-free spread, and the
                        // stopping point then missed the minimum by more
                        // than the stated uncertainty.
                        let dx = Vector2::new(nd - d, nl - l);
                        let small = (dx.transpose() * jtj * dx)[(0, 0)] < 1e-4;
                        d = nd;
                        l = nl;
                        r = nr;
                        let gain = chi2 - nc;
                        chi2 = nc;
                        lambda = (lambda / 3.0).max(1e-9);
                        improved = !small && gain > 1e-7 * chi2.max(1e-300);
                        break;
                    }
                    lambda *= 4.0;
                }
                None => lambda *= 4.0,
            }
        }
        if !improved {
            break;
        }
    }
    Minimum {
        depth_pct: d,
        location_mm: l,
        chi2,
        jacobian,
    }
}

/// The covariance of (depth, location): the larger (in every direction) of
/// the noise model's `(J^T J)^-1`, inflated by the reduced chi2, and the
/// block "sandwich" estimate `H^-1 (sum_b g_b g_b^T) H^-1`, `g_b = J_b^T
/// r_b` over blocks of consecutive points.
///
/// Why both. Inflating by the reduced chi2 is right when the residuals are
/// independent. What is left of the analyzer's own error (the f32 volts and
/// ADC rounding locked to the shaft angle, the order tracker's straight
/// angle within a revolution on a ramp, the transient model's knots) is not:
/// it is smooth along the curve, so it adds up over neighbouring points
/// instead of averaging out, and it moves the estimate across the thin
/// (correlation 0.999) valley by many times the noise-only spread while
/// barely raising chi2. Sums over blocks of about `sqrt(n)` points see that
/// correlation; with independent residuals they estimate the same matrix as
/// the first form. `B / (B - 3)` corrects for the three fitted parameters.
fn covariance(
    jacobian: &[[f64; 2]],
    h_inv: &Matrix2<f64>,
    r: &[f64],
    inflate: f64,
) -> Matrix2<f64> {
    // Residuals come 4 to a point; a block is a whole number of points.
    let points = r.len() / 4;
    let block = ((points as f64).sqrt().ceil() as usize).max(1) * 4;
    let mut meat = Matrix2::zeros();
    let mut blocks = 0usize;
    for (jb, rb) in jacobian.chunks(block).zip(r.chunks(block)) {
        let g = jb.iter().zip(rb).fold(Vector2::zeros(), |g, (row, &rk)| {
            g + Vector2::new(row[0], row[1]) * rk
        });
        meat += g * g.transpose();
        blocks += 1;
    }
    let noise = h_inv * inflate;
    if blocks <= 6 {
        return noise;
    }
    let sandwich = h_inv * meat * h_inv * (blocks as f64 / (blocks - 3) as f64);
    psd_max(&noise, &sandwich)
}

/// `H = J^T J` of the Jacobian's rows.
fn normal_matrix(jacobian: &[[f64; 2]]) -> Matrix2<f64> {
    jacobian.iter().fold(Matrix2::zeros(), |h, row| {
        let j = Vector2::new(row[0], row[1]);
        h + j * j.transpose()
    })
}

/// The analyzer's own discretisation error in (depth, location): the shift
/// of the estimate that the transient model at twice its samples per
/// revolution would give, `H^-1 J^T (rho_coarse - rho_fine)` to first order.
/// At 16 samples per revolution the order tracker sees the crack's 4X and
/// 6X alias a little differently than at the acquisition rate; without noise
/// that moved the estimate by about 2e-4 pp, several times the noise-only
/// spread. The shift is added to the covariance twice, as `2 delta
/// delta^T`: once for the model's own error and once for an error of the
/// same kind and size in how the data were made (the simulator's stepper
/// blends its transition matrices between knots, which no analyzer can
/// see). With noise the term is negligible.
fn numerical_error(
    jacobian: &[[f64; 2]],
    h_inv: &Matrix2<f64>,
    r: &[f64],
    data: &FitData,
    obj: &Objective,
    d: f64,
    l: f64,
) -> Option<Vector2<f64>> {
    let tr = data.transient.as_ref()?;
    let mut fine = data.clone();
    if let Some(t) = fine.transient.as_mut() {
        t.sample_rate_hz = 2.0 * tr.sample_rate_hz;
    }
    let rotor = obj.space.rotor(d, l)?;
    obj.evaluations.fetch_add(1, Ordering::Relaxed);
    let (r_fine, _) = residuals(&fine.points, &model_curve(&rotor, &fine));
    let g = jacobian
        .iter()
        .zip(r)
        .zip(&r_fine)
        .fold(Vector2::zeros(), |g, ((row, &a), &b)| {
            g + Vector2::new(row[0], row[1]) * (a - b)
        });
    Some(h_inv * g)
}

/// The covariance the perturbations add to the estimate's (see [`fit_with`]).
fn nuisance_covariance(
    jacobian: &[[f64; 2]],
    h_inv: &Matrix2<f64>,
    space: &CrackSpace,
    data: &FitData,
    d: f64,
    l: f64,
    perturbations: &[Perturbation],
) -> Matrix2<f64> {
    let shifts: Vec<Option<Vector2<f64>>> = perturbations
        .par_iter()
        .map(|p| {
            let at = |space: &CrackSpace, data: &FitData| {
                Objective {
                    space,
                    data,
                    evaluations: AtomicUsize::new(0),
                }
                .residuals(d, l)
                .map(|x| x.0)
            };
            let (plus, minus) = match p {
                Perturbation::Rig { plus, minus } => {
                    let (sp, sm) = (space.with_rig(plus), space.with_rig(minus));
                    (at(&sp, data)?, at(&sm, data)?)
                }
                Perturbation::Data { plus, minus } => {
                    let with = |points: &Vec<FitPoint>| FitData {
                        points: points.clone(),
                        transient: data.transient.clone(),
                    };
                    (at(space, &with(plus))?, at(space, &with(minus))?)
                }
            };
            let jt_dr = jacobian
                .iter()
                .zip(plus.iter().zip(&minus))
                .fold(Vector2::zeros(), |acc, (row, (a, b))| {
                    acc + Vector2::new(row[0], row[1]) * (0.5 * (a - b))
                });
            Some(-(h_inv * jt_dr))
        })
        .collect();
    shifts.iter().fold(Matrix2::zeros(), |acc, g| match g {
        Some(g) => acc + g * g.transpose(),
        // A perturbation that leaves the model's range: no bound.
        None => Matrix2::from_diagonal_element(f64::INFINITY),
    })
}

/// A covariance at least as large as both `a` and `b` in every direction:
/// `a` plus the positive part of `b - a`.
fn psd_max(a: &Matrix2<f64>, b: &Matrix2<f64>) -> Matrix2<f64> {
    let diff = (b - a).symmetric_eigen();
    let mut out = *a;
    for k in 0..2 {
        let v = diff.eigenvectors.column(k);
        out += v * v.transpose() * diff.eigenvalues[k].max(0.0);
    }
    out
}

/// The outline of `(x - c)^T cov^-1 (x - c) = level` in 64 points.
fn ellipse(d: f64, l: f64, cov: &Matrix2<f64>, level: f64) -> Vec<(f64, f64)> {
    let eig = cov.symmetric_eigen();
    if !eig.eigenvalues.iter().all(|v| v.is_finite() && *v >= 0.0) {
        return Vec::new();
    }
    (0..=64)
        .map(|k| {
            let a = std::f64::consts::TAU * k as f64 / 64.0;
            let u = Vector2::new(
                (eig.eigenvalues[0] * level).sqrt() * a.cos(),
                (eig.eigenvalues[1] * level).sqrt() * a.sin(),
            );
            let v = eig.eigenvectors * u;
            (d + v[0], l + v[1])
        })
        .collect()
}
