//! Probe noise: the three equivalent ways a user states it (gap, voltage or
//! tilt resolution), their conversion into one another for a given probe
//! array, and the seeded white Gaussian source that adds it to the probe
//! voltages.
//!
//! Seed policy. Every random stream in a run derives from the one scenario
//! seed, but each purpose draws from its own ChaCha stream (the 64-bit nonce,
//! see [`stream_rng`]), so that changing one part of a scenario does not
//! change the random numbers of another: adding an imbalance, a longer
//! run-up or a different crack leaves the probe noise sample-for-sample the
//! same. The probe noise uses [`PROBE_NOISE_STREAMS`], one stream per probe so
//! the three probes are independent. ChaCha8 (`rand_chacha`) is specified
//! bit-for-bit and portable across platforms and `rand` versions, unlike
//! `StdRng`; `rand_distr::StandardNormal` is a ziggurat sampler that is a
//! deterministic function of the generator's output (a golden-value test
//! guards against a value-breaking upgrade).

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use serde::Serialize;

use super::probes::ProbeArray;

/// ChaCha streams of the probe noise, one per probe. Streams 0x0100-0x01ff
/// are reserved for the instruments.
pub const PROBE_NOISE_STREAMS: [u64; 3] = [0x0100, 0x0101, 0x0102];

/// The generator for one purpose of a run: the scenario seed expanded by
/// `seed_from_u64`, on its own ChaCha stream.
pub fn stream_rng(seed: u64, stream: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream);
    rng
}

/// White Gaussian noise per probe, all RMS, in whichever quantity the user
/// thinks in (the scenario's `[noise]` states it one way).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum NoiseLevel {
    /// Equivalent tilt resolution [rad RMS].
    TiltRadRms(f64),
    /// Gap noise [m RMS].
    GapMRms(f64),
    /// Output voltage noise [V RMS].
    VoltageVRms(f64),
}

/// One noise level stated all three ways, consistent for one probe array.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct NoiseFigures {
    /// Gap noise per probe [m RMS].
    pub gap_m_rms: f64,
    /// Voltage noise per probe [V RMS]: the figure the source is built with.
    pub voltage_v_rms: f64,
    /// Resulting RMS of each reconstructed tilt component [rad RMS].
    pub tilt_rad_rms: f64,
}

impl NoiseFigures {
    /// Converts `level` with the probes' sensitivity and least-squares noise
    /// gain ([`ProbeArray::tilt_noise_per_gap_noise`]).
    pub fn new(level: NoiseLevel, probes: &ProbeArray) -> NoiseFigures {
        let per_gap = probes.tilt_noise_per_gap_noise();
        let gap = match level {
            NoiseLevel::TiltRadRms(t) => t / per_gap,
            NoiseLevel::GapMRms(g) => g,
            NoiseLevel::VoltageVRms(v) => v / probes.sensitivity,
        };
        NoiseFigures {
            gap_m_rms: gap,
            voltage_v_rms: gap * probes.sensitivity,
            tilt_rad_rms: gap * per_gap,
        }
    }
}

/// Seeded white Gaussian voltage noise, an independent stream per probe.
#[derive(Debug, Clone)]
pub struct NoiseSource {
    rngs: [ChaCha8Rng; 3],
    sigma_v: f64,
}

impl NoiseSource {
    /// Noise of RMS `sigma_v` [V] (not negative) on each probe, from the
    /// scenario `seed` on [`PROBE_NOISE_STREAMS`].
    pub fn new(seed: u64, sigma_v: f64) -> NoiseSource {
        debug_assert!(sigma_v >= 0.0, "noise RMS must not be negative");
        NoiseSource {
            rngs: PROBE_NOISE_STREAMS.map(|s| stream_rng(seed, s)),
            sigma_v,
        }
    }

    /// RMS of each probe's noise [V].
    pub fn sigma_v(&self) -> f64 {
        self.sigma_v
    }

