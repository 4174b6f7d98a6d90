//! Area moments of a circular shaft section with a flat segment of depth `a`
//! removed (the machined notch of Section 2.2 and Fig. 5), about the
//! centroidal axes of what remains: the removed segment shifts the centroid
//! away from the notch, and the bending axis parallel to the notch edge moves
//! with it (docs/design.md, convention 5).
//!
//! Coordinates: the notch edge is parallel to X; the removed segment is the
//! part with y > R - a. `I_X` is about the centroidal axis parallel to X (the
//! opening direction, stress proportional to y), `I_Y` about the symmetry
//! axis Y.

use std::f64::consts::PI;

/// Area moments of the notched section [m^4] and its area [m^2].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct NotchedSection {
    pub area: f64,
    /// Centroid shift along Y, negative (away from the notch) [m].
    pub centroid_y: f64,
    /// About the centroidal axis parallel to the notch edge.
    pub i_x: f64,
    /// About the symmetry axis (perpendicular to the notch edge).
    pub i_y: f64,
}

/// Antiderivatives over y of the section's strip integrals, from -R to `c`,
/// with `w = sqrt(R^2 - y^2)`: area, first moment, second moment about y = 0,
/// and the moment about the Y axis (integral of 2 w^3 / 3).
fn moments_below(radius: f64, c: f64) -> (f64, f64, f64, f64) {
    let r2 = radius * radius;
    let prim = |y: f64| {
        let y = y.clamp(-radius, radius);
        let w = (r2 - y * y).max(0.0).sqrt();
        let asn = (y / radius).clamp(-1.0, 1.0).asin();
        let area = y * w + r2 * asn;
        let first = -2.0 / 3.0 * w * w * w;
        let second = 0.25 * y * (2.0 * y * y - r2) * w + 0.25 * r2 * r2 * asn;
        let about_y = y * (5.0 * r2 - 2.0 * y * y) * w / 12.0 + 0.25 * r2 * r2 * asn;
        (area, first, second, about_y)
    };
    let (a1, f1, s1, y1) = prim(c);
    let (a0, f0, s0, y0) = prim(-radius);
    (a1 - a0, f1 - f0, s1 - s0, y1 - y0)
}

/// The notched section for depth `a` [m] in a shaft of radius `radius` [m].
pub fn notched_section(radius: f64, depth: f64) -> NotchedSection {
    let depth = depth.clamp(0.0, 2.0 * radius);
    let (area, first, second, about_y) = moments_below(radius, radius - depth);
    if area <= 0.0 {
        return NotchedSection {
            area: 0.0,
            centroid_y: -radius,
            i_x: 0.0,
            i_y: 0.0,
        };
    }
    let yc = first / area;
    NotchedSection {
        area,
        centroid_y: yc,
        i_x: second - area * yc * yc,
        i_y: about_y,
    }
}

/// Area moment of the full circular section, pi R^4 / 4.
pub fn full_section_moment(radius: f64) -> f64 {
    0.25 * PI * radius.powi(4)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zero_depth_is_the_full_circle() {
        let r = 5.1e-3;
        let s = notched_section(r, 0.0);
        let i = full_section_moment(r);
        assert!((s.area - PI * r * r).abs() < 1e-15);
        assert!(s.centroid_y.abs() < 1e-15);
        assert!((s.i_x / i - 1.0).abs() < 1e-12);
        assert!((s.i_y / i - 1.0).abs() < 1e-12);
    }

    #[test]
    fn half_depth_is_a_half_disc() {
        let r = 5.1e-3;
        let s = notched_section(r, r);
        let i = full_section_moment(r);
        // About the symmetry axis: exactly half the full section.
        assert!((s.i_y / i - 0.5).abs() < 1e-12);
        // Half disc: centroid 4R/(3 pi) from the flat, I_x = (pi/8 - 8/(9 pi)) R^4.
        assert!((s.centroid_y + 4.0 * r / (3.0 * PI)).abs() < 1e-15);
        let ix = (PI / 8.0 - 8.0 / (9.0 * PI)) * r.powi(4);
        assert!((s.i_x / ix - 1.0).abs() < 1e-12);
    }

    #[test]
    fn matches_numerical_integration_at_a_generic_depth() {
        // Midpoint rule over a fine grid of the remaining section.
        let r = 1.0;
        let a = 0.37;
        let n = 2000;
        let (mut area, mut sy, mut syy, mut sxx) = (0.0, 0.0, 0.0, 0.0);
        let h = 2.0 * r / n as f64;
        for i in 0..n {
            for j in 0..n {
                let x = -r + (i as f64 + 0.5) * h;
                let y = -r + (j as f64 + 0.5) * h;
                if x * x + y * y <= r * r && y <= r - a {
                    area += h * h;
                    sy += y * h * h;
                    syy += y * y * h * h;
                    sxx += x * x * h * h;
                }
            }
        }
        let yc = sy / area;
        let s = notched_section(r, a);
        assert!((s.area / area - 1.0).abs() < 2e-3);
        assert!((s.centroid_y - yc).abs() < 2e-3);
        assert!((s.i_x / (syy - area * yc * yc) - 1.0).abs() < 3e-3);
        assert!((s.i_y / sxx - 1.0).abs() < 3e-3);
    }
}
