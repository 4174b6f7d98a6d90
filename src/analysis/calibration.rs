//! What the monitoring system knows before it looks at a signal: the rig
//! parameters and the probe and ADC calibration, read back from the
//! recording's `crackrig` metadata record (never from `truth`). A file made
//! elsewhere that lacks a key gets an error naming the key, so a foreign
//! recording cannot be analysed with silently assumed calibration.

use std::collections::BTreeMap;

use crate::daq::ProbeArray;
use crate::error::{Error, Result};
use crate::record::Recording;
use crate::rig::{Rig, RigTable};

/// The metadata record the analyzer reads.
pub const METADATA_NAME: &str = "crackrig";

/// Rig, probes and ADC as recorded.
#[derive(Debug, Clone)]
pub struct Calibration {
    pub rig: Rig,
    pub probes: ProbeArray,
    pub sample_rate_hz: f64,
    /// ADC resolution (0 = no quantisation) and input range [V].
    pub adc_bits: u32,
    pub adc_range_v: (f64, f64),
    /// The stated probe noise as an equivalent tilt resolution [rad RMS]:
    /// the probe specification, used to group results when scoring, not to
    /// detect (the analyzer measures its own noise floor).
    pub stated_noise_rad_rms: Option<f64>,
    /// The speed profile the test plan names (the analyzer classifies the
    /// measured speed itself and reports both).
    pub stated_profile: Option<String>,
    pub scenario_name: Option<String>,
}

impl Calibration {
    /// Reads the `crackrig` metadata record of `rec`.
    pub fn from_recording(rec: &Recording) -> Result<Calibration> {
        let records = rec.metadata()?;
        let Some((_, m)) = records.iter().find(|(name, _)| name == METADATA_NAME) else {
            let found: Vec<&str> = records.iter().map(|(n, _)| n.as_str()).collect();
            return Err(Error::Unsuitable {
                path: rec.path().display().to_string(),
                problem: format!(
                    "no `{METADATA_NAME}` metadata record (found: {}); the analyzer needs the rig and probe \
                     calibration it holds (see README, \"The file\")",
                    if found.is_empty() {
                        "none".to_string()
                    } else {
                        found.join(", ")
                    }
                ),
            });
        };
        Calibration::from_metadata(m, &rec.path().display().to_string())
    }

    /// Parses the calibration from the metadata map; `path` names the file.
    pub fn from_metadata(m: &BTreeMap<String, String>, path: &str) -> Result<Calibration> {
        let get = |k: &str| -> Result<&str> {
            m.get(k)
                .map(String::as_str)
                .ok_or_else(|| Error::Unsuitable {
                    path: path.to_string(),
                    problem: format!("metadata record `{METADATA_NAME}` has no key `{k}`"),
                })
        };
        let bad = |k: &str, v: &str, what: &str| Error::Unsuitable {
            path: path.to_string(),
            problem: format!("metadata `{k}` = {v:?} is not {what}"),
        };
        let num = |k: &str| -> Result<f64> {
            let v = get(k)?;
            v.trim()
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| bad(k, v, "a finite number"))
        };
        let list = |k: &str, n: usize| -> Result<Vec<f64>> {
            let v = get(k)?;
            let xs: Option<Vec<f64>> = v
                .split(',')
                .map(|s| s.trim().parse::<f64>().ok().filter(|x| x.is_finite()))
                .collect();
            xs.filter(|xs| xs.len() == n)
                .ok_or_else(|| bad(k, v, &format!("{n} comma-separated numbers")))
        };

        // The rig: every `rig.*` key is a field of the [rig] table.
        let mut table = serde_json::Map::new();
        for (k, v) in m.range("rig.".to_string()..) {
            let Some(field) = k.strip_prefix("rig.") else {
                break;
            };
            let value = if field == "preset" {
                serde_json::Value::String(v.clone())
            } else {
                let x: f64 = v.trim().parse().map_err(|_| bad(k, v, "a number"))?;
                serde_json::json!(x)
            };
            table.insert(field.to_string(), value);
        }
        if table.is_empty() {
            return Err(Error::Unsuitable {
                path: path.to_string(),
                problem: format!("metadata record `{METADATA_NAME}` has no `rig.*` keys"),
            });
        }
        let table: RigTable =
            serde_json::from_value(serde_json::Value::Object(table)).map_err(|e| {
                Error::Unsuitable {
                    path: path.to_string(),
                    problem: format!("metadata `rig.*`: {e}"),
                }
            })?;
        let rig = table.to_rig()?;

        let angles = list("probes.angles_deg", 3)?;
        let range = list("probes.linear_range_mm", 2)?;
        let probes = ProbeArray::new(
            num("probes.radius_mm")? * 1e-3,
            [
                angles[0].to_radians(),
                angles[1].to_radians(),
                angles[2].to_radians(),
            ],
            num("probes.gap_mm")? * 1e-3,
            num("probes.sensitivity_v_per_mm")? * 1e3,
            (range[0] * 1e-3, range[1] * 1e-3),
        )?;
        let sample_rate_hz = num("daq.sample_rate_hz")?;
        if sample_rate_hz <= 0.0 {
            return Err(bad(
                "daq.sample_rate_hz",
                get("daq.sample_rate_hz")?,
                "a positive rate",
            ));
        }
        let bits = get("adc.bits")?;
        let adc_bits: u32 = bits
            .trim()
            .parse()
            .ok()
            .filter(|&b| b <= 32)
            .ok_or_else(|| bad("adc.bits", bits, "a bit count from 0 to 32"))?;
        let adc = list("adc.range_v", 2)?;
        Ok(Calibration {
            rig,
            probes,
            sample_rate_hz,
            adc_bits,
            adc_range_v: (adc[0], adc[1]),
            stated_noise_rad_rms: num("noise.tilt_rad_rms").ok(),
            stated_profile: m.get("speed.profile").cloned(),
            scenario_name: m.get("scenario.name").cloned(),
        })
    }

    /// RMS tilt error of one sample from the recording's own resolution
    /// [rad]: the larger of the ADC's quantisation and the rounding of the
    /// volts to the f32 the file stores them in (one unit in the last place
    /// at the static gap's voltage, whose magnitude the signal never leaves
    /// by more than a few per cent). Without noise both repeat with the
    /// shaft angle instead of averaging out, so this is the floor under any
    /// detection, not only under the noise estimate.
    pub fn resolution_tilt_rms(&self) -> f64 {
        let v = self.probes.voltage(self.probes.gap).abs() as f32;
        let ulp = f64::from(f32::from_bits(v.to_bits() + 1) - v);
        let f32_gap_rms = ulp / self.probes.sensitivity / 12f64.sqrt();
        let f32_rms = f32_gap_rms * self.probes.tilt_noise_per_gap_noise();
        self.quantisation_tilt_rms().max(f32_rms)
    }

    /// RMS tilt error of one sample from ADC quantisation alone [rad]: the
    /// floor under any noise estimate, since with little noise the
    /// quantisation error of a periodic signal repeats every revolution and
    /// cannot be seen as scatter.
    pub fn quantisation_tilt_rms(&self) -> f64 {
        if self.adc_bits == 0 {
            return 0.0;
        }
        let (lo, hi) = self.adc_range_v;
        let lsb_v = (hi - lo).abs() / 2f64.powi(self.adc_bits as i32);
        let gap_rms = lsb_v / self.probes.sensitivity / 12f64.sqrt();
        gap_rms * self.probes.tilt_noise_per_gap_noise()
    }
}
