//! Global compliance of the overhung shaft at the shaft end (Eq. (6) inverted
//! for the uncracked shaft, Eqs. (11)-(14) for the notch, Eqs. (16)-(22) for
//! the gaping fatigue crack) and its transfer to the rotor's centre of mass,
//! which sits `com_offset` beyond the shaft end and is joined to it rigidly:
//! `C_com = T C_end T^T` (docs/design.md, convention 2).
//!
//! A flexible support (beyond the paper, docs/design.md) adds its own
//! compliance at the shaft end: an end force F and moment M load the
//! support with the force F and the moment M + F L, so a translational
//! spring k_s and a rotational spring k_t give, per bending plane,
//! `[[1/k_s + L^2/k_t, L/k_t], [L/k_t, 1/k_t]]` (displacement, tilt), for
//! every crack model, before the transfer to the CoM.
//!
//! All matrices are in the rotating frame in the order (uX, uY, gammaX,
//! gammaY) of Eq. (1). Eq. (15) orders the local crack compliance as
//! (uX, uY, gammaY, gammaX); the entries are placed accordingly.

use nalgebra::Matrix4;

use super::CrackModel;
use super::lefm::{C45Convention, Dimensionless, LocalCompliance};
use super::section::{NotchedSection, full_section_moment, notched_section};
use crate::rig::Rig;

/// The depth-dependent part of a crack model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CrackSection {
    None,
    /// Area moments of the notched segment.
    Notch(NotchedSection),
    /// Local crack compliance of the GFC.
    Gfc(LocalCompliance),
}

impl CrackSection {
    /// The section of a crack model at depth ratio a/D.
    pub fn new(model: CrackModel, depth_ratio: f64, convention: C45Convention, rig: &Rig) -> Self {
        match model {
            CrackModel::None => CrackSection::None,
            CrackModel::Notch => CrackSection::Notch(notched_section(
                rig.radius(),
                depth_ratio * rig.shaft_diameter,
            )),
            CrackModel::Gfc => CrackSection::Gfc(Dimensionless::at(depth_ratio, convention).to_si(
                rig.radius(),
                rig.youngs_modulus,
                rig.poisson_ratio,
            )),
        }
    }
}

/// Compliance of the shaft and its support at the shaft's free end with the
/// crack at L1 = `location`.
pub fn shaft_end_compliance(rig: &Rig, section: &CrackSection, location: f64) -> Matrix4<f64> {
    let c = shaft_compliance(rig, section, location);
    if rig.support_is_rigid() {
        // The paper's clamp: nothing to add, so the numbers stay bit for bit.
        return c;
    }
    c + support_compliance(
        rig.shaft_length,
        rig.support_stiffness,
        rig.support_tilt_stiffness,
    )
}

/// Compliance of the support springs seen at the shaft end, in each plane's
/// sign convention (plane X: uX and gammaY couple with +; plane Y: uY and
/// gammaX with -, as in [`euler_bernoulli`]). An infinite spring adds 0.
fn support_compliance(l: f64, k_s: f64, k_t: f64) -> Matrix4<f64> {
    let a = 1.0 / k_s + l * l / k_t;
    let b = l / k_t;
    let c = 1.0 / k_t;
    Matrix4::new(
        a, 0.0, 0.0, b, //
        0.0, a, -b, 0.0, //
        0.0, -b, c, 0.0, //
        b, 0.0, 0.0, c,
    )
}

/// Compliance of the shaft alone (clamped at the support) at its free end.
fn shaft_compliance(rig: &Rig, section: &CrackSection, location: f64) -> Matrix4<f64> {
    let e = rig.youngs_modulus;
    let l = rig.shaft_length;
    let i = full_section_moment(rig.radius());
    let ei = e * i;
    match section {
        CrackSection::None => euler_bernoulli(l, ei),
        CrackSection::Gfc(c) => {
            // Eqs. (16)-(22); L1 + L2 = L for a crack of no width.
            let l2 = l - location;
            let (c22, c33, c44, c45, c55) = (c.c22, c.c33, c.c44, c.c45, c.c55);
            let d11 = c22 + c44 * l2 * l2 + l.powi(3) / (3.0 * ei);
            let d22 = c33 + c55 * l2 * l2 + l.powi(3) / (3.0 * ei);
            let d33 = c55 + l / ei;
            let d44 = c44 + l / ei;
            let d14 = c44 * l2 + l * l / (2.0 * ei);
            let d23 = -c55 * l2 - l * l / (2.0 * ei);
            #[rustfmt::skip]
            let c = Matrix4::new(
                d11, -c45 * l2 * l2, c45 * l2, d14,
                -c45 * l2 * l2, d22, d23, -c45 * l2,
                c45 * l2, d23, d33, c45,
                d14, -c45 * l2, c45, d44,
            );
            c
        }
        CrackSection::Notch(s) => {
            // Eqs. (11)-(14): Castigliano over three segments, the middle one
            // (width L_C) with the notched section's area moments.
            let lc = rig.notch_width;
            let l2 = (l - location - lc).max(0.0);
            let seg = |ij: f64| -> (f64, f64, f64) {
                let a = l2;
                let b = l2 + lc;
                let c = l2 + lc + location;
                let c11 =
                    (a.powi(3) / i + (b.powi(3) - a.powi(3)) / ij + (c.powi(3) - b.powi(3)) / i)
                        / (3.0 * e);
                let c12 = (a * a / i + (b * b - a * a) / ij + (c * c - b * b) / i) / (2.0 * e);
                let c22 = (l2 / i + lc / ij + location / i) / e;
                (c11, c12, c22)
            };
            // Loads along X bend about Y (I_Y); loads along Y bend about X.
            let (c11y, c12y, c22y) = seg(s.i_y);
            let (c11x, c12x, c22x) = seg(s.i_x);
            Matrix4::new(
                c11y, 0.0, 0.0, c12y, //
                0.0, c11x, -c12x, 0.0, //
                0.0, -c12x, c22x, 0.0, //
                c12y, 0.0, 0.0, c22y,
            )
        }
    }
}

