//! Free response: natural frequencies at rest, the Campbell diagram in the
//! inertial frame (Eq. (24)), the 2X resonance shaft speed, and stability.
//!
//! Whirl labelling (docs/design.md, convention 7): the rotating-frame eigenvalues come in
//! conjugate pairs +-i p_r. Each pair is one physical mode; its eigenvector
//! tells whether it whirls forward or backward in the rotating frame, which
//! fixes the sign of p_r, and only then does `p = p_r + n` give its inertial
//! frequency (positive: forward whirl, negative: backward). Mapping both
//! members of the pair, as Eq. (24) read literally does, adds a spurious
//! branch.
//!
//! The 2X resonance (2n = first forward natural frequency) needs no root
//! search (docs/design.md, convention 6): with p_r = n the undamped characteristic matrix is
//! `K - n^2 (M + E1 - i G1)`, a generalised eigenproblem in n^2. The matrix
//! `B = M + E1 - i G1` has rank two, `B = 2m v v^H + (2Jt - Jp) w w^H` with
//! v = (1, -i, 0, 0) and w = (0, 0, 1, -i) (the forward-circular
//! displacement and tilt), so the problem collapses to a 2x2 Hermitian one,
//! `1/n^2 = eig(D^1/2 V^H C V D^1/2)`, solved in closed form.

use nalgebra::{Complex, Matrix4, SMatrix, Vector4};
use serde::Serialize;

use super::{Rotor, hz_to_rad, rad_to_hz};

type C64 = Complex<f64>;

/// Whirl direction of a mode in the inertial frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Whirl {
    Forward,
    Backward,
}

/// One mode at one speed.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Mode {
    /// Inertial natural frequency, |p| of Eq. (24) [Hz].
    pub freq_hz: f64,
    pub whirl: Whirl,
    /// Signed rotating-frame frequency p_r [Hz] (positive: forward in the
    /// rotating frame).
    pub rotating_hz: f64,
    /// Real part of the eigenvalue [1/s]; positive means the undamped model
    /// diverges here (an asymmetric shaft between its two critical speeds).
    pub growth_rate: f64,
}

/// Forward and backward modes at one speed, each sorted by frequency.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Modes {
    pub forward: Vec<Mode>,
    pub backward: Vec<Mode>,
}

/// The Campbell diagram: modes over a list of speeds.
#[derive(Debug, Clone, Serialize)]
pub struct Campbell {
    pub speeds_hz: Vec<f64>,
    pub modes: Vec<Modes>,
}

impl Campbell {
    /// Frequencies of the `index`-th (0-based) branch of a whirl direction,
    /// NaN where that branch does not exist.
    pub fn branch(&self, whirl: Whirl, index: usize) -> Vec<f64> {
        self.modes
            .iter()
            .map(|m| {
                let list = match whirl {
                    Whirl::Forward => &m.forward,
                    Whirl::Backward => &m.backward,
                };
                list.get(index).map_or(f64::NAN, |m| m.freq_hz)
            })
            .collect()
    }
}

/// Stability of the damped rotor at a speed.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Stability {
    pub speed_hz: f64,
    pub stable: bool,
    /// Largest real part of the damped eigenvalues [1/s].
    pub max_growth_rate: f64,
    /// Smallest decay rate among the modes, -max real part [1/s] (the time
    /// constant of the slowest transient is its inverse).
    pub slowest_decay_rate: f64,
}

impl Rotor {
    /// Below this speed [Hz] whirl labels come from the limit n -> 0+.
    const TINY_HZ: f64 = 1e-3;

    /// Undamped natural frequencies at rest [Hz], ascending.
    pub fn natural_frequencies_at_rest(&self) -> [f64; 4] {
        // M is diagonal: M^-1/2 K M^-1/2 is symmetric with the same spectrum.
        let s = self.mass.map_diagonal(|m| 1.0 / m.sqrt());
        let a = Matrix4::from_diagonal(&s) * self.stiffness * Matrix4::from_diagonal(&s);
        let a = 0.5 * (a + a.transpose());
        let mut w: Vec<f64> = a
            .symmetric_eigenvalues()
            .iter()
            .map(|l| rad_to_hz(l.max(0.0).sqrt()))
            .collect();
        w.sort_by(f64::total_cmp);
        [w[0], w[1], w[2], w[3]]
    }

