//! The physical test rig: shaft, rotor and damping parameters of the paper's
//! overhung rig (Section 4), the named presets, and the `[rig]` TOML table that
//! selects a preset and overrides its values. Values are SI inside; the TOML
//! table uses the units a rig drawing uses (mm, GPa, kg, kg m^2) and says so
//! in its key names.
//!
//! Two presets ship, because the paper's own numbers disagree (docs/design.md,
//! convention 2): `paper` puts the rotor's centre of mass 10.4 mm
//! beyond the shaft end as printed (undamaged 2X resonance 60.69 Hz), while
//! the paper's 70 Hz and 73 Hz contours only exist with the centre of mass
//! 10.4 mm inboard of the shaft end, which `paper-inboard` does.
//!
//! Beyond the paper, the support may be flexible: a translational and a
//! rotational spring where the shaft is clamped (docs/design.md). Both
//! presets are rigid (`f64::INFINITY`), the paper's clamped support; the
//! `[rig]` table names a spring only when it is finite.
//!
//! The drive coupling, which only a misaligned run loads
//! ([`crate::faults::misalignment`]), has a radial and an angular stiffness
//! and sits a distance behind the support; both presets carry the same
//! documented coupling ([`COUPLING_DEFAULT`]), and the table names a
//! coupling key only when it differs from that.

use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

use crate::error::{Error, Result, check_positive, check_range};

/// Names of the presets, in the order `--help` lists them.
pub const PRESETS: &[&str] = &["paper", "paper-inboard"];

/// Rig parameters in SI units.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Rig {
    /// Preset the rig started from (overrides may have changed it since).
    pub preset: String,
    /// Shaft diameter D [m].
    pub shaft_diameter: f64,
    /// Overhung shaft length L from the support to the shaft end [m].
    pub shaft_length: f64,
    /// Young's modulus of the shaft E [Pa].
    pub youngs_modulus: f64,
    /// Poisson's ratio of the shaft.
    pub poisson_ratio: f64,
    /// Width L_C of the machined notch [m] (notch model only).
    pub notch_width: f64,
    /// Rotor mass m [kg].
    pub rotor_mass: f64,
    /// Polar mass moment of inertia J_p [kg m^2].
    pub polar_inertia: f64,
    /// Transverse mass moment of inertia J_t about the CoM [kg m^2].
    pub transverse_inertia: f64,
    /// Axial position of the rotor's centre of mass relative to the shaft end
    /// [m], positive beyond the end (away from the support).
    pub com_offset: f64,
    /// Stiffness-proportional damping coefficient beta of Eq. (7).
    pub damping_beta: f64,
    /// Gravitational acceleration g [m/s^2], fixed in the inertial frame.
    pub gravity: f64,
    /// Translational stiffness k_s of the support [N/m], the same in both
    /// bending planes; `f64::INFINITY` is the paper's rigid support.
    #[serde(skip_serializing_if = "is_rigid")]
    pub support_stiffness: f64,
    /// Rotational (tilt) stiffness k_t of the support [N m/rad];
    /// `f64::INFINITY` is rigid.
    #[serde(skip_serializing_if = "is_rigid")]
    pub support_tilt_stiffness: f64,
    /// Radial stiffness k_d of the drive coupling's flexible element [N/m].
    #[serde(skip)]
    pub coupling_radial_stiffness: f64,
    /// Stiffness k_s of the coupling's flexible element against angular
    /// misalignment [N/m], as Xia et al. (2019) write it (a force per unit
    /// of the bolt's axial displacement).
    #[serde(skip)]
    pub coupling_angular_stiffness: f64,
    /// Axial distance b from the support to the coupling, on the drive side
    /// away from the rotor [m].
    #[serde(skip)]
    pub coupling_distance: f64,
}

/// The coupling both presets carry: (radial stiffness [N/m], angular
/// stiffness [N/m], distance behind the support [m]). A small flexible
/// coupling for a 10 mm shaft; the stiffnesses are of the order ROSS's
/// example uses for its hexangular coupling (40e3 and 38e3 N/m), raised
/// to 1e5 N/m for a disc coupling of this size, and the hub sits 25 mm
/// behind the clamp.
pub const COUPLING_DEFAULT: (f64, f64, f64) = (1.0e5, 1.0e5, 25.0e-3);

