//! The rotor's equations of motion, Eq. (2), in the rotating frame:
//! `M q'' + (D + G) q' + (K - E) q = F`, with the matrices of Eqs. (3)-(7)
//! at the rotor's centre of mass. A [`Rotor`] is a rig with a crack, holding
//! the speed-independent parts; the speed enters through `G = n G1`,
//! `E = n^2 E1` and `D = beta K0 / (2n)` (K0 the undamaged stiffness at the
//! CoM, docs/design.md, convention 6). Submodules own the analyses: [`modal`] (Campbell,
//! 2X resonance, stability), [`harmonic`] (steady 0X/1X/2X response) and
//! [`integrate`] (time integration), [`stepper`] (the exact stepper of
//! linear runs) and [`substep`] (runs with the [`loads`] of other faults).

pub mod campbell_table;
pub mod harmonic;
pub mod integrate;
pub mod loads;
pub mod modal;
pub mod rest;
pub mod rotation;
pub mod stepper;
pub mod substep;

use nalgebra::Matrix4;
use std::f64::consts::PI;

use crate::crack::{Crack, CrackSection, com_compliance};
use crate::error::{Error, Result};
use crate::rig::Rig;

pub use harmonic::{Peak, SteadyState};
pub use modal::{Campbell, Mode, Stability, Whirl};

/// Converts a frequency in Hz to rad/s.
#[inline]
pub fn hz_to_rad(f: f64) -> f64 {
    2.0 * PI * f
}

/// Converts rad/s to Hz.
#[inline]
pub fn rad_to_hz(w: f64) -> f64 {
    w / (2.0 * PI)
}

/// A rig with a crack: everything of Eq. (2) that does not depend on speed.
#[derive(Debug, Clone)]
pub struct Rotor {
    pub rig: Rig,
    pub crack: Crack,
    /// Compliance C at the CoM (rotating frame, uX, uY, gammaX, gammaY).
    pub compliance: Matrix4<f64>,
    /// K = C^-1.
    pub stiffness: Matrix4<f64>,
    /// Undamaged stiffness K0 at the CoM, which the damping is proportional to.
    pub stiffness0: Matrix4<f64>,
    /// Eq. (3).
    pub mass: Matrix4<f64>,
    /// Eq. (4) divided by n.
    pub gyro1: Matrix4<f64>,
    /// Eq. (5) divided by n^2.
    pub centripetal1: Matrix4<f64>,
    /// The angular-acceleration (Euler) terms of the rotating frame divided
    /// by n': `m J` on the displacements and `(Jt - Jp) J` on the tilts,
    /// with J the quarter turn (see [`integrate`]).
    pub euler1: Matrix4<f64>,
}

/// The matrices of Eq. (2) at one shaft speed (SI; n in rad/s).
#[derive(Debug, Clone, Copy)]
pub struct Matrices {
    pub m: Matrix4<f64>,
    pub g: Matrix4<f64>,
    pub e: Matrix4<f64>,
    pub d: Matrix4<f64>,
    pub k: Matrix4<f64>,
}

impl Rotor {
    /// Builds the rotor for a rig and crack.
    pub fn new(rig: &Rig, crack: &Crack) -> Result<Self> {
        let section = crack.section(rig);
        Rotor::from_section(rig, crack, &section)
    }

    /// Builds the rotor from a precomputed crack section (maps reuse one
    /// section across all locations of a depth).
    pub fn from_section(rig: &Rig, crack: &Crack, section: &CrackSection) -> Result<Self> {
        let compliance = com_compliance(rig, section, crack.location);
        let stiffness = compliance.try_inverse().ok_or_else(|| {
            Error::Model(format!(
                "the compliance of a {} crack at {:.1} % depth, {:.2} mm is singular",
                crack.model.name(),
                crack.depth_pct(),
                crack.location_mm()
            ))
        })?;
        let c0 = com_compliance(rig, &CrackSection::None, 0.0);
        let stiffness0 = c0
            .try_inverse()
            .ok_or_else(|| Error::Model("the undamaged compliance is singular".into()))?;
        let (m, jp, jt) = (rig.rotor_mass, rig.polar_inertia, rig.transverse_inertia);
        let mass = Matrix4::from_diagonal(&nalgebra::Vector4::new(m, m, jt, jt));
        #[rustfmt::skip]
        let gyro1 = Matrix4::new(
            0.0, -2.0 * m, 0.0, 0.0,
            2.0 * m, 0.0, 0.0, 0.0,
            0.0, 0.0, 0.0, jp - 2.0 * jt,
            0.0, 0.0, -(jp - 2.0 * jt), 0.0,
        );
        #[rustfmt::skip]
        let euler1 = Matrix4::new(
            0.0, -m, 0.0, 0.0,
            m, 0.0, 0.0, 0.0,
            0.0, 0.0, 0.0, -(jt - jp),
            0.0, 0.0, jt - jp, 0.0,
        );
        let centripetal1 =
            Matrix4::from_diagonal(&nalgebra::Vector4::new(m, m, -(jp - jt), -(jp - jt)));
        Ok(Rotor {
            rig: rig.clone(),
            crack: *crack,
            compliance,
            stiffness,
            stiffness0,
            mass,
            gyro1,
            centripetal1,
            euler1,
        })
    }

    /// The undamaged rotor of the same rig.
    pub fn undamaged(rig: &Rig) -> Result<Self> {
        Rotor::new(rig, &Crack::none())
    }

    /// The matrices of Eqs. (3)-(7) at shaft speed `speed_hz`.
    pub fn matrices(&self, speed_hz: f64) -> Matrices {
        let n = hz_to_rad(speed_hz);
        Matrices {
            m: self.mass,
            g: self.gyro1 * n,
            e: self.centripetal1 * (n * n),
            d: self.damping(n),
            k: self.stiffness,
        }
    }

    /// Eq. (7): D = beta K0 / (2n) at n [rad/s]. At rest the damping of
    /// Eq. (7) is unbounded; callers avoid n = 0 (and n D, which is what the
    /// forced response uses, is finite).
    pub fn damping(&self, n: f64) -> Matrix4<f64> {
        self.stiffness0 * (self.rig.damping_beta / (2.0 * n))
    }

    /// n D = beta K0 / 2, independent of speed.
    pub fn damping_times_speed(&self) -> Matrix4<f64> {
        self.stiffness0 * (0.5 * self.rig.damping_beta)
    }
}