    /// The shaft speeds [Hz] at which 2n equals a forward natural frequency,
    /// ascending: the 2X resonance and the (far higher) second one. NaN if
    /// the compliance is not definite enough for a resonance to exist.
    pub fn resonances_2x(&self) -> [f64; 2] {
        let c = &self.compliance;
        let m2 = 2.0 * self.rig.rotor_mass;
        let a = 2.0 * self.rig.transverse_inertia - self.rig.polar_inertia;
        // v^H C v, w^H C w and v^H C w for the forward-circular vectors.
        let p = m2 * (c[(0, 0)] + c[(1, 1)]);
        let r = a * (c[(2, 2)] + c[(3, 3)]);
        let q = C64::new(c[(0, 2)] + c[(1, 3)], c[(1, 2)] - c[(0, 3)]) * (m2 * a.max(0.0)).sqrt();
        let mean = 0.5 * (p + r);
        let disc = (0.25 * (p - r) * (p - r) + q.norm_sqr()).sqrt();
        let to_hz = |mu: f64| {
            if mu > 0.0 {
                rad_to_hz((1.0 / mu).sqrt())
            } else {
                f64::NAN
            }
        };
        [to_hz(mean + disc), to_hz(mean - disc)]
    }

    /// The 2X resonance shaft speed [Hz]: 2n equals the first forward
    /// natural frequency (Section 4.1).
    pub fn resonance_2x_hz(&self) -> f64 {
        self.resonances_2x()[0]
    }

    /// Undamped modes at one speed (the damping is omitted for the free
    /// response, as in Section 4.1).
    pub fn modes(&self, speed_hz: f64) -> Modes {
        // At rest forward and backward are degenerate (or planar for a
        // cracked shaft); label them by the limit n -> 0+.
        if speed_hz.abs() < Self::TINY_HZ {
            let (at_rest, _) = self.modes_raw(0.0, None);
            let (labelled, _) = self.modes_raw(Self::TINY_HZ, None);
            return relabel_at_rest(at_rest, &labelled);
        }
        self.modes_raw(speed_hz, None).0
    }

    /// Undamped modes at a speed, optionally warm-started from a
    /// neighbouring speed's eigenvalues.
    fn modes_raw(&self, speed_hz: f64, guess: Option<&[C64; 4]>) -> (Modes, [C64; 4]) {
        let n = hz_to_rad(speed_hz);
        let kk = self.stiffness - self.centripetal1 * (n * n);
        let dg = self.gyro1 * n;
        let lams = undamped_eigenvalues(&self.mass, &dg, &kk, guess);
        let mut out = Modes::default();
        for lam in lams {
            let z = characteristic(&self.mass, &dg, &kk, lam);
            let v = null_vector(&z);
            let (m, jt) = (self.rig.rotor_mass, self.rig.transverse_inertia);
            let i = C64::i();
            let fwd = m * (v[0] + i * v[1]).norm_sqr() + jt * (v[2] + i * v[3]).norm_sqr();
            let bwd = m * (v[0] - i * v[1]).norm_sqr() + jt * (v[2] - i * v[3]).norm_sqr();
            let p = lam.im.abs();
            let p_r = if fwd >= bwd { p } else { -p };
            let inertial = p_r + n;
            let mode = Mode {
                freq_hz: rad_to_hz(inertial.abs()),
                whirl: if inertial >= 0.0 {
                    Whirl::Forward
                } else {
                    Whirl::Backward
                },
                rotating_hz: rad_to_hz(p_r),
                growth_rate: lam.re,
            };
            match mode.whirl {
                Whirl::Forward => out.forward.push(mode),
                Whirl::Backward => out.backward.push(mode),
            }
        }
        out.forward.sort_by(|a, b| a.freq_hz.total_cmp(&b.freq_hz));
        out.backward.sort_by(|a, b| a.freq_hz.total_cmp(&b.freq_hz));
        (out, lams)
    }

    /// The Campbell diagram over `speeds_hz`.
    pub fn campbell(&self, speeds_hz: &[f64]) -> Campbell {
        let mut guess: Option<[C64; 4]> = None;
        let mut modes = Vec::with_capacity(speeds_hz.len());
        for &n in speeds_hz {
            if n.abs() < Self::TINY_HZ {
                modes.push(self.modes(n));
                guess = None;
            } else {
                let (m, lams) = self.modes_raw(n, guess.as_ref());
                modes.push(m);
                guess = Some(lams);
            }
        }
        Campbell {
            speeds_hz: speeds_hz.to_vec(),
            modes,
        }
    }

