//! The rig as built: the `[as_built]` table and its `[as_built.tolerance]`
//! and `[as_built.probes]` sub-tables. `[rig]` and `[probes]` stay what the
//! monitoring system believes (the drawing and the probe data sheet, which
//! the recording's calibration metadata holds); `[as_built]` is the machine
//! that the simulation runs, which only the truth records
//! (docs/design.md, "The rig as built").
//!
//! `[as_built]` takes any `[rig]` key as an absolute value
//! (`youngs_modulus_gpa = 204.93`), including the support springs the
//! nominal model may leave out. `[as_built.tolerance]` then draws each
//! parameter from a normal distribution about that value with the stated
//! relative standard deviation (`youngs_modulus_pct = 2.0`), so that the
//! replicates of a sweep are a population of rigs. `[as_built.probes]`
//! gives each probe as installed: its own sensitivity, angle and static gap.
//!
//! Draws come from the scenario seed on their own random stream, one draw
//! per parameter in a fixed order whether or not its tolerance is set, so
//! adding a tolerance to one parameter does not change the draw of another,
//! and the noise stream is untouched. A draw is truncated at three standard
//! deviations and a relative tolerance is at most 30 %, so that every drawn
//! value keeps its sign (at least 10 % of the base value).

use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use super::ProbeSpec;
use super::units::{DEG, MM, UM, V_PER_MM};
use crate::daq::{Installation, RunoutTerm, stream_rng};
use crate::error::{Error, Result, check_range};
use crate::rig::{Rig, RigTable};

/// Random stream of the as-built draws (0x0200-0x02ff: the rig as built).
pub const AS_BUILT_STREAM: u64 = 0x0200;
/// Largest relative tolerance [%].
const MAX_PCT: f64 = 30.0;
/// Draws are truncated at this many standard deviations.
const TRUNCATE_SIGMAS: f64 = 3.0;

/// The `[as_built]` table as written: rig keys plus two sub-tables. Kept
/// as TOML so that the rig keys are exactly `[rig]`'s (a `RigTable` with
/// its unknown-key check) without listing them twice.
#[derive(Debug, Default, Clone, PartialEq)]
pub(super) struct AsBuiltTable {
    pub(super) rig: RigTable,
    pub(super) tolerance: ToleranceTable,
    pub(super) probes: ProbesTable,
    /// Whether the scenario had an `[as_built]` table at all.
    pub(super) given: bool,
}

/// `[as_built.tolerance]`: one relative standard deviation per rig
/// parameter [%], and the probes' installation scatter.
#[derive(Debug, Default, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(super) struct ToleranceTable {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) shaft_diameter_pct: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) shaft_length_pct: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) youngs_modulus_pct: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) poisson_ratio_pct: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) rotor_mass_pct: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) polar_inertia_pct: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) transverse_inertia_pct: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) com_offset_pct: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) damping_beta_pct: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) support_stiffness_pct: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) support_tilt_stiffness_pct: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) coupling_radial_stiffness_pct: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) coupling_angular_stiffness_pct: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) coupling_distance_pct: Option<f64>,
    /// Relative scatter of each probe's sensitivity [%].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) probe_sensitivity_pct: Option<f64>,
    /// Scatter of each probe's mounting angle [deg].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) probe_angle_deg: Option<f64>,
    /// Scatter of each probe's static gap [um].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) probe_gap_um: Option<f64>,
}

/// `[as_built.probes]`: each probe as installed, lists of three.
#[derive(Debug, Default, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(super) struct ProbesTable {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) sensitivity_v_per_mm: Option<Vec<f64>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) angles_deg: Option<Vec<f64>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) gap_mm: Option<Vec<f64>>,
}

/// The machine the simulation runs.
#[derive(Debug, Clone, PartialEq)]
pub struct AsBuilt {
    pub rig: Rig,
    /// The probes as mounted, with their runout.
    pub probes: Installation,
}

type Field = fn(&mut Rig) -> &mut f64;

