//! Diagnosis maps: the 2X resonance speed and the peak 2X tilt over a grid of
//! crack depth and location (the paper's Figs. 7 and 9), the same along
//! depth at one location (Fig. 6), and loci: for one 2X resonance speed, the
//! (depth, location) pairs on its contour and the 2X peak along it
//! (Figs. 10 and 11, found by "iterating the crack location until the target
//! 2X resonance shaft speed is obtained", Section 4.2.2).
//!
//! Location is L1 as a percentage of the shaft length, as in the paper. The
//! depth-dependent crack section is computed once per depth and reused
//! across locations, which is what makes a full map take milliseconds.

use serde::Serialize;

use crate::crack::{Breathing, C45Convention, Crack, CrackModel, CrackSection};
use crate::dynamics::Rotor;
use crate::error::{Error, Result};
use crate::rig::Rig;
use crate::solve::find_root;

/// One grid point of a map.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct MapPoint {
    pub depth_pct: f64,
    pub location_pct: f64,
    pub location_mm: f64,
    /// NaN where the crack does not fit (a notch reaching past the shaft end).
    pub resonance_2x_hz: f64,
    pub peak_2x_rad: f64,
    pub peak_2x_speed_hz: f64,
}

/// A depth x location map, depth-major (`points[i_depth * n_loc + i_loc]`).
#[derive(Debug, Clone, Serialize)]
pub struct Map {
    pub model: CrackModel,
    pub convention: C45Convention,
    pub depths_pct: Vec<f64>,
    pub locations_pct: Vec<f64>,
    pub points: Vec<MapPoint>,
}

impl Map {
    /// A quantity over the grid, row-major by depth (for contour plots).
    pub fn grid(&self, f: impl Fn(&MapPoint) -> f64) -> Vec<f64> {
        self.points.iter().map(f).collect()
    }
}

/// Evaluates one crack at one location from a precomputed section.
fn point(
    rig: &Rig,
    model: CrackModel,
    convention: C45Convention,
    section: &CrackSection,
    depth_pct: f64,
    location_pct: f64,
) -> MapPoint {
    let location = location_pct / 100.0 * rig.shaft_length;
    let nan = MapPoint {
        depth_pct,
        location_pct,
        location_mm: location * 1e3,
        resonance_2x_hz: f64::NAN,
        peak_2x_rad: f64::NAN,
        peak_2x_speed_hz: f64::NAN,
    };
    // Tolerate round-off at the far end of the range (100 % of a GFC).
    if location > model.max_location(rig) * (1.0 + 1e-12) {
        return nan;
    }
    let crack = Crack {
        model,
        depth_ratio: depth_pct / 100.0,
        location: location.min(model.max_location(rig)),
        convention,
        breathing: Breathing::Gaping,
    };
    let Ok(rotor) = Rotor::from_section(rig, &crack, section) else {
        return nan;
    };
    let peak = rotor.peak_2x();
    MapPoint {
        resonance_2x_hz: rotor.resonance_2x_hz(),
        peak_2x_rad: peak.map_or(f64::NAN, |p| p.magnitude_rad),
        peak_2x_speed_hz: peak.map_or(f64::NAN, |p| p.speed_hz),
        ..nan
    }
}

fn check_grid(model: CrackModel, depths_pct: &[f64], locations_pct: &[f64]) -> Result<()> {
    if model == CrackModel::None {
        return Err(Error::unknown("model", "none", &["notch", "gfc"]));
    }
    for &d in depths_pct {
        crate::error::check_range("depth_pct", d, 0.0, crate::crack::MAX_DEPTH_PCT, "%")?;
    }
    for &l in locations_pct {
        crate::error::check_range("location_pct", l, 0.0, 100.0, "% of the shaft length")?;
    }
    Ok(())
}

/// The 2X resonance speed and peak 2X tilt over depth x location.
pub fn map(
    rig: &Rig,
    model: CrackModel,
    convention: C45Convention,
    depths_pct: &[f64],
    locations_pct: &[f64],
) -> Result<Map> {
    check_grid(model, depths_pct, locations_pct)?;
    let mut points = Vec::with_capacity(depths_pct.len() * locations_pct.len());
    for &d in depths_pct {
        let section = CrackSection::new(model, d / 100.0, convention, rig);
        for &l in locations_pct {
            points.push(point(rig, model, convention, &section, d, l));
        }
    }
    Ok(Map {
        model,
        convention,
        depths_pct: depths_pct.to_vec(),
        locations_pct: locations_pct.to_vec(),
        points,
    })
}

