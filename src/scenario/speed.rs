//! The `[speed]` table: which speed profile the shaft follows (`ramp`,
//! `dwell`, `constant`) with its keys, and how the simulation starts. Keys
//! of another profile are rejected rather than ignored, and every profile is
//! held to [`MAX_SPEED_HZ`] and [`MAX_DURATION_S`]. The validated
//! [`SpeedPlan`] is expanded into segments by [`super::profile`].

use serde::{Deserialize, Serialize};

use super::profile::PlanKind;
use super::units::num;
use super::{Profile, SpeedPlan, missing, not_applicable};
use crate::error::{Error, Result, check_positive, check_range};
use crate::names;

/// Longest run a scenario may describe [s].
pub const MAX_DURATION_S: f64 = 3600.0;
/// Highest shaft speed a scenario may ask for [Hz].
pub const MAX_SPEED_HZ: f64 = 500.0;
/// Most dwell levels a scenario may list (checked before they are expanded).
const MAX_DWELL_LEVELS: usize = 100_000;

/// How the simulation starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum StartFrom {
    /// From the steady response at the first speed: no start-up transient.
    Steady,
    /// From rest (zero deflection and velocity): a start-up transient.
    Rest,
}

impl StartFrom {
    /// The name `speed.start_from` takes.
    pub fn name(self) -> String {
        names::name(&self)
    }
}

#[derive(Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(super) struct SpeedTable {
    pub(super) profile: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) start_hz: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) end_hz: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) rate_hz_per_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) duration_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) step_hz: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) speeds_hz: Option<Vec<f64>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) settle_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) record_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) transition_rate_hz_per_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) start_from: Option<String>,
}

/// Default of the optional key.
const TRANSITION_RATE_HZ_PER_S: f64 = 2.0;

fn check_speed(field: &str, v: f64) -> Result<f64> {
    check_positive(field, v, MAX_SPEED_HZ, "Hz")
}

impl SpeedTable {
    /// The profile `speed.profile` names.
    pub(super) fn kind(&self) -> Result<PlanKind> {
        names::parse("speed.profile", &self.profile)
    }

    pub(super) fn validate(&self, source: &str) -> Result<(SpeedPlan, StartFrom)> {
        let start_from = names::parse(
            "speed.start_from",
            self.start_from.as_deref().unwrap_or("steady"),
        )?;
        let why = format!("to speed.profile = {:?}", self.profile);
        let plan = match self.kind()? {
            PlanKind::Ramp => self.ramp(source, &why)?,
            PlanKind::Constant => self.constant(source, &why)?,
            PlanKind::Dwell => self.dwell(source, &why)?,
            // The scenario plans a tap test from its `[tap]` table.
            PlanKind::Tap => {
                return Err(Error::Model(
                    "a tap test's speed plan comes from its [tap] table".into(),
                ));
            }
        };
        Ok((plan, start_from))
    }

    /// The key of the profile that is given, refused as not applying to
    /// this one (`why`).
    fn reject(&self, source: &str, why: &str, fields: &[(&str, bool)]) -> Result<()> {
        match fields.iter().find(|(_, given)| *given) {
            Some((field, _)) => Err(not_applicable(source, field, why)),
            None => Ok(()),
        }
    }

