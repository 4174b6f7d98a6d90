//! The analogue-to-digital converter, and the acquisition chain of one
//! sample that ends in it: gap, the probe's linear-range saturation, the
//! probe voltage, the driver's electrical noise, the ADC, and the `f32`
//! the recorder stores. Clipping anywhere in the chain flags the sample, as
//! a monitoring system marks such a sample invalid.

use serde::Serialize;

use super::installed::Installation;
use crate::error::{Error, Result, check_range};

/// A uniform mid-tread quantiser over a voltage range.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Adc {
    /// Resolution; 0 means an ideal converter that does not quantise.
    pub bits: u32,
    /// Input range (lo, hi) [V].
    pub range: (f64, f64),
    /// LSB [V] and codes per volt, made once by [`Adc::new`] so that a
    /// conversion is multiplications only (it runs three times a sample).
    #[serde(skip)]
    lsb: f64,
    #[serde(skip)]
    per_volt: f64,
}

impl Adc {
    /// A validated converter: `bits` is 0 (ideal) to 32, `range` has lo < hi.
    pub fn new(bits: u32, range: (f64, f64)) -> Result<Adc> {
        check_range("adc.bits", f64::from(bits), 0.0, 32.0, "bits (0 = ideal)")?;
        let (lo, hi) = range;
        check_range("adc.range.lo", lo, -1e4, 1e4, "V")?;
        check_range("adc.range.hi", hi, -1e4, 1e4, "V")?;
        if lo >= hi {
            return Err(Error::range(
                "adc.range",
                format!("({lo}, {hi})"),
                "must be (lo, hi) with lo < hi, in V",
            ));
        }
        let codes = (1u64 << bits) as f64;
        let (lsb, per_volt) = if bits == 0 {
            (0.0, 0.0)
        } else {
            ((hi - lo) / codes, codes / (hi - lo))
        };
        Ok(Adc {
            bits,
            range,
            lsb,
            per_volt,
        })
    }

    /// Size of one code step [V]: the range over `2^bits` codes, or 0 for
    /// an ideal converter.
    pub fn lsb(&self) -> f64 {
        self.lsb
    }

    #[inline]
    fn codes(&self) -> f64 {
        (1u64 << self.bits) as f64
    }

    /// The voltage a sample reads back as [V] and whether it was outside the
    /// range. Codes sit at `lo + k lsb`, `k = 0 .. 2^bits - 1`, and the input
    /// rounds to the nearest (mid-tread: a range symmetric about 0 has a code
    /// at 0); inputs outside the range, and NaN, clip to the end codes. An
    /// ideal converter passes the value unchanged but still flags it.
    #[inline]
    pub fn convert(&self, v: f64) -> (f64, bool) {
        let (lo, hi) = self.range;
        let inside = v >= lo && v <= hi;
        if self.bits == 0 {
            return (v, !inside);
        }
        let (lsb, per_volt) = (self.lsb, self.per_volt);
        // By codes per volt, not a division by the LSB: the code can differ
        // from the division's only for a voltage within a rounding of a
        // half-code boundary.
        let top = self.codes() - 1.0;
        let code = if v > hi {
            top
        } else if inside {
            // Non-negative here, so truncating x + 1/2 rounds to nearest
            // (one instruction, where `round` is a libm call).
            (((v - lo) * per_volt + 0.5) as u64 as f64).min(top)
        } else {
            0.0
        };
        (lo + code * lsb, !inside)
    }
}

/// One sample of the three probes as the recorder stores it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SampleOut {
    /// ADC output per probe [V]. `f32` resolves about 1 uV at 10 V, far below
    /// any realistic noise (7.87 uV is 1 nm of gap).
    pub volts: [f32; 3],
    /// Whether each probe left its linear range or the ADC range.
    pub clipped: [bool; 3],
}

/// The acquisition chain for one sample of the three probes.
///
/// Per probe: gap from the tilt and the runout at shaft angle `theta`,
/// saturation at the edge of the probe's linear range (flagged; a non-finite
/// gap reads as the near edge), voltage `-S gap` with the probe's own
/// sensitivity, plus the driver noise `noise_v` [V] (electrical, after the
/// probe and before the converter), then the ADC.
#[inline]
pub fn acquire(
    probes: &Installation,
    adc: &Adc,
    tilt: [f64; 2],
    dz: f64,
    theta: f64,
    noise_v: [f64; 3],
) -> SampleOut {
    let gaps = probes.gaps(tilt, dz, theta);
    let (lo, hi) = probes.linear_range;
    let mut out = SampleOut {
        volts: [0.0; 3],
        clipped: [false; 3],
    };
    for k in 0..3 {
        let g = gaps[k];
        let (g, saturated) = if g >= lo && g <= hi {
            (g, false)
        } else if g > hi {
            (hi, true)
        } else {
            (lo, true)
        };
        let (v, adc_clipped) = adc.convert(probes.voltage(k, g) + noise_v[k]);
        out.volts[k] = v as f32;
        out.clipped[k] = saturated || adc_clipped;
    }
    out
}

/// The probes as installed and the converter together, so the simulator
/// holds one thing.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ProbeChain {
    pub probes: Installation,
    pub adc: Adc,
}

impl ProbeChain {
    pub fn new(probes: Installation, adc: Adc) -> ProbeChain {
        ProbeChain { probes, adc }
    }