    /// Stability of the damped rotor at `speed_hz` > 0: the eigenvalues of
    /// Eq. (2) with D. Rotating (internal) damping destabilises forward
    /// whirl above the forward critical speed.
    pub fn stability(&self, speed_hz: f64) -> Stability {
        let n = hz_to_rad(speed_hz.max(1e-6));
        let kk = self.stiffness - self.centripetal1 * (n * n);
        let dg = self.gyro1 * n + self.damping(n);
        let eig = state_matrix(&self.mass, &dg, &kk).complex_eigenvalues();
        let max_re = eig.iter().map(|l| l.re).fold(f64::NEG_INFINITY, f64::max);
        // Undamped (beta = 0) rotors sit on the stability boundary; allow for
        // the eigenvalue solver's round-off relative to the spectrum's scale.
        let scale = eig.iter().map(|l| l.norm()).fold(0.0, f64::max);
        Stability {
            speed_hz,
            stable: max_re <= 1e-10 * scale,
            max_growth_rate: max_re,
            slowest_decay_rate: -max_re,
        }
    }
}

/// Gives the at-rest frequencies the labels of the modes just above rest,
/// pairing each labelled mode with the nearest at-rest frequency.
fn relabel_at_rest(at_rest: Modes, labelled: &Modes) -> Modes {
    let mut pool: Vec<Mode> = at_rest
        .forward
        .into_iter()
        .chain(at_rest.backward)
        .collect();
    let mut out = Modes::default();
    for (whirl, list) in [
        (Whirl::Forward, &labelled.forward),
        (Whirl::Backward, &labelled.backward),
    ] {
        for m in list {
            let Some((k, _)) = pool.iter().enumerate().min_by(|a, b| {
                (a.1.freq_hz - m.freq_hz)
                    .abs()
                    .total_cmp(&(b.1.freq_hz - m.freq_hz).abs())
            }) else {
                continue;
            };
            let mut mode = pool.swap_remove(k);
            mode.whirl = whirl;
            // At rest the frames coincide: p_r = p, signed by the whirl.
            mode.rotating_hz = match whirl {
                Whirl::Forward => mode.freq_hz,
                Whirl::Backward => -mode.freq_hz,
            };
            match whirl {
                Whirl::Forward => out.forward.push(mode),
                Whirl::Backward => out.backward.push(mode),
            }
        }
    }
    out.forward.sort_by(|a, b| a.freq_hz.total_cmp(&b.freq_hz));
    out.backward.sort_by(|a, b| a.freq_hz.total_cmp(&b.freq_hz));
    out
}

/// The eigenvalues of the undamped gyroscopic system `lambda^2 M + lambda G
/// + KK`, one of each conjugate pair (imaginary part >= 0).
///
/// With G skew-symmetric and M, KK symmetric, det(lambda^2 M + lambda G + KK)
/// is even in lambda: a quartic in mu = lambda^2. Its coefficients come from
/// expanding the determinant of the matrix of quadratics exactly; its roots
/// from Aberth's simultaneous iteration, polished by Newton. This is five
/// times cheaper than the QR iteration of the 8x8 first-order form, which the
/// tests use as the reference.
pub fn undamped_eigenvalues(
    m: &Matrix4<f64>,
    g: &Matrix4<f64>,
    kk: &Matrix4<f64>,
    guess: Option<&[C64; 4]>,
) -> [C64; 4] {
    // Scale lambda by a typical frequency so the coefficients stay near one.
    let w2 = (kk.diagonal().component_div(&m.diagonal()))
        .abs()
        .mean()
        .max(1e-300);
    let s = w2.sqrt();
    // Entries as polynomials in the scaled lambda: k + g s l + m s^2 l^2.
    let mut z = [[[0.0f64; 3]; 4]; 4];
    for i in 0..4 {
        for j in 0..4 {
            z[i][j] = [kk[(i, j)], g[(i, j)] * s, m[(i, j)] * s * s];
        }
    }
    let p = poly_det4(&z);
    // Even powers only (the odd ones vanish up to round-off).
    let mut c = [p[0], p[2], p[4], p[6], p[8]];
    let lead = c[4];
    for v in &mut c {
        *v /= lead;
    }
    // A neighbouring speed's eigenvalues make Aberth converge in a sweep or
    // two (the Campbell diagram is a continuation in speed).
    let start = guess.map(|g| g.map(|l| (l / s) * (l / s)));
    let roots = quartic_roots(&c, start);
    let mut out = [C64::ZERO; 4];
    for (k, mu) in roots.iter().enumerate() {
        let mut lam = mu.sqrt();
        if lam.im < 0.0 || (lam.im == 0.0 && lam.re < 0.0) {
            lam = -lam;
        }
        out[k] = lam * s;
    }
    out
}

