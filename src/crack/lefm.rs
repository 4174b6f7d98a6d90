//! Local compliance of a gaping fatigue crack from linear elastic fracture
//! mechanics: the c22, c33, c44, c45 and c55 of Eq. (15), obtained by strip
//! integration of the strain-energy release over the crack area in the manner
//! of Dimarogonas and Papadopoulos.
//!
//! The crack of depth `a` in a shaft of radius `R` is cut into strips at `x`
//! from the middle (|x| <= b = sqrt(a (2R - a))). A strip has height
//! `h = 2 sqrt(R^2 - x^2)` and local depth `alpha(x) = sqrt(R^2 - x^2) - (R - a)`,
//! and is treated as an edge-cracked plate with Tada's geometry functions of
//! `s = alpha / h`. The energy density is
//! `J = (1 - nu^2)/E (K_I^2 + K_II^2) + (1 + nu)/E K_III^2` and
//! `c_ij = d^2/(dP_i dP_j) of the integral of J over the crack`.
//!
//! Mode assignment (crack edge parallel to the rotating X axis, docs/design.md, convention 3):
//! V_X runs along the edge (mode III, c22), V_Y across it (mode II, c33),
//! M_X bends about the edge and opens the crack (mode I with the bending
//! function F2, c55), and M_Y bends about the depth axis, loading each strip
//! in tension proportional to x (mode I with the tension function F1, c44).
//! The shear stress is taken as V / (pi R^2) (shear factor 1), which is what
//! the published tables use.
//!
//! Conventions for c45 (docs/design.md, convention 4): over the whole crack the integrand of
//! the M_X-M_Y cross term is odd in x, so `Full` gives c45 = 0. Literature
//! tables (Papadopoulos, as shipped by ROSS) integrate |x| instead and halve
//! c44; `Table` reproduces them. Its bending block is indefinite from about
//! 30 % depth on (c45^2 > c44 c55), which is unphysical but is what makes the
//! paper's loci double-valued.
//!
//! Regularisation above 50 % depth: for a > R the strips near x = +-b are
//! cracked almost through (s -> 1), where F1, F2 and F_II diverge and the
//! energy integral with them. The local depth ratio of each strip is capped
//! at `S_CAP = 0.9`: a strip deeper than that contributes as if it were 90 %
//! cracked. Below 50 % depth no strip exceeds s = 0.5 and nothing changes; the
//! cap keeps the compliance continuous and increasing with depth.

use std::f64::consts::PI;

use crate::quadrature::{gl16, gl24};

/// Largest local depth ratio alpha/h a strip may have (see module docs).
pub const S_CAP: f64 = 0.9;

/// Which c45 (and c44) convention to use.
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    Default,
    serde::Serialize,
    serde::Deserialize,
    clap::ValueEnum,
)]
#[serde(rename_all = "lowercase")]
pub enum C45Convention {
    /// The integral over the whole crack: c45 = 0 (default).
    #[default]
    Full,
    /// The literature-table convention: one-sided c45, half of c44.
    Table,
}

impl C45Convention {
    /// The convention named `s` (`convention` in errors: the edge renames it).
    pub fn parse(s: &str) -> crate::Result<Self> {
        crate::names::parse("convention", s)
    }

    /// The convention's name, as [`clap::ValueEnum`] and serde spell it.
    pub fn name(self) -> &'static str {
        match self {
            C45Convention::Full => "full",
            C45Convention::Table => "table",
        }
    }
}

/// Dimensionless local compliances in the normalisation of the published
/// tables: `E R^3 c / (1 - nu^2)` for c44, c45, c55; `E R c / (1 - nu^2)` for
/// c33; `E R c / (1 + nu)` for c22. They depend on the depth ratio alone.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct Dimensionless {
    pub c22: f64,
    pub c33: f64,
    pub c44: f64,
    pub c45: f64,
    pub c55: f64,
}

/// Local compliances in SI: c22, c33 in m/N; c44, c45, c55 in 1/(N m).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct LocalCompliance {
    pub c22: f64,
    pub c33: f64,
    pub c44: f64,
    pub c45: f64,
    pub c55: f64,
}

/// Half the crack's width along its edge, b = sqrt(a (2R - a)), in radii,
/// for the depth ratio a/D.
pub fn half_width(depth_ratio: f64) -> f64 {
    let a = 2.0 * depth_ratio.max(0.0);
    (a * (2.0 - a)).max(0.0).sqrt()
}

