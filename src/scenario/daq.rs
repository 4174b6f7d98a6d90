//! The `[daq]` table: probe sample rate, samples per message and the rate
//! of truth messages. The sample rate must keep 2X well inside Nyquist at
//! the profile's highest speed ([`MIN_SAMPLES_PER_REV`]), and the truth rate
//! must divide it evenly, so that a truth message falls on a sample.

use serde::{Deserialize, Serialize};

use super::Profile;
use super::units::num;
use crate::error::{Error, Result, check_positive};

/// The sample rate must be at least this many times the highest shaft speed,
/// which keeps 2X at no more than a fifth of the sample rate: well inside
/// Nyquist, with room for the anti-alias roll-off of a real DAQ.
pub const MIN_SAMPLES_PER_REV: f64 = 10.0;

/// Data acquisition rates and message sizes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DaqSpec {
    /// Probe sample rate [Hz].
    pub sample_rate: f64,
    /// Samples per probe message.
    pub block_size: usize,
    /// Rate of truth-state messages [Hz]; divides `sample_rate` evenly.
    pub truth_rate: f64,
}

impl DaqSpec {
    /// Probe samples per truth message (validated to be a whole number).
    pub fn truth_decimation(&self) -> usize {
        (self.sample_rate / self.truth_rate).round() as usize
    }
}

#[derive(Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(super) struct DaqTable {
    pub(super) sample_rate_hz: Option<f64>,
    pub(super) block_size: Option<usize>,
    pub(super) truth_rate_hz: Option<f64>,
}

// Defaults of the optional keys.
const SAMPLE_RATE_HZ: f64 = 10_000.0;
const BLOCK_SIZE: usize = 1000;
const TRUTH_RATE_HZ: f64 = 200.0;

impl DaqTable {
    pub(super) fn validate(&self, profile: &Profile) -> Result<DaqSpec> {
        let sample_rate = check_positive(
            "daq.sample_rate_hz",
            self.sample_rate_hz.unwrap_or(SAMPLE_RATE_HZ),
            1e6,
            "Hz",
        )?;
        let max_hz = profile.max_speed_hz();
        let min_rate = MIN_SAMPLES_PER_REV * max_hz;
        if sample_rate < min_rate {
            return Err(Error::range(
                "daq.sample_rate_hz",
                sample_rate,
                format!(
                    "must be at least {} Hz for this speed profile: {MIN_SAMPLES_PER_REV} x its \
                     highest shaft speed of {} Hz, so that 2X is at most a fifth of the sample rate",
                    num(min_rate),
                    num(max_hz)
                ),
            ));
        }
        let block_size = self.block_size.unwrap_or(BLOCK_SIZE);
        if !(10..=100_000).contains(&block_size) {
            return Err(Error::range(
                "daq.block_size",
                block_size,
                "must be between 10 and 100000 samples",
            ));
        }
        let truth_rate = check_positive(
            "daq.truth_rate_hz",
            self.truth_rate_hz.unwrap_or(TRUTH_RATE_HZ),
            sample_rate,
            "Hz (daq.sample_rate_hz)",
        )?;
        let ratio = sample_rate / truth_rate;
        if (ratio - ratio.round()).abs() > 1e-9 {
            return Err(Error::range(
                "daq.truth_rate_hz",
                truth_rate,
                format!(
                    "must divide daq.sample_rate_hz = {sample_rate} Hz evenly (it gives {} samples per \
                     truth message){}",
                    num(ratio),
                    even_divisor(sample_rate, ratio)
                        .map_or(String::new(), |r| format!(", e.g. {} Hz", num(r)))
                ),
            ));
        }
        Ok(DaqSpec {
            sample_rate,
            block_size,
            truth_rate,
        })
    }
}

/// The nearest rate to `sample_rate / ratio` that is a whole number of Hz
/// and divides `sample_rate` evenly, as a suggestion in an error message.
///
/// A rate of at least 1 Hz means at most `sample_rate` samples per truth
/// message, so the search runs outwards from the requested ratio over
/// 1..=sample_rate only (at most 1e6 after validation). It once ran up to
/// the ratio itself, which a tiny `truth_rate_hz` (3e-7 Hz) made billions
/// of steps long: the error message hung the tool.
fn even_divisor(sample_rate: f64, ratio: f64) -> Option<f64> {
    let max_k = sample_rate.floor().min(1e6) as u64;
    let base = (ratio.round().max(1.0) as u64).min(max_k);
    (0..=max_k)
        .flat_map(|d| [base.checked_add(d), base.checked_sub(d)])
        .flatten()
        .filter(|k| (1..=max_k).contains(k))
        .map(|k| sample_rate / k as f64)
        .find(|r| r.fract() == 0.0 && sample_rate / r == (sample_rate / r).round())
}

#[cfg(test)]
mod tests {
    use super::even_divisor;
    use crate::scenario::test_support::{err, mentions};

    #[test]
    fn out_of_range_values_name_field_value_and_range() {
        mentions(
            &err(&["daq.sample_rate_hz=500"]),
            &["daq.sample_rate_hz", "500", "at least 700 Hz", "70 Hz"],
        );
        mentions(
            &err(&["daq.block_size=5"]),
            &["daq.block_size", "5", "10 and 100000"],
        );
        mentions(
            &err(&["daq.truth_rate_hz=300"]),
            &[
                "daq.truth_rate_hz",
                "300",
                "divide daq.sample_rate_hz",
                "e.g. 250 Hz",
            ],
        );
        mentions(
            &err(&["daq.truth_rate_hz=20000"]),
            &["daq.truth_rate_hz", "20000"],
        );
    }

    #[test]
    fn a_tiny_truth_rate_is_refused_with_a_suggestion() {
        // 3e-7 Hz: 3.3e10 samples per truth message, which once made the
        // search for a suggestion run for minutes (found while writing the
        // scenario fuzz target).
        let e = err(&["daq.truth_rate_hz=3e-7"]);
        mentions(&e, &["daq.truth_rate_hz", "must divide", "e.g. 1 Hz"]);
        assert_eq!(even_divisor(10_000.0, 3.3e10), Some(1.0));
        assert_eq!(even_divisor(10_000.0, 3.0), Some(2500.0));
        assert_eq!(even_divisor(0.5, 3.0), None);
    }
}
