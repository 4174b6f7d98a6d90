//! The model summary behind `crackrig model`: what a rotordynamicist wants
//! to know about one rig and crack (natural frequencies, 2X resonance and
//! peak, compliance at the CoM, and optionally the state at one speed), as a
//! serialisable object for `--json` and as readable text. Edge units: Hz,
//! rad, mm, % of diameter.

use serde::Serialize;
use std::fmt::Write as _;

use crate::crack::{C45Convention, CrackModel, CrackSection, Dimensionless, LocalCompliance};
use crate::dynamics::{Rotor, Whirl};
use crate::error::Result;
use crate::rig::RigTable;

/// The crack as given at the edge.
#[derive(Debug, Clone, Serialize)]
pub struct CrackReport {
    pub model: CrackModel,
    pub depth_pct: f64,
    pub location_mm: f64,
    pub location_pct: f64,
    pub c45: C45Convention,
    /// Dimensionless local compliances (GFC only).
    pub local_compliance_dimensionless: Option<Dimensionless>,
    /// SI local compliances (GFC only).
    pub local_compliance: Option<LocalCompliance>,
    /// Notched-section area moments [m^4] (notch only): about the axis
    /// parallel to the notch edge and about the symmetry axis.
    pub notch_area_moments_m4: Option<[f64; 2]>,
}

/// The state at one speed.
#[derive(Debug, Clone, Serialize)]
pub struct SpeedReport {
    pub speed_hz: f64,
    /// 2X inertial tilt amplitude (semi-major axis) [rad].
    pub tilt_2x_rad: f64,
    pub tilt_2x_forward_rad: f64,
    pub tilt_2x_backward_rad: f64,
    /// Phase lag of the gamma_xi 2X component behind the keyphasor [deg].
    pub tilt_2x_phase_lag_deg: f64,
    /// Magnitude of the static (0X) tilt [rad].
    pub tilt_static_rad: f64,
    /// First forward / backward inertial natural frequency (undamped) [Hz].
    pub forward_hz: f64,
    pub backward_hz: f64,
    /// All forward / backward natural frequencies [Hz], ascending.
    pub forward_all_hz: Vec<f64>,
    pub backward_all_hz: Vec<f64>,
    pub stable: bool,
    /// Largest real part of the damped eigenvalues [1/s].
    pub max_growth_rate_per_s: f64,
}

/// Everything `crackrig model` reports.
#[derive(Debug, Clone, Serialize)]
pub struct ModelReport {
    pub rig: RigTable,
    pub crack: CrackReport,
    pub resonance_2x_hz: f64,
    /// Second 2X resonance (2n = second forward natural frequency) [Hz].
    pub resonance_2x_second_hz: f64,
    pub peak_2x_rad: f64,
    pub peak_2x_speed_hz: f64,
    pub natural_frequencies_at_rest_hz: [f64; 4],
    /// 4x4 at the CoM, SI, rotating frame order uX, uY, gammaX, gammaY.
    pub compliance: [[f64; 4]; 4],
    /// The state at `--speed-hz`, its fields at the top level of the JSON.
    #[serde(flatten)]
    pub at_speed: Option<SpeedReport>,
    pub warnings: Vec<String>,
}

