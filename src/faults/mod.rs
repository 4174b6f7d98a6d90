//! The faults a run can carry, beside or instead of the crack: which are
//! present, the class a monitoring system should give the run, the loads
//! each puts on the rotor ([`crate::dynamics::loads`]) and what the truth
//! records of them. A gaping crack lives in the rotor's stiffness
//! ([`crate::crack`]) and needs no load; every other fault is one.

pub mod misalignment;
pub mod rub;

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::crack::{Crack, CrackModel};
use crate::dynamics::Rotor;
use crate::dynamics::loads::Load;
use crate::error::Result;
use crate::rig::Rig;
use misalignment::Misalignment;
use rub::RubSpec;

/// What a run is diagnosed as: the truth's label and the analyzer's answer.
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    Hash,
    PartialOrd,
    Ord,
    Serialize,
    Deserialize,
    Default,
    clap::ValueEnum,
)]
#[serde(rename_all = "lowercase")]
pub enum FaultClass {
    /// No fault that makes 2X.
    #[default]
    None,
    Crack,
    Misalignment,
    Rub,
    /// The analyzer's answer when the evidence fits no class; never a label.
    Unknown,
}

impl FaultClass {
    /// Every class, in the order of a confusion matrix.
    pub const ALL: [FaultClass; 5] = [
        FaultClass::None,
        FaultClass::Crack,
        FaultClass::Misalignment,
        FaultClass::Rub,
        FaultClass::Unknown,
    ];

    /// The class's name, as [`clap::ValueEnum`] and serde spell it (a test
    /// checks: a `&'static str` cannot come from the derive itself).
    pub fn name(self) -> &'static str {
        match self {
            FaultClass::None => "none",
            FaultClass::Crack => "crack",
            FaultClass::Misalignment => "misalignment",
            FaultClass::Rub => "rub",
            FaultClass::Unknown => "unknown",
        }
    }

    /// Parses a class name as [`name`](Self::name) writes it.
    pub fn parse(s: &str) -> Option<Self> {
        <Self as clap::ValueEnum>::from_str(s, false).ok()
    }
}

/// The faults of one run: the crack, and the loads that may sit beside it.
/// The scenario gathers them ([`crate::scenario::Scenario::faults`]).
#[derive(Debug, Clone, Copy)]
pub struct Faults<'a> {
    pub crack: &'a Crack,
    pub misalignment: Option<&'a Misalignment>,
    pub rub: Option<RubSpec>,
}

impl Faults<'_> {
    /// The faults present, in a fixed order.
    pub fn present(&self) -> Vec<FaultClass> {
        let mut out = Vec::new();
        if self.crack.model != CrackModel::None {
            out.push(FaultClass::Crack);
        }
        if self.misalignment.is_some() {
            out.push(FaultClass::Misalignment);
        }
        if self.rub.is_some() {
            out.push(FaultClass::Rub);
        }
        out
    }

    /// The class of the run: the crack when there is one (it is the fault
    /// whose depth and location are asked for, and the one that must not be
    /// missed), else a rub, else misalignment, else none.
    pub fn label(&self) -> FaultClass {
        let p = self.present();
        [FaultClass::Crack, FaultClass::Rub, FaultClass::Misalignment]
            .into_iter()
            .find(|c| p.contains(c))
            .unwrap_or(FaultClass::None)
    }

    /// The loads of the faults on `rotor` (the rig as built with the crack)
    /// for a run up to `top_speed_hz`; empty for a run the exact stepper can
    /// take.
    pub fn loads(&self, rotor: &Rotor, top_speed_hz: f64) -> Result<Vec<Box<dyn Load>>> {
        let mut out: Vec<Box<dyn Load>> = Vec::new();
        if let Some(m) = self.misalignment {
            out.push(Box::new(misalignment::MisalignmentLoad::new(m, rotor)));
        }
        if let Some(spec) = self.rub {
            out.push(Box::new(rub::SealRub::new(spec, rotor)));
        }
        if let Some(l) = crate::crack::breathing::BreathingLoad::new(rotor, top_speed_hz)? {
            out.push(Box::new(l));
        }
        Ok(out)
    }

    /// The faults as truth metadata scalars: `faults` (the classes present,
    /// comma-separated, or `none`), `fault_class` (the run's label) and each
    /// fault's parameters under its own prefix; `rig` is the rig as built.
    pub fn truth_entries(&self, rig: &Rig) -> BTreeMap<String, String> {
        let names: Vec<&str> = self.present().iter().map(|c| c.name()).collect();
        let mut m = BTreeMap::new();
        m.insert(
            "faults".to_string(),
            if names.is_empty() {
                "none".to_string()
            } else {
                names.join(",")
            },
        );
        m.insert("fault_class".to_string(), self.label().name().to_string());
        if let Some(mis) = self.misalignment {
            m.extend(misalignment::truth_entries(mis, rig));
        }
        if let Some(spec) = &self.rub {
            m.extend(rub::truth_entries(spec));
        }
        m.extend(crate::crack::breathing::truth_entries(self.crack));
        m
    }

    /// The faults for the truth document: the run's label, the classes
    /// present, and each fault's parameters; `rig` is the rig as built.
    pub fn truth_json(&self, rig: &Rig) -> serde_json::Value {
        let mut doc = serde_json::json!({
            "class": self.label(),
            "present": self.present(),
        });
        if let Some(m) = self.misalignment {
            doc["misalignment"] = misalignment::truth_json(m, rig);
        }
        if let Some(spec) = &self.rub {
            doc["rub"] = rub::truth_json(spec, rig);
        }
        if let Some(c) = crate::crack::breathing::truth_json(self.crack) {
            doc["crack"] = c;
        }
        doc
    }
}

/// Adds to the truth document's faults what the run measured of each load,
/// from the sub-stepper's account: a rub's fraction of the run's
/// `duration_s` in contact, and a breathing crack's open share of its
/// compliance (`crack.open`: the mean and the fraction of samples more than
/// half open, rounded to 6 digits: averages of a model state, not
/// measurements).
pub fn record_measured(
    doc: &mut serde_json::Value,
    stepper: &crate::dynamics::substep::SubStepper,
    duration_s: f64,
) {
    let loads = stepper.loads().iter();
    for ((l, t), share) in loads.zip(stepper.engaged_s()).zip(stepper.shares()) {
        match l.name() {
            "rub" => {
                let fraction = if duration_s > 0.0 {
                    t / duration_s
                } else {
                    0.0
                };
                doc["rub"]["contact_fraction"] = serde_json::json!(fraction);
            }
            "breathing" => {
                let r = |x: f64| (x * 1e6).round() / 1e6;
                doc["crack"]["open"] = serde_json::json!({
                    "open_fraction_mean": r(share.mean()),
                    "more_than_half_open_fraction": r(share.above_half()),
                });
            }
            _ => {}
        }
    }
}

#[cfg(test)]
mod tests {
    use super::FaultClass;

    /// `ALL`, `name` and the derives are spellings of one table: they agree.
    #[test]
    fn class_names_agree_with_the_derives() {
        assert_eq!(
            &FaultClass::ALL[..],
            <FaultClass as clap::ValueEnum>::value_variants()
        );
        for c in FaultClass::ALL {
            assert_eq!(c.name(), crate::names::name(&c));
            assert_eq!(serde_json::to_value(c).unwrap(), c.name());
            assert_eq!(FaultClass::parse(c.name()), Some(c));
        }
        assert_eq!(FaultClass::parse("Crack"), None);
    }
}
