//! The `[noise]` table: white probe noise, stated in exactly one of three
//! quantities (tilt, gap or voltage RMS), and the ADC's resolution and input
//! range, which must hold the probes' static output. The noise model itself
//! and the level it is stated in ([`NoiseLevel`]) are in `daq::noise`.

use serde::{Deserialize, Serialize};

use super::ProbeSpec;
use super::units::{MV, UM, num};
pub use crate::daq::NoiseLevel;
use crate::error::{Error, Result, check_range};

/// Noise and the ADC.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NoiseSpec {
    pub level: NoiseLevel,
    /// ADC resolution; 0 means no quantisation.
    pub adc_bits: u32,
    /// ADC input range [V].
    pub adc_range: (f64, f64),
}

#[derive(Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(super) struct NoiseTable {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) tilt_rad_rms: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) gap_um_rms: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) voltage_mv_rms: Option<f64>,
    pub(super) adc_bits: Option<u32>,
    pub(super) adc_range_v: Option<[f64; 2]>,
}

// Defaults of the optional keys.
const ADC_BITS: u32 = 16;
const ADC_RANGE_V: [f64; 2] = [-24.0, 0.0];

impl NoiseTable {
    pub(super) fn validate(&self, source: &str, probes: &ProbeSpec) -> Result<NoiseSpec> {
        let given: Vec<&str> = [
            ("noise.tilt_rad_rms", self.tilt_rad_rms),
            ("noise.gap_um_rms", self.gap_um_rms),
            ("noise.voltage_mv_rms", self.voltage_mv_rms),
        ]
        .iter()
        .filter(|(_, v)| v.is_some())
        .map(|(k, _)| *k)
        .collect();
        if given.len() != 1 {
            return Err(Error::Conflict {
                settings: source.to_string(),
                message: format!(
                    "give exactly one of noise.tilt_rad_rms, noise.gap_um_rms or \
                     noise.voltage_mv_rms (0 for noise-free); {}",
                    if given.is_empty() {
                        "none is given".to_string()
                    } else {
                        format!("{} are given", given.join(" and "))
                    }
                ),
            });
        }
        let level = if let Some(v) = self.tilt_rad_rms {
            NoiseLevel::TiltRadRms(check_range("noise.tilt_rad_rms", v, 0.0, 1e-2, "rad")?)
        } else if let Some(v) = self.gap_um_rms {
            NoiseLevel::GapMRms(UM.si(check_range("noise.gap_um_rms", v, 0.0, 1000.0, "um")?))
        } else {
            let v = self.voltage_mv_rms.unwrap_or_default();
            NoiseLevel::VoltageVRms(MV.si(check_range(
                "noise.voltage_mv_rms",
                v,
                0.0,
                10_000.0,
                "mV",
            )?))
        };
        let adc_bits = self.adc_bits.unwrap_or(ADC_BITS);
        if adc_bits != 0 && !(8..=24).contains(&adc_bits) {
            return Err(Error::range(
                "noise.adc_bits",
                adc_bits,
                "must be 0 (no quantisation) or 8 to 24",
            ));
        }
        let [lo, hi] = self.adc_range_v.unwrap_or(ADC_RANGE_V);
        if !(lo.is_finite() && hi.is_finite() && lo < hi && lo >= -1000.0 && hi <= 1000.0) {
            return Err(Error::range(
                "noise.adc_range_v",
                format!("[{lo}, {hi}]"),
                "must be [low, high] with -1000 <= low < high <= 1000 V",
            ));
        }
        // A static output outside the ADC range would clip every sample.
        let static_v = -probes.sensitivity * probes.gap;
        if adc_bits != 0 && !(lo..=hi).contains(&static_v) {
            return Err(Error::range(
                "noise.adc_range_v",
                format!("[{lo}, {hi}]"),
                format!(
                    "must contain the probes' static output -S x gap = {} V (probe outputs are negative)",
                    num(static_v)
                ),
            ));
        }
        Ok(NoiseSpec {
            level,
            adc_bits,
            adc_range: (lo, hi),
        })
    }
}

#[cfg(test)]
mod tests {
    use crate::scenario::Scenario;
    use crate::scenario::test_support::{GFC, err, mentions};

    #[test]
    fn out_of_range_values_name_field_value_and_range() {
        mentions(
            &err(&["noise.tilt_rad_rms=-1e-5"]),
            &["noise.tilt_rad_rms", "-0.00001", "between 0 and"],
        );
        mentions(
            &err(&["noise.gap_um_rms=0.5"]),
            &[
                "noise.tilt_rad_rms",
                "noise.gap_um_rms",
                "noise.voltage_mv_rms",
                "exactly one",
            ],
        );
        mentions(
            &Scenario::from_toml(
                &GFC.replace("tilt_rad_rms = 1e-5", "adc_bits = 16"),
                "f",
                &[],
            )
            .unwrap_err()
            .to_string(),
            &[
                "noise.tilt_rad_rms",
                "noise.gap_um_rms",
                "noise.voltage_mv_rms",
                "none is given",
            ],
        );
        mentions(
            &err(&["noise.adc_bits=4"]),
            &["noise.adc_bits", "4", "8 to 24"],
        );
        mentions(
            &err(&["noise.adc_range_v=[0, 24]"]),
            &["noise.adc_range_v", "-9.99"],
        );
    }
}
