//! Steady-state forced response by harmonic balance: the static (0X) tilt
//! and the 2X tilt from gravity, and the 1X tilt from imbalance, in the
//! inertial frame (Eq. (23)).
//!
//! Gravity is fixed in the inertial frame (docs/design.md, convention 1): in the rotating
//! frame it is `m g (cos theta, -sin theta, 0, 0) = Re(m g (1, i, 0, 0) e^{i theta})`,
//! a single harmonic at the shaft speed. With `G = n G1`, `E = n^2 E1` and
//! `n D = beta K0 / 2` the rotating-frame amplitude is one complex 4x4 solve,
//! `Q = [K - n^2 (M + E1) + i n^2 G1 + i beta K0 / 2]^-1 m g (1, i, 0, 0)`.
//! Moving it to the inertial frame splits it into a constant (the 0X sag)
//! and a 2X whirl. The imbalance of Eq. (8) is constant in the rotating
//! frame (`(K - E) Q1 = m_e eps n^2 (cos phi, sin phi, 0, 0)`) and appears
//! in the inertial frame at 1X.
//!
//! Phasors follow the cosine convention `x(theta) = Re(A e^{i k theta})` with
//! theta = 0 when the rotating X axis is aligned with the inertial xi axis
//! (the keyphasor reference); gravity acts along +xi.

use nalgebra::{Complex, Matrix4, Vector4};
use serde::Serialize;

use super::{Rotor, hz_to_rad};
use crate::solve::maximize;

type C64 = Complex<f64>;

/// One harmonic of an inertial orbit: complex amplitudes of gamma_xi and
/// gamma_eta, `gamma(theta) = Re(A e^{i k theta})`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Harmonic {
    pub xi: C64,
    pub eta: C64,
}

impl Harmonic {
    /// Full-spectrum forward part: coefficient of e^{+ik theta} in
    /// gamma_xi + i gamma_eta.
    pub fn forward(&self) -> C64 {
        0.5 * (self.xi + C64::i() * self.eta)
    }

    /// Full-spectrum backward part: coefficient of e^{-ik theta}.
    pub fn backward(&self) -> C64 {
        0.5 * (self.xi.conj() + C64::i() * self.eta.conj())
    }

    /// Semi-major axis of the orbit, |forward| + |backward| [rad].
    pub fn amplitude(&self) -> f64 {
        self.forward().norm() + self.backward().norm()
    }

    /// Phase lag of the gamma_xi component behind the keyphasor, in degrees
    /// in [0, 360): gamma_xi = |A| cos(k theta - lag).
    pub fn phase_lag_deg(&self) -> f64 {
        (-self.xi.arg().to_degrees()).rem_euclid(360.0)
    }
}

/// Steady response to gravity at one speed.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct SteadyState {
    pub speed_hz: f64,
    /// Static (0X) inertial tilt (gamma_xi, gamma_eta) [rad].
    pub tilt_static: [f64; 2],
    /// 2X inertial tilt.
    pub tilt_2x: Harmonic,
    /// Static (0X) inertial displacement of the CoM (u_xi, u_eta) [m].
    pub disp_static: [f64; 2],
    /// 2X inertial displacement of the CoM.
    pub disp_2x: Harmonic,
}

/// The largest 2X tilt over speed.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Peak {
    /// Shaft speed of the maximum [Hz].
    pub speed_hz: f64,
    /// 2X tilt amplitude there [rad].
    pub magnitude_rad: f64,
}

/// Splits a rotating-frame phasor pair (a, b) of (qX, qY), at e^{i theta},
/// into the inertial static part and the 2X harmonic of Eq. (23).
fn to_inertial(a: C64, b: C64) -> ([f64; 2], Harmonic) {
    // gamma_xi = cos(theta) qX - sin(theta) qY, gamma_eta = sin(theta) qX + cos(theta) qY,
    // with qX = Re(a e^{i theta}), qY = Re(b e^{i theta}); products of
    // harmonics give the 0 and 2 theta terms below.
    let i = C64::i();
    let stat = [0.5 * (a.re + b.im), 0.5 * (b.re - a.im)];
    let h = Harmonic {
        xi: 0.5 * (a + i * b),
        eta: 0.5 * (b - i * a),
    };
    (stat, h)
}

