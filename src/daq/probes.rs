//! The three eddy-current proximity probes that look axially at the rotor
//! face: the gap each one sees for a given tilt, its output voltage, and the
//! inverse a monitoring system applies, least squares from gaps back to the
//! two inertial tilts.
//!
//! Sign convention. The face centre is the origin, the probes sit at polar
//! angles `angles[k]` measured from the inertial xi axis towards eta, at
//! `radius` on the face. `z` is the axial unit vector from the probes towards
//! the face, so a face point that moves along +z moves away from its probe
//! and its gap grows. A small rotation vector `gamma = (gamma_xi, gamma_eta, 0)`
//! moves the face point `p = (r cos a, r sin a, 0)` axially by
//! `(gamma x p)_z = r (gamma_xi sin a - gamma_eta cos a)`. An axial offset `dz`
//! of the whole face is counted positive towards the probes (closing every
//! gap). Hence
//!
//! `gap_k = gap - dz + r (gamma_xi sin a_k - gamma_eta cos a_k)`.

use serde::Serialize;

use super::installed::Installation;
use crate::error::{Error, Result, check_positive, check_range};

/// API 670 probe sensitivity: 7.87 V/mm [V/m].
pub const API670_SENSITIVITY: f64 = 7.87e3;
/// API 670 static gap, 1.27 mm, which reads -10 V [m].
pub const API670_GAP: f64 = 1.27e-3;
/// API 670 linear range, 0.25 to 2.29 mm [m].
pub const API670_LINEAR_RANGE: (f64, f64) = (0.25e-3, 2.29e-3);
/// Default probe radius on the rotor face (the face radius is about 37 mm) [m].
pub const DEFAULT_RADIUS: f64 = 30e-3;
/// Three probes 120 degrees apart, probe A on the +xi axis [rad].
pub const EQUAL_SPACING: [f64; 3] = [
    0.0,
    2.0 * std::f64::consts::PI / 3.0,
    4.0 * std::f64::consts::PI / 3.0,
];

/// Least-squares plans for one probe geometry: the rows of the pseudo-inverse
/// that give the tilts from three gaps, and for each probe that may be
/// masked, the 2x2 inverse that gives the tilts from the other two.
#[derive(Debug, Clone, Copy, PartialEq)]
struct LsPlan {
    radius: f64,
    angles: [f64; 3],
    /// Tilt rows of `(H^T H)^-1 H^T` for the unknowns (mean gap, gamma_xi, gamma_eta).
    full: [[f64; 3]; 2],
    /// Diagonal of `(H^T H)^-1` for the two tilts [1/m^2].
    tilt_variance: [f64; 2],
    /// `pair[k]`: tilts from the gap deviations of the two probes other than k,
    /// in increasing probe order; `None` when those two probes are
    /// diametrically opposite (or coincide) and cannot resolve both tilts.
    pair: [Option<[[f64; 2]; 2]>; 3],
}

/// The two probes left when probe k is masked, in increasing order.
const OTHER_TWO: [(usize, usize); 3] = [(1, 2), (0, 2), (0, 1)];

/// Row of the design matrix for one probe: d gap / d(mean gap, gamma_xi, gamma_eta).
fn row(radius: f64, angle: f64) -> [f64; 3] {
    let (s, c) = angle.sin_cos();
    [1.0, radius * s, -radius * c]
}

fn det3(m: &[[f64; 3]; 3]) -> f64 {
    m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
        - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
}

fn inv3(m: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let d = det3(m);
    let mut out = [[0.0; 3]; 3];
    for (i, out_row) in out.iter_mut().enumerate() {
        for (j, v) in out_row.iter_mut().enumerate() {
            // Cofactor of (j, i): the transpose gives the adjugate.
            let (r0, r1) = ((j + 1) % 3, (j + 2) % 3);
            let (c0, c1) = ((i + 1) % 3, (i + 2) % 3);
            *v = (m[r0][c0] * m[r1][c1] - m[r0][c1] * m[r1][c0]) / d;
        }
    }
    out
}