/// The rig parameters a tolerance applies to, in draw order.
const RIG_PARAMETERS: [(&str, Field); 11] = [
    ("shaft_diameter_pct", |r| &mut r.shaft_diameter),
    ("shaft_length_pct", |r| &mut r.shaft_length),
    ("youngs_modulus_pct", |r| &mut r.youngs_modulus),
    ("poisson_ratio_pct", |r| &mut r.poisson_ratio),
    ("rotor_mass_pct", |r| &mut r.rotor_mass),
    ("polar_inertia_pct", |r| &mut r.polar_inertia),
    ("transverse_inertia_pct", |r| &mut r.transverse_inertia),
    ("com_offset_pct", |r| &mut r.com_offset),
    ("damping_beta_pct", |r| &mut r.damping_beta),
    ("support_stiffness_pct", |r| &mut r.support_stiffness),
    ("support_tilt_stiffness_pct", |r| {
        &mut r.support_tilt_stiffness
    }),
];

/// The coupling's parameters, drawn after the probes' scatter so that the
/// draws of every scenario written before the coupling existed stay the
/// same.
const COUPLING_PARAMETERS: [(&str, Field); 3] = [
    ("coupling_radial_stiffness_pct", |r| {
        &mut r.coupling_radial_stiffness
    }),
    ("coupling_angular_stiffness_pct", |r| {
        &mut r.coupling_angular_stiffness
    }),
    ("coupling_distance_pct", |r| &mut r.coupling_distance),
];

impl ToleranceTable {
    fn rig_pct(&self, key: &str) -> Option<f64> {
        match key {
            "shaft_diameter_pct" => self.shaft_diameter_pct,
            "shaft_length_pct" => self.shaft_length_pct,
            "youngs_modulus_pct" => self.youngs_modulus_pct,
            "poisson_ratio_pct" => self.poisson_ratio_pct,
            "rotor_mass_pct" => self.rotor_mass_pct,
            "polar_inertia_pct" => self.polar_inertia_pct,
            "transverse_inertia_pct" => self.transverse_inertia_pct,
            "com_offset_pct" => self.com_offset_pct,
            "damping_beta_pct" => self.damping_beta_pct,
            "support_stiffness_pct" => self.support_stiffness_pct,
            "support_tilt_stiffness_pct" => self.support_tilt_stiffness_pct,
            "coupling_radial_stiffness_pct" => self.coupling_radial_stiffness_pct,
            "coupling_angular_stiffness_pct" => self.coupling_angular_stiffness_pct,
            "coupling_distance_pct" => self.coupling_distance_pct,
            _ => None,
        }
    }
}

/// Renames the `rig.` field of a rig validation error to `prefix`, so that a
/// bad as-built value is reported under the key the user wrote.
fn renamed(e: Error, prefix: &str) -> Error {
    match e {
        Error::OutOfRange {
            field,
            value,
            allowed,
        } => Error::OutOfRange {
            field: field.replacen("rig.", prefix, 1),
            value,
            allowed,
        },
        other => other,
    }
}

/// A list of three numbers, or an error naming the key.
fn three(field: &str, v: &Option<Vec<f64>>) -> Result<Option<[f64; 3]>> {
    match v {
        None => Ok(None),
        Some(xs) => <[f64; 3]>::try_from(xs.as_slice()).map(Some).map_err(|_| {
            Error::range(
                field,
                format!("{xs:?}"),
                "must list exactly 3 values, one per probe (a, b, c)",
            )
        }),
    }
}