/// The mode-I stress intensity factors per unit section moment at the tip
/// of the strip at `x` (in radii) of a crack of depth ratio a/D, up to the
/// common factor `4 sqrt(pi alpha) / (pi R^4)`: `(w F2(s), x F1(s))`, the
/// parts that M_X and M_Y multiply, so that the strip's K_I has the sign of
/// `M_X w F2 - M_Y x F1` (crack mouth on +Y, see
/// [`Dimensionless::open_over`]). The breathing crack's closure line lies
/// where this changes sign ([`crate::crack::breathing`]).
pub fn tip_factors(depth_ratio: f64, x: f64) -> (f64, f64) {
    let a = 2.0 * depth_ratio;
    let w = (1.0 - x * x).max(0.0).sqrt();
    let h = 2.0 * w;
    let alpha = (w - (1.0 - a)).max(0.0);
    let s = if h > 0.0 { (alpha / h).min(S_CAP) } else { 0.0 };
    let (f1, f2, _, _) = geometry(s);
    (w * f2, x * f1)
}

/// Tada's geometry functions at s = alpha/h: (F1, F2, F_II, F_III).
#[inline]
fn geometry(s: f64) -> (f64, f64, f64, f64) {
    let t = 0.5 * PI * s;
    let (sin_t, cos_t) = t.sin_cos();
    // tan(t)/t -> 1 as s -> 0; the series avoids 0/0 at the quadrature's
    // smallest nodes only in the limit, so guard the exact zero.
    let r = if t > 1e-8 { sin_t / (cos_t * t) } else { 1.0 };
    let sr = r.sqrt();
    let one_minus = 1.0 - sin_t;
    let f1 = sr * (0.752 + 2.02 * s + 0.37 * one_minus.powi(3)) / cos_t;
    let f2 = sr * (0.923 + 0.199 * one_minus.powi(4)) / cos_t;
    let f_ii = (1.122 - 0.561 * s + 0.085 * s * s + 0.18 * s * s * s) / (1.0 - s).sqrt();
    (f1, f2, f_ii, sr)
}

/// Inner integrals over the local depth, in units of s: the integral from 0
/// to `s_top` of s F^2 ds for F1, F2, F_II, F_III, and of s F1 F2 ds.
#[inline]
fn inner(s_top: f64) -> [f64; 5] {
    let mut acc = [0.0; 5];
    if s_top <= 0.0 {
        return acc;
    }
    let rule = gl16();
    let half = 0.5 * s_top;
    for (x, w) in rule.nodes.iter().zip(&rule.weights) {
        let s = half * (1.0 + x);
        let (f1, f2, f_ii, f_iii) = geometry(s);
        let ws = w * s;
        acc[0] += ws * f1 * f1;
        acc[1] += ws * f2 * f2;
        acc[2] += ws * f_ii * f_ii;
        acc[3] += ws * f_iii * f_iii;
        acc[4] += ws * f1 * f2;
    }
    for v in &mut acc {
        *v *= half;
    }
    acc
}

/// The outer strip integrals of a crack of depth `a` (in radii) over the
/// pieces `(lo, hi)` of x, each by one fixed Gauss-Legendre rule (the
/// pieces must be where the integrands are smooth): x^2 h^2 Phi1,
/// w^2 h^2 Phi2, h^2 PhiII, h^2 PhiIII and x w h^2 Phi12.
fn strip_sums(a: f64, pieces: impl IntoIterator<Item = (f64, f64)>) -> [f64; 5] {
    let rule = gl24();
    let mut acc = [0.0; 5];
    for (lo, hi) in pieces {
        if hi <= lo {
            continue;
        }
        let half = 0.5 * (hi - lo);
        let mid = 0.5 * (hi + lo);
        for (xn, wn) in rule.nodes.iter().zip(&rule.weights) {
            let x = mid + half * xn;
            let w = (1.0 - x * x).max(0.0).sqrt();
            let h = 2.0 * w;
            let alpha = w - (1.0 - a);
            if alpha <= 0.0 || h <= 0.0 {
                continue;
            }
            let phi = inner((alpha / h).min(S_CAP));
            let wh = wn * half * h * h;
            acc[0] += wh * x * x * phi[0];
            acc[1] += wh * w * w * phi[1];
            acc[2] += wh * phi[2];
            acc[3] += wh * phi[3];
            acc[4] += wh * x * w * phi[4];
        }
    }
    acc
}