impl LsPlan {
    /// `None` when the three probes cannot resolve mean gap and both tilts.
    fn build(radius: f64, angles: [f64; 3]) -> Option<LsPlan> {
        let h = angles.map(|a| row(radius, a));
        // Work on the unit-radius problem for the conditioning test, so that
        // the threshold does not depend on the radius: three points on a
        // circle are never collinear unless two of them coincide.
        let unit = angles.map(|a| row(1.0, a));
        let solvable = det3(&unit).abs() > 1e-6 && radius.is_finite() && radius > 0.0;
        if !solvable {
            return None;
        }
        let mut hth = [[0.0; 3]; 3];
        for (i, hth_row) in hth.iter_mut().enumerate() {
            for (j, v) in hth_row.iter_mut().enumerate() {
                *v = (0..3).map(|k| h[k][i] * h[k][j]).sum();
            }
        }
        let cov = inv3(&hth);
        let mut full = [[0.0; 3]; 2];
        for (t, full_row) in full.iter_mut().enumerate() {
            for (k, v) in full_row.iter_mut().enumerate() {
                *v = (0..3).map(|j| cov[t + 1][j] * h[k][j]).sum();
            }
        }
        let pair = [0, 1, 2].map(|masked| {
            let (i, j) = OTHER_TWO[masked];
            // Unknowns (gamma_xi, gamma_eta): rows [r sin a, -r cos a].
            let (a, b, c, d) = (h[i][1], h[i][2], h[j][1], h[j][2]);
            let det = a * d - b * c;
            // det = r^2 sin(a_j - a_i): reject near-opposite pairs, whose
            // tilt along their common diameter is unobservable.
            if det.abs() > 1e-6 * radius * radius {
                Some([[d / det, -b / det], [-c / det, a / det]])
            } else {
                None
            }
        });
        Some(LsPlan {
            radius,
            angles,
            full,
            tilt_variance: [cov[1][1], cov[2][2]],
            pair,
        })
    }
}

/// Three axial eddy-current probes on the stator, facing the rotor face.
///
/// Build it with [`ProbeArray::new`], which validates the geometry and plans
/// the least squares. The fields stay public for reading; if `radius` or
/// `angles` are changed afterwards the inverse notices and replans on the fly
/// (correct, only slower), so prefer building a new array.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ProbeArray {
    /// Radius of the probe circle on the rotor face [m].
    pub radius: f64,
    /// Polar angle of each probe from the inertial xi axis towards eta [rad].
    pub angles: [f64; 3],
    /// Static gap with the rotor untilted [m].
    pub gap: f64,
    /// Probe sensitivity, positive; the output is `-sensitivity * gap` [V/m].
    pub sensitivity: f64,
    /// Gaps between which the probe output is linear (lo, hi) [m].
    pub linear_range: (f64, f64),
    #[serde(skip)]
    plan: LsPlan,
}

impl ProbeArray {
    /// A validated probe array. `angles` must be three distinct directions
    /// (mod 360 degrees) so that the mean gap and both tilts are observable;
    /// the static gap must lie inside the linear range.
    pub fn new(
        radius: f64,
        angles: [f64; 3],
        gap: f64,
        sensitivity: f64,
        linear_range: (f64, f64),
    ) -> Result<ProbeArray> {
        check_positive("probes.radius", radius, 1.0, "m")?;
        for (k, a) in angles.iter().enumerate() {
            check_range(
                &format!("probes.angles[{k}]"),
                *a,
                -4.0 * std::f64::consts::PI,
                4.0 * std::f64::consts::PI,
                "rad",
            )?;
        }
        check_positive("probes.sensitivity", sensitivity, 1e9, "V/m")?;
        let (lo, hi) = linear_range;
        check_range("probes.linear_range.lo", lo, 0.0, 0.1, "m")?;
        check_range("probes.linear_range.hi", hi, 0.0, 0.1, "m")?;
        if lo >= hi {
            return Err(Error::range(
                "probes.linear_range",
                format!("({lo}, {hi})"),
                "must be (lo, hi) with lo < hi, in m",
            ));
        }
        check_range("probes.gap", gap, lo, hi, "m (inside probes.linear_range)")?;
        let plan = LsPlan::build(radius, angles).ok_or_else(|| {
            Error::range(
                "probes.angles",
                format!(
                    "[{:.3}, {:.3}, {:.3}] deg",
                    angles[0].to_degrees(),
                    angles[1].to_degrees(),
                    angles[2].to_degrees()
                ),
                "must be three distinct directions (mod 360 deg), e.g. 120 deg apart, \
                 so that both tilts and the mean gap can be solved for",
            )
        })?;
        Ok(ProbeArray {
            radius,
            angles,
            gap,
            sensitivity,
            linear_range,
            plan,
        })
    }

