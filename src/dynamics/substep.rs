//! Sub-stepped, event-aware fourth-order Runge-Kutta for runs with loads
//! beyond Eq. (2) ([`super::loads`]): a rub that switches on and off within
//! a revolution, a breathing crack whose stiffness follows the shaft's angle
//! or its own bending, the forces of a misaligned coupling. The exact
//! stepper of [`super::stepper`] cannot carry a state-dependent load, and
//! runs without one keep it.
//!
//! Each sample interval is cut into `m` equal sub-steps, `m` chosen so that
//! the rotor's fastest free motion (its stiffest mode in the rotating frame
//! at the profile's top speed) turns by at most [`MAX_PHASE_PER_STEP`] per
//! sub-step when a load strikes the rotor, [`MAX_SMOOTH_PHASE_PER_STEP`]
//! when none does. While a load is engaged (its switch positive: a rub in
//! contact), a sub-step is cut further, so that the load's own frequency
//! (the contact spring against the rotor's inertia, plus the shaft speed,
//! since the equations are integrated in the rotating frame) turns by at
//! most [`MAX_CONTACT_PHASE_PER_STEP`]: a rub in contact for a fifth of the
//! time pays for the fine steps a fifth of the time. A switch (contact made
//! or lost) leaves the load continuous with a kink, which would cost RK4 its
//! order (second instead of fourth, `tests/physics/rub.rs`); a sub-step over which a
//! switch function changes sign is therefore cut at the switch, located by
//! the Illinois variant of regula falsi on the Runge-Kutta solution itself,
//! and finished from there. Both limits come from the convergence against a
//! fine-step reference (docs/design.md, convention 16). A contact made and
//! lost again inside one free sub-step (a graze shorter than about a
//! sample) is not seen; its penetration is second order in its duration.
//! The steps are allocation-free.

use nalgebra::Vector4;

use super::Rotor;
use super::integrate::{Imbalance, Integrator, Kinematics, SpeedProfile, StateVector};
use super::loads::{Load, ShareTally};

/// Largest rotation [rad] of the rotor's fastest free mode over one
/// sub-step.
pub const MAX_PHASE_PER_STEP: f64 = 0.3;

/// Largest rotation [rad] of the rotor's fastest free mode over one
/// sub-step when no load strikes the rotor (breathing, misalignment): that
/// mode is then driven only quasi-statically by forcing at 4X or below,
/// whose rotating-frame frequencies turn by at most 0.25 rad per sub-step
/// at 10 kHz and 70 Hz, where RK4's relative frequency error,
/// (h w)^4 / 120, is below 4e-5. The tests that pin it: the breathing
/// crack fully open against the exact stepper through the 2X resonance
/// (`tests/physics/breathing.rs`), the misaligned coupling against harmonic
/// balance (`tests/physics/misalignment.rs`), and no load against the exact
/// stepper (below).
pub const MAX_SMOOTH_PHASE_PER_STEP: f64 = 0.7;

/// Largest rotation [rad] of an engaged load's own mode over one sub-step.
pub const MAX_CONTACT_PHASE_PER_STEP: f64 = 0.15;

/// Switches located within one sub-step at most; more means a chattering
/// contact, which is then stepped through without further cuts.
const MAX_EVENTS_PER_STEP: usize = 4;

/// Iterations of the switch search at most; each shrinks the bracket by a
/// factor of two or better.
const EVENT_ITERATIONS: usize = 60;

/// Width of the bracket [fraction of the sub-step] at which the switch
/// search stops: a cut this far past the switch straddles the kink by a
/// negligible amount.
const EVENT_TOLERANCE: f64 = 1e-9;

/// The RK4 stepper of a rotor with loads.
#[derive(Debug)]
pub struct SubStepper {
    rhs: Integrator,
    inv_mass: Vector4<f64>,
    loads: Vec<Box<dyn Load>>,
    h: f64,
    substeps: u32,
    /// Pieces each sub-step is cut into while a load is engaged.
    contact_split: u32,
    events: bool,
    /// Each load's switch value at the start of the current piece.
    g_start: Vec<f64>,
    /// Each load's switch value at the end of a trial step.
    g_end: Vec<f64>,
    /// Time [s] each load has spent with its switch positive.
    engaged: Vec<f64>,
    /// Each load's [`Load::share`] over the samples stepped from.
    shares: Vec<ShareTally>,
    /// Switches located so far.
    located: u64,
}