/// One point of a locus of constant 2X resonance speed.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct LocusPoint {
    pub depth_pct: f64,
    pub location_mm: f64,
    pub location_pct: f64,
    pub peak_2x_rad: f64,
    pub peak_2x_speed_hz: f64,
}

/// The (depth, location) pairs with one 2X resonance speed.
#[derive(Debug, Clone, Serialize)]
pub struct Locus {
    pub model: CrackModel,
    pub convention: C45Convention,
    pub resonance_2x_hz: f64,
    /// Sorted by depth; a depth may appear twice if the contour folds.
    pub points: Vec<LocusPoint>,
    /// Depths at which no location gives this resonance speed.
    pub unreachable_depths_pct: Vec<f64>,
    /// 2X resonance speeds this model reaches over the depths asked for
    /// (min over depth and location, max = the undamaged value).
    pub reachable_hz: (f64, f64),
}

/// The 2X resonance speed of a crack at `location` [m].
fn resonance_at(
    rig: &Rig,
    model: CrackModel,
    conv: C45Convention,
    s: &CrackSection,
    d: f64,
    loc: f64,
) -> f64 {
    let crack = Crack {
        model,
        depth_ratio: d,
        location: loc,
        convention: conv,
        breathing: Breathing::Gaping,
    };
    Rotor::from_section(rig, &crack, s).map_or(f64::NAN, |r| r.resonance_2x_hz())
}

/// The locus of the 2X resonance speed `target_hz` over `depths_pct`.
pub fn locus(
    rig: &Rig,
    model: CrackModel,
    convention: C45Convention,
    target_hz: f64,
    depths_pct: &[f64],
) -> Result<Locus> {
    check_grid(model, depths_pct, &[])?;
    crate::error::check_positive("target_hz", target_hz, 1e5, "Hz")?;
    const SCAN: usize = 48;
    let l_max = model.max_location(rig);
    let mut points = Vec::new();
    let mut unreachable = Vec::new();
    let (mut lo_hz, mut hi_hz) = (f64::INFINITY, f64::NEG_INFINITY);
    for &d in depths_pct {
        let ratio = d / 100.0;
        let section = CrackSection::new(model, ratio, convention, rig);
        let f = |loc: f64| resonance_at(rig, model, convention, &section, ratio, loc) - target_hz;
        // Scan for every sign change (the table convention can fold the
        // contour), then refine each bracket.
        let xs: Vec<f64> = (0..=SCAN).map(|i| l_max * i as f64 / SCAN as f64).collect();
        let fs: Vec<f64> = xs.iter().map(|&x| f(x)).collect();
        for &v in &fs {
            lo_hz = lo_hz.min(v + target_hz);
            hi_hz = hi_hz.max(v + target_hz);
        }
        let mut found = false;
        for k in 0..SCAN {
            let (a, b) = (xs[k], xs[k + 1]);
            let (fa, fb) = (fs[k], fs[k + 1]);
            let root = if fa == 0.0 {
                Some(a)
            } else if fa.signum() != fb.signum() && fb != 0.0 {
                find_root(f, a, b, 1e-10)
            } else if k + 1 == SCAN && fb == 0.0 {
                Some(b)
            } else {
                None
            };
            if let Some(loc) = root {
                let crack = Crack {
                    model,
                    depth_ratio: ratio,
                    location: loc,
                    convention,
                    breathing: Breathing::Gaping,
                };
                let rotor = Rotor::from_section(rig, &crack, &section)?;
                let peak = rotor.peak_2x();
                points.push(LocusPoint {
                    depth_pct: d,
                    location_mm: loc * 1e3,
                    location_pct: 100.0 * loc / rig.shaft_length,
                    peak_2x_rad: peak.map_or(f64::NAN, |p| p.magnitude_rad),
                    peak_2x_speed_hz: peak.map_or(f64::NAN, |p| p.speed_hz),
                });
                found = true;
            }
        }
        if !found {
            unreachable.push(d);
        }
    }
    Ok(Locus {
        model,
        convention,
        resonance_2x_hz: target_hz,
        points,
        unreachable_depths_pct: unreachable,
        reachable_hz: (lo_hz, hi_hz),
    })
}

/// 2X resonance speed and peak along depth at one location [m] (Fig. 6).
pub fn depth_curve(
    rig: &Rig,
    model: CrackModel,
    convention: C45Convention,
    location: f64,
    depths_pct: &[f64],
) -> Result<Vec<MapPoint>> {
    let location_pct = 100.0 * location / rig.shaft_length;
    check_grid(model, depths_pct, &[location_pct])?;
    Ok(depths_pct
        .iter()
        .map(|&d| {
            let section = CrackSection::new(model, d / 100.0, convention, rig);
            point(rig, model, convention, &section, d, location_pct)
        })
        .collect())
}