    /// Whether each key only a dwell takes is given.
    fn dwell_keys(&self) -> [(&'static str, bool); 5] {
        [
            ("speed.step_hz", self.step_hz.is_some()),
            ("speed.speeds_hz", self.speeds_hz.is_some()),
            ("speed.settle_s", self.settle_s.is_some()),
            ("speed.record_s", self.record_s.is_some()),
            (
                "speed.transition_rate_hz_per_s",
                self.transition_rate_hz_per_s.is_some(),
            ),
        ]
    }

    /// `v`, or that `field` is required by this profile.
    fn need(&self, source: &str, field: &str, v: Option<f64>) -> Result<f64> {
        v.ok_or_else(|| {
            missing(
                source,
                field,
                &format!("for speed.profile = {:?}", self.profile),
            )
        })
    }

    fn ramp(&self, source: &str, why: &str) -> Result<SpeedPlan> {
        self.reject(
            source,
            why,
            &[("speed.duration_s", self.duration_s.is_some())],
        )?;
        self.reject(source, why, &self.dwell_keys())?;
        let need = |field: &str, v: Option<f64>| self.need(source, field, v);
        let start_hz = check_speed("speed.start_hz", need("speed.start_hz", self.start_hz)?)?;
        let end_hz = check_speed("speed.end_hz", need("speed.end_hz", self.end_hz)?)?;
        let rate = check_positive(
            "speed.rate_hz_per_s",
            need("speed.rate_hz_per_s", self.rate_hz_per_s)?,
            1000.0,
            "Hz/s",
        )?;
        if start_hz == end_hz {
            return Err(Error::range(
                "speed.end_hz",
                end_hz,
                "must differ from speed.start_hz for a ramp (use profile = \"constant\")",
            ));
        }
        let duration = (end_hz - start_hz).abs() / rate;
        if duration > MAX_DURATION_S {
            return Err(Error::range(
                "speed.rate_hz_per_s",
                rate,
                format!(
                    "must be at least {} Hz/s so that the ramp from {start_hz} to {end_hz} Hz \
                     lasts at most {MAX_DURATION_S} s (it would last {} s)",
                    num((end_hz - start_hz).abs() / MAX_DURATION_S),
                    num(duration)
                ),
            ));
        }
        Ok(SpeedPlan::Ramp {
            start_hz,
            end_hz,
            rate_hz_per_s: rate,
        })
    }

    fn constant(&self, source: &str, why: &str) -> Result<SpeedPlan> {
        self.reject(
            source,
            why,
            &[
                ("speed.end_hz", self.end_hz.is_some()),
                ("speed.rate_hz_per_s", self.rate_hz_per_s.is_some()),
            ],
        )?;
        self.reject(source, why, &self.dwell_keys())?;
        let need = |field: &str, v: Option<f64>| self.need(source, field, v);
        Ok(SpeedPlan::Constant {
            speed_hz: check_speed("speed.start_hz", need("speed.start_hz", self.start_hz)?)?,
            duration_s: check_positive(
                "speed.duration_s",
                need("speed.duration_s", self.duration_s)?,
                MAX_DURATION_S,
                "s",
            )?,
        })
    }

    fn dwell(&self, source: &str, why: &str) -> Result<SpeedPlan> {
        if self.rate_hz_per_s.is_some() {
            return Err(not_applicable(
                source,
                "speed.rate_hz_per_s",
                &format!("{why} (between levels use speed.transition_rate_hz_per_s)"),
            ));
        }
        if self.duration_s.is_some() {
            return Err(not_applicable(source, "speed.duration_s", why));
        }
        let need = |field: &str, v: Option<f64>| {
            v.ok_or_else(|| missing(source, field, "for speed.profile = \"dwell\""))
        };
        let levels_hz = match (&self.speeds_hz, self.step_hz) {
            (Some(_), Some(_)) => {
                return Err(Error::Conflict {
                    settings: source.to_string(),
                    message: "speed.speeds_hz and speed.step_hz are alternatives: give one".into(),
                });
            }
            (Some(list), None) => {
                for (field, given) in [
                    ("speed.start_hz", self.start_hz),
                    ("speed.end_hz", self.end_hz),
                ] {
                    if given.is_some() {
                        return Err(not_applicable(
                            source,
                            field,
                            "with an explicit speed.speeds_hz list",
                        ));
                    }
                }
                if list.is_empty() || list.len() > MAX_DWELL_LEVELS {
                    return Err(Error::range(
                        "speed.speeds_hz",
                        format!("a list of {}", list.len()),
                        format!("must list 1 to {MAX_DWELL_LEVELS} speeds"),
                    ));
                }
                for &v in list {
                    check_speed("speed.speeds_hz", v)?;
                }
                list.clone()
            }
            (None, step) => {
                let start = check_speed("speed.start_hz", need("speed.start_hz", self.start_hz)?)?;
                let end = check_speed("speed.end_hz", need("speed.end_hz", self.end_hz)?)?;
                let step = need("speed.step_hz", step).map_err(|_| {
                    missing(
                        source,
                        "speed.step_hz (or a speed.speeds_hz list)",
                        "for speed.profile = \"dwell\"",
                    )
                })?;
                let step = check_positive("speed.step_hz", step, MAX_SPEED_HZ, "Hz")?;
                // Inclusive of the end within round-off, like the CLI's
                // start:stop:step ranges.
                let count = ((end - start).abs() / step + 1e-9).floor() + 1.0;
                if count > MAX_DWELL_LEVELS as f64 {
                    return Err(Error::range(
                        "speed.step_hz",
                        step,
                        format!(
                            "must be at least {} Hz: at most {MAX_DWELL_LEVELS} levels",
                            num((end - start).abs() / (MAX_DWELL_LEVELS - 1) as f64)
                        ),
                    ));
                }
                let sign = if end < start { -1.0 } else { 1.0 };
                // Rounded to 1e-9 Hz so that 53.5 + 3 x 0.05 is 53.65 as
                // written, not 53.650000000000006.
                (0..count as usize)
                    .map(|i| ((start + sign * step * i as f64) * 1e9).round() / 1e9)
                    .collect()
            }
        };
        let settle_s = check_range(
            "speed.settle_s",
            need("speed.settle_s", self.settle_s)?,
            0.0,
            MAX_DURATION_S,
            "s",
        )?;
        let record_s = check_positive(
            "speed.record_s",
            need("speed.record_s", self.record_s)?,
            MAX_DURATION_S,
            "s",
        )?;
        let transition = check_positive(
            "speed.transition_rate_hz_per_s",
            self.transition_rate_hz_per_s
                .unwrap_or(TRANSITION_RATE_HZ_PER_S),
            1000.0,
            "Hz/s",
        )?;
        let plan = SpeedPlan::Dwell {
            levels_hz,
            settle_s,
            record_s,
            transition_rate_hz_per_s: transition,
        };
        let duration = Profile::new(&plan).duration_s();
        if duration > MAX_DURATION_S {
            let SpeedPlan::Dwell { levels_hz, .. } = &plan else {
                unreachable!()
            };
            return Err(Error::range(
                "speed",
                format!(
                    "{} levels x (settle_s {settle_s} + record_s {record_s}) + transitions = {} s",
                    levels_hz.len(),
                    num(duration)
                ),
                format!(
                    "the run must last at most {MAX_DURATION_S} s: use fewer levels or shorter \
                     speed.settle_s / speed.record_s"
                ),
            ));
        }
        Ok(plan)
    }
}

#[cfg(test)]
mod tests {
    use crate::scenario::test_support::{GFC, err, mentions, ov};
    use crate::scenario::{Scenario, SpeedPlan};