type Poly = [f64; 9];

fn poly_mul(a: &Poly, da: usize, b: &[f64; 3]) -> Poly {
    let mut out = [0.0; 9];
    for i in 0..=da {
        if a[i] == 0.0 {
            continue;
        }
        for (j, bj) in b.iter().enumerate() {
            if i + j < 9 {
                out[i + j] += a[i] * bj;
            }
        }
    }
    out
}

/// Determinant of a 4x4 matrix of quadratics, by expansion along the first
/// row with 3x3 and 2x2 minors.
fn poly_det4(z: &[[[f64; 3]; 4]; 4]) -> Poly {
    let lift = |q: &[f64; 3]| -> Poly {
        let mut p = [0.0; 9];
        p[..3].copy_from_slice(q);
        p
    };
    let add = |a: &mut Poly, b: &Poly, sign: f64| {
        for k in 0..9 {
            a[k] += sign * b[k];
        }
    };
    let det2 = |r: [usize; 2], c: [usize; 2]| -> Poly {
        let mut out = poly_mul(&lift(&z[r[0]][c[0]]), 2, &z[r[1]][c[1]]);
        add(
            &mut out,
            &poly_mul(&lift(&z[r[0]][c[1]]), 2, &z[r[1]][c[0]]),
            -1.0,
        );
        out
    };
    let det3 = |r: [usize; 3], c: [usize; 3]| -> Poly {
        let mut out = [0.0; 9];
        for (k, sign) in [(0usize, 1.0), (1, -1.0), (2, 1.0)] {
            let rest: [usize; 2] = match k {
                0 => [c[1], c[2]],
                1 => [c[0], c[2]],
                _ => [c[0], c[1]],
            };
            let minor = det2([r[1], r[2]], rest);
            add(&mut out, &poly_mul(&minor, 4, &z[r[0]][c[k]]), sign);
        }
        out
    };
    let mut out = [0.0; 9];
    for (k, sign) in [(0usize, 1.0), (1, -1.0), (2, 1.0), (3, -1.0)] {
        let cols: [usize; 3] = match k {
            0 => [1, 2, 3],
            1 => [0, 2, 3],
            2 => [0, 1, 3],
            _ => [0, 1, 2],
        };
        let minor = det3([1, 2, 3], cols);
        add(&mut out, &poly_mul(&minor, 6, &z[0][k]), sign);
    }
    out
}

/// Roots of the monic quartic c0 + c1 x + c2 x^2 + c3 x^3 + x^4.
fn quartic_roots(c: &[f64; 5], start: Option<[C64; 4]>) -> [C64; 4] {
    let eval = |x: C64| -> (C64, C64) {
        let mut p = C64::new(1.0, 0.0);
        let mut d = C64::ZERO;
        for k in (0..4).rev() {
            d = d * x + p;
            p = p * x + c[k];
        }
        (p, d)
    };
    // Aberth-Ehrlich from points on a circle of the roots' geometric-mean
    // radius, rotated off the axes so no start is real or symmetric.
    let r = c[0].abs().powf(0.25).max(1e-12);
    let circle = || {
        std::array::from_fn(|k| C64::from_polar(r, 0.4 + k as f64 * std::f64::consts::FRAC_PI_2))
    };
    // Aberth needs distinct starting points; a warm start with coincident
    // roots (a round shaft at rest) falls back to the circle.
    let mut x: [C64; 4] = match start {
        Some(st) if (0..4).all(|i| (0..i).all(|j| (st[i] - st[j]).norm() > 1e-6 * r)) => st,
        _ => circle(),
    };
    for _ in 0..80 {
        let mut moved = 0.0f64;
        for k in 0..4 {
            let (p, d) = eval(x[k]);
            if p == C64::ZERO {
                continue;
            }
            let ratio = p / d;
            let mut sum = C64::ZERO;
            for j in 0..4 {
                if j != k {
                    sum += C64::new(1.0, 0.0) / (x[k] - x[j]);
                }
            }
            let step = ratio / (C64::new(1.0, 0.0) - ratio * sum);
            x[k] -= step;
            moved = moved.max(step.norm() / x[k].norm().max(1e-300));
        }
        // Simple roots converge cubically to round-off in a handful of
        // sweeps; the near-double roots of a slowly spinning round shaft
        // stall at ~1e-9 relative, which is 1e-7 Hz.
        if moved < 1e-14 {
            break;
        }
    }
    x
}