/// How finely a [`SubStepper`] steps.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Resolution {
    /// Sub-steps per sample.
    pub substeps: u32,
    /// Pieces each sub-step is cut into while a load is engaged.
    pub contact_split: u32,
}

impl SubStepper {
    /// A stepper for samples every `1 / sample_rate` seconds through
    /// speeds up to `top_speed_hz`.
    pub fn new(
        rotor: &Rotor,
        imbalance: Imbalance,
        loads: Vec<Box<dyn Load>>,
        sample_rate: f64,
        top_speed_hz: f64,
    ) -> Self {
        let r = resolution(rotor, &loads, sample_rate, top_speed_hz);
        Self::with_resolution(rotor, imbalance, loads, sample_rate, r)
    }

    /// A stepper with `substeps` equal sub-steps per sample whether or not
    /// a load is engaged (the fine-step references of the tests).
    pub fn with_substeps(
        rotor: &Rotor,
        imbalance: Imbalance,
        loads: Vec<Box<dyn Load>>,
        sample_rate: f64,
        substeps: u32,
    ) -> Self {
        let r = Resolution {
            substeps,
            contact_split: 1,
        };
        Self::with_resolution(rotor, imbalance, loads, sample_rate, r)
    }

    /// A stepper at a given resolution.
    pub fn with_resolution(
        rotor: &Rotor,
        imbalance: Imbalance,
        loads: Vec<Box<dyn Load>>,
        sample_rate: f64,
        r: Resolution,
    ) -> Self {
        let n = loads.len();
        SubStepper {
            rhs: Integrator::new(rotor, imbalance),
            inv_mass: rotor.mass.diagonal().map(|v| 1.0 / v),
            loads,
            h: 1.0 / sample_rate,
            substeps: r.substeps.max(1),
            contact_split: r.contact_split.max(1),
            events: true,
            g_start: vec![0.0; n],
            g_end: vec![0.0; n],
            engaged: vec![0.0; n],
            shares: vec![ShareTally::default(); n],
            located: 0,
        }
    }

    /// The same stepper with its switch location on or off: off, it steps
    /// straight over every kink of the loads (the comparison that shows
    /// what the location buys).
    pub fn with_events(mut self, on: bool) -> Self {
        self.events = on;
        self
    }

    /// How finely the stepper steps.
    pub fn resolution(&self) -> Resolution {
        Resolution {
            substeps: self.substeps,
            contact_split: self.contact_split,
        }
    }

    /// Sub-steps per sample out of contact.
    pub fn substeps(&self) -> u32 {
        self.substeps
    }

    /// The loads, in the order given.
    pub fn loads(&self) -> &[Box<dyn Load>] {
        &self.loads
    }

    /// Time [s] each load (in the order of [`loads`](Self::loads)) has been
    /// engaged, its switch positive, over the steps so far; exact up to the
    /// location of the switches (to [`EVENT_TOLERANCE`] of a sub-step), or
    /// to a sub-step with the events off.
    pub fn engaged_s(&self) -> &[f64] {
        &self.engaged
    }

    /// Each load's [`Load::share`] (in the order of [`loads`](Self::loads))
    /// over the samples stepped from so far; empty tallies for loads
    /// without one.
    pub fn shares(&self) -> &[ShareTally] {
        &self.shares
    }

    /// Switches located so far.
    pub fn events_located(&self) -> u64 {
        self.located
    }

    /// y' with every load added, with the forcing at the time given.
    #[inline]
    fn derivative(&self, kin: Kinematics, force: &Vector4<f64>, y: &StateVector) -> StateVector {
        let mut d = self.rhs.derivative_with(kin, force, y);
        let mut f = Vector4::zeros();
        for l in &self.loads {
            f += l.force(&kin, y);
        }
        for i in 0..4 {
            d[i + 4] += f[i] * self.inv_mass[i];
        }
        d
    }