impl Rotor {
    /// Rotating-frame complex amplitude of the gravity response at `speed_hz`.
    pub fn gravity_phasor(&self, speed_hz: f64) -> Vector4<C64> {
        let n = hz_to_rad(speed_hz);
        let n2 = n * n;
        let nd = self.damping_times_speed();
        let z: Matrix4<C64> = Matrix4::from_fn(|r, c| {
            C64::new(
                self.stiffness[(r, c)] - n2 * (self.mass[(r, c)] + self.centripetal1[(r, c)]),
                n2 * self.gyro1[(r, c)] + nd[(r, c)],
            )
        });
        let mg = self.rig.rotor_mass * self.rig.gravity;
        let f = Vector4::new(C64::new(mg, 0.0), C64::new(0.0, mg), C64::ZERO, C64::ZERO);
        z.lu()
            .solve(&f)
            .unwrap_or_else(|| Vector4::from_element(C64::new(f64::NAN, f64::NAN)))
    }

    /// Steady 0X and 2X response to gravity at `speed_hz` > 0.
    pub fn steady_state(&self, speed_hz: f64) -> SteadyState {
        let q = self.gravity_phasor(speed_hz);
        let (tilt_static, tilt_2x) = to_inertial(q[2], q[3]);
        let (disp_static, disp_2x) = to_inertial(q[0], q[1]);
        SteadyState {
            speed_hz,
            tilt_static,
            tilt_2x,
            disp_static,
            disp_2x,
        }
    }

    /// 2X tilt amplitude [rad] at `speed_hz` (the forward whirl radius).
    pub fn tilt_2x_amplitude(&self, speed_hz: f64) -> f64 {
        let q = self.gravity_phasor(speed_hz);
        0.5 * (q[2] + C64::i() * q[3]).norm()
    }

    /// 1X inertial tilt from an imbalance `m_e eps` [kg m] at angle
    /// `phase_deg` in the rotor-fixed frame (Eq. (8)), at `speed_hz`.
    pub fn imbalance_tilt(
        &self,
        speed_hz: f64,
        mass_eccentricity: f64,
        phase_deg: f64,
    ) -> Harmonic {
        let n = hz_to_rad(speed_hz);
        let (s, c) = phase_deg.to_radians().sin_cos();
        let f = mass_eccentricity * n * n;
        let kk = self.stiffness - self.centripetal1 * (n * n);
        let q = kk
            .lu()
            .solve(&Vector4::new(f * c, f * s, 0.0, 0.0))
            .unwrap_or_else(|| Vector4::from_element(f64::NAN));
        // Constant in the rotating frame: the inertial orbit is
        // e^{i theta} (qX + i qY), a forward 1X whirl.
        let z = C64::new(q[2], q[3]);
        Harmonic {
            xi: z,
            eta: -C64::i() * z,
        }
    }

    /// The 2X peak: the speed of the largest 2X tilt near the 2X resonance
    /// and its magnitude. Damping moves the peak only slightly off the
    /// undamped resonance; the bracket of +-4 % holds a single maximum, far
    /// from the next resonance of the gravity response.
    pub fn peak_2x(&self) -> Option<Peak> {
        let n_res = self.resonance_2x_hz();
        if !n_res.is_finite() {
            return None;
        }
        let (speed_hz, magnitude_rad) = maximize(
            |n| self.tilt_2x_amplitude(n),
            0.96 * n_res,
            1.04 * n_res,
            1e-7 * n_res,
        );
        Some(Peak {
            speed_hz,
            magnitude_rad,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn circular_orbits_decompose_into_one_direction() {
        let a = C64::from_polar(2.0, 0.3);
        let fwd = Harmonic {
            xi: a,
            eta: -C64::i() * a,
        };
        assert!((fwd.forward().norm() - 2.0).abs() < 1e-15 && fwd.backward().norm() < 1e-15);
        let bwd = Harmonic {
            xi: a,
            eta: C64::i() * a,
        };
        assert!((bwd.backward().norm() - 2.0).abs() < 1e-15 && bwd.forward().norm() < 1e-15);
        // A line orbit is half forward, half backward.
        let line = Harmonic {
            xi: a,
            eta: C64::ZERO,
        };
        assert!((line.forward().norm() - 1.0).abs() < 1e-15);
        assert!((line.amplitude() - 2.0).abs() < 1e-15);
    }
}
