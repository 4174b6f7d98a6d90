//! Speed profiles: the `[speed]` plan of a scenario (a ramp, a dwell-step
//! sequence or a constant speed) turned into a piecewise-linear shaft speed
//! n(t) with its exact angle theta(t) = integral of n dt, which the run-up
//! integrator needs for the gravity forcing and the frame transform (docs/design.md,
//! convention 8).
//!
//! A profile is planned once and then evaluated at every integrator stage, so
//! [`Profile::at`] is a binary search over precomputed segment starts with
//! closed-form integrals: O(log segments) and allocation-free.

use std::f64::consts::TAU;

use crate::dynamics::integrate::{Kinematics, SpeedProfile};

/// What the `[speed]` table asks for, validated and in Hz and seconds.
#[derive(Debug, Clone, PartialEq)]
pub enum SpeedPlan {
    /// A linear run-up (end above start) or coast-down (end below start).
    Ramp {
        start_hz: f64,
        end_hz: f64,
        rate_hz_per_s: f64,
    },
    /// Steps through `levels_hz` in order: at each level the speed settles
    /// for `settle_s`, then holds for `record_s` (the steady-state window an
    /// analyzer uses); between levels it ramps at `transition_rate_hz_per_s`.
    Dwell {
        levels_hz: Vec<f64>,
        settle_s: f64,
        record_s: f64,
        transition_rate_hz_per_s: f64,
    },
    /// One speed for the whole run.
    Constant { speed_hz: f64, duration_s: f64 },
    /// The rotor at rest, struck at t = 0 and recorded for `record_s`
    /// (a tap test; the strike is the scenario's `[tap]`).
    Tap { record_s: f64 },
}

/// The profiles by name, without their parameters: the one table of the
/// names `speed.profile` takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum PlanKind {
    Ramp,
    Dwell,
    Constant,
    Tap,
}

impl SpeedPlan {
    /// The profile without its parameters.
    pub fn kind(&self) -> PlanKind {
        match self {
            SpeedPlan::Ramp { .. } => PlanKind::Ramp,
            SpeedPlan::Dwell { .. } => PlanKind::Dwell,
            SpeedPlan::Constant { .. } => PlanKind::Constant,
            SpeedPlan::Tap { .. } => PlanKind::Tap,
        }
    }

    /// The name used for `speed.profile` in scenario files.
    pub fn name(&self) -> String {
        crate::names::name(&self.kind())
    }
}

/// What a stretch of the profile is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SegmentKind {
    /// The whole of a ramp plan.
    Ramp,
    /// A dwell plan's ramp from one level to the next.
    Transition,
    /// A dwell level while its transient dies out.
    Settle,
    /// A dwell level once it is steady: the window to analyse.
    Record,
    /// The whole of a constant plan.
    Constant,
    /// The whole of a tap test: the rotor at rest.
    Rest,
}

/// One linear piece of the speed profile.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    /// Start time [s].
    pub start_s: f64,
    /// End time [s].
    pub end_s: f64,
    pub kind: SegmentKind,
    /// Shaft speed at `start_s` [Hz].
    pub speed_hz_start: f64,
    /// Shaft speed at `end_s` [Hz].
    pub speed_hz_end: f64,
}

impl Segment {
    pub fn duration_s(&self) -> f64 {
        self.end_s - self.start_s
    }

    /// Angular acceleration of the shaft in Hz/s.
    pub fn slope_hz_per_s(&self) -> f64 {
        (self.speed_hz_end - self.speed_hz_start) / self.duration_s()
    }
}

/// The evaluation data of one segment, kept apart from [`Segment`] so the hot
/// path never divides and theta(t) is continuous by construction.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Piece {
    t0: f64,
    /// Speed at t0 [Hz].
    f0: f64,
    /// [Hz/s].
    slope: f64,
    /// theta at t0 [rad].
    theta0: f64,
}

/// A piecewise-linear speed profile starting at t = 0 with theta(0) = 0.
/// Before t = 0 and after the end it holds the first and last speed.
#[derive(Debug, Clone, PartialEq)]
pub struct Profile {
    segments: Vec<Segment>,
    pieces: Vec<Piece>,
    end_s: f64,
    start_hz: f64,
    end_hz: f64,
    end_theta: f64,
}

