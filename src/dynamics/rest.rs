//! The rotor at rest, struck (a tap test): its damped modes and the free
//! decay of its tilts, sampled as a data acquisition would.
//!
//! At rest (n = 0) the rotating frame is the inertial frame (theta = 0):
//! gravity acts along +X (`m g` on uX, as [`super::Rotor::gravity_phasor`]
//! has it at theta = 0) and sags the rotor statically by `q_s = K^-1 F_g`.
//! The impulse `P` of the strike [N s], at axial position `s` from the
//! support and in direction `psi` from xi towards eta, hits a point of the
//! rigid rotor `d = s - (L + e)` beyond the centre of mass. That point moves
//! by `(uX + d gammaY, uY - d gammaX)` ([`crate::crack::to_com`]), so by
//! virtual work the generalised impulse at the CoM is
//! `(P cos psi, P sin psi, -d P sin psi, d P cos psi)`: the linear impulse and
//! its moment about the CoM. The rotor starts at the sag with the velocity
//! `M^-1 P`.
//!
//! Damping at rest. Eq. (7), `D = beta K0 / (2n)`, is unbounded at n = 0.
//! Read as a material loss factor it is finite: at speed n the 2X response
//! it damps has the frequency 2n, and `D = beta K0 / (2n)` is the viscous
//! damping whose loss factor at that frequency is beta (`2n D = beta K0`).
//! At rest the same material damps each mode at its own frequency omega_i
//! with the same loss factor: with the mass-normalised undamped modes phi_i
//! of (M, K), `D_rest = sum_i (beta phi_i^T K0 phi_i / omega_i) (M phi_i)(M phi_i)^T`,
//! which is diagonal in the modes, so each mode decays on its own. For the
//! uncracked rotor (K = K0, including a flexible support, whose springs
//! then share the material's loss factor) every mode has the damping ratio
//! beta / 2 exactly; a crack, which softens K but not K0, raises it slightly.
//!
//! [`RingDown`] steps the 8-state free response with the exact transition
//! `exp(A h)` of one sample interval, computed once; each sample is one
//! 8 x 8 product, with no allocation.

use nalgebra::{Matrix4, SMatrix, SVector, Vector4};
use serde::Serialize;

use super::{Rotor, rad_to_hz};
use crate::error::{Error, Result, check_positive};
use crate::rig::Rig;

/// The strike of a tap test.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Tap {
    /// Impulse of the hammer [N s].
    pub impulse_n_s: f64,
    /// Axial position of the struck point from the support along the rotor
    /// axis [m]; the CoM is at `shaft_length + com_offset`.
    pub location: f64,
    /// Direction of the impulse [rad] from the inertial xi (X) axis towards
    /// eta (Y).
    pub direction: f64,
}

/// Largest impulse accepted [N s]: a hand-held hammer on a bench rig gives
/// hundredths of that.
pub const MAX_IMPULSE_N_S: f64 = 10.0;

impl Tap {
    /// Axial span of the rotor [m from the support]: the uniform cylinder of
    /// the rotor's mass and inertias, centred on the CoM. With
    /// Jp = m r^2 / 2 and Jt = m r^2 / 4 + m h^2 / 12 its length is
    /// `h = sqrt(12 (Jt - Jp / 2) / m)` (about 31 mm for the paper's rotor).
    /// A strike elsewhere would hit the massless shaft, which the model
    /// cannot take an impulse on.
    pub fn rotor_span(rig: &Rig) -> (f64, f64) {
        let com = rig.shaft_length + rig.com_offset;
        let h = (12.0 * (rig.transverse_inertia - 0.5 * rig.polar_inertia) / rig.rotor_mass)
            .max(0.0)
            .sqrt();
        (com - 0.5 * h, com + 0.5 * h)
    }