    /// The API 670 probe (7.87 V/mm, 1.27 mm static gap, 0.25-2.29 mm linear
    /// range), three probes 120 degrees apart at `radius`, probe A on +xi.
    pub fn api670(radius: f64) -> Result<ProbeArray> {
        ProbeArray::new(
            radius,
            EQUAL_SPACING,
            API670_GAP,
            API670_SENSITIVITY,
            API670_LINEAR_RANGE,
        )
    }

    /// Gap at each probe [m] for inertial tilts `tilt = (gamma_xi, gamma_eta)`
    /// [rad] and an axial offset `dz` of the rotor face [m], positive towards
    /// the probes (usually 0). See the module doc for the sign convention,
    /// which [`Installation::gaps`] implements for the probes as mounted:
    /// these are the gaps of probes mounted exactly as this array says.
    pub fn gaps(&self, tilt: [f64; 2], dz: f64) -> [f64; 3] {
        Installation::nominal(self).gaps(tilt, dz, 0.0)
    }

    /// Probe output [V] for a gap [m]: `-sensitivity * gap`, no saturation
    /// (see [`crate::daq::acquire`] for the linear range).
    #[inline]
    pub fn voltage(&self, gap: f64) -> f64 {
        -self.sensitivity * gap
    }

    /// The gap [m] a probe voltage [V] stands for.
    #[inline]
    pub fn gap_from_voltage(&self, v: f64) -> f64 {
        // By the reciprocal, which a caller's loop over samples hoists: a
        // division per probe and sample was a tenth of a run-up's time.
        -v * (1.0 / self.sensitivity)
    }

    /// Whether a gap is inside the probe's linear range (edges included).
    #[inline]
    pub fn in_linear_range(&self, gap: f64) -> bool {
        gap >= self.linear_range.0 && gap <= self.linear_range.1
    }

    /// Runs `f` with the plan for the current geometry: the one made in
    /// `new()` unless `radius` or `angles` have been changed since.
    #[inline]
    fn with_plan<R>(&self, f: impl FnOnce(&LsPlan) -> Option<R>) -> Option<R> {
        if self.plan.radius == self.radius && self.plan.angles == self.angles {
            f(&self.plan)
        } else {
            f(&LsPlan::build(self.radius, self.angles)?)
        }
    }

    /// Inertial tilts (gamma_xi, gamma_eta) [rad] from the three gaps [m],
    /// dropping the probes whose `valid` flag is false (clipped samples).
    ///
    /// With three valid probes this is the least-squares solution for
    /// (mean gap, gamma_xi, gamma_eta), exact for three probes, so an axial
    /// offset of the face does not leak into the tilts. With two, the mean gap
    /// is taken as the static gap and the two tilts are solved from the pair
    /// (`None` if the pair is diametrically opposite). With fewer, `None`.
    pub fn tilts_from_gaps(&self, gaps: [f64; 3], valid: [bool; 3]) -> Option<[f64; 2]> {
        self.with_plan(|plan| match valid.iter().filter(|v| **v).count() {
            3 => {
                // The tilt rows annihilate a common gap, so removing the
                // static gap first changes nothing but the rounding.
                let d = gaps.map(|g| g - self.gap);
                Some(plan.full.map(|r| r[0] * d[0] + r[1] * d[1] + r[2] * d[2]))
            }
            2 => {
                let masked = valid.iter().position(|v| !*v)?;
                let m = plan.pair[masked]?;
                let (i, j) = OTHER_TWO[masked];
                let d = [gaps[i] - self.gap, gaps[j] - self.gap];
                Some([
                    m[0][0] * d[0] + m[0][1] * d[1],
                    m[1][0] * d[0] + m[1][1] * d[1],
                ])
            }
            _ => None,
        })
    }

    /// RMS of each reconstructed tilt component [rad] per metre RMS of white
    /// gap noise on every probe, from the least-squares covariance
    /// `sigma^2 (H^T H)^-1` [1/m]. For 120 degree spacing both components
    /// have `sqrt(2/3) / radius`; for other spacings this is the RMS over the
    /// two components (see [`ProbeArray::tilt_noise_components`]).
    pub fn tilt_noise_per_gap_noise(&self) -> f64 {
        let [a, b] = self.tilt_noise_components();
        (0.5 * (a * a + b * b)).sqrt()
    }