impl Profile {
    /// Plans the segments of `plan`. Zero-length segments (a dwell with
    /// `settle_s = 0`, a transition between equal levels) are left out so
    /// that every segment has a well-defined slope.
    pub fn new(plan: &SpeedPlan) -> Profile {
        let mut b = Builder::default();
        match plan {
            SpeedPlan::Ramp {
                start_hz,
                end_hz,
                rate_hz_per_s,
            } => {
                b.ramp(SegmentKind::Ramp, *start_hz, *end_hz, *rate_hz_per_s);
            }
            SpeedPlan::Dwell {
                levels_hz,
                settle_s,
                record_s,
                transition_rate_hz_per_s,
            } => {
                let mut previous: Option<f64> = None;
                for &level in levels_hz {
                    if let Some(p) = previous {
                        b.ramp(SegmentKind::Transition, p, level, *transition_rate_hz_per_s);
                    }
                    b.hold(SegmentKind::Settle, level, *settle_s);
                    b.hold(SegmentKind::Record, level, *record_s);
                    previous = Some(level);
                }
            }
            SpeedPlan::Constant {
                speed_hz,
                duration_s,
            } => b.hold(SegmentKind::Constant, *speed_hz, *duration_s),
            SpeedPlan::Tap { record_s } => b.hold(SegmentKind::Rest, 0.0, *record_s),
        }
        let first_hz = match plan {
            SpeedPlan::Ramp { start_hz, .. } => *start_hz,
            SpeedPlan::Dwell { levels_hz, .. } => levels_hz.first().copied().unwrap_or(0.0),
            SpeedPlan::Constant { speed_hz, .. } => *speed_hz,
            SpeedPlan::Tap { .. } => 0.0,
        };
        b.finish(first_hz)
    }

    /// Length of the run [s].
    pub fn duration_s(&self) -> f64 {
        self.end_s
    }

    pub fn segments(&self) -> &[Segment] {
        &self.segments
    }

    /// The steady windows of a dwell plan, in time order.
    pub fn record_windows(&self) -> impl Iterator<Item = &Segment> {
        self.segments
            .iter()
            .filter(|s| s.kind == SegmentKind::Record)
    }

    /// Highest shaft speed anywhere in the profile [Hz].
    pub fn max_speed_hz(&self) -> f64 {
        self.segments
            .iter()
            .map(|s| s.speed_hz_start.max(s.speed_hz_end))
            .fold(self.start_hz, f64::max)
    }

    /// Lowest shaft speed anywhere in the profile [Hz].
    pub fn min_speed_hz(&self) -> f64 {
        self.segments
            .iter()
            .map(|s| s.speed_hz_start.min(s.speed_hz_end))
            .fold(self.start_hz, f64::min)
    }

    /// Shaft speed at time `t` [Hz].
    pub fn speed_hz_at(&self, t: f64) -> f64 {
        match self.piece(t) {
            Some(p) => p.f0 + p.slope * (t - p.t0),
            None if t < 0.0 => self.start_hz,
            None => self.end_hz,
        }
    }

    /// The piece in force at `t`; at a boundary, the one that starts there.
    #[inline]
    fn piece(&self, t: f64) -> Option<&Piece> {
        if !(t >= 0.0 && t < self.end_s) {
            return None;
        }
        let i = self.pieces.partition_point(|p| p.t0 <= t);
        self.pieces.get(i.wrapping_sub(1))
    }
}

impl SpeedProfile for Profile {
    #[inline]
    fn at(&self, t: f64) -> Kinematics {
        let (angle, hz, slope) = match self.piece(t) {
            Some(p) => {
                let tau = t - p.t0;
                let angle = p.theta0 + TAU * tau * (p.f0 + 0.5 * p.slope * tau);
                (angle, p.f0 + p.slope * tau, p.slope)
            }
            None if t < 0.0 => (TAU * self.start_hz * t, self.start_hz, 0.0),
            None => (
                self.end_theta + TAU * self.end_hz * (t - self.end_s),
                self.end_hz,
                0.0,
            ),
        };
        Kinematics {
            angle,
            speed: TAU * hz,
            accel: TAU * slope,
        }
    }
}

