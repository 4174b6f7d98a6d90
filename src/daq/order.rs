//! Per-revolution order tracking, as a monitoring system computes it live:
//! between two keyphasor pulses, the speed and the 1X to 4X phasors of the
//! reconstructed tilts (the recorded `Revolution` messages carry 1X and 2X;
//! 3X and 4X are what tells a breathing crack, a misalignment or a rub from
//! a gaping crack). The shaft angle across the revolution is the
//! quadratic in time through the revolution's two pulses and the one before
//! them, which is exact for a constant angular acceleration, so the first
//! revolution after a start or a missed pulse gives no summary. A straight
//! angle (`theta = 2 pi (t - t0) / (t1 - t0)`) on a ramp is off
//! by up to `alpha T^2 / 8` within the revolution, which moves a part of
//! that order's amplitude into its neighbours: with a large 1X, enough 2X
//! to be called a crack on a noise-free uncracked run-up.
//!
//! The phasors come from a DFT over the samples of the revolution that is
//! corrected for the revolution not holding a whole number of samples. A
//! plain DFT of N samples is the least-squares fit of `1, cos k theta,
//! sin k theta` because those are orthogonal on a uniform grid of exactly
//! one period; here they are not quite, and a plain DFT would leak DC and
//! the other orders into 1X and 2X by O(1/N). Solving the small Gram system
//! of the sampled basis (orders 0 to [`FITTED_ORDERS`]) removes the leakage
//! among the fitted orders, so a signal made of those orders is recovered
//! to rounding, at any samples-per-revolution ratio; on an exact grid the
//! result is the plain DFT.
//!
//! The angle needs the *next* pulse time, so the tracker buffers one
//! revolution of samples. The buffer keeps its capacity, so after the
//! slowest revolution has been seen nothing is allocated per sample.

use std::f64::consts::TAU;

use nalgebra::Complex;
use serde::Serialize;

use crate::dynamics::harmonic::Harmonic;
use crate::dynamics::rotation::Rotation;

/// Highest order fitted jointly with 1X and 2X, so that 3X and 4X, where a
/// signal has them, do not leak into 1X and 2X.
pub const FITTED_ORDERS: usize = 4;
/// Number of basis functions, which is also the number of orders (0 to
/// 2 FITTED_ORDERS) their products contain.
const NB: usize = 2 * FITTED_ORDERS + 1;

/// What one revolution of the tilts shows.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RevolutionSummary {
    /// Index of the keyphasor pulse that starts the revolution.
    pub revolution: u64,
    /// Times of the starting and ending pulses [s].
    pub start_s: f64,
    pub end_s: f64,
    /// Mean shaft speed over the revolution, 1 / pulse interval [Hz].
    pub speed_hz: f64,
    /// 1X and 2X tilt phasors, `gamma_xi = Re(xi e^{i k theta})` [rad].
    pub x1: Harmonic,
    pub x2: Harmonic,
    /// 3X and 4X tilt phasors, same convention [rad]; zero when the
    /// revolution holds too few samples to fit them.
    pub x3: Harmonic,
    pub x4: Harmonic,
    /// Mean (0X) tilt (gamma_xi, gamma_eta) [rad].
    pub mean_tilt: [f64; 2],
}

/// Collects the tilt samples of the current revolution and summarises it
/// at each keyphasor pulse.
///
/// Call [`push`](Self::push) for every sample and [`pulse`](Self::pulse)
/// for every keyphasor pulse, in either order within a step: samples are
/// assigned to revolutions by their time, not by call order.
#[derive(Debug, Clone, Default)]
pub struct RevolutionTracker {
    /// Samples (t, gamma_xi, gamma_eta) from the last pulse on, in time order.
    samples: Vec<(f64, [f64; 2])>,
    /// The pulse that started the current revolution.
    start: Option<(u64, f64)>,
    /// The pulse before it, if its index was one less.
    previous: Option<f64>,
}

impl RevolutionTracker {
    pub fn new() -> Self {
        Self::default()
    }

    /// A tracker whose buffer holds `samples_per_revolution` samples
    /// (sample rate / slowest speed) before it has to grow.
    pub fn with_capacity(samples_per_revolution: usize) -> Self {
        RevolutionTracker {
            samples: Vec::with_capacity(samples_per_revolution + 2),
            start: None,
            previous: None,
        }
    }