/// Range of a coupling stiffness [N/m].
pub const COUPLING_STIFFNESS_RANGE: (f64, f64) = (1e2, 1e9);

/// Range of a finite translational support stiffness [N/m]: from a soft
/// mount (far below the paper shaft's own 4.7e5 N/m at its end) to one that
/// no longer differs from rigid.
pub const SUPPORT_STIFFNESS_RANGE: (f64, f64) = (1e3, 1e12);

/// Range of a finite rotational support stiffness [N m/rad] (the paper
/// shaft's own tilt stiffness EI/L is about 1.2e3 N m/rad).
pub const SUPPORT_TILT_STIFFNESS_RANGE: (f64, f64) = (1.0, 1e9);

/// A support spring that is infinitely stiff (rigid) is left out of
/// serialised output: JSON has no infinity.
fn is_rigid(k: &f64) -> bool {
    *k == f64::INFINITY
}

/// Checks a support stiffness: `+inf` (rigid) or finite within `range`.
fn check_support(field: &str, k: f64, range: (f64, f64), unit: &str) -> Result<()> {
    if k == f64::INFINITY || (k.is_finite() && k >= range.0 && k <= range.1) {
        Ok(())
    } else {
        Err(Error::range(
            field,
            k,
            format!(
                "must be between {:e} and {:e} {unit}, or absent for a rigid support",
                range.0, range.1
            ),
        ))
    }
}

impl Default for Rig {
    fn default() -> Self {
        Rig::paper()
    }
}

impl Rig {
    /// The paper's Section 4 parameters, CoM 10.4 mm beyond the shaft end.
    pub fn paper() -> Self {
        Rig {
            preset: "paper".into(),
            shaft_diameter: 10.2e-3,
            shaft_length: 88.9e-3,
            youngs_modulus: 207e9,
            poisson_ratio: 0.33,
            notch_width: 1.0e-3,
            rotor_mass: 0.57,
            polar_inertia: 3.85e-4,
            transverse_inertia: 2.37e-4,
            com_offset: 10.4e-3,
            damping_beta: 0.01,
            gravity: 9.81,
            support_stiffness: f64::INFINITY,
            support_tilt_stiffness: f64::INFINITY,
            coupling_radial_stiffness: COUPLING_DEFAULT.0,
            coupling_angular_stiffness: COUPLING_DEFAULT.1,
            coupling_distance: COUPLING_DEFAULT.2,
        }
    }

    /// The paper's parameters with the CoM 10.4 mm inboard of the shaft end,
    /// the reading under which the paper's 70 Hz and 73 Hz contours exist.
    pub fn paper_inboard() -> Self {
        Rig {
            preset: "paper-inboard".into(),
            com_offset: -10.4e-3,
            ..Rig::paper()
        }
    }

    /// A preset by name.
    pub fn preset(name: &str) -> Result<Self> {
        match name {
            "paper" => Ok(Rig::paper()),
            "paper-inboard" => Ok(Rig::paper_inboard()),
            _ => Err(Error::unknown("rig.preset", name, PRESETS)),
        }
    }

    /// Shaft radius R [m].
    pub fn radius(&self) -> f64 {
        0.5 * self.shaft_diameter
    }

    /// Area moment of inertia of the uncracked section, I = pi D^4 / 64 [m^4].
    pub fn area_moment(&self) -> f64 {
        PI * self.shaft_diameter.powi(4) / 64.0
    }

    /// Bending stiffness EI of the uncracked shaft [N m^2].
    pub fn bending_stiffness(&self) -> f64 {
        self.youngs_modulus * self.area_moment()
    }

    /// Radius of the rotor face implied by a uniform disc, J_p = m r^2 / 2 [m].
    pub fn rotor_face_radius(&self) -> f64 {
        (2.0 * self.polar_inertia / self.rotor_mass).sqrt()
    }

