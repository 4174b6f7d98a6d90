//! The steady response measured by the RK4 reference integrator, for tests
//! that hold harmonic balance (and anything built on it) to a second
//! method: Eq. (2) integrated from rest at constant speed, 256 steps a
//! revolution, until the slowest transient has decayed by e^-18, then the
//! inertial tilt projected onto 0X, 1X and forward and backward 2X over 16
//! whole revolutions.

use crackrig::dynamics::Rotor;
use crackrig::dynamics::integrate::{
    ConstantSpeed, Imbalance, Integrator, StateVector, to_inertial,
};
use nalgebra::{Complex, Vector4};

type C64 = Complex<f64>;

/// The projections of the steady inertial tilt `gamma_xi + i gamma_eta`.
pub struct Measured {
    pub static_tilt: C64,
    pub fwd1: C64,
    pub fwd2: C64,
    pub bwd2: C64,
}

/// Integrates at `speed_hz`; `decay` is the slowest transient's decay rate
/// in 1/s (the rotor's own, or a bound a caller already has).
pub fn integrate(rotor: &Rotor, speed_hz: f64, imbalance: Imbalance, decay: f64) -> Measured {
    assert!(decay > 0.0, "unstable at {speed_hz} Hz");
    let per_rev = 256;
    let dt = 1.0 / (speed_hz * per_rev as f64);
    let settle_revs = (18.0 / decay * speed_hz).ceil() as usize;
    let measure_revs = 16;
    let profile = ConstantSpeed {
        speed_hz,
        angle0: 0.0,
    };
    let integ = Integrator::new(rotor, imbalance);
    let mut y = StateVector::zeros();
    let (mut s0, mut s1, mut s2f, mut s2b) = (C64::ZERO, C64::ZERO, C64::ZERO, C64::ZERO);
    let mut count = 0.0;
    for k in 0..(settle_revs + measure_revs) * per_rev {
        y = integ.step(&profile, k as f64 * dt, dt, &y);
        if k >= settle_revs * per_rev {
            let theta = 2.0 * std::f64::consts::PI * speed_hz * (k + 1) as f64 * dt;
            let g = to_inertial(&Vector4::new(y[0], y[1], y[2], y[3]), theta);
            let z = C64::new(g[2], g[3]);
            s0 += z;
            s1 += z * C64::from_polar(1.0, -theta);
            s2f += z * C64::from_polar(1.0, -2.0 * theta);
            s2b += z * C64::from_polar(1.0, 2.0 * theta);
            count += 1.0;
        }
    }
    Measured {
        static_tilt: s0 / count,
        fwd1: s1 / count,
        fwd2: s2f / count,
        bwd2: s2b / count,
    }
}

/// [`integrate`] with the rotor's own slowest decay rate at `speed_hz`.
pub fn integrate_steady(rotor: &Rotor, speed_hz: f64, imbalance: Imbalance) -> Measured {
    integrate(
        rotor,
        speed_hz,
        imbalance,
        rotor.stability(speed_hz).slowest_decay_rate,
    )
}