    /// One classical RK4 step; the middle two stages share their time, and
    /// so their kinematics and forcing.
    #[inline]
    fn rk4(&self, profile: &impl SpeedProfile, t: f64, dt: f64, y: &StateVector) -> StateVector {
        let k0 = profile.at(t);
        let kh = profile.at(t + 0.5 * dt);
        let k1 = profile.at(t + dt);
        let sc0 = k0.angle.sin_cos();
        let f0 = self.rhs.forcing_at(k0, sc0);
        let fh = self.rhs.forcing_at(kh, turned(sc0, k0.angle, kh.angle));
        let f1 = self.rhs.forcing_at(k1, turned(sc0, k0.angle, k1.angle));
        let a = self.derivative(k0, &f0, y);
        let b = self.derivative(kh, &fh, &(y + a * (0.5 * dt)));
        let c = self.derivative(kh, &fh, &(y + b * (0.5 * dt)));
        let d = self.derivative(k1, &f1, &(y + c * dt));
        y + (a + b * 2.0 + c * 2.0 + d) * (dt / 6.0)
    }

    /// Each load's switch value at (kin, y) into `g` (0 for a load without
    /// one).
    fn switches(loads: &[Box<dyn Load>], g: &mut [f64], kin: &Kinematics, y: &StateVector) {
        for (g, l) in g.iter_mut().zip(loads) {
            *g = l.switch(kin, y).unwrap_or(0.0);
        }
    }

    /// Counts `span` towards every load engaged at the start of the piece.
    fn account(&mut self, span: f64) {
        for (e, g) in self.engaged.iter_mut().zip(&self.g_start) {
            if *g > 0.0 {
                *e += span;
            }
        }
    }

    /// The root of load `i`'s switch along the Runge-Kutta solution from
    /// `from` = (t, y) over `(0, span)`, where its values at the ends are
    /// `g` = (g0, g1) of opposite signs and the state at the far end is
    /// `y_end`: the end of the final bracket on the far side of the root,
    /// and the state there.
    ///
    /// `s -> rk4(t, s)` is a smooth continuation of the solution from the
    /// side of y (it does not see the kink), so its crossing of the switch
    /// is where the true solution meets it, to RK4's order. The search is
    /// the Illinois variant of regula falsi, which converges superlinearly
    /// and never leaves the bracket.
    fn locate(
        &self,
        profile: &impl SpeedProfile,
        i: usize,
        from: (f64, &StateVector),
        span: f64,
        g: (f64, f64),
        y_end: &StateVector,
    ) -> (f64, StateVector) {
        let (t, y) = from;
        let load = &self.loads[i];
        let (mut lo, mut hi, mut glo, mut ghi) = (0.0, span, g.0, g.1);
        let mut y_hi = *y_end;
        let mut side = 0i8;
        for _ in 0..EVENT_ITERATIONS {
            if hi - lo <= EVENT_TOLERANCE * span {
                break;
            }
            let mut s = (lo * ghi - hi * glo) / (ghi - glo);
            if !(s > lo && s < hi) {
                s = 0.5 * (lo + hi);
            }
            let ys = self.rk4(profile, t, s, y);
            let gs = load.switch(&profile.at(t + s), &ys).unwrap_or(0.0);
            if (gs > 0.0) == (glo > 0.0) {
                lo = s;
                glo = gs;
                if side == -1 {
                    ghi *= 0.5;
                }
                side = -1;
            } else {
                hi = s;
                ghi = gs;
                y_hi = ys;
                if side == 1 {
                    glo *= 0.5;
                }
                side = 1;
            }
        }
        (hi, y_hi)
    }

    /// One piece from t to t + dt, cut at every switch inside it; `g_start`
    /// holds the switches at (t, y) on entry and at the end on return.
    fn advance(
        &mut self,
        profile: &impl SpeedProfile,
        mut t: f64,
        dt: f64,
        y: &StateVector,
    ) -> StateVector {
        let end = t + dt;
        let mut y = *y;
        for _ in 0..MAX_EVENTS_PER_STEP {
            let span = end - t;
            let y1 = self.rk4(profile, t, span, &y);
            let k1 = profile.at(end);
            Self::switches(&self.loads, &mut self.g_end, &k1, &y1);
            // The earliest switch inside the piece, if any.
            let mut cut: Option<(f64, StateVector)> = None;
            if self.events {
                for i in 0..self.loads.len() {
                    let (g0, g1) = (self.g_start[i], self.g_end[i]);
                    if (g0 > 0.0) == (g1 > 0.0) {
                        continue;
                    }
                    let (s, ys) = self.locate(profile, i, (t, &y), span, (g0, g1), &y1);
                    if cut.is_none_or(|(best, _)| s < best) {
                        cut = Some((s, ys));
                    }
                }
            }
            let Some((s, ys)) = cut else {
                self.account(span);
                std::mem::swap(&mut self.g_start, &mut self.g_end);
                return y1;
            };
            self.located += 1;
            // The piece up to the switch lies on the side of its start; the
            // rest of the step starts just past it, on the other side.
            self.account(s);
            t += s;
            y = ys;
            Self::switches(&self.loads, &mut self.g_start, &profile.at(t), &y);
            if end - t <= 1e-12 * dt {
                return y;
            }
        }
        let span = end - t;
        let y1 = self.rk4(profile, t, span, &y);
        self.account(span);
        Self::switches(&self.loads, &mut self.g_start, &profile.at(end), &y1);
        y1
    }