    /// The next noise sample of each probe [V]. Noiseless sources draw
    /// nothing and return zeros.
    #[inline]
    pub fn sample(&mut self) -> [f64; 3] {
        if self.sigma_v == 0.0 {
            return [0.0; 3];
        }
        let s = self.sigma_v;
        let [a, b, c] = &mut self.rngs;
        [
            s * a.sample::<f64, _>(StandardNormal),
            s * b.sample::<f64, _>(StandardNormal),
            s * c.sample::<f64, _>(StandardNormal),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::daq::probes::DEFAULT_RADIUS;

    fn api() -> ProbeArray {
        ProbeArray::api670(DEFAULT_RADIUS).unwrap()
    }

    fn assert_consistent(f: &NoiseFigures, p: &ProbeArray) {
        let rel = |a: f64, b: f64| ((a - b) / b).abs();
        assert!(rel(f.voltage_v_rms, f.gap_m_rms * p.sensitivity) < 1e-14);
        assert!(rel(f.tilt_rad_rms, f.gap_m_rms * p.tilt_noise_per_gap_noise()) < 1e-14);
    }

    #[test]
    fn figures_are_consistent_for_each_way_of_stating_noise() {
        let p = api();
        let per_gap = (2.0f64 / 3.0).sqrt() / DEFAULT_RADIUS;

        let f = NoiseFigures::new(NoiseLevel::TiltRadRms(0.5e-5), &p);
        assert_consistent(&f, &p);
        assert_eq!(f.tilt_rad_rms, 0.5e-5);
        assert!((f.gap_m_rms - 0.5e-5 / per_gap).abs() < 1e-18);

        let f = NoiseFigures::new(NoiseLevel::GapMRms(1e-6), &p);
        assert_consistent(&f, &p);
        assert_eq!(f.gap_m_rms, 1e-6);
        // 1 um at 7.87 V/mm is 7.87 mV.
        assert!((f.voltage_v_rms - 7.87e-3).abs() < 1e-15);

        let f = NoiseFigures::new(NoiseLevel::VoltageVRms(10e-3), &p);
        assert_consistent(&f, &p);
        assert_eq!(f.voltage_v_rms, 10e-3);
        assert!((f.gap_m_rms - 10e-3 / 7870.0).abs() < 1e-18);

        // All three statements of the same level agree.
        let a = NoiseFigures::new(NoiseLevel::GapMRms(2e-6), &p);
        let b = NoiseFigures::new(NoiseLevel::VoltageVRms(a.voltage_v_rms), &p);
        let c = NoiseFigures::new(NoiseLevel::TiltRadRms(a.tilt_rad_rms), &p);
        for x in [b, c] {
            assert!((x.gap_m_rms - a.gap_m_rms).abs() < 1e-15 * a.gap_m_rms);
            assert!((x.tilt_rad_rms - a.tilt_rad_rms).abs() < 1e-15 * a.tilt_rad_rms);
        }
    }

    #[test]
    fn source_rms_is_within_one_percent_and_probes_are_independent() {
        let sigma = 7.87e-3;
        let mut src = NoiseSource::new(42, sigma);
        let n = 200_000;
        let mut sum = [0.0; 3];
        let mut sum2 = [0.0; 3];
        let mut cross = [0.0; 3];
        for _ in 0..n {
            let x = src.sample();
            for k in 0..3 {
                sum[k] += x[k];
                sum2[k] += x[k] * x[k];
                cross[k] += x[k] * x[(k + 1) % 3];
            }
        }
        let n = n as f64;
        for k in 0..3 {
            let rms = (sum2[k] / n).sqrt();
            assert!((rms / sigma - 1.0).abs() < 0.01, "probe {k}: {rms}");
            assert!((sum[k] / n).abs() < 0.01 * sigma);
            let corr = cross[k] / n / (sigma * sigma);
            assert!(corr.abs() < 0.01, "probes {k}, {}: {corr}", (k + 1) % 3);
        }
    }

    #[test]
    fn source_is_reproducible_for_a_seed_and_differs_between_seeds() {
        let run = |seed| {
            let mut s = NoiseSource::new(seed, 1.0);
            (0..1000).map(|_| s.sample()).collect::<Vec<_>>()
        };
        assert_eq!(run(1), run(1));
        assert_ne!(run(1), run(2));
        let a = run(1);
        assert!(a.iter().all(|x| x[0] != x[1] && x[1] != x[2]));
    }

    #[test]
    fn noiseless_source_returns_zeros() {
        let mut s = NoiseSource::new(3, 0.0);
        assert_eq!(s.sample(), [0.0; 3]);
    }

    /// Golden values: a change here means a dependency upgrade changed the
    /// noise of every recorded dataset, which breaks "same seed, same bytes".
    #[test]
    fn golden_values_for_seed_zero() {
        let mut s = NoiseSource::new(0, 1.0);
        let got: Vec<[f64; 3]> = (0..2).map(|_| s.sample()).collect();
        let golden: [[f64; 3]; 2] = GOLDEN;
        for (g, e) in got.iter().zip(golden.iter()) {
            for k in 0..3 {
                assert_eq!(g[k].to_bits(), e[k].to_bits(), "{got:?}");
            }
        }
    }

    const GOLDEN: [[f64; 3]; 2] = [
        [-1.649076455020023, -0.4224926362798448, -1.6414566663553627],
        [-0.3813850496990832, 0.5699057433859577, -1.765288654562439],
    ];
}
