//! The crack models of Section 2: none, the machined notch (Section 2.2) and
//! the gaping fatigue crack (Section 2.3). A [`Crack`] is a model with a depth
//! (fraction of the diameter) and a location `L1` from the support to the
//! crack's near edge (docs/design.md, convention 3); it yields the global compliance of the
//! cracked overhung shaft at the rotor's centre of mass. A GFC may also
//! breathe ([`breathing`]), beyond the paper.

pub mod breathing;
pub mod compliance;
pub mod lefm;
pub mod section;

use serde::Serialize;

use crate::error::{Result, check_range};
use crate::rig::Rig;

pub use breathing::{Breathing, BreathingModel};
pub use compliance::{CrackSection, com_compliance, shaft_end_compliance, to_com};
pub use lefm::{C45Convention, Dimensionless, LocalCompliance};
pub use section::{NotchedSection, notched_section};

/// Deepest crack the models are used for [% of diameter].
pub const MAX_DEPTH_PCT: f64 = 60.0;

/// Which crack model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum CrackModel {
    None,
    Notch,
    Gfc,
}

impl CrackModel {
    /// The model named `s` (`model` in errors: the edge renames it).
    pub fn parse(s: &str) -> Result<Self> {
        crate::names::parse("model", s)
    }

    /// The model's name, as [`clap::ValueEnum`] and serde spell it (checked
    /// by a test: a `&'static str` cannot come from the derive itself).
    pub fn name(self) -> &'static str {
        match self {
            CrackModel::None => "none",
            CrackModel::Notch => "notch",
            CrackModel::Gfc => "gfc",
        }
    }

    /// Largest allowed L1 [m]: the notch must fit on the shaft.
    pub fn max_location(self, rig: &Rig) -> f64 {
        match self {
            CrackModel::Notch => rig.shaft_length - rig.notch_width,
            _ => rig.shaft_length,
        }
    }
}

/// A crack: model, depth and location, SI inside.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Crack {
    pub model: CrackModel,
    /// Depth a as a fraction of the shaft diameter (0 to 0.6).
    pub depth_ratio: f64,
    /// L1, from the support to the crack's near edge [m].
    pub location: f64,
    /// c45 convention of the GFC's local compliance.
    pub convention: C45Convention,
    /// Whether the crack's faces close (a GFC only); gaping by default.
    #[serde(skip_serializing_if = "Breathing::is_gaping")]
    pub breathing: Breathing,
}

impl Crack {
    /// The uncracked shaft.
    pub fn none() -> Self {
        Crack {
            model: CrackModel::None,
            depth_ratio: 0.0,
            location: 0.0,
            convention: C45Convention::Full,
            breathing: Breathing::Gaping,
        }
    }

    /// A validated crack from edge units: depth in % of the diameter, L1 in mm.
    pub fn new(
        model: CrackModel,
        depth_pct: f64,
        location_mm: f64,
        convention: C45Convention,
        rig: &Rig,
    ) -> Result<Self> {
        if model == CrackModel::None {
            return Ok(Crack::none());
        }
        check_range(
            "depth_pct",
            depth_pct,
            0.0,
            MAX_DEPTH_PCT,
            "% of the diameter",
        )?;
        let max_mm = model.max_location(rig) * 1e3;
        let what = match model {
            CrackModel::Notch => "mm (the notch must fit: shaft length minus notch width)",
            _ => "mm (within the shaft)",
        };
        check_range("location_mm", location_mm, 0.0, max_mm, what)?;
        Ok(Crack {
            model,
            depth_ratio: depth_pct / 100.0,
            location: location_mm * 1e-3,
            convention,
            breathing: Breathing::Gaping,
        })
    }

    /// The crack with its faces breathing as `breathing` says, refused for
    /// a crack that cannot close ([`Breathing::check`]).
    pub fn with_breathing(self, breathing: Breathing) -> Result<Self> {
        Ok(Crack {
            breathing: breathing.check(&self)?,
            ..self
        })
    }

    pub fn depth_pct(&self) -> f64 {
        100.0 * self.depth_ratio
    }

    pub fn location_mm(&self) -> f64 {
        1e3 * self.location
    }

    /// The depth-dependent part of the crack model (section moments or local
    /// compliances), which maps reuse across locations.
    pub fn section(&self, rig: &Rig) -> CrackSection {
        CrackSection::new(self.model, self.depth_ratio, self.convention, rig)
    }

    /// Global compliance at the rotor's centre of mass (rotating frame, order
    /// uX, uY, gammaX, gammaY).
    pub fn compliance(&self, rig: &Rig) -> nalgebra::Matrix4<f64> {
        com_compliance(rig, &self.section(rig), self.location)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `name` and the derives are two spellings of one table: they agree.
    #[test]
    fn names_agree_with_the_derives() {
        for m in [CrackModel::None, CrackModel::Notch, CrackModel::Gfc] {
            assert_eq!(m.name(), crate::names::name(&m));
            assert_eq!(serde_json::to_value(m).unwrap(), m.name());
            assert_eq!(CrackModel::parse(m.name()).unwrap(), m);
        }
        for c in [C45Convention::Full, C45Convention::Table] {
            assert_eq!(c.name(), crate::names::name(&c));
            assert_eq!(serde_json::to_value(c).unwrap(), c.name());
            assert_eq!(C45Convention::parse(c.name()).unwrap(), c);
        }
        let e = CrackModel::parse("crack").unwrap_err().to_string();
        assert_eq!(
            e,
            "model = \"crack\" is not known: use one of none, notch, gfc"
        );
    }
}