    /// Tilt noise per gap noise for gamma_xi and gamma_eta separately [1/m].
    pub fn tilt_noise_components(&self) -> [f64; 2] {
        self.with_plan(|p| Some(p.tilt_variance.map(f64::sqrt)))
            .unwrap_or([f64::INFINITY; 2])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use rand_distr::StandardNormal;

    fn api() -> ProbeArray {
        ProbeArray::api670(DEFAULT_RADIUS).unwrap()
    }

    #[test]
    fn api670_static_gap_reads_minus_ten_volts() {
        let p = api();
        assert!((p.voltage(API670_GAP) + 9.9949).abs() < 1e-4);
        assert_eq!(p.gaps([0.0, 0.0], 0.0), [API670_GAP; 3]);
    }

    #[test]
    fn gap_voltage_round_trip() {
        let p = api();
        for g in [0.25e-3, 1.0e-3, 1.27e-3, 2.29e-3, 5e-3] {
            let v = p.voltage(g);
            assert!(v < 0.0);
            assert!((p.gap_from_voltage(v) - g).abs() < 1e-18);
        }
    }

    #[test]
    fn gaps_follow_the_documented_sign_convention() {
        let p = api();
        let r = p.radius;
        // gamma_xi > 0 lifts the face at +eta (sin a > 0) away from its probe.
        let g = p.gaps([1e-3, 0.0], 0.0);
        assert_eq!(g[0], API670_GAP);
        assert!((g[1] - (API670_GAP + r * 1e-3 * (3f64.sqrt() / 2.0))).abs() < 1e-15);
        // gamma_eta > 0 brings the face at +xi towards the probe: probe A closes.
        let g = p.gaps([0.0, 1e-3], 0.0);
        assert!((g[0] - (API670_GAP - r * 1e-3)).abs() < 1e-15);
        // dz > 0 closes every gap.
        let g = p.gaps([0.0, 0.0], 1e-4);
        assert!(g.iter().all(|x| (x - (API670_GAP - 1e-4)).abs() < 1e-16));
    }

    #[test]
    fn rejects_bad_geometry_with_a_message() {
        let bad = ProbeArray::new(0.03, [0.0, 0.0, 1.0], 1.27e-3, 7870.0, (0.25e-3, 2.29e-3));
        let msg = bad.unwrap_err().to_string();
        assert!(msg.contains("probes.angles"), "{msg}");
        let two_pi = 2.0 * std::f64::consts::PI;
        assert!(
            ProbeArray::new(
                0.03,
                [0.0, two_pi, 2.0],
                1.27e-3,
                7870.0,
                (0.25e-3, 2.29e-3)
            )
            .is_err()
        );
        assert!(ProbeArray::new(0.0, EQUAL_SPACING, 1.27e-3, 7870.0, (0.25e-3, 2.29e-3)).is_err());
        assert!(ProbeArray::new(0.03, EQUAL_SPACING, 1.27e-3, -1.0, (0.25e-3, 2.29e-3)).is_err());
        assert!(ProbeArray::new(0.03, EQUAL_SPACING, 1.27e-3, 7870.0, (2.29e-3, 0.25e-3)).is_err());
        assert!(ProbeArray::new(0.03, EQUAL_SPACING, 3e-3, 7870.0, (0.25e-3, 2.29e-3)).is_err());
        // Unequal but distinct spacing is fine.
        assert!(
            ProbeArray::new(0.03, [0.1, 1.0, 3.0], 1.27e-3, 7870.0, (0.25e-3, 2.29e-3)).is_ok()
        );
    }

    #[test]
    fn tilts_from_gaps_inverts_gaps_for_random_tilts() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for p in [
            api(),
            ProbeArray::new(0.025, [0.3, 1.9, 4.0], 1.27e-3, 7870.0, (0.25e-3, 2.29e-3)).unwrap(),
        ] {
            for _ in 0..1000 {
                let tilt = [
                    1e-3 * rng.sample::<f64, _>(StandardNormal),
                    1e-3 * rng.sample::<f64, _>(StandardNormal),
                ];
                let dz = 1e-5 * rng.sample::<f64, _>(StandardNormal);
                let g = p.gaps(tilt, dz);
                let back = p.tilts_from_gaps(g, [true; 3]).unwrap();
                for i in 0..2 {
                    assert!((back[i] - tilt[i]).abs() < 1e-14, "{back:?} vs {tilt:?}");
                }
                // Any one probe masked: exact when the face has no axial offset.
                let g0 = p.gaps(tilt, 0.0);
                for masked in 0..3 {
                    let mut valid = [true; 3];
                    valid[masked] = false;
                    let back = p.tilts_from_gaps(g0, valid).unwrap();
                    for i in 0..2 {
                        assert!((back[i] - tilt[i]).abs() < 1e-13, "{back:?} vs {tilt:?}");
                    }
                }
                assert_eq!(p.tilts_from_gaps(g, [true, false, false]), None);
                assert_eq!(p.tilts_from_gaps(g, [false; 3]), None);
            }
        }
    }