/// First-order form of `M q'' + DG q' + KK q = 0`, M diagonal.
fn state_matrix(m: &Matrix4<f64>, dg: &Matrix4<f64>, kk: &Matrix4<f64>) -> SMatrix<f64, 8, 8> {
    let mut a = SMatrix::<f64, 8, 8>::zeros();
    for i in 0..4 {
        a[(i, i + 4)] = 1.0;
        let inv = 1.0 / m[(i, i)];
        for j in 0..4 {
            a[(i + 4, j)] = -kk[(i, j)] * inv;
            a[(i + 4, j + 4)] = -dg[(i, j)] * inv;
        }
    }
    a
}

/// `lambda^2 M + lambda DG + KK`.
fn characteristic(
    m: &Matrix4<f64>,
    dg: &Matrix4<f64>,
    kk: &Matrix4<f64>,
    lam: C64,
) -> Matrix4<C64> {
    Matrix4::from_fn(|i, j| lam * lam * m[(i, j)] + lam * dg[(i, j)] + kk[(i, j)])
}

/// A null vector of a (numerically) singular 4x4 matrix: the row of
/// cofactors with the largest norm, which is a column of the adjugate.
fn null_vector(z: &Matrix4<C64>) -> Vector4<C64> {
    let mut best = Vector4::zeros();
    let mut best_norm = -1.0;
    for k in 0..4 {
        let mut v = Vector4::zeros();
        for i in 0..4 {
            let minor = minor3(z, k, i);
            v[i] = if (k + i) % 2 == 0 { minor } else { -minor };
        }
        let n = v.norm_squared();
        if n > best_norm {
            best_norm = n;
            best = v;
        }
    }
    best
}

/// Determinant of `z` without row `r` and column `c`.
fn minor3(z: &Matrix4<C64>, r: usize, c: usize) -> C64 {
    let skip = |k: usize| -> [usize; 3] {
        let mut out = [0; 3];
        let mut n = 0;
        for i in 0..4 {
            if i != k {
                out[n] = i;
                n += 1;
            }
        }
        out
    };
    let (rows, cols) = (skip(r), skip(c));
    let e = |i: usize, j: usize| z[(rows[i], cols[j])];
    e(0, 0) * (e(1, 1) * e(2, 2) - e(1, 2) * e(2, 1))
        - e(0, 1) * (e(1, 0) * e(2, 2) - e(1, 2) * e(2, 0))
        + e(0, 2) * (e(1, 0) * e(2, 1) - e(1, 1) * e(2, 0))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::crack::{C45Convention, Crack, CrackModel};
    use crate::rig::Rig;

    #[test]
    fn quartic_eigenvalues_match_the_first_order_qr_reference() {
        let rig = Rig::paper();
        for (model, depth, loc) in [
            (CrackModel::None, 0.0, 0.0),
            (CrackModel::Gfc, 40.0, 6.35),
            (CrackModel::Notch, 55.0, 30.0),
            (CrackModel::Gfc, 60.0, 0.0),
        ] {
            let crack = Crack::new(model, depth, loc, C45Convention::Full, &rig).unwrap();
            let r = Rotor::new(&rig, &crack).unwrap();
            for speed in [0.5, 37.0, 60.0, 108.0, 113.0, 160.0, 400.0] {
                let n = hz_to_rad(speed);
                let kk = r.stiffness - r.centripetal1 * (n * n);
                let g = r.gyro1 * n;
                let fast = undamped_eigenvalues(&r.mass, &g, &kk, None);
                let reference = state_matrix(&r.mass, &g, &kk).complex_eigenvalues();
                let scale = reference.iter().map(|l| l.norm()).fold(0.0, f64::max);
                for lam in fast {
                    assert!(lam.im >= 0.0);
                    let nearest = reference
                        .iter()
                        .map(|l| (l - lam).norm())
                        .fold(f64::INFINITY, f64::min);
                    assert!(
                        nearest < 1e-8 * scale,
                        "{model:?} at {speed} Hz: {lam} is {nearest} from the QR spectrum"
                    );
                }
            }
        }
    }
}