    #[test]
    fn dwell_levels_and_alternatives() {
        let dwell = GFC
            .replace(
                "profile = \"ramp\"\nstart_hz = 45.0",
                "profile = \"dwell\"\nstart_hz = 53.5",
            )
            .replace(
                "end_hz = 70.0\nrate_hz_per_s = 0.25",
                "end_hz = 54.5\nstep_hz = 0.05\nsettle_s = 3.0\nrecord_s = 2.0",
            );
        let s = Scenario::from_toml(&dwell, "d", &[]).unwrap();
        let SpeedPlan::Dwell {
            levels_hz,
            transition_rate_hz_per_s,
            ..
        } = &s.speed
        else {
            panic!("{:?}", s.speed)
        };
        assert_eq!(levels_hz.len(), 21);
        assert_eq!(levels_hz[3], 53.65);
        assert_eq!(levels_hz[20], 54.5);
        assert_eq!(*transition_rate_hz_per_s, 2.0);
        assert!((s.duration_s() - (21.0 * 5.0 + 20.0 * 0.05 / 2.0)).abs() < 1e-9);
        let e = Scenario::from_toml(&dwell, "d", &ov(&["speed.speeds_hz=[54.0]"]))
            .unwrap_err()
            .to_string();
        mentions(&e, &["speed.speeds_hz", "speed.step_hz"]);
        let e = Scenario::from_toml(&dwell, "d", &ov(&["speed.record_s=0"]))
            .unwrap_err()
            .to_string();
        mentions(&e, &["speed.record_s", "greater than 0"]);
        let e = Scenario::from_toml(&dwell, "d", &ov(&["speed.settle_s=-1"]))
            .unwrap_err()
            .to_string();
        mentions(&e, &["speed.settle_s", "-1", "between 0 and 3600"]);
        let e = Scenario::from_toml(&dwell, "d", &ov(&["speed.record_s=200"]))
            .unwrap_err()
            .to_string();
        mentions(&e, &["speed", "3600 s"]);
        let e = Scenario::from_toml(&dwell, "d", &ov(&["speed.rate_hz_per_s=1"]))
            .unwrap_err()
            .to_string();
        mentions(
            &e,
            &[
                "speed.rate_hz_per_s",
                "does not apply",
                "transition_rate_hz_per_s",
            ],
        );
    }

    #[test]
    fn out_of_range_values_name_field_value_and_range() {
        mentions(
            &err(&["speed.start_hz=600"]),
            &["speed.start_hz", "600", "500 Hz"],
        );
        mentions(
            &err(&["speed.end_hz=0"]),
            &["speed.end_hz", "greater than 0"],
        );
        mentions(
            &err(&["speed.rate_hz_per_s=0"]),
            &["speed.rate_hz_per_s", "greater than 0"],
        );
        mentions(
            &err(&["speed.rate_hz_per_s=0.001"]),
            &["speed.rate_hz_per_s", "0.001", "3600 s"],
        );
        mentions(&err(&["speed.end_hz=45"]), &["speed.end_hz", "constant"]);
        mentions(
            &err(&["speed.duration_s=10"]),
            &["speed.duration_s", "does not apply"],
        );
        mentions(
            &err(&["speed.profile=spin"]),
            &["speed.profile", "spin", "ramp, dwell, constant"],
        );
        mentions(
            &err(&["speed.start_from=cold"]),
            &["speed.start_from", "steady, rest"],
        );
    }
}