    /// One sub-step from t to t + dt: a single RK4 step while no load is
    /// engaged at either end, else [`contact_split`](Resolution) event-aware
    /// pieces (a trial step that ends engaged is thrown away and redone).
    fn substep(
        &mut self,
        profile: &impl SpeedProfile,
        t: f64,
        dt: f64,
        y: &StateVector,
    ) -> StateVector {
        let engaged = |g: &[f64]| g.iter().any(|&g| g > 0.0);
        if self.contact_split > 1 && !engaged(&self.g_start) {
            let y1 = self.rk4(profile, t, dt, y);
            Self::switches(&self.loads, &mut self.g_end, &profile.at(t + dt), &y1);
            if !engaged(&self.g_end) {
                std::mem::swap(&mut self.g_start, &mut self.g_end);
                return y1;
            }
        }
        if self.contact_split == 1 {
            return self.advance(profile, t, dt, y);
        }
        let piece = dt / f64::from(self.contact_split);
        let mut y = *y;
        for i in 0..self.contact_split {
            y = self.advance(profile, t + f64::from(i) * piece, piece, &y);
        }
        y
    }

    /// Advances the state from sample `k` to `k + 1`.
    #[inline]
    pub fn step(&mut self, profile: &impl SpeedProfile, k: u64, y: &StateVector) -> StateVector {
        let dt = self.h / f64::from(self.substeps);
        let t0 = k as f64 * self.h;
        let kin = profile.at(t0);
        for (tally, l) in self.shares.iter_mut().zip(&self.loads) {
            if let Some(share) = l.share(&kin, y) {
                tally.push(share);
            }
        }
        Self::switches(&self.loads, &mut self.g_start, &kin, y);
        let mut y = *y;
        for j in 0..self.substeps {
            y = self.substep(profile, t0 + f64::from(j) * dt, dt, &y);
        }
        y
    }
}

/// (sin, cos) of the angle `to`, given (sin, cos) of the angle `from`: the
/// rotation by the short turn between them by its Taylor series (exact to
/// rounding for turns below 0.05 rad, which a sub-step's never exceeds at
/// the shaft speeds the scenarios allow), which is cheaper than a fresh
/// `sin_cos` of a large angle.
#[inline]
fn turned((s0, c0): (f64, f64), from: f64, to: f64) -> (f64, f64) {
    let d = to - from;
    if d.abs() > 0.05 {
        return to.sin_cos();
    }
    let d2 = d * d;
    // Truncation d^9 / 9! and d^10 / 10!: below 1e-17 at 0.05 rad.
    let sd = d * (1.0 - d2 / 6.0 * (1.0 - d2 / 20.0 * (1.0 - d2 / 42.0 * (1.0 - d2 / 72.0))));
    let cd = 1.0 - d2 / 2.0 * (1.0 - d2 / 12.0 * (1.0 - d2 / 30.0 * (1.0 - d2 / 56.0)));
    (s0 * cd + c0 * sd, c0 * cd - s0 * sd)
}

