//! A breathing fatigue crack: one whose faces close under compression, so
//! that the shaft's stiffness changes within a revolution (docs/design.md,
//! convention 17). `gaping` is the paper's model, always open, and lives in
//! the rotor's stiffness alone. The two breathing models keep that rotor,
//! whose stiffness is the open crack's `K_open`, and add the load
//! `(K_open - K(t)) q` at the CoM ([`crate::dynamics::loads`]), so that the
//! total restoring load is `K(t) q`:
//!
//! - `cosine` (after Mayes & Davies): the crack's added compliance scales
//!   with a function of the shaft angle alone, `f(psi) = (1 + cos psi) / 2`,
//!   psi the angle between the crack's mouth and the tension side of
//!   gravity's bending, stretched so that the crack is fully open over
//!   `breathing_open_deg` of psi; `K(t) = (C_closed + f (C_open - C_closed))^-1`,
//!   exact through a generalised eigen-decomposition done once.
//! - `response` (the crack-closure line of Jun et al. and Darpe, Gupta &
//!   Chawla): the strips of the crack whose mode-I stress intensity factor
//!   under the crack section's actual bending moment is positive are open,
//!   the rest closed; the closure line between them is perpendicular to the
//!   crack's edge ([`tip_factors`]). The moment is the shaft's own
//!   load at the CoM, elastic and internal damping, `K(t) q + D q'`,
//!   carried to the crack section (exact for the massless shaft of Eq. (2)),
//!   found by fixed-point passes from `K_open q` until it settles. The stiffness of every closure
//!   state is tabulated once per rotor over the moment's direction, so the
//!   hot path is a table lookup.
//!
//! A machined notch is a slot whose faces never touch, and the uncracked
//! shaft has nothing to close: both admit only `gaping`.

use std::f64::consts::PI;

use nalgebra::{Matrix4, Vector4};
use serde::Serialize;

use super::lefm::{Dimensionless, half_width, tip_factors};
use super::{C45Convention, Crack, CrackModel, CrackSection, com_compliance};
use crate::dynamics::Rotor;
use crate::dynamics::integrate::{Kinematics, StateVector};
use crate::dynamics::loads::Load;
use crate::dynamics::substep::fastest_rotating_mode;
use crate::error::{Error, Result, check_range};
use crate::rig::Rig;

/// How the crack's faces behave.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Breathing {
    /// Always open (the paper's model).
    #[default]
    Gaping,
    /// Opens and closes with the shaft angle; fully open over `open_rad` of
    /// the angle between the crack's mouth and gravity's tension side.
    Cosine { open_rad: f64 },
    /// Opens and closes with the crack section's own bending moment.
    Response,
}

/// The breathing models by name, without their parameters: the one table
/// of the names a scenario's `crack.breathing` takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum BreathingModel {
    Gaping,
    Cosine,
    Response,
}

impl Breathing {
    /// The model named `name` (`breathing` in errors); `open_deg` is the
    /// cosine model's fully open range (0, pure Mayes-Davies, when not
    /// given; `open_deg` in errors). The edge renames both.
    pub fn parse(name: &str, open_deg: Option<f64>) -> Result<Self> {
        Self::new(crate::names::parse("breathing", name)?, open_deg)
    }

    /// The breathing of `model`, with the cosine model's `open_deg`.
    pub fn new(model: BreathingModel, open_deg: Option<f64>) -> Result<Self> {
        match model {
            BreathingModel::Gaping => Ok(Breathing::Gaping),
            BreathingModel::Response => Ok(Breathing::Response),
            BreathingModel::Cosine => {
                let deg = check_range(
                    "open_deg",
                    open_deg.unwrap_or(0.0),
                    0.0,
                    360.0,
                    "deg of shaft angle (0: pure Mayes-Davies, 360: always open)",
                )?;
                // As the scenario's degrees convert (`units::DEG`), so that
                // the effective scenario reads back bit for bit.
                Ok(Breathing::Cosine {
                    open_rad: deg * (PI / 180.0),
                })
            }
        }
    }