impl ModelReport {
    /// Builds the report; `speed_hz` adds the state at that speed.
    pub fn new(rotor: &Rotor, speed_hz: Option<f64>) -> Result<Self> {
        let rig = &rotor.rig;
        let crack = &rotor.crack;
        let section = crack.section(rig);
        let mut warnings = Vec::new();
        let (dimless, local, notch) = match section {
            CrackSection::Gfc(l) => (
                Some(Dimensionless::at(crack.depth_ratio, crack.convention)),
                Some(l),
                None,
            ),
            CrackSection::Notch(s) => (None, None, Some([s.i_x, s.i_y])),
            CrackSection::None => (None, None, None),
        };
        if crack.model == CrackModel::Gfc && crack.convention == C45Convention::Table {
            let definite = local.is_some_and(|l| l.bending_block_is_definite());
            warnings.push(format!(
                "c45 = table is the literature-table convention (one-sided c45, half c44); it is not the \
                 energy integral over the crack{}",
                if definite {
                    ""
                } else {
                    ", and here its bending block is indefinite (c45^2 > c44 c55): an unphysical compliance"
                }
            ));
        }
        if crack.model == CrackModel::Gfc && crack.depth_ratio > 0.5 {
            warnings.push(format!(
                "depth above 50 %: strips deeper than {:.0} % of their height are capped (regularisation of the \
                 strip integrals, see crack::lefm)",
                100.0 * crate::crack::lefm::S_CAP
            ));
        }
        let peak = rotor.peak_2x();
        let res = rotor.resonances_2x();
        let mut compliance = [[0.0; 4]; 4];
        for (i, row) in compliance.iter_mut().enumerate() {
            for (j, v) in row.iter_mut().enumerate() {
                *v = rotor.compliance[(i, j)];
            }
        }
        let at_speed = match speed_hz {
            Some(n) => {
                crate::error::check_positive("speed_hz", n, 10_000.0, "Hz")?;
                let ss = rotor.steady_state(n);
                let modes = rotor.modes(n);
                let stab = rotor.stability(n);
                if !stab.stable {
                    warnings.push(format!(
                        "unstable at {n} Hz: a mode grows at {:.3} 1/s (internal damping above the forward \
                         critical speed); the steady state printed there is never reached",
                        stab.max_growth_rate
                    ));
                }
                let first = |w: Whirl| {
                    let list = if w == Whirl::Forward {
                        &modes.forward
                    } else {
                        &modes.backward
                    };
                    list.first().map_or(f64::NAN, |m| m.freq_hz)
                };
                Some(SpeedReport {
                    speed_hz: n,
                    tilt_2x_rad: ss.tilt_2x.amplitude(),
                    tilt_2x_forward_rad: ss.tilt_2x.forward().norm(),
                    tilt_2x_backward_rad: ss.tilt_2x.backward().norm(),
                    tilt_2x_phase_lag_deg: ss.tilt_2x.phase_lag_deg(),
                    tilt_static_rad: ss.tilt_static[0].hypot(ss.tilt_static[1]),
                    forward_hz: first(Whirl::Forward),
                    backward_hz: first(Whirl::Backward),
                    forward_all_hz: modes.forward.iter().map(|m| m.freq_hz).collect(),
                    backward_all_hz: modes.backward.iter().map(|m| m.freq_hz).collect(),
                    stable: stab.stable,
                    max_growth_rate_per_s: stab.max_growth_rate,
                })
            }
            None => None,
        };
        Ok(ModelReport {
            rig: rig.table(),
            crack: CrackReport {
                model: crack.model,
                depth_pct: crack.depth_pct(),
                location_mm: crack.location_mm(),
                location_pct: 100.0 * crack.location / rig.shaft_length,
                c45: crack.convention,
                local_compliance_dimensionless: dimless,
                local_compliance: local,
                notch_area_moments_m4: notch,
            },
            resonance_2x_hz: res[0],
            resonance_2x_second_hz: res[1],
            peak_2x_rad: peak.map_or(f64::NAN, |p| p.magnitude_rad),
            peak_2x_speed_hz: peak.map_or(f64::NAN, |p| p.speed_hz),
            natural_frequencies_at_rest_hz: rotor.natural_frequencies_at_rest(),
            compliance,
            at_speed,
            warnings,
        })
    }