/// The inverse of Eq. (6): compliance of a uniform cantilever at its tip.
fn euler_bernoulli(l: f64, ei: f64) -> Matrix4<f64> {
    let a = l.powi(3) / (3.0 * ei);
    let b = l * l / (2.0 * ei);
    let c = l / ei;
    Matrix4::new(
        a, 0.0, 0.0, b, //
        0.0, a, -b, 0.0, //
        0.0, -b, c, 0.0, //
        b, 0.0, 0.0, c,
    )
}

/// Moves a compliance from the shaft end to a point `offset` further along
/// the rotor axis. A tilt gammaY turns the axis towards +X, gammaX towards
/// -Y, so the displacements there are uX + offset gammaY and uY - offset
/// gammaX; loads transfer with the transpose.
pub fn to_com(c_end: &Matrix4<f64>, offset: f64) -> Matrix4<f64> {
    let t = Matrix4::new(
        1.0, 0.0, 0.0, offset, //
        0.0, 1.0, -offset, 0.0, //
        0.0, 0.0, 1.0, 0.0, //
        0.0, 0.0, 0.0, 1.0,
    );
    t * c_end * t.transpose()
}

/// Compliance at the rotor's centre of mass.
pub fn com_compliance(rig: &Rig, section: &CrackSection, location: f64) -> Matrix4<f64> {
    to_com(
        &shaft_end_compliance(rig, section, location),
        rig.com_offset,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Eq. (6) as printed, for comparison with the inverted compliance.
    fn eq6(l: f64, ei: f64) -> Matrix4<f64> {
        let (a, b, c) = (12.0 * ei / l.powi(3), 6.0 * ei / (l * l), 4.0 * ei / l);
        Matrix4::new(
            a, 0.0, 0.0, -b, //
            0.0, a, b, 0.0, //
            0.0, b, c, 0.0, //
            -b, 0.0, 0.0, c,
        )
    }

    fn sections(rig: &Rig) -> [(CrackSection, f64); 3] {
        use crate::crack::{C45Convention, Crack, CrackModel};
        let gfc = Crack::new(CrackModel::Gfc, 35.0, 40.0, C45Convention::Full, rig).unwrap();
        let notch = Crack::new(CrackModel::Notch, 40.0, 6.35, C45Convention::Full, rig).unwrap();
        [
            (CrackSection::None, 0.0),
            (gfc.section(rig), gfc.location),
            (notch.section(rig), notch.location),
        ]
    }

    fn flexible() -> Rig {
        Rig {
            support_stiffness: 3.0e6,
            support_tilt_stiffness: 2.0e4,
            ..Rig::paper()
        }
    }

    /// The rigid support is today's compliance bit for bit: the sum written
    /// out here is the one the code had before supports existed.
    #[test]
    fn a_rigid_support_leaves_every_model_bit_for_bit() {
        let rig = Rig::paper();
        for (section, location) in sections(&rig) {
            let c = shaft_end_compliance(&rig, &section, location);
            let reference = shaft_compliance(&rig, &section, location);
            for (a, b) in c.iter().zip(reference.iter()) {
                assert_eq!(a.to_bits(), b.to_bits());
            }
        }
        // And the uncracked shaft is exactly Eq. (6) inverted as before.
        let c = shaft_end_compliance(&rig, &CrackSection::None, 0.0);
        let (l, ei) = (
            rig.shaft_length,
            rig.youngs_modulus * full_section_moment(rig.radius()),
        );
        assert_eq!(c[(0, 0)].to_bits(), (l.powi(3) / (3.0 * ei)).to_bits());
        assert_eq!(c[(0, 3)].to_bits(), (l * l / (2.0 * ei)).to_bits());
        assert_eq!(c[(3, 3)].to_bits(), (l / ei).to_bits());
    }

    /// An end force F along X: the support gives way by F/k_s, turns by
    /// F L / k_t (the moment F L at the support), which swings the end by
    /// F L^2 / k_t; the cantilever adds F L^3/(3EI) and F L^2/(2EI). Along Y
    /// the tilt gammaX has the opposite sign (the axis turns towards -Y).
    #[test]
    fn an_end_force_deflects_the_support_and_the_shaft_in_closed_form() {
        let rig = flexible();
        let (l, ei) = (rig.shaft_length, rig.bending_stiffness());
        let (ks, kt) = (rig.support_stiffness, rig.support_tilt_stiffness);
        let f = 7.0;
        let c = shaft_end_compliance(&rig, &CrackSection::None, 0.0);
        let ux = f / ks + f * l * l / kt + f * l.powi(3) / (3.0 * ei);
        let gy = f * l / kt + f * l * l / (2.0 * ei);
        let qx = c * nalgebra::Vector4::new(f, 0.0, 0.0, 0.0);
        let qy = c * nalgebra::Vector4::new(0.0, f, 0.0, 0.0);
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs();
        assert!(close(qx[0], ux) && close(qx[3], gy), "{qx}");
        assert!(close(qy[1], ux) && close(qy[2], -gy), "{qy}");
        assert!(qx[1] == 0.0 && qx[2] == 0.0);
        // An end moment M about Y turns the support by M/k_t and the shaft
        // by M L/EI; it swings the end by M L/k_t + M L^2/(2EI).
        let m = 0.3;
        let qm = c * nalgebra::Vector4::new(0.0, 0.0, 0.0, m);
        assert!(
            close(qm[3], m / kt + m * l / ei) && close(qm[0], m * l / kt + m * l * l / (2.0 * ei))
        );
        // Every crack model gains the same support compliance.
        let rigid = Rig::paper();
        for ((s, loc), (s0, _)) in sections(&rig).into_iter().zip(sections(&rigid)) {
            let added =
                shaft_end_compliance(&rig, &s, loc) - shaft_end_compliance(&rigid, &s0, loc);
            let want = shaft_end_compliance(&rig, &CrackSection::None, 0.0)
                - shaft_end_compliance(&rigid, &CrackSection::None, 0.0);
            assert!(
                (added - want).abs().max() <= 1e-12 * want.abs().max(),
                "{added} {want}"
            );
        }
    }

    /// A shaft a million times stiffer than the paper's on the support
    /// springs is a rigid body on two springs. With a = L + e from the support
    /// to the CoM, the support moves by w = u - a gamma and turns by gamma, so
    /// V = k_s (u - a gamma)^2 / 2 + k_t gamma^2 / 2 and, per plane,
    /// K = [[k_s, -k_s a], [-k_s a, k_s a^2 + k_t]], M = diag(m, Jt):
    /// m Jt w^4 - (k_s Jt + m (k_s a^2 + k_t)) w^2 + k_s k_t = 0, each root
    /// twice (two planes).
    #[test]
    fn a_rigid_shaft_on_support_springs_has_the_two_spring_frequencies() {
        use crate::dynamics::Rotor;
        let rig = Rig {
            youngs_modulus: 207e9 * 1e6,
            ..flexible()
        };
        let (ks, kt) = (rig.support_stiffness, rig.support_tilt_stiffness);
        let (m, jt) = (rig.rotor_mass, rig.transverse_inertia);
        let a = rig.shaft_length + rig.com_offset;
        let b = ks * jt + m * (ks * a * a + kt);
        let disc = (b * b - 4.0 * m * jt * ks * kt).sqrt();
        let hz = |w2: f64| w2.sqrt() / (2.0 * std::f64::consts::PI);
        let (lo, hi) = (
            hz((b - disc) / (2.0 * m * jt)),
            hz((b + disc) / (2.0 * m * jt)),
        );
        let f = Rotor::undamaged(&rig)
            .unwrap()
            .natural_frequencies_at_rest();
        // The shaft's compliance is now at most 1.6e-5 of the springs' (its
        // tilt compliance L/EI = 8.1e-10 rad/(N m) against 1/k_t = 5e-5),
        // which moves a frequency by at most about half that.
        for (got, want) in f.iter().zip([lo, lo, hi, hi]) {
            assert!((got / want - 1.0).abs() < 1.5e-5, "{f:?} vs {lo} {hi}");
        }
        // A stiff shaft on rigid supports has none of these frequencies.
        let f_rigid = Rotor::undamaged(&Rig {
            support_stiffness: f64::INFINITY,
            support_tilt_stiffness: f64::INFINITY,
            ..rig.clone()
        })
        .unwrap()
        .natural_frequencies_at_rest();
        assert!(f_rigid[0] > 10.0 * hi, "{f_rigid:?}");
    }

    #[test]
    fn uncracked_compliance_inverts_eq6() {
        let rig = Rig::paper();
        let c = shaft_end_compliance(&rig, &CrackSection::None, 0.0);
        let k = eq6(rig.shaft_length, rig.bending_stiffness());
        let id = k * c;
        assert!((id - Matrix4::identity()).abs().max() < 1e-12, "{id}");
    }
}