    /// True when both support springs are rigid (the paper's clamp).
    pub fn support_is_rigid(&self) -> bool {
        self.support_stiffness == f64::INFINITY && self.support_tilt_stiffness == f64::INFINITY
    }

    /// Checks every parameter against the range the model is meant for.
    pub fn validate(&self) -> Result<()> {
        check_positive(
            "rig.shaft_diameter_mm",
            self.shaft_diameter * 1e3,
            1000.0,
            "mm",
        )?;
        check_positive(
            "rig.shaft_length_mm",
            self.shaft_length * 1e3,
            10_000.0,
            "mm",
        )?;
        if self.shaft_length < 2.0 * self.shaft_diameter {
            return Err(Error::range(
                "rig.shaft_length_mm",
                self.shaft_length * 1e3,
                format!(
                    "must be at least twice the shaft diameter ({} mm) for beam theory to hold",
                    2e3 * self.shaft_diameter
                ),
            ));
        }
        check_range(
            "rig.youngs_modulus_gpa",
            self.youngs_modulus * 1e-9,
            1.0,
            1000.0,
            "GPa",
        )?;
        check_range("rig.poisson_ratio", self.poisson_ratio, 0.0, 0.49, "")?;
        check_range(
            "rig.notch_width_mm",
            self.notch_width * 1e3,
            0.0,
            0.5 * self.shaft_length * 1e3,
            "mm (half the shaft length)",
        )?;
        check_positive("rig.rotor_mass_kg", self.rotor_mass, 1e4, "kg")?;
        check_positive("rig.polar_inertia_kg_m2", self.polar_inertia, 1e3, "kg m^2")?;
        check_positive(
            "rig.transverse_inertia_kg_m2",
            self.transverse_inertia,
            1e3,
            "kg m^2",
        )?;
        // A rigid body needs Jp <= 2 Jt (perpendicular axis theorem: Jp = Jx + Jy
        // and Jt >= Jx); the paper's 2Jt - Jp > 0 also keeps Eq. (4) meaningful.
        if self.polar_inertia > 2.0 * self.transverse_inertia {
            return Err(Error::range(
                "rig.polar_inertia_kg_m2",
                self.polar_inertia,
                format!(
                    "must not exceed twice rig.transverse_inertia_kg_m2 ({}) for a rigid rotor",
                    2.0 * self.transverse_inertia
                ),
            ));
        }
        check_range(
            "rig.com_offset_mm",
            self.com_offset * 1e3,
            -self.shaft_length * 1e3,
            self.shaft_length * 1e3,
            "mm (within one shaft length of the shaft end; negative = inboard)",
        )?;
        check_range("rig.damping_beta", self.damping_beta, 0.0, 1.0, "")?;
        check_range("rig.gravity_m_s2", self.gravity, 0.0, 100.0, "m/s^2")?;
        check_support(
            "rig.support_stiffness_n_per_m",
            self.support_stiffness,
            SUPPORT_STIFFNESS_RANGE,
            "N/m",
        )?;
        check_support(
            "rig.support_tilt_stiffness_n_m_per_rad",
            self.support_tilt_stiffness,
            SUPPORT_TILT_STIFFNESS_RANGE,
            "N m/rad",
        )?;
        let (lo, hi) = COUPLING_STIFFNESS_RANGE;
        check_range(
            "rig.coupling_radial_stiffness_n_per_m",
            self.coupling_radial_stiffness,
            lo,
            hi,
            "N/m",
        )?;
        check_range(
            "rig.coupling_angular_stiffness_n_per_m",
            self.coupling_angular_stiffness,
            lo,
            hi,
            "N/m",
        )?;
        check_range(
            "rig.coupling_distance_mm",
            self.coupling_distance * 1e3,
            0.0,
            1000.0,
            "mm (from the support, on the drive side)",
        )?;
        Ok(())
    }