impl Dimensionless {
    /// The dimensionless compliances at depth ratio `a/D` (0 to 0.6).
    pub fn at(depth_ratio: f64, convention: C45Convention) -> Self {
        if depth_ratio <= 0.0 {
            return Dimensionless::default();
        }
        // Work with R = 1: a is the depth in radii.
        let a = 2.0 * depth_ratio;
        let b = (a * (2.0 - a)).sqrt();
        // For a > 1 the cap is reached at x_k; split there so that each piece
        // is smooth and the fixed rule stays accurate.
        let mut pieces = [(0.0, b), (b, b)];
        if a > 1.0 {
            let w_k = (a - 1.0) / (2.0 * S_CAP - 1.0);
            if w_k < 1.0 {
                let x_k = (1.0 - w_k * w_k).sqrt().min(b);
                pieces = [(0.0, x_k), (x_k, b)];
            }
        }
        // sums of the outer integrands over x in [0, b]:
        // c44: x^2 h^2 Phi1, c55: (1 - x^2) h^2 Phi2, c33: h^2 PhiII,
        // c22: h^2 PhiIII, c45 (table): |x| w h^2 Phi12
        let acc = strip_sums(a, pieces);
        // The integrals over [-b, b] are twice those over [0, b] (even
        // integrands); the prefactors follow from K = sigma sqrt(pi alpha) F
        // with sigma = 4 M y / (pi R^4) for moments, V / (pi R^2) for shear,
        // and c = 2/E' times the integral of (K/P)^2.
        let moment = 2.0 * 32.0 / PI;
        let shear = 2.0 * 2.0 / PI;
        let full = Dimensionless {
            c22: shear * acc[3],
            c33: shear * acc[2],
            c44: moment * acc[0],
            c45: 0.0,
            c55: moment * acc[1],
        };
        match convention {
            C45Convention::Full => full,
            C45Convention::Table => Dimensionless {
                c44: 0.5 * full.c44,
                c45: moment * acc[4],
                ..full
            },
        }
    }

    /// The compliances of a partly closed crack whose strips at `x` in
    /// `[lo, hi]` (in radii, clamped to the crack's `[-b, b]`) are open and
    /// the others closed: the integrals of [`at`](Self::at) over the open
    /// strips alone. Over a part of the crack the M_X-M_Y cross term no
    /// longer cancels: with the crack's mouth on the +Y side (the side a
    /// positive section moment M_X puts in tension, docs/design.md,
    /// convention 17), M_X stresses a strip's tip by `4 M_X w / (pi R^4)` and
    /// M_Y by `-4 M_Y x / (pi R^4)`, so the cross term's integrand is
    /// `-x w h^2 Phi12`, odd in x. Over the whole crack this is `at` with
    /// `C45Convention::Full` (to rounding; the pieces are the same rule's,
    /// mirrored).
    pub fn open_over(depth_ratio: f64, lo: f64, hi: f64) -> Self {
        if depth_ratio <= 0.0 {
            return Dimensionless::default();
        }
        let a = 2.0 * depth_ratio;
        let b = half_width(depth_ratio);
        let (lo, hi) = (lo.max(-b), hi.min(b));
        if hi <= lo {
            return Dimensionless::default();
        }
        // The same pieces as `at`, mirrored: each smooth, so one fixed rule
        // per piece stays accurate; the open range cuts them.
        let mut cuts = [-b, -b, 0.0, b, b];
        if a > 1.0 {
            let w_k = (a - 1.0) / (2.0 * S_CAP - 1.0);
            if w_k < 1.0 {
                let x_k = (1.0 - w_k * w_k).sqrt().min(b);
                cuts = [-b, -x_k, 0.0, x_k, b];
            }
        }
        let acc = strip_sums(
            a,
            cuts.windows(2)
                .map(|pair| (pair[0].max(lo), pair[1].min(hi))),
        );
        // `at`'s prefactors without its doubling (these integrals already
        // run over the open strips on both sides of the middle).
        let moment = 32.0 / PI;
        let shear = 2.0 / PI;
        Dimensionless {
            c22: shear * acc[3],
            c33: shear * acc[2],
            c44: moment * acc[0],
            c45: -moment * acc[4],
            c55: moment * acc[1],
        }
    }

    /// The SI compliances for a shaft of radius `radius` [m], Young's modulus
    /// `e` [Pa] and Poisson's ratio `nu`.
    pub fn to_si(&self, radius: f64, e: f64, nu: f64) -> LocalCompliance {
        let bend = (1.0 - nu * nu) / (e * radius.powi(3));
        LocalCompliance {
            c22: self.c22 * (1.0 + nu) / (e * radius),
            c33: self.c33 * (1.0 - nu * nu) / (e * radius),
            c44: self.c44 * bend,
            c45: self.c45 * bend,
            c55: self.c55 * bend,
        }
    }
}

impl LocalCompliance {
    /// Whether the bending block [[c44, c45], [c45, c55]] is positive
    /// semi-definite (it is not for the table convention beyond ~30 % depth).
    pub fn bending_block_is_definite(&self) -> bool {
        self.c44 >= 0.0 && self.c55 >= 0.0 && self.c44 * self.c55 >= self.c45 * self.c45
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn geometry_functions_start_at_tada_values() {
        let (f1, f2, f_ii, f_iii) = geometry(0.0);
        assert!((f1 - (0.752 + 0.37)).abs() < 1e-12);
        assert!((f2 - (0.923 + 0.199)).abs() < 1e-12);
        assert!((f_ii - 1.122).abs() < 1e-12);
        assert!((f_iii - 1.0).abs() < 1e-12);
    }

    #[test]
    fn zero_depth_has_zero_compliance() {
        assert_eq!(
            Dimensionless::at(0.0, C45Convention::Full),
            Dimensionless::default()
        );
    }
}