    /// The model without its parameters.
    pub fn model(self) -> BreathingModel {
        match self {
            Breathing::Gaping => BreathingModel::Gaping,
            Breathing::Cosine { .. } => BreathingModel::Cosine,
            Breathing::Response => BreathingModel::Response,
        }
    }

    /// The model's name, as [`Breathing::parse`] reads it.
    pub fn name(self) -> String {
        crate::names::name(&self.model())
    }

    pub fn is_gaping(&self) -> bool {
        *self == Breathing::Gaping
    }

    /// Whether `crack` can breathe this way; the reason when it cannot.
    pub fn check(self, crack: &Crack) -> Result<Self> {
        if self.is_gaping() {
            return Ok(self);
        }
        let why = match (crack.model, crack.convention, self) {
            (CrackModel::None, _, _) => {
                "must be \"gaping\" for crack.model = \"none\": an uncracked shaft has no crack to close"
            }
            (CrackModel::Notch, _, _) => {
                "must be \"gaping\" for crack.model = \"notch\": a machined notch is a slot \
                 (rig.notch_width_mm wide) whose faces never touch, so it does not close"
            }
            (CrackModel::Gfc, C45Convention::Table, Breathing::Response) => {
                "needs crack.c45 = \"full\": the table convention is not an integral over the crack, \
                 so a closure line cannot cut it"
            }
            _ => return Ok(self),
        };
        Err(Error::range("breathing", self.name(), why))
    }
}

/// The truth metadata of a breathing crack: nothing for a gaping one (whose
/// recordings stay as they were), else `crack.breathing` and its parameter.
pub fn truth_entries(crack: &Crack) -> Vec<(String, String)> {
    let mut out = Vec::new();
    if crack.breathing.is_gaping() {
        return out;
    }
    out.push((
        "crack.breathing".to_string(),
        crack.breathing.name().to_string(),
    ));
    if let Breathing::Cosine { open_rad } = crack.breathing {
        out.push((
            "crack.breathing_open_deg".to_string(),
            crate::rig::round_edge(open_rad.to_degrees()).to_string(),
        ));
    }
    out
}

/// The breathing crack for truth.json, `None` for a gaping one.
pub fn truth_json(crack: &Crack) -> Option<serde_json::Value> {
    match crack.breathing {
        Breathing::Gaping => None,
        Breathing::Cosine { open_rad } => Some(serde_json::json!({
            "breathing": "cosine",
            "breathing_open_deg": crate::rig::round_edge(open_rad.to_degrees()),
        })),
        Breathing::Response => Some(serde_json::json!({ "breathing": "response" })),
    }
}

/// The cosine model's openness at shaft angle `angle` [rad]: 1 while the
/// angle psi between the crack's mouth (+Y) and the tension side of
/// gravity's bending (opposite to gravity, `(-cos theta, sin theta)` in the
/// rotating frame, docs/design.md, convention 1) is within half the open
/// range of 0, then `(1 + cos)/2` stretched over the rest, reaching 0 with
/// the mouth on the compressed side. With no open range this is Mayes and
/// Davies' `(1 + cos psi) / 2`, with `cos psi = sin theta`.
#[inline]
pub fn cosine_openness(open_rad: f64, angle: f64) -> f64 {
    let half = 0.5 * open_rad;
    if half >= PI {
        return 1.0;
    }
    let psi = ((angle - 0.5 * PI) + PI).rem_euclid(2.0 * PI) - PI;
    let off = psi.abs() - half;
    if off <= 0.0 {
        1.0
    } else {
        0.5 * (1.0 + (PI * off / (PI - half)).cos())
    }
}

/// Points of the response model's table over the moment's direction.
pub const TABLE_POINTS: usize = 1024;

/// Most fixed-point passes from `K_open q` to the moment of `K(t) q`.
pub const MAX_MOMENT_PASSES: usize = 8;

/// A pass that moves the moment by less than this share of a table step
/// ends the passes: the error left is about the crack's share of the
/// stiffness times that (three passes for a crack 30 % deep).
pub const SETTLED_STEP: f64 = 0.05;