    /// The rig scalars with the units used at the edges (for reports, JSON
    /// output and file metadata).
    pub fn table(&self) -> RigTable {
        RigTable {
            preset: Some(self.preset.clone()),
            shaft_diameter_mm: Some(round_edge(self.shaft_diameter * 1e3)),
            shaft_length_mm: Some(round_edge(self.shaft_length * 1e3)),
            youngs_modulus_gpa: Some(round_edge(self.youngs_modulus * 1e-9)),
            poisson_ratio: Some(self.poisson_ratio),
            notch_width_mm: Some(round_edge(self.notch_width * 1e3)),
            rotor_mass_kg: Some(self.rotor_mass),
            polar_inertia_kg_m2: Some(self.polar_inertia),
            transverse_inertia_kg_m2: Some(self.transverse_inertia),
            com_offset_mm: Some(round_edge(self.com_offset * 1e3)),
            damping_beta: Some(self.damping_beta),
            gravity_m_s2: Some(self.gravity),
            // Written only when finite: the recording's metadata is built by
            // iterating this table, and a rigid support has no number.
            support_stiffness_n_per_m: Some(self.support_stiffness).filter(|k| k.is_finite()),
            support_tilt_stiffness_n_m_per_rad: Some(self.support_tilt_stiffness)
                .filter(|k| k.is_finite()),
            // Named only when not the default coupling, so that recordings
            // of rigs that never mention it keep their metadata.
            coupling_radial_stiffness_n_per_m: Some(self.coupling_radial_stiffness)
                .filter(|k| *k != COUPLING_DEFAULT.0),
            coupling_angular_stiffness_n_per_m: Some(self.coupling_angular_stiffness)
                .filter(|k| *k != COUPLING_DEFAULT.1),
            coupling_distance_mm: Some(self.coupling_distance)
                .filter(|b| *b != COUPLING_DEFAULT.2)
                .map(|b| round_edge(b * 1e3)),
        }
    }
}

/// The `[rig]` table of a scenario or rig file: a preset plus overrides, in
/// edge units. Unknown keys are errors.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RigTable {
    pub preset: Option<String>,
    pub shaft_diameter_mm: Option<f64>,
    pub shaft_length_mm: Option<f64>,
    pub youngs_modulus_gpa: Option<f64>,
    pub poisson_ratio: Option<f64>,
    pub notch_width_mm: Option<f64>,
    pub rotor_mass_kg: Option<f64>,
    pub polar_inertia_kg_m2: Option<f64>,
    pub transverse_inertia_kg_m2: Option<f64>,
    pub com_offset_mm: Option<f64>,
    pub damping_beta: Option<f64>,
    pub gravity_m_s2: Option<f64>,
    /// Absent: rigid.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub support_stiffness_n_per_m: Option<f64>,
    /// Absent: rigid.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub support_tilt_stiffness_n_m_per_rad: Option<f64>,
    /// Absent: [`COUPLING_DEFAULT`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub coupling_radial_stiffness_n_per_m: Option<f64>,
    /// Absent: [`COUPLING_DEFAULT`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub coupling_angular_stiffness_n_per_m: Option<f64>,
    /// Absent: [`COUPLING_DEFAULT`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub coupling_distance_mm: Option<f64>,
}

impl RigTable {
    /// The number at `key` (a `[rig]` key, edge units), if the table has one.
    pub fn value(&self, key: &str) -> Option<f64> {
        serde_json::to_value(self).ok()?.get(key)?.as_f64()
    }

    /// The table with `key` (a numeric `[rig]` key, edge units) set to `value`.
    pub fn with_value(&self, key: &str, value: f64) -> Result<RigTable> {
        let mut v = serde_json::to_value(self).map_err(|e| Error::Model(e.to_string()))?;
        if let serde_json::Value::Object(o) = &mut v {
            o.insert(key.to_string(), serde_json::json!(value));
        }
        serde_json::from_value(v).map_err(|e| Error::Model(format!("rig key {key}: {e}")))
    }