    /// Checks the strike against the rig, naming the `[tap]` keys.
    pub fn validate(&self, rig: &Rig) -> Result<()> {
        check_positive("tap.impulse_n_s", self.impulse_n_s, MAX_IMPULSE_N_S, "N s")?;
        let (lo, hi) = Self::rotor_span(rig);
        let mm = self.location * 1e3;
        if !(self.location.is_finite() && self.location >= lo && self.location <= hi) {
            return Err(Error::range(
                "tap.location_mm",
                mm,
                format!(
                    "must be on the rotor, between {:.2} and {:.2} mm from the support",
                    lo * 1e3,
                    hi * 1e3
                ),
            ));
        }
        if !self.direction.is_finite() {
            return Err(Error::range(
                "tap.direction_deg",
                self.direction.to_degrees(),
                "must be a finite angle",
            ));
        }
        Ok(())
    }

    /// The generalised impulse at the CoM DOFs (uX, uY, gammaX, gammaY)
    /// [N s, N s, N m s, N m s] (module documentation).
    pub fn generalised_impulse(&self, rig: &Rig) -> Vector4<f64> {
        let d = self.location - (rig.shaft_length + rig.com_offset);
        let (s, c) = self.direction.sin_cos();
        let (px, py) = (self.impulse_n_s * c, self.impulse_n_s * s);
        Vector4::new(px, py, -d * py, d * px)
    }
}

/// One damped mode at rest.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RestMode {
    /// Undamped natural frequency omega_i / (2 pi) [Hz].
    pub natural_frequency_hz: f64,
    /// Frequency of the free oscillation, `f sqrt(1 - zeta^2)` [Hz] (0 if
    /// the mode is overdamped).
    pub damped_frequency_hz: f64,
    /// Damping ratio zeta.
    pub damping_ratio: f64,
}

/// The undamped modes of (M, K): omega_i [rad/s] ascending and the
/// mass-normalised mode shapes as columns. M is diagonal, so
/// `M^-1/2 K M^-1/2` is symmetric with the same spectrum.
fn undamped_modes(rotor: &Rotor) -> ([f64; 4], Matrix4<f64>) {
    let s = rotor.mass.map_diagonal(|m| 1.0 / m.sqrt());
    let s = Matrix4::from_diagonal(&s);
    let a = s * rotor.stiffness * s;
    let eig = (0.5 * (a + a.transpose())).symmetric_eigen();
    let mut order = [0usize, 1, 2, 3];
    order.sort_by(|&i, &j| eig.eigenvalues[i].total_cmp(&eig.eigenvalues[j]));
    let mut omega = [0.0; 4];
    let mut phi = Matrix4::zeros();
    for (k, &i) in order.iter().enumerate() {
        omega[k] = eig.eigenvalues[i].max(0.0).sqrt();
        phi.set_column(k, &(s * eig.eigenvectors.column(i)));
    }
    (omega, phi)
}

/// Modal damping coefficients `c_i = beta phi_i^T K0 phi_i / omega_i`
/// [1/s] (a mode of no stiffness gets none).
fn modal_damping(rotor: &Rotor, omega: &[f64; 4], phi: &Matrix4<f64>) -> [f64; 4] {
    let beta = rotor.rig.damping_beta;
    std::array::from_fn(|i| {
        let p = phi.column(i);
        if omega[i] > 0.0 {
            beta * (p.transpose() * rotor.stiffness0 * p)[0] / omega[i]
        } else {
            0.0
        }
    })
}

/// The damping matrix at rest (module documentation).
pub fn damping_at_rest(rotor: &Rotor) -> Matrix4<f64> {
    let (omega, phi) = undamped_modes(rotor);
    let c = modal_damping(rotor, &omega, &phi);
    let mut d = Matrix4::zeros();
    for (i, ci) in c.iter().enumerate() {
        let mp = rotor.mass * phi.column(i);
        d += mp * mp.transpose() * *ci;
    }
    0.5 * (d + d.transpose())
}

/// The four damped modes at rest, ascending in natural frequency (an
/// uncracked rotor's come in equal pairs, one per bending plane).
pub fn modes_at_rest(rotor: &Rotor) -> Vec<RestMode> {
    let (omega, phi) = undamped_modes(rotor);
    let c = modal_damping(rotor, &omega, &phi);
    omega
        .iter()
        .zip(c)
        .map(|(&w, c)| {
            // Each mode obeys x'' + c x' + w^2 x = 0: c = 2 zeta w.
            let zeta = if w > 0.0 { 0.5 * c / w } else { 0.0 };
            RestMode {
                natural_frequency_hz: rad_to_hz(w),
                damped_frequency_hz: if zeta < 1.0 {
                    rad_to_hz(w * (1.0 - zeta * zeta).sqrt())
                } else {
                    0.0
                },
                damping_ratio: zeta,
            }
        })
        .collect()
}