/// Lays segments end to end.
#[derive(Default)]
struct Builder {
    segments: Vec<Segment>,
    t: f64,
}

impl Builder {
    fn push(&mut self, kind: SegmentKind, f0: f64, f1: f64, duration: f64) {
        // Also drops NaN durations of unvalidated plans.
        if !duration.is_finite() || duration <= 0.0 {
            return;
        }
        let start_s = self.t;
        self.t += duration;
        self.segments.push(Segment {
            start_s,
            end_s: self.t,
            kind,
            speed_hz_start: f0,
            speed_hz_end: f1,
        });
    }

    fn ramp(&mut self, kind: SegmentKind, f0: f64, f1: f64, rate: f64) {
        self.push(kind, f0, f1, (f1 - f0).abs() / rate);
    }

    fn hold(&mut self, kind: SegmentKind, f: f64, duration: f64) {
        self.push(kind, f, f, duration);
    }

    fn finish(self, first_hz: f64) -> Profile {
        let mut pieces = Vec::with_capacity(self.segments.len());
        let mut theta = 0.0;
        for s in &self.segments {
            let slope = s.slope_hz_per_s();
            pieces.push(Piece {
                t0: s.start_s,
                f0: s.speed_hz_start,
                slope,
                theta0: theta,
            });
            // The same expression `at` uses at the segment's end, so theta
            // carries over to the next segment without a jump.
            let d = s.end_s - s.start_s;
            theta += TAU * d * (s.speed_hz_start + 0.5 * slope * d);
        }
        let start_hz = self.segments.first().map_or(first_hz, |s| s.speed_hz_start);
        let end_hz = self.segments.last().map_or(start_hz, |s| s.speed_hz_end);
        Profile {
            end_s: self.t,
            segments: self.segments,
            pieces,
            start_hz,
            end_hz,
            end_theta: theta,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ramp(start_hz: f64, end_hz: f64, rate_hz_per_s: f64) -> Profile {
        Profile::new(&SpeedPlan::Ramp {
            start_hz,
            end_hz,
            rate_hz_per_s,
        })
    }

    fn dwell() -> Profile {
        Profile::new(&SpeedPlan::Dwell {
            levels_hz: vec![53.5, 53.55, 53.6, 53.6, 53.4],
            settle_s: 3.0,
            record_s: 2.0,
            transition_rate_hz_per_s: 2.0,
        })
    }

    /// Samples t densely over the profile and a little beyond both ends,
    /// including every segment boundary.
    fn times(p: &Profile) -> Vec<f64> {
        let mut t: Vec<f64> = (0..=4000)
            .map(|i| -0.5 + (p.duration_s() + 1.0) * i as f64 / 4000.0)
            .collect();
        t.extend(p.segments().iter().flat_map(|s| [s.start_s, s.end_s]));
        t
    }

    fn check_theta_is_integral_of_speed(p: &Profile) {
        assert_eq!(p.at(0.0).angle, 0.0);
        let h = 1e-4;
        for t in times(p) {
            let (a, b, mid) = (p.at(t - h), p.at(t + h), p.at(t));
            // Continuity: no jump across a boundary beyond what the speed
            // can turn in 2h.
            assert!(
                (b.angle - a.angle).abs() <= 2.0 * h * TAU * 501.0,
                "jump at {t}"
            );
            // Central difference of theta equals the mean speed over the
            // interval, which for a piecewise-linear speed is exact up to
            // round-off when the interval lies in one segment, and within
            // O(h * slope) across a corner.
            let fd = (b.angle - a.angle) / (2.0 * h);
            let mean = 0.5 * (a.speed + b.speed);
            assert!(
                (fd - mean).abs() < 1e-6 * mid.speed + 2.0 * h * 30.0,
                "t {t}: {fd} vs {mean}"
            );
            assert!((mid.speed - TAU * p.speed_hz_at(t)).abs() < 1e-9);
        }
    }

    #[test]
    fn ramp_duration_speeds_and_acceleration() {
        let p = ramp(45.0, 70.0, 0.25);
        assert_eq!(p.duration_s(), 100.0);
        assert_eq!(p.segments().len(), 1);
        assert_eq!((p.min_speed_hz(), p.max_speed_hz()), (45.0, 70.0));
        assert!((p.speed_hz_at(40.0) - 55.0).abs() < 1e-12);
        let k = p.at(40.0);
        assert!((k.accel - TAU * 0.25).abs() < 1e-12);
        // theta = 2 pi (f0 t + rate t^2 / 2)
        let expect = TAU * (45.0 * 40.0 + 0.5 * 0.25 * 1600.0);
        assert!((k.angle - expect).abs() < 1e-9 * expect);
        check_theta_is_integral_of_speed(&p);
    }

    #[test]
    fn beyond_the_end_holds_the_last_speed() {
        let p = ramp(45.0, 70.0, 0.25);
        let end = p.at(100.0);
        let later = p.at(110.0);
        assert_eq!(end.speed, TAU * 70.0);
        assert_eq!(end.accel, 0.0);
        assert_eq!(later.speed, TAU * 70.0);
        assert!((later.angle - end.angle - TAU * 700.0).abs() < 1e-6);
        let before = p.at(-1.0);
        assert_eq!((before.speed, before.accel), (TAU * 45.0, 0.0));
    }

    #[test]
    fn coast_down_runs_backwards() {
        let p = ramp(62.0, 45.0, 0.25);
        assert_eq!(p.duration_s(), 68.0);
        assert_eq!((p.min_speed_hz(), p.max_speed_hz()), (45.0, 62.0));
        assert!(p.at(10.0).accel < 0.0);
        assert!((p.speed_hz_at(68.0) - 45.0).abs() < 1e-12);
        assert!(p.speed_hz_at(30.0) < p.speed_hz_at(20.0));
        check_theta_is_integral_of_speed(&p);
    }

    #[test]
    fn dwell_records_where_the_speed_is_constant() {
        let p = dwell();
        // 5 levels x (settle + record), 3 transitions (one pair of levels is
        // equal, so its transition has no length).
        let kinds: Vec<_> = p.segments().iter().map(|s| s.kind).collect();
        assert_eq!(
            kinds
                .iter()
                .filter(|k| **k == SegmentKind::Transition)
                .count(),
            3
        );
        let transition_s = (0.05 + 0.05 + 0.2) / 2.0;
        assert!((p.duration_s() - (25.0 + transition_s)).abs() < 1e-9);
        let windows: Vec<_> = p.record_windows().collect();
        assert_eq!(windows.len(), 5);
        for (w, level) in windows.iter().zip([53.5, 53.55, 53.6, 53.6, 53.4]) {
            assert_eq!(w.duration_s(), 2.0);
            for i in 0..=20 {
                let t = w.start_s + w.duration_s() * i as f64 / 20.0;
                let t = t.min(w.end_s - 1e-9);
                assert_eq!(p.speed_hz_at(t), level);
                assert_eq!(p.at(t).accel, 0.0);
            }
        }
        // The speed changes only in transitions.
        for s in p.segments() {
            let moving = s.speed_hz_start != s.speed_hz_end;
            assert_eq!(moving, s.kind == SegmentKind::Transition, "{s:?}");
        }
        check_theta_is_integral_of_speed(&p);
    }

    #[test]
    fn boundaries_use_the_segment_that_starts_there() {
        let p = dwell();
        let transition = p.segments()[2];
        assert_eq!(transition.kind, SegmentKind::Transition);
        assert!(p.at(transition.start_s).accel > 0.0);
        assert_eq!(p.at(transition.end_s).accel, 0.0);
        // Segments tile the run.
        for w in p.segments().windows(2) {
            assert_eq!(w[0].end_s, w[1].start_s);
        }
    }

    #[test]
    fn constant_speed_is_linear_angle() {
        let p = Profile::new(&SpeedPlan::Constant {
            speed_hz: 53.9,
            duration_s: 2.0,
        });
        assert_eq!(p.duration_s(), 2.0);
        let k = p.at(1.5);
        assert!((k.angle - TAU * 53.9 * 1.5).abs() < 1e-12);
        assert_eq!(k.accel, 0.0);
        check_theta_is_integral_of_speed(&p);
    }
}