    /// Builds and validates the rig this table describes.
    pub fn to_rig(&self) -> Result<Rig> {
        let mut rig = Rig::preset(self.preset.as_deref().unwrap_or("paper"))?;
        let mm = |v: Option<f64>, dst: &mut f64| {
            if let Some(v) = v {
                *dst = v * 1e-3;
            }
        };
        mm(self.shaft_diameter_mm, &mut rig.shaft_diameter);
        mm(self.shaft_length_mm, &mut rig.shaft_length);
        mm(self.notch_width_mm, &mut rig.notch_width);
        mm(self.com_offset_mm, &mut rig.com_offset);
        mm(self.coupling_distance_mm, &mut rig.coupling_distance);
        let set = |v: Option<f64>, dst: &mut f64| {
            if let Some(v) = v {
                *dst = v;
            }
        };
        if let Some(v) = self.youngs_modulus_gpa {
            rig.youngs_modulus = v * 1e9;
        }
        set(self.poisson_ratio, &mut rig.poisson_ratio);
        set(self.rotor_mass_kg, &mut rig.rotor_mass);
        set(self.polar_inertia_kg_m2, &mut rig.polar_inertia);
        set(self.transverse_inertia_kg_m2, &mut rig.transverse_inertia);
        set(self.damping_beta, &mut rig.damping_beta);
        set(self.gravity_m_s2, &mut rig.gravity);
        set(self.support_stiffness_n_per_m, &mut rig.support_stiffness);
        set(
            self.support_tilt_stiffness_n_m_per_rad,
            &mut rig.support_tilt_stiffness,
        );
        set(
            self.coupling_radial_stiffness_n_per_m,
            &mut rig.coupling_radial_stiffness,
        );
        set(
            self.coupling_angular_stiffness_n_per_m,
            &mut rig.coupling_angular_stiffness,
        );
        rig.validate()?;
        Ok(rig)
    }
}

/// `x` rounded to 12 significant digits: unit conversions at the edges then
/// print as the values the user wrote (10.2 mm, not 10.200000000000001).
pub fn round_edge(x: f64) -> f64 {
    format!("{x:.11e}").parse().unwrap_or(x)
}

/// A rig file holds one `[rig]` table.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RigFile {
    rig: RigTable,
}

/// Reads a rig from a TOML document holding a `[rig]` table.
pub fn rig_from_toml(text: &str, context: &str) -> Result<Rig> {
    let file: RigFile = toml::from_str(text).map_err(|e| Error::Toml {
        document: context.to_string(),
        message: e.to_string(),
    })?;
    file.rig.to_rig()
}