    #[test]
    fn opposite_pair_cannot_resolve_both_tilts() {
        let pi = std::f64::consts::PI;
        let p = ProbeArray::new(
            0.03,
            [0.0, pi, pi / 2.0],
            1.27e-3,
            7870.0,
            (0.25e-3, 2.29e-3),
        )
        .unwrap();
        let g = p.gaps([1e-4, 2e-4], 0.0);
        assert_eq!(p.tilts_from_gaps(g, [true, true, false]), None);
        assert!(p.tilts_from_gaps(g, [true, false, true]).is_some());
    }

    #[test]
    fn replans_when_geometry_is_changed_in_place() {
        let mut p = api();
        p.radius = 0.02;
        p.angles = [0.2, 2.0, 4.1];
        let tilt = [3e-4, -1e-4];
        let back = p.tilts_from_gaps(p.gaps(tilt, 0.0), [true; 3]).unwrap();
        assert!((back[0] - tilt[0]).abs() < 1e-15 && (back[1] - tilt[1]).abs() < 1e-15);
    }

    #[test]
    fn equal_spacing_noise_figure_is_sqrt_two_thirds_over_radius() {
        let p = api();
        let expect = (2.0f64 / 3.0).sqrt() / p.radius;
        assert!((p.tilt_noise_per_gap_noise() - expect).abs() < 1e-12 * expect);
        for c in p.tilt_noise_components() {
            assert!((c - expect).abs() < 1e-12 * expect);
        }
    }

    #[test]
    fn noise_figure_matches_monte_carlo() {
        let sigma = 1e-6;
        for p in [
            api(),
            ProbeArray::new(0.03, [0.0, 1.2, 2.8], 1.27e-3, 7870.0, (0.25e-3, 2.29e-3)).unwrap(),
        ] {
            let mut rng = ChaCha8Rng::seed_from_u64(11);
            let n = 100_000;
            let tilt = [2e-4, -1e-4];
            let clean = p.gaps(tilt, 0.0);
            let mut sum2 = [0.0; 2];
            for _ in 0..n {
                let g = clean.map(|g| g + sigma * rng.sample::<f64, _>(StandardNormal));
                let t = p.tilts_from_gaps(g, [true; 3]).unwrap();
                for i in 0..2 {
                    sum2[i] += (t[i] - tilt[i]).powi(2);
                }
            }
            let rms = sum2.map(|s| (s / n as f64).sqrt());
            let predicted = p.tilt_noise_components().map(|c| c * sigma);
            for i in 0..2 {
                let rel = rms[i] / predicted[i] - 1.0;
                assert!(
                    rel.abs() < 0.02,
                    "component {i}: {} vs {}",
                    rms[i],
                    predicted[i]
                );
            }
            let overall = (0.5 * (rms[0] * rms[0] + rms[1] * rms[1])).sqrt();
            let rel = overall / (p.tilt_noise_per_gap_noise() * sigma) - 1.0;
            assert!(rel.abs() < 0.02);
        }
    }

    #[test]
    fn linear_range_includes_its_edges() {
        let p = api();
        assert!(p.in_linear_range(0.25e-3) && p.in_linear_range(2.29e-3));
        assert!(!p.in_linear_range(0.2e-3) && !p.in_linear_range(2.3e-3));
        assert!(!p.in_linear_range(f64::NAN));
    }
}
