//! Reading a calibrated rig file back: the document parsed by serde, then
//! what serde cannot check (correlation keys, the uncertainty against what
//! was identified, the runout table's probes and terms), each refusal
//! naming its table and key.

use std::collections::{BTreeMap, BTreeSet};

use super::document::{Doc, RUNOUT_KEYS, TermDoc};
use super::{CalibratedRig, Uncertainty};
use crate::calibrate::runout::{PROBE_NAMES, RunoutTerm, RunoutVectors};
use crate::daq::FITTED_ORDERS;
use crate::error::{Error, Result, check_positive, check_range};

impl CalibratedRig {
    /// Parses and validates a calibrated rig file; `context` names it in
    /// errors.
    pub fn from_toml(text: &str, context: &str) -> Result<CalibratedRig> {
        let doc: Doc = toml::from_str(text).map_err(|e| toml_error(context, e.to_string()))?;
        let rig = doc.rig.to_rig()?;
        let mut uncertainty = Uncertainty {
            std: doc.rig_uncertainty.into_iter().collect(),
            correlation: Vec::new(),
        };
        for (k, r) in doc.rig_correlation {
            let Some((a, b)) = k.split_once(':') else {
                return Err(toml_error(
                    context,
                    format!("rig_correlation: key `{k}` is not \"key_a:key_b\""),
                ));
            };
            uncertainty.correlation.push((a.into(), b.into(), r));
        }
        uncertainty.canonicalise();
        uncertainty.validate().map_err(|e| match e {
            Error::Toml {
                document: table,
                message,
            } => toml_error(context, format!("{table}: {message}")),
            other => other,
        })?;
        let cal = doc.calibration;
        for (k, _) in &uncertainty.std {
            if !cal.identified.contains(k) {
                return Err(toml_error(
                    context,
                    format!(
                        "rig_uncertainty.{k}: `{k}` has a 1-sigma but is not in calibration.identified"
                    ),
                ));
            }
        }
        for n in &cal.not_identified {
            if cal.identified.contains(&n.key) {
                return Err(toml_error(
                    context,
                    format!(
                        "calibration: `{}` is in both identified and not_identified",
                        n.key
                    ),
                ));
            }
        }
        let runout = doc
            .runout_compensation
            .map(|t| runout_from(t, context))
            .transpose()?;
        Ok(CalibratedRig {
            rig,
            table: doc.rig,
            uncertainty,
            runout,
            sources: cal.sources,
            identified: cal.identified,
            not_identified: cal
                .not_identified
                .into_iter()
                .map(|n| (n.key, n.why))
                .collect(),
            warnings: cal.warnings,
        })
    }
}

fn toml_error(document: &str, message: impl Into<String>) -> Error {
    Error::Toml {
        document: document.to_string(),
        message: message.into(),
    }
}

/// The `[runout_compensation]` table: speed, revolutions, natural frequency
/// and one `probe_<letter>` list per probe, which must be the recording's
/// three.
fn runout_from(table: toml::Table, context: &str) -> Result<RunoutVectors> {
    let RunoutKeys {
        speed,
        revs,
        f1,
        probes,
    } = RunoutKeys::read(&table, context)?;
    let need = |k: &str, v: Option<f64>| {
        v.ok_or_else(|| toml_error(context, format!("runout_compensation: missing key `{k}`")))
    };
    let speed_hz = check_positive(
        "runout_compensation.speed_hz",
        need("speed_hz", speed)?,
        1e3,
        "Hz",
    )?;
    let first_natural_hz = check_positive(
        "runout_compensation.first_natural_hz",
        need("first_natural_hz", f1)?,
        1e6,
        "Hz",
    )?;
    let revolutions =
        revs.ok_or_else(|| toml_error(context, "runout_compensation: missing key `revolutions`"))?;
    Ok(RunoutVectors {
        probes: runout_terms(&probes, context)?,
        speed_hz,
        revolutions,
        first_natural_hz,
    })
}

/// The keys of `[runout_compensation]` as given, each of the right type.
struct RunoutKeys {
    speed: Option<f64>,
    revs: Option<usize>,
    f1: Option<f64>,
    probes: BTreeMap<String, Vec<TermDoc>>,
}