/// Resolves `rig`, a preset name or the path of a TOML file (`rig` in
/// errors: the edge renames it to its flag).
pub fn rig_from_arg(rig: &str) -> Result<Rig> {
    if PRESETS.contains(&rig) {
        return Rig::preset(rig);
    }
    let path = std::path::Path::new(rig);
    if path.extension().is_some_and(|e| e == "toml") || path.exists() {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        return rig_from_toml(&text, rig);
    }
    Err(Error::unknown(
        "rig",
        rig,
        &[
            "paper",
            "paper-inboard",
            "a path to a .toml file with a [rig] table",
        ],
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_validate() {
        for name in PRESETS {
            Rig::preset(name).unwrap().validate().unwrap();
        }
    }

    #[test]
    fn toml_overrides_and_names_bad_fields() {
        let rig = rig_from_toml(
            "[rig]\npreset = \"paper-inboard\"\nshaft_length_mm = 80.0\n",
            "t",
        )
        .unwrap();
        assert_eq!(rig.shaft_length, 80.0e-3);
        assert_eq!(rig.com_offset, -10.4e-3);
        let err = rig_from_toml("[rig]\npoisson_ratio = 0.7\n", "t").unwrap_err();
        let msg = err.to_string();
        assert!(msg.contains("rig.poisson_ratio") && msg.contains("0.7") && msg.contains("0.49"));
        let err = rig_from_toml("[rig]\nshaft_lenght_mm = 80.0\n", "t").unwrap_err();
        assert!(err.to_string().contains("shaft_lenght_mm"));
        let err = rig_from_toml("[rig]\npreset = \"lab\"\n", "t").unwrap_err();
        assert!(err.to_string().contains("paper-inboard"));
    }

    #[test]
    fn support_springs_round_trip_and_a_rigid_one_is_not_written() {
        let rigid = Rig::paper().table();
        assert_eq!(rigid.support_stiffness_n_per_m, None);
        assert_eq!(rigid.support_tilt_stiffness_n_m_per_rad, None);
        let json = serde_json::to_value(&rigid).unwrap();
        assert!(!json.to_string().contains("null"), "{json}");
        assert!(!json.to_string().contains("support"), "{json}");
        assert!(
            !serde_json::to_string(&Rig::paper())
                .unwrap()
                .contains("support")
        );

        let rig = rig_from_toml(
            "[rig]\nsupport_stiffness_n_per_m = 2.5e6\nsupport_tilt_stiffness_n_m_per_rad = 4.0e4\n",
            "t",
        )
        .unwrap();
        assert_eq!(rig.support_stiffness, 2.5e6);
        assert_eq!(rig.support_tilt_stiffness, 4.0e4);
        assert!(!rig.support_is_rigid());
        let t = rig.table();
        assert_eq!(t.support_stiffness_n_per_m, Some(2.5e6));
        assert_eq!(t.support_tilt_stiffness_n_m_per_rad, Some(4.0e4));
        assert_eq!(t.to_rig().unwrap().table(), t);
        // Only the tilt spring: the other stays rigid.
        let tilt =
            rig_from_toml("[rig]\nsupport_tilt_stiffness_n_m_per_rad = 4.0e4\n", "t").unwrap();
        assert_eq!(tilt.support_stiffness, f64::INFINITY);
    }

    #[test]
    fn a_bad_support_stiffness_is_refused_by_name() {
        for (key, value, range) in [
            ("support_stiffness_n_per_m", "0.0", "1e3"),
            ("support_stiffness_n_per_m", "-5e6", "1e12"),
            ("support_stiffness_n_per_m", "1e13", "1e12"),
            ("support_stiffness_n_per_m", "nan", "1e3"),
            ("support_tilt_stiffness_n_m_per_rad", "0.5", "1e0"),
            ("support_tilt_stiffness_n_m_per_rad", "-inf", "1e9"),
        ] {
            let err = rig_from_toml(&format!("[rig]\n{key} = {value}\n"), "t").unwrap_err();
            let msg = err.to_string();
            assert!(
                matches!(err, Error::OutOfRange { .. })
                    && msg.contains(&format!("rig.{key}"))
                    && msg.contains(range)
                    && msg.contains("rigid"),
                "{key} = {value}: {msg}"
            );
        }
    }

    #[test]
    fn the_default_coupling_is_not_written_and_another_round_trips() {
        let t = Rig::paper().table();
        let json = serde_json::to_value(&t).unwrap().to_string();
        assert!(!json.contains("coupling"), "{json}");
        let rig = rig_from_toml(
            "[rig]\ncoupling_radial_stiffness_n_per_m = 2.5e5\ncoupling_angular_stiffness_n_per_m = 4e4\ncoupling_distance_mm = 30.0\n",
            "t",
        )
        .unwrap();
        assert_eq!(rig.coupling_radial_stiffness, 2.5e5);
        assert_eq!(rig.coupling_angular_stiffness, 4e4);
        assert_eq!(rig.coupling_distance, 30e-3);
        let t = rig.table();
        assert_eq!(t.coupling_distance_mm, Some(30.0));
        let back = t.to_rig().unwrap();
        assert_eq!(
            back.coupling_radial_stiffness,
            rig.coupling_radial_stiffness
        );
        assert_eq!(
            back.coupling_angular_stiffness,
            rig.coupling_angular_stiffness
        );
        assert_eq!(back.coupling_distance, rig.coupling_distance);
        let err = rig_from_toml("[rig]\ncoupling_distance_mm = -1\n", "t").unwrap_err();
        let msg = err.to_string();
        assert!(
            msg.contains("rig.coupling_distance_mm") && msg.contains("-1") && msg.contains("1000")
        );
    }

    #[test]
    fn rotor_face_radius_is_about_37_mm() {
        let r = Rig::paper().rotor_face_radius();
        assert!((r - 0.0368).abs() < 0.0005, "{r}");
    }
}