    /// See [`acquire`].
    #[inline]
    pub fn acquire(&self, tilt: [f64; 2], dz: f64, theta: f64, noise_v: [f64; 3]) -> SampleOut {
        acquire(&self.probes, &self.adc, tilt, dz, theta, noise_v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::daq::probes::{API670_GAP, DEFAULT_RADIUS, ProbeArray};

    #[test]
    fn lsb_and_codes() {
        let adc = Adc::new(16, (-24.0, 0.0)).unwrap();
        assert_eq!(adc.lsb(), 24.0 / 65536.0);
        // Mid-tread: a symmetric range has a code at exactly 0.
        let sym = Adc::new(12, (-10.0, 10.0)).unwrap();
        assert_eq!(sym.convert(0.0), (0.0, false));
        assert_eq!(sym.convert(0.4 * sym.lsb()), (0.0, false));
        assert_eq!(sym.convert(0.6 * sym.lsb()), (sym.lsb(), false));
        // Quantisation error is at most half an LSB inside the range.
        for i in 0..1000 {
            let v = -23.99 + 0.02399 * i as f64;
            let (q, c) = adc.convert(v);
            assert!(!c);
            assert!((q - v).abs() <= 0.5 * adc.lsb() + 1e-15, "{v} -> {q}");
        }
        // The top of the range lies half an LSB above the top code.
        assert_eq!(adc.convert(0.0), (-adc.lsb(), false));
    }

    #[test]
    fn clipping_goes_to_end_codes_and_is_flagged() {
        let adc = Adc::new(8, (-20.0, 0.0)).unwrap();
        let lsb = adc.lsb();
        assert_eq!(adc.convert(-25.0), (-20.0, true));
        assert_eq!(adc.convert(3.0), (-lsb, true));
        assert_eq!(adc.convert(f64::NAN), (-20.0, true));
        assert_eq!(adc.convert(-20.0), (-20.0, false));

        let ideal = Adc::new(0, (-20.0, 0.0)).unwrap();
        assert_eq!(ideal.lsb(), 0.0);
        assert_eq!(ideal.convert(-12.345), (-12.345, false));
        assert_eq!(ideal.convert(-25.0), (-25.0, true));
    }

    #[test]
    fn rejects_bad_settings() {
        assert!(Adc::new(33, (-1.0, 1.0)).is_err());
        assert!(Adc::new(16, (1.0, -1.0)).is_err());
        assert!(Adc::new(16, (f64::NAN, 1.0)).is_err());
        assert!(Adc::new(32, (-1.0, 1.0)).is_ok());
    }

    #[test]
    fn chain_reads_static_gap_and_saturates_at_linear_range() {
        let probes = ProbeArray::api670(DEFAULT_RADIUS).unwrap();
        let chain = ProbeChain::new(
            Installation::nominal(&probes),
            Adc::new(0, (-24.0, 0.0)).unwrap(),
        );
        let s = chain.acquire([0.0, 0.0], 0.0, 0.0, [0.0; 3]);
        let v = (-probes.sensitivity * API670_GAP) as f32;
        assert_eq!(s.volts, [v; 3]);
        assert_eq!(s.clipped, [false; 3]);

        // gamma_eta = 0.04 rad closes probe A by 0.04 * 30 mm = 1.2 mm, to
        // 0.07 mm, below the linear range; B and C open by half that.
        let s = chain.acquire([0.0, 0.04], 0.0, 0.0, [0.0; 3]);
        assert_eq!(s.clipped, [true, false, false]);
        assert_eq!(s.volts[0], probes.voltage(0.25e-3) as f32);
        // Noise rides on the saturated output (it is electrical).
        let s = chain.acquire([0.0, 0.04], 0.0, 0.0, [0.01, 0.0, 0.0]);
        assert_eq!(s.volts[0], (probes.voltage(0.25e-3) + 0.01) as f32);
        assert!(s.clipped[0]);
        // Opening beyond 2.29 mm saturates high.
        let s = chain.acquire([0.0, 0.0], -1.5e-3, 0.0, [0.0; 3]);
        assert_eq!(s.clipped, [true; 3]);
        assert_eq!(s.volts, [probes.voltage(2.29e-3) as f32; 3]);
        // A non-finite tilt is flagged, not propagated as NaN.
        let s = chain.acquire([f64::NAN, 0.0], 0.0, 0.0, [0.0; 3]);
        assert!(s.clipped.iter().all(|c| *c) && s.volts.iter().all(|v| v.is_finite()));
    }

    #[test]
    fn adc_range_clipping_is_flagged_inside_the_linear_range() {
        let probes = ProbeArray::api670(DEFAULT_RADIUS).unwrap();
        // Range that ends at -11 V: the static gap (-10 V) is above it.
        let adc = Adc::new(16, (-20.0, -11.0)).unwrap();
        let s = acquire(
            &Installation::nominal(&probes),
            &adc,
            [0.0, 0.0],
            0.0,
            0.0,
            [0.0; 3],
        );
        assert_eq!(s.clipped, [true; 3]);
        assert_eq!(s.volts, [(-11.0 - adc.lsb()) as f32; 3]);
    }

    #[test]
    fn quantised_noise_free_chain_recovers_tilt_to_lsb() {
        let probes = ProbeArray::api670(DEFAULT_RADIUS).unwrap();
        let adc = Adc::new(16, (-24.0, 0.0)).unwrap();
        let tilt = [1.3e-4, -0.7e-4];
        let s = acquire(
            &Installation::nominal(&probes),
            &adc,
            tilt,
            0.0,
            0.0,
            [0.0; 3],
        );
        let gaps = s.volts.map(|v| probes.gap_from_voltage(f64::from(v)));
        let back = probes.tilts_from_gaps(gaps, [true; 3]).unwrap();
        // Half an LSB of voltage on each gap, through the LS gain.
        let bound = 0.5 * adc.lsb() / probes.sensitivity * 2.0 / probes.radius;
        for i in 0..2 {
            assert!((back[i] - tilt[i]).abs() < bound, "{back:?}");
        }
    }
}