impl AsBuiltTable {
    /// Splits the raw `[as_built]` table into its rig keys and sub-tables.
    pub(super) fn from_toml(raw: Option<toml::Table>) -> Result<AsBuiltTable> {
        let Some(mut raw) = raw else {
            return Ok(AsBuiltTable::default());
        };
        let sub = |raw: &mut toml::Table, key: &str| -> Result<toml::Table> {
            match raw.remove(key) {
                None => Ok(toml::Table::new()),
                Some(toml::Value::Table(t)) => Ok(t),
                Some(v) => Err(Error::range(
                    &format!("as_built.{key}"),
                    v.to_string(),
                    "must be a table",
                )),
            }
        };
        let parse = |what: &str, e: toml::de::Error| Error::Toml {
            document: format!("[{what}]"),
            message: e.to_string(),
        };
        let tolerance = sub(&mut raw, "tolerance")?
            .try_into()
            .map_err(|e| parse("as_built.tolerance", e))?;
        let probes = sub(&mut raw, "probes")?
            .try_into()
            .map_err(|e| parse("as_built.probes", e))?;
        let rig: RigTable = raw.try_into().map_err(|e| parse("as_built", e))?;
        if rig.preset.is_some() {
            return Err(Error::range(
                "as_built.preset",
                rig.preset.as_deref().unwrap_or_default(),
                "is not allowed: the rig as built starts from the nominal [rig]; give the values that differ",
            ));
        }
        Ok(AsBuiltTable {
            rig,
            tolerance,
            probes,
            given: true,
        })
    }

    /// The table as TOML for the effective scenario (`None` if not given).
    pub(super) fn to_toml(&self) -> Option<toml::Table> {
        if !self.given {
            return None;
        }
        // Plain numbers and strings: always representable.
        let mut t = toml::Table::try_from(&self.rig).expect("a rig table serializes");
        let tolerance = toml::Table::try_from(&self.tolerance).expect("tolerances serialize");
        if !tolerance.is_empty() {
            t.insert("tolerance".into(), toml::Value::Table(tolerance));
        }
        let probes = toml::Table::try_from(&self.probes).expect("probe lists serialize");
        if !probes.is_empty() {
            t.insert("probes".into(), toml::Value::Table(probes));
        }
        Some(t)
    }