/// The open strips `[lo, hi]` (in radii) of a crack of depth ratio a/D
/// under a section moment in the direction `phi`, `(M_X, M_Y) = |M| (sin
/// phi, cos phi)`: where `M_X w F2 - M_Y x F1 > 0` ([`tip_factors`]), which
/// holds on one side of a single closure point (the ratio `x F1 / (w F2)`
/// rises monotonically along the edge). An empty range has `hi <= lo`.
pub fn open_strips(depth_ratio: f64, phi: f64) -> (f64, f64) {
    let b = half_width(depth_ratio);
    let (s, c) = phi.sin_cos();
    let g = |x: f64| {
        let (p, r) = tip_factors(depth_ratio, x);
        s * p - c * r
    };
    let (open_lo, open_hi) = (g(-b) > 0.0, g(b) > 0.0);
    match (open_lo, open_hi) {
        (true, true) => (-b, b),
        (false, false) => (0.0, 0.0),
        _ => {
            let (mut lo, mut hi) = (-b, b);
            for _ in 0..80 {
                let mid = 0.5 * (lo + hi);
                if (g(mid) > 0.0) == open_lo {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            let x_c = 0.5 * (lo + hi);
            if open_lo { (-b, x_c) } else { (x_c, b) }
        }
    }
}

/// Stiffness at the CoM with the crack's local compliance `d` at `location`.
fn stiffness_with(rig: &Rig, d: &Dimensionless, location: f64) -> Result<Matrix4<f64>> {
    let section = CrackSection::Gfc(d.to_si(rig.radius(), rig.youngs_modulus, rig.poisson_ratio));
    com_compliance(rig, &section, location)
        .try_inverse()
        .ok_or_else(|| Error::Model("a partly closed crack's compliance is singular".into()))
}

/// The share of the crack's gaping bending compliance (c44 + c55) that an
/// open part `d` has: 1 open, 0 closed.
fn open_share(d: &Dimensionless, full: &Dimensionless) -> f64 {
    (d.c44 + d.c55) / (full.c44 + full.c55)
}

/// The cosine model on one rotor.
#[derive(Debug, Clone)]
pub struct CosineCrack {
    open_rad: f64,
    /// Columns w_i with `K(f) = sum_i w_i w_i^T / (1 + f lambda_i)`.
    w: Matrix4<f64>,
    /// `1 / (1 + lambda_i) - 1 / (1 + f lambda_i)` at the shaft angles
    /// `2 pi j / ANGLE_POINTS`, f the openness there, one beyond the last:
    /// the hot path's weights, with no division or trigonometry.
    weights: Vec<Vector4<f64>>,
}

/// Points of the cosine model's table over a revolution (a power of two);
/// linear interpolation between them is off by at most h^2 / 8 of the
/// openness's curvature (at most 1/2 per rad^2 for no open range), 1.5e-7.
pub const ANGLE_POINTS: usize = 4096;

impl CosineCrack {
    /// With `C_closed = L L^T` and `L^-1 (C_open - C_closed) L^-T = U Lambda
    /// U^T`, `C(f) = L U (I + f Lambda) U^T L^T`, so `K(f) = W (I + f
    /// Lambda)^-1 W^T` with `W = L^-T U`: exact at every f, with no inverse
    /// in the hot path. `C(f)` is a convex combination of two positive
    /// definite compliances for f in [0, 1], so `1 + f lambda_i > 0`.
    fn new(rotor: &Rotor, open_rad: f64) -> Result<Self> {
        let closed = com_compliance(&rotor.rig, &CrackSection::None, 0.0);
        let chol = closed.cholesky().ok_or_else(|| {
            Error::Model("the uncracked compliance is not positive definite".into())
        })?;
        let l_inv = chol
            .l()
            .try_inverse()
            .ok_or_else(|| Error::Model("the uncracked compliance is singular".into()))?;
        let s = l_inv * (rotor.compliance - closed) * l_inv.transpose();
        let eig = nalgebra::SymmetricEigen::new(0.5 * (s + s.transpose()));
        let lambda = eig.eigenvalues;
        let open_weight = lambda.map(|l| 1.0 / (1.0 + l));
        let weight = |f: f64| {
            if f >= 1.0 {
                Vector4::zeros()
            } else {
                Vector4::from_fn(|i, _| open_weight[i] - 1.0 / (1.0 + f * lambda[i]))
            }
        };
        let weights = (0..=ANGLE_POINTS)
            .map(|j| {
                let angle = 2.0 * PI * j as f64 / ANGLE_POINTS as f64;
                weight(cosine_openness(open_rad, angle))
            })
            .collect();
        Ok(CosineCrack {
            open_rad,
            w: l_inv.transpose() * eig.eigenvectors,
            weights,
        })
    }

    /// `(K_open - K(t)) q` at shaft angle `angle`, from the table.
    #[inline]
    fn force_at_angle(&self, angle: f64, q: &Vector4<f64>) -> Vector4<f64> {
        let u = angle * (ANGLE_POINTS as f64 / (2.0 * PI));
        let k = u.floor();
        let t = u - k;
        // The table repeats every revolution; ANGLE_POINTS is a power of two.
        let i = (k as i64 & (ANGLE_POINTS as i64 - 1)) as usize;
        let c = self.weights[i] * (1.0 - t) + self.weights[i + 1] * t;
        self.w * c.component_mul(&(self.w.transpose() * q))
    }
}

/// The response model on one rotor.
#[derive(Debug, Clone)]
pub struct ResponseCrack {
    /// `K_open - K` at the table's moment directions, one beyond the last
    /// to close the circle.
    delta: Vec<Matrix4<f64>>,
    /// The rows of `S K` at the same directions, S carrying a load at the
    /// CoM to the crack section's (M_X, M_Y): what the fixed-point passes
    /// need of `K(t) q`, at a quarter of the cost.
    moment: Vec<nalgebra::Matrix2x4<f64>>,
    /// S K_open: the section moment of the open crack's elastic load.
    moment_open: nalgebra::Matrix2x4<f64>,
    /// S (beta K0 / 2): the section moment of the shaft's internal
    /// damping load `D q' = (beta K0 / 2) q' / n`.
    damping_moment: nalgebra::Matrix2x4<f64>,
    /// The open share at the same directions.
    open: Vec<f64>,
}

/// A monotone stand-in for the angle of the moment (M_X, M_Y) =
/// |M| (sin phi, cos phi), in [0, 4), without trigonometry: the "diamond
/// angle", one unit per quadrant, 0 along +M_Y and 1 along +M_X.
#[inline]
fn diamond(mx: f64, my: f64) -> f64 {
    let sum = mx.abs() + my.abs();
    if sum == 0.0 {
        return 0.0;
    }
    match (mx >= 0.0, my >= 0.0) {
        (true, true) => mx / sum,
        (true, false) => 1.0 - my / sum,
        (false, false) => 2.0 - mx / sum,
        (false, true) => 3.0 + my / sum,
    }
}

/// The moment direction (M_X, M_Y) of diamond angle `d`, as (sin, cos).
fn undiamond(d: f64) -> (f64, f64) {
    let k = d.floor();
    let t = d - k;
    let (mx, my) = match k as i64 {
        0 => (t, 1.0 - t),
        1 => (1.0 - t, -t),
        2 => (-t, t - 1.0),
        _ => (t - 1.0, t),
    };
    let n = mx.hypot(my);
    (mx / n, my / n)
}

impl ResponseCrack {
    fn new(rotor: &Rotor) -> Result<Self> {
        let rig = &rotor.rig;
        let (depth, location) = (rotor.crack.depth_ratio, rotor.crack.location);
        let b = half_width(depth);
        let full = Dimensionless::open_over(depth, -b, b);
        // Relative to the same integration fully open, so that an open
        // crack adds exactly nothing.
        let k_all = stiffness_with(rig, &full, location)?;
        let lever = rig.shaft_length - location + rig.com_offset;
        #[rustfmt::skip]
        let to_section = nalgebra::Matrix2x4::new(
            0.0, -lever, 1.0, 0.0,
            lever, 0.0, 0.0, 1.0,
        );
        let k_open = rotor.stiffness;
        let n = TABLE_POINTS + 1;
        let (mut delta, mut moment, mut open) = (
            Vec::with_capacity(n),
            Vec::with_capacity(n),
            Vec::with_capacity(n),
        );
        for j in 0..TABLE_POINTS {
            let (s, c) = undiamond(4.0 * j as f64 / TABLE_POINTS as f64);
            let (lo, hi) = open_strips(depth, s.atan2(c));
            let d = Dimensionless::open_over(depth, lo, hi);
            let dk = k_all - stiffness_with(rig, &d, location)?;
            delta.push(dk);
            moment.push(to_section * (k_open - dk));
            open.push(open_share(&d, &full));
        }
        delta.push(delta[0]);
        moment.push(moment[0]);
        open.push(open[0]);
        Ok(ResponseCrack {
            delta,
            moment,
            moment_open: to_section * k_open,
            damping_moment: to_section * rotor.damping_times_speed(),
            open,
        })
    }

    /// Table position of a moment: index and weight of the next point.
    #[inline]
    fn position(mx: f64, my: f64) -> (usize, f64) {
        let u = diamond(mx, my) * (TABLE_POINTS as f64 / 4.0);
        let i = (u as usize).min(TABLE_POINTS - 1);
        (i, u - i as f64)
    }

    /// The table position of the section moment of the shaft's internal
    /// load `K(t) q + D q'`, `K(t)` the stiffness of the closure state that
    /// moment makes: a fixed point, reached by passes from the open
    /// crack's `K_open q` (each pass shrinks the error by about the crack's
    /// share of the stiffness). The damping load is the shaft's too (its
    /// material's), so it stresses the crack's faces with the elastic one;
    /// without it the moment would lag the weight by beta / 2 at any speed.
    #[inline]
    fn settled(&self, speed: f64, y: &StateVector) -> (usize, f64) {
        let q = y.fixed_rows::<4>(0).into_owned();
        let qd = y.fixed_rows::<4>(4).into_owned();
        let md = self.damping_moment * qd * (1.0 / speed);
        let m = self.moment_open * q + md;
        let (mut i, mut t) = Self::position(m[0], m[1]);
        let mut u = i as f64 + t;
        for _ in 1..MAX_MOMENT_PASSES {
            let a = self.moment[i] * (1.0 - t) + self.moment[i + 1] * t;
            let m = a * q + md;
            (i, t) = Self::position(m[0], m[1]);
            let v = i as f64 + t;
            let moved = (v - u).abs();
            u = v;
            if moved.min(TABLE_POINTS as f64 - moved) < SETTLED_STEP {
                break;
            }
        }
        (i, t)
    }

    #[inline]
    fn force(&self, speed: f64, y: &StateVector) -> Vector4<f64> {
        let (i, t) = self.settled(speed, y);
        (self.delta[i] * (1.0 - t) + self.delta[i + 1] * t) * y.fixed_rows::<4>(0)
    }

    fn open_fraction(&self, speed: f64, y: &StateVector) -> f64 {
        let (i, t) = self.settled(speed, y);
        self.open[i] * (1.0 - t) + self.open[i + 1] * t
    }
}

/// A breathing crack as a load on its rotor.
#[derive(Debug, Clone)]
pub enum BreathingCrack {
    Cosine(CosineCrack),
    Response(ResponseCrack),
}

/// What a breathing crack puts on the sub-stepper: its load and the
/// stiffest motion it allows (the closed rotor's).
#[derive(Debug, Clone)]
pub struct BreathingLoad {
    pub crack: BreathingCrack,
    stiffest_rad_s: f64,
}

impl BreathingLoad {
    /// The load of `rotor`'s crack through speeds up to `top_speed_hz`;
    /// `None` for a gaping crack.
    pub fn new(rotor: &Rotor, top_speed_hz: f64) -> Result<Option<Self>> {
        let crack = match rotor.crack.breathing.check(&rotor.crack)? {
            Breathing::Gaping => return Ok(None),
            Breathing::Cosine { open_rad } => {
                BreathingCrack::Cosine(CosineCrack::new(rotor, open_rad)?)
            }
            Breathing::Response => BreathingCrack::Response(ResponseCrack::new(rotor)?),
        };
        // A closed crack leaves the uncracked shaft, whose modes are the
        // fastest the rotor can have.
        let closed = Rotor::undamaged(&rotor.rig)?;
        let stiffest_rad_s = fastest_rotating_mode(&closed, top_speed_hz)
            .max(fastest_rotating_mode(rotor, top_speed_hz));
        Ok(Some(BreathingLoad {
            crack,
            stiffest_rad_s,
        }))
    }

    /// The crack's open share of its gaping bending compliance at this
    /// state: 1 fully open, 0 closed.
    pub fn open_fraction(&self, kin: &Kinematics, y: &StateVector) -> f64 {
        match &self.crack {
            BreathingCrack::Cosine(c) => cosine_openness(c.open_rad, kin.angle),
            BreathingCrack::Response(r) => r.open_fraction(kin.speed, y),
        }
    }
}

impl Load for BreathingLoad {
    fn share(&self, kin: &Kinematics, y: &StateVector) -> Option<f64> {
        Some(self.open_fraction(kin, y))
    }

    fn name(&self) -> &'static str {
        "breathing"
    }

    #[inline]
    fn force(&self, kin: &Kinematics, y: &StateVector) -> Vector4<f64> {
        match &self.crack {
            BreathingCrack::Cosine(c) => {
                c.force_at_angle(kin.angle, &y.fixed_rows::<4>(0).into_owned())
            }
            BreathingCrack::Response(r) => r.force(kin.speed, y),
        }
    }

    fn stiffest_rad_s(&self) -> f64 {
        self.stiffest_rad_s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rotor(breathing: Breathing) -> Rotor {
        let rig = Rig::paper();
        let crack = Crack::new(CrackModel::Gfc, 30.0, 20.0, C45Convention::Full, &rig)
            .unwrap()
            .with_breathing(breathing)
            .unwrap();
        Rotor::new(&rig, &crack).unwrap()
    }

    #[test]
    fn cosine_openness_is_mayes_davies_and_stretches_with_the_open_range() {
        for k in 0..=72 {
            let theta = 2.0 * PI * k as f64 / 72.0;
            let md = 0.5 * (1.0 + theta.sin());
            assert!((cosine_openness(0.0, theta) - md).abs() < 1e-12);
            assert_eq!(cosine_openness(2.0 * PI, theta), 1.0);
        }
        // 90 deg open: fully open from theta = 45 to 135 deg, closed at 270.
        let o = 90f64.to_radians();
        assert_eq!(cosine_openness(o, 50f64.to_radians()), 1.0);
        assert_eq!(cosine_openness(o, 130f64.to_radians()), 1.0);
        assert!(cosine_openness(o, 270f64.to_radians()).abs() < 1e-15);
        // Halfway between the open edge (45 deg from the mouth) and the
        // closed point (180 deg): half open.
        let mid = (90.0f64 - 45.0 - 67.5).to_radians();
        assert!((cosine_openness(o, mid) - 0.5).abs() < 1e-12);
    }

    /// The tabulated, eigen-decomposed stiffness against the inverse of
    /// the interpolated compliance, at angles all around the turn (and far
    /// from the first, as late in a run).
    #[test]
    fn the_cosine_stiffness_is_the_inverse_of_the_interpolated_compliance() {
        for open_deg in [0.0f64, 47.0, 200.0] {
            let r = rotor(Breathing::Cosine {
                open_rad: open_deg.to_radians(),
            });
            let BreathingCrack::Cosine(c) = BreathingLoad::new(&r, 60.0).unwrap().unwrap().crack
            else {
                panic!()
            };
            let closed = com_compliance(&r.rig, &CrackSection::None, 0.0);
            let q = Vector4::new(1e-5, -3e-5, 2e-4, 7e-4);
            let scale = (r.stiffness * q).norm();
            for k in -500..500 {
                let angle = 0.01234 * k as f64 + 1e3;
                let f = cosine_openness(c.open_rad, angle);
                let k_f = (closed + (r.compliance - closed) * f)
                    .try_inverse()
                    .unwrap();
                let want = (r.stiffness - k_f) * q;
                let got = c.force_at_angle(angle, &q);
                assert!(
                    (got - want).norm() <= 1e-7 * scale,
                    "{open_deg} deg at {angle}: {got} vs {want}"
                );
            }
        }
    }

    #[test]
    fn the_closure_ratio_rises_along_the_edge_so_one_line_divides_the_crack() {
        for pct in [5.0, 20.0, 30.0, 45.0, 55.0, 60.0] {
            let d = pct / 100.0;
            let b = half_width(d);
            let mut last = f64::NEG_INFINITY;
            for k in 1..400 {
                let x = -b + 2.0 * b * k as f64 / 400.0;
                let (p, r) = tip_factors(d, x);
                let ratio = r / p;
                assert!(ratio > last, "{pct} %: x = {x}");
                last = ratio;
            }
        }
    }

    #[test]
    fn open_strips_follow_the_moment() {
        let d = 0.3;
        let b = half_width(d);
        // M_X > 0 alone opens everything, M_X < 0 closes everything, M_Y
        // alone opens the half at negative x for M_Y > 0.
        assert_eq!(open_strips(d, 0.5 * PI), (-b, b));
        let (lo, hi) = open_strips(d, -0.5 * PI);
        assert!(hi <= lo);
        let (lo, hi) = open_strips(d, 0.0);
        assert_eq!(lo, -b);
        assert!(hi.abs() < 1e-12);
        let (lo, hi) = open_strips(d, PI);
        assert!(lo.abs() < 1e-12 && hi == b);
    }

    #[test]
    fn the_diamond_angle_is_monotone_and_inverts() {
        let mut last = -1.0;
        for k in 0..400 {
            let phi = 2.0 * PI * k as f64 / 400.0;
            let d = diamond(phi.sin(), phi.cos());
            assert!(d > last && d < 4.0, "{phi}");
            let (s, c) = undiamond(d);
            assert!((s - phi.sin()).abs() < 1e-12 && (c - phi.cos()).abs() < 1e-12);
            last = d;
        }
    }

    #[test]
    fn the_passes_settle_the_moment_of_the_current_stiffness() {
        let rig = Rig::paper();
        for (pct, mm) in [(30.0, 20.0), (55.0, 6.35)] {
            let crack = Crack::new(CrackModel::Gfc, pct, mm, C45Convention::Full, &rig)
                .unwrap()
                .with_breathing(Breathing::Response)
                .unwrap();
            let r = Rotor::new(&rig, &crack).unwrap();
            let BreathingCrack::Response(c) = BreathingLoad::new(&r, 60.0).unwrap().unwrap().crack
            else {
                panic!()
            };
            let lever = r.rig.shaft_length - r.crack.location + r.rig.com_offset;
            let mut worst: f64 = 0.0;
            for k in 0..360 {
                let t = (k as f64).to_radians();
                // A sag-like deflection in every direction.
                let q = r.compliance * Vector4::new(t.cos(), -t.sin(), 0.0, 0.0);
                let mut y = StateVector::zeros();
                y.fixed_rows_mut::<4>(0).copy_from(&q);
                let (i, w) = c.settled(300.0, &y);
                let dk = c.delta[i] * (1.0 - w) + c.delta[i + 1] * w;
                let p = (r.stiffness - dk) * q;
                let (j, v) = ResponseCrack::position(p[2] - lever * p[1], p[3] + lever * p[0]);
                worst = worst.max((j as f64 + v - i as f64 - w).abs());
            }
            // In table steps (6e-3 rad): well below one.
            assert!(worst < 0.02, "{pct} %: {worst}");
        }
    }
}