/// Largest sample rate accepted [Hz].
pub const MAX_SAMPLE_RATE_HZ: f64 = 1e7;

/// The free decay after a strike, sampled at a fixed rate.
#[derive(Debug, Clone)]
pub struct RingDown {
    /// exp(A h) of the state (q - q_s, q').
    transition: SMatrix<f64, 8, 8>,
    state: SVector<f64, 8>,
    /// Inertial tilts (gamma_xi, gamma_eta) of the static sag [rad].
    sag: [f64; 2],
}

impl RingDown {
    /// The ring-down of `rotor` struck by `tap` at t = 0, sampled every
    /// `1 / sample_rate_hz` seconds.
    pub fn new(rotor: &Rotor, tap: &Tap, sample_rate_hz: f64) -> Result<RingDown> {
        tap.validate(&rotor.rig)?;
        check_positive(
            "daq.sample_rate_hz",
            sample_rate_hz,
            MAX_SAMPLE_RATE_HZ,
            "Hz",
        )?;
        let h = 1.0 / sample_rate_hz;
        let d = damping_at_rest(rotor);
        let mut a = SMatrix::<f64, 8, 8>::zeros();
        for i in 0..4 {
            a[(i, i + 4)] = 1.0;
            let inv = 1.0 / rotor.mass[(i, i)];
            for j in 0..4 {
                a[(i + 4, j)] = -rotor.stiffness[(i, j)] * inv;
                a[(i + 4, j + 4)] = -d[(i, j)] * inv;
            }
        }
        let transition = (a * h).exp();
        let weight = rotor.rig.rotor_mass * rotor.rig.gravity;
        let q_s = rotor.compliance * Vector4::new(weight, 0.0, 0.0, 0.0);
        let p = tap.generalised_impulse(&rotor.rig);
        let mut state = SVector::<f64, 8>::zeros();
        for i in 0..4 {
            state[i + 4] = p[i] / rotor.mass[(i, i)];
        }
        if !transition.iter().all(|x| x.is_finite()) {
            return Err(Error::Model(
                "the transition matrix of the ring-down is not finite".into(),
            ));
        }
        Ok(RingDown {
            transition,
            state,
            sag: [q_s[2], q_s[3]],
        })
    }

    /// The inertial tilts of the static sag (gamma_xi, gamma_eta) [rad],
    /// about which the rotor rings down.
    pub fn static_tilt(&self) -> [f64; 2] {
        self.sag
    }

