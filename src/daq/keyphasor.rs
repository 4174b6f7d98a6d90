//! The keyphasor: one pulse per revolution, when the notch under the
//! keyphasor probe (at shaft angle 0 mod 2 pi) passes it. The pulse time is
//! interpolated between samples, as a real keyphasor's edge is timed by a
//! counter far faster than the ADC, so the pulse carries no sample-grid jitter.

use std::f64::consts::TAU;

/// Edge detector on the shaft angle. Feed it every integration step; it
/// needs the angle to increase (positive speed).
#[derive(Debug, Clone, Default)]
pub struct Keyphasor {
    pulses: u64,
    last: Option<(u64, f64)>,
}

impl Keyphasor {
    pub fn new() -> Self {
        Self::default()
    }

    /// The pulse in `(theta_prev, theta]`, if the shaft angle crossed
    /// `2 pi k` (k = 1, 2, ...) in this step: the revolution index `k` and
    /// the crossing time [s], linear in time between the two samples. If
    /// the step crossed more than one multiple (under one sample per
    /// revolution, which no useful recording has), the last one is reported.
    #[inline]
    pub fn push(&mut self, t_prev: f64, theta_prev: f64, t: f64, theta: f64) -> Option<(u64, f64)> {
        let k_prev = (theta_prev / TAU).floor();
        let k = (theta / TAU).floor();
        let crossed = k.is_finite() && k > k_prev && k >= 1.0;
        if !crossed {
            return None;
        }
        let frac = (k * TAU - theta_prev) / (theta - theta_prev);
        let pulse = (k as u64, t_prev + frac * (t - t_prev));
        self.pulses += 1;
        self.last = Some(pulse);
        Some(pulse)
    }

    /// Number of pulses emitted so far.
    pub fn pulses(&self) -> u64 {
        self.pulses
    }

    /// The latest pulse (revolution index, time [s]).
    pub fn last(&self) -> Option<(u64, f64)> {
        self.last
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pulses(f: f64, fs: f64, t_end: f64, theta0: f64) -> Vec<(u64, f64)> {
        let mut kp = Keyphasor::new();
        let mut out = Vec::new();
        let n = (t_end * fs) as u64;
        let theta = |t: f64| theta0 + TAU * f * t;
        for i in 1..=n {
            let (t0, t1) = ((i - 1) as f64 / fs, i as f64 / fs);
            if let Some(p) = kp.push(t0, theta(t0), t1, theta(t1)) {
                out.push(p);
            }
        }
        assert_eq!(kp.pulses(), out.len() as u64);
        out
    }

    #[test]
    fn constant_speed_pulses_at_k_over_f() {
        for (f, fs) in [(50.0, 10e3), (47.3, 10e3), (61.234, 5e3), (3.7, 1e3)] {
            let p = pulses(f, fs, 10.0, 0.0);
            assert_eq!(p.len(), (10.0 * f) as usize);
            for (i, (k, t)) in p.iter().enumerate() {
                assert_eq!(*k, i as u64 + 1);
                assert!((t - *k as f64 / f).abs() < 1e-12, "{f} Hz, rev {k}: {t}");
            }
        }
    }

    #[test]
    fn starting_mid_revolution_numbers_by_angle() {
        // Start at 1.5 revolutions: the first pulse is revolution 2.
        let f = 20.0;
        let p = pulses(f, 1e3, 1.0, 1.5 * TAU);
        assert_eq!(p[0].0, 2);
        assert!((p[0].1 - 0.5 / f).abs() < 1e-12);
    }

    #[test]
    fn accelerating_shaft_is_timed_by_interpolation() {
        // theta = 2 pi (f0 t + a t^2 / 2): crossing of rev k solves a quadratic.
        let (f0, a, fs) = (10.0, 2.0, 20e3);
        let theta = |t: f64| TAU * (f0 * t + 0.5 * a * t * t);
        let mut kp = Keyphasor::new();
        let mut prev = (0.0, 0.0);
        let mut seen = 0;
        for i in 1..=(5.0 * fs) as u64 {
            let t = i as f64 / fs;
            if let Some((k, tp)) = kp.push(prev.0, prev.1, t, theta(t)) {
                let exact = (-f0 + (f0 * f0 + 2.0 * a * k as f64).sqrt()) / a;
                // Linear interpolation error ~ theta'' dt^2 / (8 theta').
                assert!((tp - exact).abs() < 1e-9, "rev {k}: {tp} vs {exact}");
                seen += 1;
            }
            prev = (t, theta(t));
        }
        assert_eq!(seen, 75);
        assert_eq!(kp.last().unwrap().0, 75);
    }

    #[test]
    fn a_sample_exactly_on_the_notch_pulses_once() {
        let mut kp = Keyphasor::new();
        assert_eq!(kp.push(0.0, TAU - 0.1, 1.0, TAU), Some((1, 1.0)));
        assert_eq!(kp.push(1.0, TAU, 2.0, TAU + 0.1), None);
        assert_eq!(kp.push(0.0, 0.0, 1.0, 0.1), None);
    }
}
