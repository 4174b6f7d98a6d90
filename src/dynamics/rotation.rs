//! The sine and cosine of a shaft angle that advances by small steps, by
//! rotation instead of by `sin_cos` at every sample (a tenth of a run-up's
//! CPU time went to libm's `sincos`).
//!
//! Each step rotates the previous `(cos, sin)` by the step's angle, whose
//! sine and cosine come from their Taylor series: the steps are small (a
//! sample at 10 kHz of a shaft at 60 Hz turns it 0.038 rad), and the series
//! below is exact to rounding up to [`MAX_STEP_RAD`]. The step is the
//! difference of two consecutive angles of the caller, which is exact in
//! floating point (Sterbenz: the two are within a factor of two), so the
//! steps add up to the caller's angle with no drift of their own; what
//! accumulates is the rounding of the rotations, about 1e-16 a step. Every
//! [`ANCHOR_STEPS`] steps, and whenever a step is out of the series' range,
//! the pair is taken afresh from `sin_cos`, which bounds the difference from
//! `angle.sin_cos()` to about 1e-14 and makes each value depend only on the
//! angles since the last anchor, not on the run's history.

/// Steps between two exact evaluations.
pub const ANCHOR_STEPS: u32 = 64;
/// Largest step [rad] the series takes: its first omitted terms,
/// `x^13 / 13!` and `x^14 / 14!`, are then below 3e-18 (a step of 0.25 rad
/// is a shaft at 400 Hz sampled at 10 kHz; beyond it every sample is
/// anchored).
pub const MAX_STEP_RAD: f64 = 0.25;

/// `(cos, sin)` of an angle fed in small steps.
#[derive(Debug, Clone, Copy)]
pub struct Rotation {
    angle: f64,
    cos: f64,
    sin: f64,
    steps: u32,
}

impl Rotation {
    /// Starts at `angle` [rad].
    pub fn new(angle: f64) -> Rotation {
        let (sin, cos) = angle.sin_cos();
        Rotation {
            angle,
            cos,
            sin,
            steps: 0,
        }
    }

    /// Moves to `angle` [rad] and returns its `(sin, cos)`, as
    /// `angle.sin_cos()` does (to about 1e-14).
    #[inline]
    pub fn to(&mut self, angle: f64) -> (f64, f64) {
        let step = angle - self.angle;
        self.steps += 1;
        // False for a NaN step too, which then takes the angle afresh.
        let in_range = step.abs() <= MAX_STEP_RAD;
        if self.steps >= ANCHOR_STEPS || !in_range {
            *self = Rotation::new(angle);
        } else {
            let (s, c) = small_sin_cos(step);
            let cos = self.cos * c - self.sin * s;
            let sin = self.sin * c + self.cos * s;
            self.cos = cos;
            self.sin = sin;
            self.angle = angle;
        }
        (self.sin, self.cos)
    }
}

/// Taylor coefficients of `sin x / x` and `cos x` in powers of `x^2`.
const SIN: [f64; 6] = [
    1.0,
    -1.0 / 6.0,
    1.0 / 120.0,
    -1.0 / 5040.0,
    1.0 / 362_880.0,
    -1.0 / 39_916_800.0,
];
const COS: [f64; 7] = [
    1.0,
    -1.0 / 2.0,
    1.0 / 24.0,
    -1.0 / 720.0,
    1.0 / 40_320.0,
    -1.0 / 3_628_800.0,
    1.0 / 479_001_600.0,
];

/// `(sin x, cos x)` for `|x| <= MAX_STEP_RAD` by Horner's rule, through
/// `x^11` and `x^12`.
#[inline]
fn small_sin_cos(x: f64) -> (f64, f64) {
    let x2 = x * x;
    let mut s = SIN[5];
    for c in SIN[..5].iter().rev() {
        s = s * x2 + c;
    }
    let mut c = COS[6];
    for k in COS[..6].iter().rev() {
        c = c * x2 + k;
    }
    (s * x, c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_series_is_sin_and_cos_to_rounding_over_its_range() {
        for i in -1000..=1000 {
            let x = MAX_STEP_RAD * f64::from(i) / 1000.0;
            let (s, c) = small_sin_cos(x);
            let (se, ce) = x.sin_cos();
            assert!((s - se).abs() <= 2.0 * f64::EPSILON, "sin {x}: {s} vs {se}");
            assert!((c - ce).abs() <= 2.0 * f64::EPSILON, "cos {x}: {c} vs {ce}");
        }
    }

    /// A run-up's angles (a quadratic, as the profile makes them) from rest
    /// to 200 Hz over 100 s at 10 kHz: every value against `sin_cos`.
    #[test]
    fn follows_a_run_up_to_within_1e_14() {
        let fs = 10_000.0;
        let theta = |k: u64| {
            let t = k as f64 / fs;
            std::f64::consts::TAU * t * (0.5 + 0.5 * 2.0 * t)
        };
        let mut r = Rotation::new(theta(0));
        let mut worst: f64 = 0.0;
        for k in 1..1_000_000u64 {
            let a = theta(k);
            let (s, c) = r.to(a);
            let (se, ce) = a.sin_cos();
            worst = worst.max((s - se).abs()).max((c - ce).abs());
        }
        // 64 rotations of ~1e-16 each; the bound leaves a factor 10.
        assert!(worst < 1e-14, "worst difference {worst:e}");
        assert!(worst > 0.0, "the recurrence was not used");
    }

    #[test]
    fn a_jump_or_a_nan_takes_the_angle_afresh() {
        let mut r = Rotation::new(0.0);
        assert_eq!(r.to(3.0), 3.0f64.sin_cos());
        let (s, c) = r.to(f64::NAN);
        assert!(s.is_nan() && c.is_nan());
        assert_eq!(r.to(1.0), 1.0f64.sin_cos());
    }
}