impl RunoutKeys {
    fn read(table: &toml::Table, context: &str) -> Result<RunoutKeys> {
        let number = |k: &str, v: &toml::Value| -> Result<f64> {
            match v {
                toml::Value::Float(x) => Ok(*x),
                toml::Value::Integer(i) => Ok(*i as f64),
                other => Err(toml_error(
                    context,
                    format!("runout_compensation.{k} = {other} is not a number"),
                )),
            }
        };
        let (mut speed, mut revs, mut f1) = (None, None, None);
        let mut probes: BTreeMap<String, Vec<TermDoc>> = BTreeMap::new();
        for (k, v) in table {
            match k.as_str() {
                "speed_hz" => speed = Some(number(k, v)?),
                "first_natural_hz" => f1 = Some(number(k, v)?),
                "revolutions" => {
                    revs = Some(match v {
                        toml::Value::Integer(i) if *i >= 1 => *i as usize,
                        other => {
                            return Err(Error::range(
                                "runout_compensation.revolutions",
                                other,
                                "must be a whole number of at least 1",
                            ));
                        }
                    })
                }
                _ if is_probe_key(k) => {
                    let terms: Vec<TermDoc> =
                        v.clone().try_into().map_err(|e: toml::de::Error| {
                            toml_error(context, format!("runout_compensation.{k}: {}", e.message()))
                        })?;
                    probes.insert(k.clone(), terms);
                }
                _ => {
                    return Err(toml_error(
                        context,
                        format!(
                            "runout_compensation: unknown key `{k}`: use {}, {}",
                            RUNOUT_KEYS.join(", "),
                            PROBE_NAMES.join(", ")
                        ),
                    ));
                }
            }
        }
        Ok(RunoutKeys {
            speed,
            revs,
            f1,
            probes,
        })
    }
}

/// The runout terms of each probe of the recording, checked and sorted by
/// order; a table for other probes is refused as another machine's.
fn runout_terms(
    probes: &BTreeMap<String, Vec<TermDoc>>,
    context: &str,
) -> Result<[Vec<RunoutTerm>; 3]> {
    let given: Vec<&str> = probes.keys().map(String::as_str).collect();
    let odd = given
        .iter()
        .find(|k| !PROBE_NAMES.contains(k))
        .map(|k| format!("{k} is not a probe of the recording"))
        .or_else(|| {
            PROBE_NAMES
                .iter()
                .find(|k| !given.contains(k))
                .map(|k| format!("{k} is missing"))
        });
    if let Some(why) = odd {
        return Err(Error::RigMismatch {
            file: context.to_string(),
            field: "runout_compensation".into(),
            recorded: format!("3 probes ({})", PROBE_NAMES.join(", ")),
            given: format!("runout for {} probes ({})", given.len(), given.join(", ")),
            allowed: format!("one runout list per probe of the recording: {why}"),
        });
    }

    let mut out: [Vec<RunoutTerm>; 3] = Default::default();
    for (slot, name) in out.iter_mut().zip(PROBE_NAMES) {
        let mut orders = BTreeSet::new();
        for (i, t) in probes[name].iter().enumerate() {
            let field = |f: &str| format!("runout_compensation.{name}[{i}].{f}");
            if !(1..=FITTED_ORDERS as u32).contains(&t.order) {
                return Err(Error::range(
                    &field("order"),
                    t.order,
                    format!("must be 1 to {FITTED_ORDERS} (the orders the tracker fits)"),
                ));
            }
            if !orders.insert(t.order) {
                return Err(Error::range(
                    &field("order"),
                    t.order,
                    "must be given at most once per probe",
                ));
            }
            check_range(&field("um"), t.um, 0.0, 1000.0, "um")?;
            check_range(&field("phase_deg"), t.phase_deg, -360.0, 360.0, "deg")?;
            check_range(&field("um_std"), t.um_std, 0.0, 1000.0, "um")?;
            slot.push(RunoutTerm::from_edge(t.order, t.um, t.phase_deg, t.um_std));
        }
        slot.sort_by_key(|t| t.order);
    }
    Ok(out)
}

/// `probe_` and one lower-case letter: a probe's runout, whether or not
/// the recording has that probe.
fn is_probe_key(k: &str) -> bool {
    k.strip_prefix("probe_")
        .is_some_and(|l| l.len() == 1 && l.chars().all(|c| c.is_ascii_lowercase()))
}
