//! Global compliance of the overhung shaft at the shaft end (Eq. (6) inverted
//! for the uncracked shaft, Eqs. (11)-(14) for the notch, Eqs. (16)-(22) for
//! the gaping fatigue crack) and its transfer to the rotor's centre of mass,
//! which sits `com_offset` beyond the shaft end and is joined to it rigidly:
//! `C_com = T C_end T^T` (docs/design.md, convention 2).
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

/// Compliance of the shaft at its free end with the crack at L1 = `location`.
pub fn shaft_end_compliance(rig: &Rig, section: &CrackSection, location: f64) -> Matrix4<f64> {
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

    #[test]
    fn uncracked_compliance_inverts_eq6() {
        let rig = Rig::paper();
        let c = shaft_end_compliance(&rig, &CrackSection::None, 0.0);
        let k = eq6(rig.shaft_length, rig.bending_stiffness());
        let id = k * c;
        assert!((id - Matrix4::identity()).abs().max() < 1e-12, "{id}");
    }
}