    /// The machine as built from the nominal rig and probes, drawn with
    /// `seed`, with `runout` on the probes.
    pub(super) fn validate(
        &self,
        nominal: &RigTable,
        probes: &ProbeSpec,
        runout: [Vec<RunoutTerm>; 3],
        seed: u64,
    ) -> Result<AsBuilt> {
        let mut table = nominal.clone();
        macro_rules! overlay {
            ($($f:ident),*) => { $( if self.rig.$f.is_some() { table.$f = self.rig.$f; } )* };
        }
        overlay!(
            shaft_diameter_mm,
            shaft_length_mm,
            youngs_modulus_gpa,
            poisson_ratio,
            notch_width_mm,
            rotor_mass_kg,
            polar_inertia_kg_m2,
            transverse_inertia_kg_m2,
            com_offset_mm,
            damping_beta,
            gravity_m_s2,
            support_stiffness_n_per_m,
            support_tilt_stiffness_n_m_per_rad,
            coupling_radial_stiffness_n_per_m,
            coupling_angular_stiffness_n_per_m,
            coupling_distance_mm
        );
        let mut rig = table.to_rig().map_err(|e| renamed(e, "as_built."))?;

        let t = &self.tolerance;
        let mut rng = stream_rng(seed, AS_BUILT_STREAM);
        let mut draw = || -> f64 {
            let z: f64 = StandardNormal.sample(&mut rng);
            z.clamp(-TRUNCATE_SIGMAS, TRUNCATE_SIGMAS)
        };
        for (key, field) in RIG_PARAMETERS {
            let z = draw();
            if let Some(pct) = t.rig_pct(key) {
                let pct =
                    check_range(&format!("as_built.tolerance.{key}"), pct, 0.0, MAX_PCT, "%")?;
                *field(&mut rig) *= 1.0 + pct / 100.0 * z;
            }
        }

        let sens_pct = check_range(
            "as_built.tolerance.probe_sensitivity_pct",
            t.probe_sensitivity_pct.unwrap_or(0.0),
            0.0,
            MAX_PCT,
            "%",
        )?;
        let angle_sd = check_range(
            "as_built.tolerance.probe_angle_deg",
            t.probe_angle_deg.unwrap_or(0.0),
            0.0,
            10.0,
            "degrees",
        )?;
        let gap_sd = check_range(
            "as_built.tolerance.probe_gap_um",
            t.probe_gap_um.unwrap_or(0.0),
            0.0,
            100.0,
            "um",
        )?;
        let p = &self.probes;
        let mut sens = [probes.sensitivity; 3];
        if let Some(v) = three(
            "as_built.probes.sensitivity_v_per_mm",
            &p.sensitivity_v_per_mm,
        )? {
            for (k, s) in v.into_iter().enumerate() {
                let s = check_range(
                    &format!("as_built.probes.sensitivity_v_per_mm[{k}]"),
                    s,
                    1e-3,
                    100.0,
                    "V/mm",
                )?;
                sens[k] = V_PER_MM.si(s);
            }
        }
        let mut angles = probes.angles;
        if let Some(v) = three("as_built.probes.angles_deg", &p.angles_deg)? {
            for (k, a) in v.into_iter().enumerate() {
                let a = check_range(
                    &format!("as_built.probes.angles_deg[{k}]"),
                    a,
                    -360.0,
                    360.0,
                    "degrees",
                )?;
                angles[k] = DEG.si(a);
            }
        }
        let (lo, hi) = probes.linear_range;
        let mut gaps = [probes.gap; 3];
        if let Some(v) = three("as_built.probes.gap_mm", &p.gap_mm)? {
            for (k, g) in v.into_iter().enumerate() {
                let g = check_range(
                    &format!("as_built.probes.gap_mm[{k}]"),
                    g,
                    lo * 1e3,
                    hi * 1e3,
                    "mm (the probes' linear range, probes.linear_range_mm)",
                )?;
                gaps[k] = MM.si(g);
            }
        }
        for s in &mut sens {
            *s *= 1.0 + sens_pct / 100.0 * draw();
        }
        for a in &mut angles {
            *a += DEG.si(angle_sd) * draw();
        }
        for (k, g) in gaps.iter_mut().enumerate() {
            *g += UM.si(gap_sd) * draw();
            if !(*g > lo && *g < hi) {
                return Err(Error::range(
                    &format!("as_built.tolerance.probe_gap_um (probe {k})"),
                    gap_sd,
                    format!(
                        "draws a static gap of {} mm, outside the linear range: make it smaller",
                        MM.edge(*g)
                    ),
                ));
            }
        }
        for (key, field) in COUPLING_PARAMETERS {
            let z = draw();
            if let Some(pct) = t.rig_pct(key) {
                let pct =
                    check_range(&format!("as_built.tolerance.{key}"), pct, 0.0, MAX_PCT, "%")?;
                *field(&mut rig) *= 1.0 + pct / 100.0 * z;
            }
        }
        if t != &ToleranceTable::default() {
            rig.validate()
                .map_err(|e| renamed(e, "as_built (drawn from as_built.tolerance) "))?;
        }
        Ok(AsBuilt {
            rig,
            probes: Installation::new(
                probes.radius,
                angles,
                gaps,
                sens,
                probes.linear_range,
                runout,
            ),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::super::Scenario;

    use super::super::test_support::GFC as BASE;

    fn scenario(extra: &str) -> crate::Result<Scenario> {
        Scenario::from_toml(&format!("{BASE}{extra}"), "t", &[])
    }

    #[test]
    fn without_as_built_the_machine_is_the_nominal_rig() {
        let s = scenario("").unwrap();
        assert_eq!(s.as_built.rig, s.rig);
        assert_eq!(s.as_built.probes.sensitivities, [s.probes.sensitivity; 3]);
        assert_eq!(s.as_built.probes.gaps, [s.probes.gap; 3]);
        assert_eq!(s.as_built.probes.angles, s.probes.angles);
    }

    #[test]
    fn absolute_values_override_only_the_machine() {
        let s = scenario(
            "[as_built]\nyoungs_modulus_gpa = 204.93\ndamping_beta = 0.012\n\
             [as_built.probes]\nsensitivity_v_per_mm = [7.87, 7.95, 7.80]\n",
        )
        .unwrap();
        assert_eq!(s.rig.youngs_modulus, 207e9);
        assert_eq!(s.as_built.rig.youngs_modulus, 204.93e9);
        assert_eq!(s.as_built.rig.damping_beta, 0.012);
        assert_eq!(s.as_built.probes.sensitivities[1], 7.95e3);
        // The effective scenario reads back to the same machine.
        let back = Scenario::from_toml(&s.to_toml(), "effective", &[]).unwrap();
        assert_eq!(back.as_built, s.as_built);
    }

    #[test]
    fn tolerances_draw_a_reproducible_population() {
        let tol = "[as_built.tolerance]\nyoungs_modulus_pct = 2.0\ndamping_beta_pct = 30.0\n";
        let a = scenario(tol).unwrap();
        let b = scenario(tol).unwrap();
        assert_eq!(a.as_built, b.as_built);
        // Another seed, another rig; the nominal rig is untouched.
        let c = Scenario::from_toml(&format!("{BASE}{tol}"), "t", &[("seed".into(), "8".into())])
            .unwrap();
        assert_ne!(a.as_built.rig.youngs_modulus, c.as_built.rig.youngs_modulus);
        assert_eq!(a.rig, c.rig);
        // Adding a tolerance on another parameter leaves this draw alone.
        let d = scenario(&format!("{tol}rotor_mass_pct = 0.5\n")).unwrap();
        assert_eq!(a.as_built.rig.youngs_modulus, d.as_built.rig.youngs_modulus);
        assert_ne!(a.as_built.rig.rotor_mass, d.as_built.rig.rotor_mass);
        // Over many seeds the spread is the stated one.
        let n = 400;
        let rel: Vec<f64> = (0..n)
            .map(|seed| {
                let s = Scenario::from_toml(
                    &format!("{BASE}{tol}"),
                    "t",
                    &[("seed".into(), seed.to_string())],
                )
                .unwrap();
                s.as_built.rig.youngs_modulus / 207e9 - 1.0
            })
            .collect();
        let mean = rel.iter().sum::<f64>() / n as f64;
        let sd = (rel.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt();
        // Standard error of a standard deviation from 400 draws: 3.5 %;
        // truncation at 3 sigma lowers it by 1.4 %.
        assert!((sd / 0.02 - 1.0).abs() < 0.12, "{sd}");
        assert!(mean.abs() < 4.0 * 0.02 / (n as f64).sqrt(), "{mean}");
    }

    #[test]
    fn bad_as_built_values_are_named() {
        let e = scenario("[as_built]\nyoungs_modulus_gpa = 0.1\n").unwrap_err();
        assert!(e.to_string().contains("as_built.youngs_modulus_gpa"), "{e}");
        let e = scenario("[as_built]\npreset = \"paper\"\n").unwrap_err();
        assert!(e.to_string().contains("as_built.preset"), "{e}");
        let e = scenario("[as_built]\nyoungs_modulus = 2.0\n").unwrap_err();
        assert!(e.to_string().contains("youngs_modulus"), "{e}");
        let e = scenario("[as_built.tolerance]\ndamping_beta_pct = 50.0\n").unwrap_err();
        let m = e.to_string();
        assert!(
            m.contains("as_built.tolerance.damping_beta_pct") && m.contains("30"),
            "{m}"
        );
        let e = scenario("[as_built.probes]\ngap_mm = [1.2, 1.3]\n").unwrap_err();
        assert!(e.to_string().contains("as_built.probes.gap_mm"), "{e}");
        let e = scenario("[as_built.probes]\ngap_mm = [1.2, 1.3, 3.0]\n").unwrap_err();
        assert!(e.to_string().contains("as_built.probes.gap_mm[2]"), "{e}");
    }
}
