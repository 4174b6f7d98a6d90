//! From an analysed recording to its diagnosis, before the warnings and
//! without the truth: what was measured, which fault makes the 2X, and,
//! where there is a crack to estimate, its depth and location by the chosen
//! method ([`super::paper`] or [`super::fit`]). Each reason not to estimate
//! is stated in the diagnosis.

use crate::analysis::{self, Analysis};
use crate::calibrate::rig_file::CalibratedRig;
use crate::crack::CrackModel;
use crate::daq::ProbeArray;
use crate::error::Result;
use crate::faults::FaultClass;

use super::{
    Candidate, CrackSpace, Diagnosis, Estimate, FitData, Measured, Method, Options, ProfileSummary,
    RigUsed, calibrated, fault, fit, fit_data, paper,
};

/// Detection, then the estimate by the chosen method where there is a
/// crack to estimate.
pub(super) fn estimate(
    a: &Analysis,
    opts: &Options,
    file: &str,
    rig: Option<(&CalibratedRig, &str)>,
) -> Result<Diagnosis> {
    let cal = &a.signals.calibration;
    let space = CrackSpace::new(&cal.rig, opts.assume, opts.convention);
    let mut notes = Vec::new();
    if !a.signals.complete {
        notes.push(format!(
            "the file is incomplete; only its intact prefix ({:.3} s) was analysed: {}",
            a.signals.duration_s(),
            a.signals.problem.as_deref().unwrap_or("cut short")
        ));
    }
    let (data, seed) = fit_data(a);
    let fault = fault::classify(a, &space, &data);
    let mut d = Diagnosis {
        file: file.to_string(),
        method: opts.method,
        assume: opts.assume.name(),
        c45: opts.convention.name(),
        profile: profile_summary(a, opts.method),
        signals: a.signal_summary(),
        detected: a.detection.detected && fault.class == FaultClass::Crack,
        detection: a.detection,
        fault,
        measured: measured(a),
        candidates: Vec::new(),
        ambiguous: false,
        estimate: None,
        no_estimate_reason: None,
        paper: None,
        fit: None,
        stated_noise_rad_rms: cal.stated_noise_rad_rms,
        truth: None,
        error: None,
        warnings: Vec::new(),
        notes,
        rig: RigUsed::of(rig),
    };
    if nothing_to_estimate(&mut d, a, opts) {
        return Ok(d);
    }
    let attempted = match opts.method {
        Method::Paper => by_paper(&mut d, &space, &data, opts.assume),
        Method::Fit => {
            by_fit(&mut d, &space, &data, &seed, rig, &cal.probes)?;
            true
        }
    };
    if attempted && d.estimate.is_none() {
        d.no_estimate_reason = Some(format!(
            "no {} crack on the rig matches the measured 2X",
            opts.assume.name()
        ));
    }
    Ok(d)
}

/// What was measured, before any crack model.
fn measured(a: &Analysis) -> Measured {
    Measured {
        resonance_2x_hz: a.peak.map(|p| p.speed_hz),
        peak_2x_rad: a.peak.map(|p| p.forward_2x_rad),
        spacing_hz: a.peak.map(|p| p.spacing_hz),
        peak_points: a.peak.map_or(0, |p| p.points_used),
        noise_rad_rms: a.floor.tilt_rad_rms,
        noise_scatter_rad_rms: a.floor.scatter_rad_rms,
        bode_points: a.bode.points.len(),
        bode_source: a.bode.source,
    }
}

/// The speed profile, and how `method` handles a ramp's shift of the peak.
fn profile_summary(a: &Analysis, method: Method) -> ProfileSummary {
    let ramp_handling = match (a.profile.kind.is_ramp(), method) {
        (false, _) => "none needed: settled plateaus are steady-state points",
        (true, Method::Fit) => {
            "the transient is modelled: the fit simulates the rotor along the measured speed over the whole ramp"
        }
        (true, Method::Paper) => {
            "the identifiers are corrected by the transient model's shift of the apparent peak"
        }
    };
    ProfileSummary {
        kind: a.profile.kind.name(),
        min_hz: a.profile.min_hz,
        max_hz: a.profile.max_hz,
        rate_hz_per_s: a.profile.rate_hz_per_s,
        plateaus: a.profile.plateaus.len(),
        stated: a.signals.calibration.stated_profile.clone(),
        ramp_handling,
    }
}

