//! The probes as installed on the rig, which the acquisition chain uses to
//! turn tilts into gaps: each probe with its own angle, static gap and
//! sensitivity (the rig as built, `[as_built.probes]`), and the runout each
//! one reads (`[runout]`). The monitoring side never sees this: it converts
//! the volts back with the nominal [`ProbeArray`] of the calibration record,
//! so an installation error shows up in the data the way it does on a real
//! machine, as a small gain and direction error of the rebuilt tilts.
//!
//! Runout is what a probe reads that is not the rotor's motion: mechanical
//! (the target surface's form, scratches) and electrical (conductivity and
//! permeability variations of the target). Both are patterns fixed on the
//! rotating target, so each adds `sum_h a_h cos(h theta + phi_h)` to the
//! probe's apparent gap at shaft angle theta, independent of speed
//! (docs/design.md, "The rig as built").

use std::f64::consts::TAU;

use serde::Serialize;

use super::probes::ProbeArray;

/// One order of a probe's runout: `amplitude cos(order theta + phase)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RunoutTerm {
    pub order: u32,
    /// Peak gap amplitude [m].
    pub amplitude: f64,
    /// Phase at theta = 0 [rad].
    pub phase: f64,
}

/// The three probes as mounted, with their runout.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Installation {
    /// Radius of the probe circle [m] (the nominal one: the mounting ring).
    pub radius: f64,
    /// Polar angle of each probe [rad].
    pub angles: [f64; 3],
    /// Static gap of each probe [m].
    pub gaps: [f64; 3],
    /// Sensitivity of each probe [V/m].
    pub sensitivities: [f64; 3],
    /// Linear range shared by the probes (lo, hi) [m].
    pub linear_range: (f64, f64),
    /// Runout per probe.
    pub runout: [Vec<RunoutTerm>; 3],
    #[serde(skip)]
    sin_cos: [(f64, f64); 3],
}

impl Installation {
    /// Probes mounted exactly as the data sheet says, with no runout.
    pub fn nominal(p: &ProbeArray) -> Installation {
        Installation::new(
            p.radius,
            p.angles,
            [p.gap; 3],
            [p.sensitivity; 3],
            p.linear_range,
            Default::default(),
        )
    }

    pub fn new(
        radius: f64,
        angles: [f64; 3],
        gaps: [f64; 3],
        sensitivities: [f64; 3],
        linear_range: (f64, f64),
        runout: [Vec<RunoutTerm>; 3],
    ) -> Installation {
        Installation {
            radius,
            angles,
            gaps,
            sensitivities,
            linear_range,
            runout,
            sin_cos: angles.map(f64::sin_cos),
        }
    }

    /// Runout gap of probe `k` at shaft angle `theta` [m].
    #[inline]
    pub fn runout_gap(&self, k: usize, theta: f64) -> f64 {
        self.runout[k]
            .iter()
            .map(|r| r.amplitude * (f64::from(r.order) * theta.rem_euclid(TAU) + r.phase).cos())
            .sum()
    }

    /// Apparent gap at each probe [m]: static gap, tilt (the same sign
    /// convention as [`ProbeArray::gaps`]), axial offset `dz` and runout.
    #[inline]
    pub fn gaps(&self, tilt: [f64; 2], dz: f64, theta: f64) -> [f64; 3] {
        // A plain loop: `array::from_fn` was not inlined into the sample loop.
        let mut out = [0.0; 3];
        for (k, g) in out.iter_mut().enumerate() {
            let (s, c) = self.sin_cos[k];
            *g = (self.gaps[k] - dz) + self.radius * (tilt[0] * s - tilt[1] * c);
        }
        // Tested once, outside the loop: inside it, the compiler hoisted the
        // runout's `rem_euclid` (an fmod call) above the test, paying it at
        // every sample of a run without runout.
        if self.runout.iter().any(|r| !r.is_empty()) {
            for (k, g) in out.iter_mut().enumerate() {
                *g += self.runout_gap(k, theta);
            }
        }
        out
    }

    /// Output of probe `k` for a gap [V].
    #[inline]
    pub fn voltage(&self, k: usize, gap: f64) -> f64 {
        -self.sensitivities[k] * gap
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nominal_installation_reads_what_the_probe_array_says() {
        let p = ProbeArray::api670(30e-3).unwrap();
        let inst = Installation::nominal(&p);
        for tilt in [[1e-4, -3e-4], [0.0, 0.0], [-2e-3, 5e-4]] {
            let (a, b) = (p.gaps(tilt, 1e-6), inst.gaps(tilt, 1e-6, 1.3));
            // Bit for bit: recordings without [as_built] keep their bytes.
            assert_eq!(a, b);
            for k in 0..3 {
                assert_eq!(p.voltage(a[k]), inst.voltage(k, b[k]));
            }
        }
    }

    #[test]
    fn runout_is_locked_to_the_shaft_angle() {
        let p = ProbeArray::api670(30e-3).unwrap();
        let mut inst = Installation::nominal(&p);
        inst.runout[1] = vec![
            RunoutTerm {
                order: 1,
                amplitude: 3e-6,
                phase: 0.2,
            },
            RunoutTerm {
                order: 2,
                amplitude: 1e-6,
                phase: -1.0,
            },
        ];
        for theta in [0.0, 0.7, 2.0, 100.0] {
            let g = inst.gaps([0.0, 0.0], 0.0, theta);
            let want = 3e-6 * (theta + 0.2).cos() + 1e-6 * (2.0 * theta - 1.0).cos();
            assert!((g[1] - p.gap - want).abs() < 1e-18, "{theta}");
            assert_eq!(g[0], p.gap);
            // One revolution later the pattern repeats.
            let g2 = inst.gaps([0.0, 0.0], 0.0, theta + TAU);
            assert!((g2[1] - g[1]).abs() < 1e-18);
        }
    }
}
