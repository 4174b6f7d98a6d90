//! Edge units: the conversions between the units a scenario file is written
//! in (mm, um, mV, V/mm, degrees, percent) and SI. [`Unit::edge`] picks the
//! edge value that converts back to the stored SI value bit for bit, which
//! is what lets [`Scenario::to_toml`](super::Scenario::to_toml) write a file
//! that reads back to an equal scenario. Also the number format of error
//! messages ([`num`]).

use std::f64::consts::PI;

/// A number for a message, without the round-off tail of a computed value.
pub(super) fn num(v: f64) -> String {
    format!("{v:.9e}")
        .parse::<f64>()
        .map_or_else(|_| v.to_string(), |r| r.to_string())
}

/// A conversion from an edge unit to SI by multiplication.
#[derive(Clone, Copy)]
pub(super) struct Unit(f64);

pub(super) const MM: Unit = Unit(1e-3);
pub(super) const UM: Unit = Unit(1e-6);
pub(super) const MV: Unit = Unit(1e-3);
pub(super) const V_PER_MM: Unit = Unit(1e3);
pub(super) const DEG: Unit = Unit(PI / 180.0);

impl Unit {
    pub(super) fn si(self, edge: f64) -> f64 {
        edge * self.0
    }

    pub(super) fn edge(self, si: f64) -> f64 {
        edge(si, |e| e * self.0, 1.0 / self.0)
    }
}

/// The edge value that `to_si` maps to `si` exactly: plain division would
/// not always survive the round trip (6.35 mm -> m -> mm is
/// 6.3500000000000005), and of the values that do, the shortest decimal
/// reads best (120 degrees, not 119.99999999999999).
pub(super) fn edge(si: f64, to_si: impl Fn(f64) -> f64, per_si: f64) -> f64 {
    let guess = si * per_si;
    for digits in 1..=17 {
        let short = format!("{:.*e}", digits - 1, guess)
            .parse::<f64>()
            .unwrap_or(guess);
        if to_si(short) == si {
            return short;
        }
    }
    let (mut up, mut down) = (guess, guess);
    for _ in 0..64 {
        if to_si(up) == si {
            return up;
        }
        if to_si(down) == si {
            return down;
        }
        up = next_ulp(up, true);
        down = next_ulp(down, false);
    }
    guess
}

/// The neighbouring double above (`up`) or below `x` (`f64::next_up` needs a
/// newer Rust than the crate's MSRV).
fn next_ulp(x: f64, up: bool) -> f64 {
    if !x.is_finite() {
        return x;
    }
    if x == 0.0 {
        let tiny = f64::from_bits(1);
        return if up { tiny } else { -tiny };
    }
    let bits = x.to_bits();
    // Magnitude grows with the bit pattern on both sides of zero.
    if (x > 0.0) == up {
        f64::from_bits(bits + 1)
    } else {
        f64::from_bits(bits - 1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::test_support::with;

    #[test]
    fn edge_values_survive_the_round_trip_exactly() {
        for v in [6.35, 0.1, 0.3, 1.27, 2.29, 88.9, 12.345678, 1e-3, 33.3] {
            let si = MM.si(v);
            assert_eq!(MM.si(MM.edge(si)), si, "{v}");
            let si = DEG.si(v);
            assert_eq!(DEG.si(DEG.edge(si)), si, "{v}");
            let r = v / 100.0;
            assert_eq!(edge(r, |p| p / 100.0, 100.0) / 100.0, r, "{v}");
        }
        assert_eq!(MM.edge(MM.si(6.35)), 6.35);
        assert_eq!(DEG.edge(DEG.si(120.0)), 120.0);
        for x in [1.0, -1.0, 0.0, 6.35, -1e-300] {
            assert!(next_ulp(x, true) > x && next_ulp(x, false) < x, "{x}");
            assert_eq!(next_ulp(next_ulp(x, true), false), x);
        }
        assert_eq!(DEG.edge(DEG.si(240.0)), 240.0);
        let text = with(&[]).unwrap().to_toml();
        assert!(text.contains("angles_deg = [0.0, 120.0, 240.0]"), "{text}");
    }
}