/// Whether there is no crack to estimate (no Bode curve, no 2X, another
/// fault, no crack model assumed); if so, says why in `d`.
fn nothing_to_estimate(d: &mut Diagnosis, a: &Analysis, opts: &Options) -> bool {
    if a.profile.kind == analysis::ProfileKind::Constant {
        d.notes
            .push("a constant-speed run has no Bode curve: detection only".into());
        d.no_estimate_reason = Some("a constant-speed run has no Bode curve".into());
        return true;
    }
    if !d.detection.detected {
        d.notes.push(format!(
            "no crack detected: no 2X above the noise floor at a false-alarm rate of {}",
            opts.false_alarm_rate
        ));
        d.no_estimate_reason = Some("no 2X above the noise".into());
        return true;
    }
    if d.fault.class != FaultClass::Crack {
        d.no_estimate_reason = Some(format!(
            "the 2X is classed as {} ({}); a depth and location are estimated for a crack only",
            d.fault.class.name(),
            d.fault.reason
        ));
        return true;
    }
    if opts.assume == CrackModel::None {
        d.no_estimate_reason = Some("the assumed crack model is none".into());
        return true;
    }
    false
}

/// The paper's estimate into `d`. Without a measured peak there is nothing
/// to invert, and the diagnosis says no more: gives whether it was tried.
fn by_paper(d: &mut Diagnosis, space: &CrackSpace, data: &FitData, assume: CrackModel) -> bool {
    let (Some(f), Some(amp)) = (d.measured.resonance_2x_hz, d.measured.peak_2x_rad) else {
        return false;
    };
    let p = paper::paper(space, f, amp, data);
    d.candidates = p.candidates.clone();
    d.ambiguous = p.candidates.len() > 1;
    d.estimate = p.candidates.first().map(|c| Estimate {
        depth_pct: c.depth_pct,
        location_mm: c.location_mm,
        depth_std_pp: None,
        location_std_mm: None,
    });
    if p.candidates.is_empty() {
        d.notes.push(format!(
            "no {} crack on the rig has a 2X peak of {:.4e} rad at {:.4} Hz",
            assume.name(),
            p.peak_2x_rad,
            p.resonance_2x_hz
        ));
    }
    d.paper = Some(p);
    true
}

/// The fit's estimate into `d`, with a calibrated rig's uncertainty when
/// one is given; the candidates are the best fit and the alternatives
/// within the 95 % contour.
fn by_fit(
    d: &mut Diagnosis,
    space: &CrackSpace,
    data: &FitData,
    seed: &FitData,
    rig: Option<(&CalibratedRig, &str)>,
    probes: &ProbeArray,
) -> Result<()> {
    let perturbations = match rig {
        Some((r, _)) => {
            let (p, notes) = calibrated::perturbations(r, probes, &data.points)?;
            d.notes.extend(notes);
            p
        }
        None => Vec::new(),
    };
    let Some(r) = fit::fit_with(space, data, seed, &perturbations) else {
        return Ok(());
    };
    d.candidates = std::iter::once(Candidate {
        depth_pct: r.depth_pct,
        location_mm: r.location_mm,
    })
    .chain(
        r.alternatives
            .iter()
            .filter(|x| x.delta_chi2 < fit::CHI2_2DOF_95 * r.chi2_reduced.max(1.0))
            .map(|x| Candidate {
                depth_pct: x.depth_pct,
                location_mm: x.location_mm,
            }),
    )
    .collect();
    d.ambiguous = r.ambiguous;
    d.estimate = Some(Estimate {
        depth_pct: r.depth_pct,
        location_mm: r.location_mm,
        depth_std_pp: Some(r.depth_std_pp),
        location_std_mm: Some(r.location_std_mm),
    });
    d.fit = Some(r);
    Ok(())
}