    /// One sample of the reconstructed tilts (gamma_xi, gamma_eta) [rad] at
    /// `t` [s]; times must not decrease.
    #[inline]
    pub fn push(&mut self, t: f64, tilt: [f64; 2]) {
        if self.start.is_none() {
            // Before the first pulse only the latest sample can still fall
            // after it (when the pulse is reported after its sample).
            self.samples.clear();
        }
        self.samples.push((t, tilt));
    }

    /// The keyphasor pulse `revolution` at `t_pulse` [s]. Returns the summary
    /// of the revolution it completes: none for the first pulse, after a
    /// missed pulse (the index did not advance by one), or when the
    /// revolution holds fewer than 5 samples (1X and 2X need 5 unknowns).
    pub fn pulse(&mut self, revolution: u64, t_pulse: f64) -> Option<RevolutionSummary> {
        let split = self.samples.partition_point(|(t, _)| *t < t_pulse);
        let consecutive =
            matches!(self.start, Some((r0, t0)) if revolution == r0 + 1 && t_pulse > t0);
        let summary = match (self.start, self.previous) {
            (Some((r0, t0)), Some(tp)) if consecutive => {
                let angle = Angle::through(tp, t0, t_pulse);
                summarise(&self.samples[..split], r0, t0, t_pulse, angle)
            }
            _ => None,
        };
        self.samples.drain(..split);
        self.previous = if consecutive {
            self.start.map(|s| s.1)
        } else {
            None
        };
        self.start = Some((revolution, t_pulse));
        summary
    }
}

/// `cos m theta`, `sin m theta` for m = 0 ..= 2 FITTED_ORDERS: the
/// products of two basis functions reduce to these, so the Gram matrix
/// needs 2 * (2K + 1) running sums instead of (2K + 1)^2.
#[inline]
fn harmonics((s1, c1): (f64, f64)) -> ([f64; NB], [f64; NB]) {
    let mut c = [0.0; NB];
    let mut s = [0.0; NB];
    c[0] = 1.0;
    for m in 1..NB {
        c[m] = c[m - 1] * c1 - s[m - 1] * s1;
        s[m] = s[m - 1] * c1 + c[m - 1] * s1;
    }
    (c, s)
}

/// Gram matrix of the basis `1, cos theta, sin theta, cos 2 theta, ...`
/// (in that order) from the sums `cs[m] = sum cos m theta` and
/// `ss[m] = sum sin m theta`, by the product-to-sum identities.
fn gram(cs: &[f64; NB], ss: &[f64; NB]) -> [[f64; NB]; NB] {
    // Index of basis function b: order and whether it is a sine.
    let kind = |b: usize| (b.div_ceil(2), b > 0 && b % 2 == 0);
    let sin_signed = |m: isize| {
        if m < 0 {
            -ss[m.unsigned_abs()]
        } else {
            ss[m as usize]
        }
    };
    let mut g = [[0.0; NB]; NB];
    for (a, row) in g.iter_mut().enumerate() {
        for (b, v) in row.iter_mut().enumerate() {
            let ((i, si), (j, sj)) = (kind(a), kind(b));
            let (diff, sum) = (i.abs_diff(j), i + j);
            *v = match (si, sj) {
                (false, false) => 0.5 * (cs[diff] + cs[sum]),
                (true, true) => 0.5 * (cs[diff] - cs[sum]),
                // cos i sin j = (sin (i + j) + sin (j - i)) / 2
                (false, true) => 0.5 * (ss[sum] + sin_signed(j as isize - i as isize)),
                (true, false) => 0.5 * (ss[sum] + sin_signed(i as isize - j as isize)),
            };
        }
    }
    g
}

/// Cholesky solve of the leading `m x m` block of `g` (symmetric positive
/// definite; only the upper triangle is read) for two right-hand sides.
fn solve_spd(g: &[[f64; NB]; NB], b: &[[f64; 2]; NB], m: usize) -> Option<[[f64; 2]; NB]> {
    let mut l = [[0.0; NB]; NB];
    for j in 0..m {
        let d = g[j][j] - l[j][..j].iter().map(|x| x * x).sum::<f64>();
        if d.is_nan() || d <= 0.0 {
            return None;
        }
        let d = d.sqrt();
        l[j][j] = d;
        for i in j + 1..m {
            let dot: f64 = l[i][..j].iter().zip(&l[j][..j]).map(|(a, b)| a * b).sum();
            l[i][j] = (g[j][i] - dot) / d;
        }
    }
    let mut x = [[0.0; 2]; NB];
    for c in 0..2 {
        for i in 0..m {
            let mut v = b[i][c];
            for k in 0..i {
                v -= l[i][k] * x[k][c];
            }
            x[i][c] = v / l[i][i];
        }
        for i in (0..m).rev() {
            let mut v = x[i][c];
            for k in i + 1..m {
                v -= l[k][i] * x[k][c];
            }
            x[i][c] = v / l[i][i];
        }
    }
    Some(x)
}