    /// Inertial tilts (gamma_xi, gamma_eta) [rad] at the next sample (the
    /// first call gives t = 0).
    #[inline]
    pub fn next_tilt(&mut self) -> [f64; 2] {
        // theta = 0: the rotating gammaX, gammaY are the inertial ones.
        let out = [self.sag[0] + self.state[2], self.sag[1] + self.state[3]];
        self.state = self.transition * self.state;
        // A long record decays into subnormal numbers, which multiply a
        // hundred times slower; below 1e-200 rad (rad/s) is nothing.
        for x in self.state.iter_mut() {
            if x.abs() < 1e-200 {
                *x = 0.0;
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::crack::{C45Convention, Crack, CrackModel};
    use nalgebra::Vector3;
    use num_complex::Complex;
    use std::f64::consts::PI;

    fn paper() -> Rotor {
        Rotor::undamaged(&Rig::paper()).unwrap()
    }

    fn tap(rig: &Rig) -> Tap {
        Tap {
            impulse_n_s: 0.02,
            location: rig.shaft_length + rig.com_offset + 12e-3,
            direction: 35f64.to_radians(),
        }
    }

    fn record(rotor: &Rotor, tap: &Tap, rate: f64, n: usize) -> Vec<[f64; 2]> {
        let mut r = RingDown::new(rotor, tap, rate).unwrap();
        (0..n).map(|_| r.next_tilt()).collect()
    }

    /// The Fourier sum of `x` over samples `[k0, k0 + len)` with a Hann
    /// window, at `f_hz`, phase referred to the window's start.
    fn hann_dtft(x: &[f64], k0: usize, len: usize, f_hz: f64, rate: f64) -> Complex<f64> {
        let w = 2.0 * PI * f_hz / rate;
        (0..len)
            .map(|j| {
                let hann = 0.5 - 0.5 * (2.0 * PI * j as f64 / len as f64).cos();
                Complex::from_polar(hann * x[k0 + j], -w * j as f64)
            })
            .sum()
    }

    #[test]
    fn the_impulse_gives_the_momentum_and_angular_momentum_of_the_strike() {
        let rig = Rig::paper();
        let (m, jt) = (rig.rotor_mass, rig.transverse_inertia);
        for (dz, dir_deg) in [(12e-3, 35.0), (-9e-3, 200.0), (0.0, 90.0)] {
            let t = Tap {
                impulse_n_s: 0.03,
                location: rig.shaft_length + rig.com_offset + dz,
                direction: f64::to_radians(dir_deg),
            };
            let p = t.generalised_impulse(&rig);
            let v = Vector4::new(p[0] / m, p[1] / m, p[2] / jt, p[3] / jt);
            // Linear momentum m u' equals the impulse vector; angular
            // momentum about the CoM, Jt (gammaX', gammaY'), equals r x P
            // with r = dz along the axis (gammaX, gammaY are right-handed
            // turns about X and Y: to_com's gammaY turns the axis to +X).
            let pv = Vector3::new(0.03 * t.direction.cos(), 0.03 * t.direction.sin(), 0.0);
            let l = Vector3::new(0.0, 0.0, dz).cross(&pv);
            assert!((m * v[0] - pv[0]).abs() < 1e-15 && (m * v[1] - pv[1]).abs() < 1e-15);
            assert!((jt * v[2] - l[0]).abs() < 1e-15 && (jt * v[3] - l[1]).abs() < 1e-15);
            // The struck point moves along the impulse with the rigid body's
            // effective mass 1 / (1/m + dz^2/Jt).
            // (to_com's convention: uX + dz gammaY, uY - dz gammaX).
            let vp = [v[0] + dz * v[3], v[1] - dz * v[2]];
            let eff = 0.03 * (1.0 / m + dz * dz / jt);
            assert!((vp[0] - eff * t.direction.cos()).abs() < 1e-12);
            assert!((vp[1] - eff * t.direction.sin()).abs() < 1e-12);
        }
    }

    #[test]
    fn a_strike_off_the_rotor_or_a_bad_rate_is_refused_by_name() {
        let rotor = paper();
        let (lo, hi) = Tap::rotor_span(&rotor.rig);
        // The paper's rotor: about 31 mm long around the CoM at 99.3 mm.
        assert!((hi - lo - 30.6e-3).abs() < 0.1e-3, "{lo} {hi}");
        let mut t = tap(&rotor.rig);
        t.location = 0.05;
        let e = RingDown::new(&rotor, &t, 5e3).unwrap_err().to_string();
        assert!(
            e.contains("tap.location_mm") && e.contains("50") && e.contains("84.00"),
            "{e}"
        );
        t = tap(&rotor.rig);
        t.impulse_n_s = -1.0;
        let e = RingDown::new(&rotor, &t, 5e3).unwrap_err().to_string();
        assert!(e.contains("tap.impulse_n_s") && e.contains("-1"), "{e}");
        let e = RingDown::new(&rotor, &tap(&rotor.rig), 0.0)
            .unwrap_err()
            .to_string();
        assert!(e.contains("daq.sample_rate_hz"), "{e}");
    }

    #[test]
    fn uncracked_modes_have_half_the_loss_factor_as_damping_ratio() {
        for rig in [
            Rig::paper(),
            Rig {
                support_tilt_stiffness: 2e4,
                support_stiffness: 5e6,
                damping_beta: 0.03,
                ..Rig::paper_inboard()
            },
        ] {
            let rotor = Rotor::undamaged(&rig).unwrap();
            let modes = modes_at_rest(&rotor);
            let f = rotor.natural_frequencies_at_rest();
            for (m, f) in modes.iter().zip(f) {
                assert!(
                    (m.damping_ratio - rig.damping_beta / 2.0).abs() < 1e-12,
                    "{m:?}"
                );
                assert!(
                    (m.natural_frequency_hz / f - 1.0).abs() < 1e-12,
                    "{m:?} {f}"
                );
                let fd = f * (1.0 - (rig.damping_beta / 2.0).powi(2)).sqrt();
                assert!((m.damped_frequency_hz / fd - 1.0).abs() < 1e-12);
            }
            // The damping matrix is the modes' own: phi^T D phi is diagonal
            // with 2 zeta omega, and D is symmetric positive definite.
            let d = damping_at_rest(&rotor);
            assert!(d.cholesky().is_some());
            let (omega, phi) = undamped_modes(&rotor);
            let dm = phi.transpose() * d * phi;
            for i in 0..4 {
                for j in 0..4 {
                    let want = if i == j {
                        rig.damping_beta * omega[i]
                    } else {
                        0.0
                    };
                    assert!((dm[(i, j)] - want).abs() < 1e-9 * omega[3], "{dm}");
                }
            }
        }
        // A crack softens K, not K0: the damping ratios rise above beta/2.
        let rig = Rig::paper();
        let c = Crack::new(CrackModel::Notch, 40.0, 6.35, C45Convention::Full, &rig).unwrap();
        let modes = modes_at_rest(&Rotor::new(&rig, &c).unwrap());
        assert!(modes.iter().all(|m| m.damping_ratio > 0.005), "{modes:?}");
        assert!(modes.iter().any(|m| m.damping_ratio > 0.00502), "{modes:?}");
    }

    /// The spectral peaks of the ring-down sit at the damped natural
    /// frequencies of an independent eigen solve. The peak of a decaying
    /// sinusoid's spectrum is biased by the tails of the other mode and of
    /// its own negative-frequency image by O(zeta^2) relative (2.5e-5
    /// here); the sampled transition is exact, so 1e-4 is the tolerance
    /// (an error in the time step or the stiffness fails it a hundredfold).
    #[test]
    fn ring_down_frequencies_are_the_natural_frequencies_at_rest() {
        use rustfft::FftPlanner;
        let rotor = paper();
        let rate = 20e3;
        let n = 60_000; // 3 s: 11 time constants of the slow mode
        let x = record(&rotor, &tap(&rotor.rig), rate, n);
        let sag = RingDown::new(&rotor, &tap(&rotor.rig), rate)
            .unwrap()
            .static_tilt();
        let zeta = rotor.rig.damping_beta / 2.0;
        let f_nat = rotor.natural_frequencies_at_rest();
        for ch in 0..2 {
            let y: Vec<f64> = x.iter().map(|t| t[ch] - sag[ch]).collect();
            let len = 1 << 19;
            let mut buf: Vec<Complex<f64>> = (0..len)
                .map(|k| Complex::new(y.get(k).copied().unwrap_or(0.0), 0.0))
                .collect();
            FftPlanner::new().plan_fft_forward(len).process(&mut buf);
            let df = rate / len as f64;
            // The two largest local maxima of |X| below Nyquist.
            let mag: Vec<f64> = buf[..len / 2].iter().map(|c| c.norm()).collect();
            let mut peaks: Vec<usize> = (1..mag.len() - 1)
                .filter(|&k| mag[k] > mag[k - 1] && mag[k] >= mag[k + 1])
                .collect();
            peaks.sort_by(|&a, &b| mag[b].total_cmp(&mag[a]));
            let mut found: Vec<f64> = peaks[..2]
                .iter()
                .map(|&k| {
                    let dtft = |f: f64| -> f64 {
                        let w = 2.0 * PI * f / rate;
                        y.iter()
                            .enumerate()
                            .map(|(j, v)| Complex::from_polar(*v, -w * j as f64))
                            .sum::<Complex<f64>>()
                            .norm()
                    };
                    let f0 = k as f64 * df;
                    crate::solve::maximize(dtft, f0 - df, f0 + df, 1e-6).0
                })
                .collect();
            found.sort_by(f64::total_cmp);
            for (got, f) in found.iter().zip([f_nat[0], f_nat[2]]) {
                let fd = f * (1.0 - zeta * zeta).sqrt();
                assert!((got / fd - 1.0).abs() < 1e-4, "channel {ch}: {got} vs {fd}");
            }
        }
    }

    /// Each mode decays at zeta omega = beta omega / 2: the Hann-windowed
    /// Fourier sum at a mode's frequency over two windows of equal length
    /// shrinks by exp(-zeta omega dt) between them (exact for one damped
    /// sinusoid; the other mode and the image leak below 1e-5 through the
    /// window), so the decay rate is read to about 1e-4.
    #[test]
    fn each_mode_decays_at_half_the_loss_factor() {
        let rotor = paper();
        let rate = 20e3;
        let x = record(&rotor, &tap(&rotor.rig), rate, 40_000);
        let zeta = rotor.rig.damping_beta / 2.0;
        let f_nat = rotor.natural_frequencies_at_rest();
        // (mode, window length [s], start of the first window [s])
        for (f, win, t0) in [(f_nat[0], 0.5, 0.1), (f_nat[2], 0.05, 0.0)] {
            let fd = f * (1.0 - zeta * zeta).sqrt();
            let len = (win * rate) as usize;
            let k0 = (t0 * rate) as usize;
            let a: f64 = (0..2)
                .map(|ch| {
                    let y: Vec<f64> = x.iter().map(|t| t[ch]).collect();
                    let (p, q) = (
                        hann_dtft(&y, k0, len, fd, rate).norm(),
                        hann_dtft(&y, k0 + len, len, fd, rate).norm(),
                    );
                    (p / q).ln() / win
                })
                .sum::<f64>()
                / 2.0;
            let want = zeta * 2.0 * PI * f;
            assert!((a / want - 1.0).abs() < 1e-3, "{f} Hz: {a} vs {want}");
        }
    }

    /// The rotor leaves the sag with the tilt velocity the strike gives
    /// (three-point difference at 200 kHz: error (omega h)^2 / 3 = 3e-4),
    /// and ends at rest on the static sag of a cantilever with an end load
    /// m g at the CoM: end force m g and moment m g e give the tilt
    /// m g (L^2 / 2 + e L) / EI about Y.
    #[test]
    fn the_ring_down_starts_with_the_strike_and_ends_on_the_sag() {
        let rotor = paper();
        let rig = &rotor.rig;
        let t = tap(rig);
        let rate = 200e3;
        let x = record(&rotor, &t, rate, 3);
        let ei = rig.bending_stiffness();
        let (l, e) = (rig.shaft_length, rig.com_offset);
        let sag = rig.rotor_mass * rig.gravity * (0.5 * l * l + e * l) / ei;
        assert!(
            x[0][0].abs() < 1e-18 && (x[0][1] / sag - 1.0).abs() < 1e-12,
            "{:?}",
            x[0]
        );
        let d = 12e-3;
        let (s, c) = t.direction.sin_cos();
        let want = [
            -d * t.impulse_n_s * s / rig.transverse_inertia,
            d * t.impulse_n_s * c / rig.transverse_inertia,
        ];
        for ch in 0..2 {
            let v = (-3.0 * x[0][ch] + 4.0 * x[1][ch] - x[2][ch]) * rate / 2.0;
            assert!(
                (v / want[ch] - 1.0).abs() < 1e-3,
                "{ch}: {v} vs {}",
                want[ch]
            );
        }
        // 6 s at 2 kHz: the slow mode has decayed by exp(-22).
        let x = record(&rotor, &t, 2e3, 12_000);
        let tail = &x[11_000..];
        let mean = |ch: usize| tail.iter().map(|v| v[ch]).sum::<f64>() / tail.len() as f64;
        assert!(mean(0).abs() < 1e-12 && (mean(1) / sag - 1.0).abs() < 1e-6);
    }
}