    /// A readable summary.
    pub fn text(&self) -> String {
        let mut s = String::new();
        let c = &self.crack;
        let rig = &self.rig;
        let _ = writeln!(
            s,
            "rig       {} (shaft {:.2} x {:.2} mm, rotor {:.3} kg, CoM {:+.2} mm from shaft end, beta {})",
            rig.preset.as_deref().unwrap_or("custom"),
            rig.shaft_diameter_mm.unwrap_or(f64::NAN),
            rig.shaft_length_mm.unwrap_or(f64::NAN),
            rig.rotor_mass_kg.unwrap_or(f64::NAN),
            rig.com_offset_mm.unwrap_or(f64::NAN),
            rig.damping_beta.unwrap_or(f64::NAN),
        );
        if rig.support_stiffness_n_per_m.is_some()
            || rig.support_tilt_stiffness_n_m_per_rad.is_some()
        {
            let spring = |k: Option<f64>, unit: &str| {
                k.map_or("rigid".to_string(), |k| format!("{k:e} {unit}"))
            };
            let _ = writeln!(
                s,
                "support   translational {}, tilt {}",
                spring(rig.support_stiffness_n_per_m, "N/m"),
                spring(rig.support_tilt_stiffness_n_m_per_rad, "N m/rad")
            );
        }
        match c.model {
            CrackModel::None => {
                let _ = writeln!(s, "crack     none");
            }
            m => {
                let _ = writeln!(
                    s,
                    "crack     {} {:.2} % of diameter at L1 = {:.3} mm ({:.2} % of L){}",
                    m.name(),
                    c.depth_pct,
                    c.location_mm,
                    c.location_pct,
                    if m == CrackModel::Gfc {
                        format!(", c45 {}", c.c45.name())
                    } else {
                        String::new()
                    }
                );
            }
        }
        if let Some(d) = &c.local_compliance_dimensionless {
            let _ = writeln!(
                s,
                "local     E R^3 c/(1-nu^2): c44 {:.5}  c45 {:.5}  c55 {:.5};  c33 {:.5}  c22 {:.5} (E R c/(1+nu))",
                d.c44, d.c45, d.c55, d.c33, d.c22
            );
        }
        let f = &self.natural_frequencies_at_rest_hz;
        let _ = writeln!(
            s,
            "at rest   natural frequencies {:.2}  {:.2}  {:.2}  {:.2} Hz",
            f[0], f[1], f[2], f[3]
        );
        let _ = writeln!(
            s,
            "2X        resonance shaft speed {:.3} Hz (2n = first forward natural frequency); second {:.1} Hz",
            self.resonance_2x_hz, self.resonance_2x_second_hz
        );
        let _ = writeln!(
            s,
            "          peak 2X tilt {:.4e} rad at {:.4} Hz",
            self.peak_2x_rad, self.peak_2x_speed_hz
        );
        let _ = writeln!(
            s,
            "compliance at the CoM (uX, uY, gX, gY; m/N, 1/N, rad/(N m)):"
        );
        for row in &self.compliance {
            let _ = writeln!(
                s,
                "          {:>11.4e} {:>11.4e} {:>11.4e} {:>11.4e}",
                row[0], row[1], row[2], row[3]
            );
        }
        if let Some(a) = &self.at_speed {
            let _ = writeln!(s, "at {:.3} Hz:", a.speed_hz);
            let _ = writeln!(
                s,
                "          2X tilt {:.4e} rad (forward {:.4e}, backward {:.1e}), phase lag {:.1} deg",
                a.tilt_2x_rad,
                a.tilt_2x_forward_rad,
                a.tilt_2x_backward_rad,
                a.tilt_2x_phase_lag_deg
            );
            let _ = writeln!(s, "          static tilt {:.4e} rad", a.tilt_static_rad);
            let _ = writeln!(
                s,
                "          natural frequencies: forward {:?} Hz, backward {:?} Hz",
                round2(&a.forward_all_hz),
                round2(&a.backward_all_hz)
            );
            let _ = writeln!(
                s,
                "          {} (largest damped growth rate {:.4} 1/s)",
                if a.stable { "stable" } else { "UNSTABLE" },
                a.max_growth_rate_per_s
            );
        }
        for w in &self.warnings {
            let _ = writeln!(s, "warning: {w}");
        }
        s
    }
}

fn round2(v: &[f64]) -> Vec<f64> {
    v.iter().map(|x| (x * 100.0).round() / 100.0).collect()
}