/// The shaft angle across one revolution, `theta = a u + b u^2` with
/// `u = t - t0`.
#[derive(Debug, Clone, Copy)]
struct Angle {
    a: f64,
    b: f64,
}

impl Angle {
    /// Through `(t_prev, -2 pi)`, `(t0, 0)` and `(t1, 2 pi)`.
    fn through(t_prev: f64, t0: f64, t1: f64) -> Angle {
        let (tp, t1) = (t0 - t_prev, t1 - t0);
        let b = TAU * (tp - t1) / (tp * t1 * (tp + t1));
        Angle {
            a: (TAU - b * t1 * t1) / t1,
            b,
        }
    }

    #[inline]
    fn at(self, u: f64) -> f64 {
        u * (self.a + self.b * u)
    }
}

fn summarise(
    samples: &[(f64, [f64; 2])],
    revolution: u64,
    t0: f64,
    t1: f64,
    angle: Angle,
) -> Option<RevolutionSummary> {
    let n = samples.len();
    let orders = FITTED_ORDERS.min(n.saturating_sub(1) / 2);
    if orders < 2 {
        return None;
    }
    let m = 2 * orders + 1;
    let mut cs = [0.0; NB];
    let mut ss = [0.0; NB];
    let mut b = [[0.0; 2]; NB];
    let mut rotation = Rotation::new(samples.first().map_or(0.0, |&(t, _)| angle.at(t - t0)));
    for &(t, tilt) in samples {
        let (c, s) = harmonics(rotation.to(angle.at(t - t0)));
        for h in 0..NB {
            cs[h] += c[h];
            ss[h] += s[h];
        }
        b[0][0] += tilt[0];
        b[0][1] += tilt[1];
        for k in 1..=FITTED_ORDERS {
            b[2 * k - 1][0] += c[k] * tilt[0];
            b[2 * k - 1][1] += c[k] * tilt[1];
            b[2 * k][0] += s[k] * tilt[0];
            b[2 * k][1] += s[k] * tilt[1];
        }
    }
    let g = gram(&cs, &ss);
    let x = solve_spd(&g, &b, m)?;
    // cos/sin coefficients (a, b) of order k give the phasor a - i b.
    let phasor = |k: usize, c: usize| Complex::new(x[2 * k - 1][c], -x[2 * k][c]);
    let harmonic = |k| {
        if k > orders {
            return Harmonic::default();
        }
        Harmonic {
            xi: phasor(k, 0),
            eta: phasor(k, 1),
        }
    };
    Some(RevolutionSummary {
        revolution,
        start_s: t0,
        end_s: t1,
        speed_hz: 1.0 / (t1 - t0),
        x1: harmonic(1),
        x2: harmonic(2),
        x3: harmonic(3),
        x4: harmonic(4),
        mean_tilt: [x[0][0], x[0][1]],
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::daq::keyphasor::Keyphasor;

    type C = Complex<f64>;

    /// A tilt signal made of given harmonics (index = order) on top of a mean.
    struct Signal {
        mean: [f64; 2],
        orders: Vec<(usize, Harmonic)>,
    }

    impl Signal {
        fn at(&self, theta: f64) -> [f64; 2] {
            let mut out = self.mean;
            for (k, h) in &self.orders {
                let e = C::from_polar(1.0, *k as f64 * theta);
                out[0] += (h.xi * e).re;
                out[1] += (h.eta * e).re;
            }
            out
        }
    }

    /// Runs keyphasor and tracker over a sampled run; `theta(t)`, samples at
    /// `(i + offset) / fs`. `pulse_first` chooses the call order per step.
    fn track(
        sig: &Signal,
        theta: impl Fn(f64) -> f64,
        fs: f64,
        offset: f64,
        t_end: f64,
        pulse_first: bool,
    ) -> Vec<RevolutionSummary> {
        let mut kp = Keyphasor::new();
        let mut tr = RevolutionTracker::with_capacity(1000);
        let mut out = Vec::new();
        let mut prev: Option<(f64, f64)> = None;
        let mut i = 0u64;
        loop {
            let t = (i as f64 + offset) / fs;
            if t > t_end {
                break;
            }
            let th = theta(t);
            let tilt = sig.at(th);
            let p = prev.and_then(|(tp, thp)| kp.push(tp, thp, t, th));
            if !pulse_first {
                tr.push(t, tilt);
            }
            if let Some((k, tk)) = p {
                out.extend(tr.pulse(k, tk));
            }
            if pulse_first {
                tr.push(t, tilt);
            }
            prev = Some((t, th));
            i += 1;
        }
        out
    }

    fn harm(xr: f64, xi: f64, er: f64, ei: f64) -> Harmonic {
        Harmonic {
            xi: C::new(xr, xi),
            eta: C::new(er, ei),
        }
    }

    fn assert_close(a: &Harmonic, b: &Harmonic, tol: f64) {
        let scale = b.xi.norm().max(b.eta.norm());
        let err = (a.xi - b.xi).norm().max((a.eta - b.eta).norm());
        assert!(
            err <= tol * scale,
            "{a:?} vs {b:?}: rel err {}",
            err / scale
        );
    }

    fn rich_signal() -> (Signal, Harmonic, Harmonic) {
        let x1 = harm(3e-5, 1e-5, -1e-5, 2e-5);
        let x2 = harm(-2e-5, 4e-5, 0.5e-5, -3e-5);
        let sig = Signal {
            mean: [1.2e-4, -2.5e-4],
            orders: vec![
                (1, x1),
                (2, x2),
                (3, harm(1e-5, -1e-5, 2e-5, 0.0)),
                (4, harm(0.0, 3e-6, -3e-6, 1e-6)),
            ],
        };
        (sig, x1, x2)
    }

    #[test]
    fn recovers_known_phasors_at_non_integer_samples_per_revolution() {
        let (sig, x1, x2) = rich_signal();
        for (f, fs, offset) in [
            (50.0, 10e3, 0.0),
            (50.0, 10e3, 0.37),
            (47.3, 10e3, 0.61),
            (83.1, 2e3, 0.2),
        ] {
            let theta = |t: f64| TAU * f * t;
            let revs = track(&sig, theta, fs, offset, 1.0, false);
            // One second: f pulses, the first two of which start no summary.
            assert!(revs.len() as f64 >= f - 3.0, "{} revolutions", revs.len());
            for r in &revs {
                assert!((r.speed_hz - f).abs() < 1e-9 * f, "{}", r.speed_hz);
                assert!((r.end_s - r.start_s - 1.0 / f).abs() < 1e-12);
                assert_close(&r.x1, &x1, 1e-9);
                assert_close(&r.x2, &x2, 1e-9);
                assert_close(&r.x3, &sig.orders[2].1, 1e-9);
                assert_close(&r.x4, &sig.orders[3].1, 1e-9);
                for c in 0..2 {
                    assert!((r.mean_tilt[c] - sig.mean[c]).abs() < 1e-9 * 2.5e-4);
                }
                // Amplitude and phase as a user reads them.
                assert!((r.x2.amplitude() / x2.amplitude() - 1.0).abs() < 1e-9);
                let dphi = r.x2.phase_lag_deg() - x2.phase_lag_deg();
                assert!(dphi.abs() < 1e-6, "{dphi}");
            }
            for w in revs.windows(2) {
                assert_eq!(w[1].revolution, w[0].revolution + 1);
                assert_eq!(w[1].start_s, w[0].end_s);
            }
        }
    }

    #[test]
    fn plain_dft_would_leak_at_this_ratio() {
        // Guards the premise of the Gram correction: at 211.4 samples per
        // revolution an uncorrected DFT of a pure DC offset shows 1X.
        let f: f64 = 47.3;
        let fs: f64 = 10e3;
        let n = (fs / f).floor() as usize;
        let sum: C = (0..n)
            .map(|j| C::from_polar(1.0, -TAU * f * j as f64 / fs))
            .sum();
        assert!((2.0 / n as f64 * sum).norm() > 1e-3);
    }

    #[test]
    fn call_order_within_a_step_does_not_matter() {
        let (sig, _, _) = rich_signal();
        let theta = |t: f64| TAU * 47.3 * t;
        let a = track(&sig, theta, 10e3, 0.5, 0.5, false);
        let b = track(&sig, theta, 10e3, 0.5, 0.5, true);
        assert_eq!(a.len(), b.len());
        for (x, y) in a.iter().zip(&b) {
            assert_eq!(x.revolution, y.revolution);
            assert_close(&x.x2, &y.x2, 1e-12);
        }
    }

    #[test]
    fn splits_forward_backward_and_line_orbits() {
        let a = 2e-5;
        let cases = [
            // gamma_xi = a cos 2 theta, gamma_eta = a sin 2 theta: forward circle.
            ("forward", harm(a, 0.0, 0.0, -a), a, 0.0),
            // gamma_eta = -a sin 2 theta: backward circle.
            ("backward", harm(a, 0.0, 0.0, a), 0.0, a),
            // gamma_eta = 0: a line, half forward and half backward.
            ("line", harm(a, 0.0, 0.0, 0.0), 0.5 * a, 0.5 * a),
        ];
        for (name, h, fwd, bwd) in cases {
            let sig = Signal {
                mean: [0.0; 2],
                orders: vec![(2, h)],
            };
            let revs = track(&sig, |t| TAU * 52.7 * t, 10e3, 0.3, 0.2, false);
            assert!(!revs.is_empty());
            for r in &revs {
                let (f, b) = (r.x2.forward().norm(), r.x2.backward().norm());
                assert!((f - fwd).abs() < 1e-9 * a, "{name}: forward {f}");
                assert!((b - bwd).abs() < 1e-9 * a, "{name}: backward {b}");
                assert!((r.x2.amplitude() - a).abs() < 1e-9 * a, "{name}");
                assert!(r.x1.amplitude() < 1e-9 * a, "{name}: 1X leak");
            }
        }
    }

    #[test]
    fn follows_a_run_up() {
        // 1 Hz/s from 40 Hz: the angle is quadratic within a revolution,
        // which the tracker follows from the second revolution on.
        let (f0, rate) = (40.0, 1.0);
        let theta = |t: f64| TAU * (f0 * t + 0.5 * rate * t * t);
        let x2 = harm(2e-5, 1e-5, 1e-5, -2e-5);
        let sig = Signal {
            mean: [1e-4, 0.0],
            orders: vec![(2, x2)],
        };
        let revs = track(&sig, theta, 10e3, 0.0, 3.0, false);
        for r in &revs {
            let mid = 0.5 * (r.start_s + r.end_s);
            assert!(
                (r.speed_hz - (f0 + rate * mid)).abs() < 1e-5,
                "{}",
                r.speed_hz
            );
            assert_close(&r.x2, &x2, 1e-7);
        }
    }

    #[test]
    fn a_ramp_does_not_move_1x_into_2x() {
        // 1 Hz/s from 40 Hz with a large 1X and no 2X. A straight angle
        // within the revolution is off by up to 2 pi a T^2 / 8 = 4.9e-4 rad,
        // which put about 1e-4 of the 1X into 2X; the quadratic through the
        // previous pulse is exact for a constant acceleration.
        let (f0, rate) = (40.0, 1.0);
        let theta = |t: f64| TAU * (f0 * t + 0.5 * rate * t * t);
        let x1 = harm(1e-3, 0.0, 0.0, -1e-3);
        let sig = Signal {
            mean: [1e-4, 0.0],
            orders: vec![(1, x1)],
        };
        let revs = track(&sig, theta, 10e3, 0.0, 3.0, false);
        for r in &revs {
            assert!(
                r.x2.xi.norm().max(r.x2.eta.norm()) < 1e-11,
                "revolution {}: {:?}",
                r.revolution,
                r.x2
            );
            // What is left is the keyphasor's pulse time, interpolated
            // linearly in angle between samples: about 1e-8.
            assert_close(&r.x1, &x1, 1e-7);
        }
    }

    #[test]
    fn missed_pulses_and_short_revolutions_give_nothing() {
        let mut tr = RevolutionTracker::new();
        for i in 0..=10 {
            tr.push(i as f64 * 1e-3, [0.0, 0.0]);
        }
        assert!(tr.pulse(1, 0.0105).is_none());
        for i in 11..=100 {
            tr.push(i as f64 * 1e-3, [0.0, 0.0]);
        }
        // The index jumped from 1 to 3: a pulse was missed.
        assert!(tr.pulse(3, 0.1005).is_none());
        tr.push(0.101, [1.0, 0.0]);
        tr.push(0.102, [1.0, 0.0]);
        // Two samples cannot give 1X and 2X.
        assert!(tr.pulse(4, 0.1025).is_none());
        for i in 0..20 {
            tr.push(0.103 + i as f64 * 1e-4, [1.0, 0.0]);
        }
        let s = tr.pulse(5, 0.1050).unwrap();
        assert_eq!(s.revolution, 4);
        assert!((s.speed_hz - 400.0).abs() < 1e-9);
        assert!((s.mean_tilt[0] - 1.0).abs() < 1e-12);
        assert!(s.x1.amplitude() < 1e-12 && s.x2.amplitude() < 1e-12);
    }
}