/// The resolution for a rotor with `loads` at `sample_rate` through speeds
/// up to `top_speed_hz`. A load's own frequency counts with the top shaft
/// speed added (a motion fixed in the inertial frame turns faster by up to
/// the shaft speed in the rotating frame, where the equations are
/// integrated). The sub-steps resolve, at [`MAX_PHASE_PER_STEP`], the faster
/// of the rotor's fastest free mode and the loads' own frequencies: a
/// contact stiffer than the rotor's fastest mode strikes it in impacts short
/// against its period, and it rings on after the contact opens. While a load
/// is engaged, each sub-step is cut into pieces short enough that the load's
/// frequency turns by at most [`MAX_CONTACT_PHASE_PER_STEP`] in each.
pub fn resolution(
    rotor: &Rotor,
    loads: &[Box<dyn Load>],
    sample_rate: f64,
    top_speed_hz: f64,
) -> Resolution {
    let spin = super::hz_to_rad(top_speed_hz.max(0.0));
    let own = loads
        .iter()
        .map(|l| l.stiffest_rad_s())
        .filter(|&w| w > 0.0)
        .map(|w| w + spin)
        .fold(0.0, f64::max);
    let free = fastest_rotating_mode(rotor, top_speed_hz).max(own);
    let phase = if loads.iter().any(|l| l.impacts()) {
        MAX_PHASE_PER_STEP
    } else {
        MAX_SMOOTH_PHASE_PER_STEP
    };
    let substeps = ((free / sample_rate / phase).ceil() as u32).max(1);
    let dt = 1.0 / (sample_rate * f64::from(substeps));
    let contact_split = ((own * dt / MAX_CONTACT_PHASE_PER_STEP).ceil() as u32).max(1);
    Resolution {
        substeps,
        contact_split,
    }
}

/// The largest angular frequency [rad/s] of the rotor's free motion in the
/// rotating frame, where the equations are integrated, over speeds up to
/// `top_speed_hz`: at rest and at the top speed (the tilt mode's gyroscopic
/// stiffening grows monotonically with speed).
pub fn fastest_rotating_mode(rotor: &Rotor, top_speed_hz: f64) -> f64 {
    let mut w = super::hz_to_rad(rotor.natural_frequencies_at_rest()[3]);
    let modes = rotor.modes(top_speed_hz.max(0.0));
    for m in modes.forward.iter().chain(&modes.backward) {
        w = w.max(super::hz_to_rad(m.rotating_hz.abs()));
    }
    w
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_short_turn_rotates_sin_and_cos_to_rounding() {
        for (from, d) in [
            (0.0f64, 0.01),
            (1.0e4, -0.049),
            (3.7, 0.0),
            (-2.0, 0.03),
            (5.0, 0.2),
        ] {
            let to = from + d;
            let (s, c) = turned(from.sin_cos(), from, to);
            let (se, ce) = to.sin_cos();
            assert!(
                (s - se).abs() < 4e-16 && (c - ce).abs() < 4e-16,
                "{from} {d}: {s} {se} {c} {ce}"
            );
        }
    }
    use crate::crack::{C45Convention, Crack, CrackModel};
    use crate::dynamics::integrate::LinearRamp;
    use crate::dynamics::stepper::{Stepper, steady_initial_state};
    use crate::rig::Rig;

    #[test]
    fn with_no_load_it_agrees_with_the_exact_stepper_through_the_2x_resonance() {
        let rig = Rig::paper();
        let crack = Crack::new(CrackModel::Gfc, 40.0, 6.35, C45Convention::Full, &rig).unwrap();
        let rotor = Rotor::new(&rig, &crack).unwrap();
        let imb = Imbalance {
            mass_eccentricity: 2e-5,
            phase: 1.0,
        };
        let profile = LinearRamp {
            start: crate::dynamics::hz_to_rad(53.5),
            accel: crate::dynamics::hz_to_rad(0.5),
        };
        let fs = 10_000.0;
        let mut sub = SubStepper::new(&rotor, imb, Vec::new(), fs, 56.0);
        assert_eq!(sub.substeps(), 1, "the paper rig at 10 kHz, no impacts");
        let mut exact = Stepper::new(&rotor, imb, fs, &profile);
        let y0 = steady_initial_state(&rotor, imb, 53.5, 0.0);
        let (mut ya, mut yb) = (y0, y0);
        let mut worst: f64 = 0.0;
        for k in 0..(2.0 * fs) as u64 {
            ya = sub.step(&profile, k, &ya);
            yb = exact.step(&profile, k, &yb);
            let scale = yb.fixed_rows::<4>(0).norm();
            worst = worst.max((ya - yb).fixed_rows::<4>(0).norm() / scale);
        }
        // The exact stepper's own bound through this ramp is 2e-5 (its knot
        // blend); RK4 at these sub-steps adds less than that.
        assert!(worst < 2e-5, "worst relative difference {worst:e}");
    }
}
