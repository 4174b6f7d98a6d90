//! The measured 2X as the fit's data: on a ramp, one point per revolution
//! inside the window the transient model simulates (with the pulses it
//! simulates along) and bins of revolutions for the steady model outside
//! it; on plateaus, one point per plateau. Beside it, a cheaper binned seed
//! for the fit's grid search.

use crate::analysis::{self, Analysis};
use crate::daq::RevolutionSummary;

use super::model::{self, FitData, FitPoint, Transient};

/// Seconds before the transient window in which the model starts from the
/// steady state and is not compared (six decay time constants of the rig).
const TRANSIENT_LEAD_S: f64 = 3.0;
/// Revolutions the transient model simulates at most, centred on the
/// apparent peak. The steady model's error off resonance falls only as the
/// square of the detuning (about `n' / delta^2` relative, with `n'` the 2X
/// frequency's sweep rate): with a window of 8 s either side of the peak it
/// was 0.1 to 1 % of the 2X at the window's edges, far above the noise of a
/// fine probe, and the fit's stated uncertainty missed the truth. The whole
/// ramp is therefore simulated; past this many revolutions (about 330 s at
/// 60 Hz, already 8 Hz of detuning either side on a 0.05 Hz/s ramp, where
/// the steady model is within 1e-4 of the 2X) the rest is steady.
const MAX_TRANSIENT_REVOLUTIONS: usize = 20_000;
/// Revolutions averaged into one point outside the transient window, where
/// the 2X changes slowly with speed.
const STEADY_BIN_REVOLUTIONS: usize = 8;
/// Revolutions averaged into one point of the grid's seed data, near the
/// apparent peak (within [`SEED_NEAR_PEAK_HZ`]) and away from it.
const SEED_BIN_REVOLUTIONS: [usize; 2] = [8, 64];
const SEED_NEAR_PEAK_HZ: f64 = 2.0;

/// How many times more revolutions each steady and seed bin holds: one for a
/// ramp of at most [`MAX_TRANSIENT_REVOLUTIONS`] (every bundled ramp), and
/// proportionally more for a longer one, so that the model's points, and
/// with them the cost of every evaluation of the fit and the fault
/// classification, stop growing with the run's length (a one-hour run-up
/// has 207 000 revolutions). The bins then span at most `8 / 20000` of the
/// ramp's speed range each (0.01 Hz on 25 Hz), narrower than the bundled
/// run-up's eight-revolution bins (0.03 to 0.04 Hz), over which the 2X
/// changes by a second-order amount only.
fn bin_widening(revolutions: usize) -> usize {
    revolutions.div_ceil(MAX_TRANSIENT_REVOLUTIONS).max(1)
}

/// The points the model is fitted to, and the binned seed version.
pub fn fit_data(a: &Analysis) -> (FitData, FitData) {
    let pts = &a.bode.points;
    if !a.profile.kind.is_ramp() {
        let data = FitData {
            points: pts.iter().map(|p| fit_point(p, None)).collect(),
            transient: None,
        };
        return (data.clone(), data);
    }
    let revs = &a.signals.revolutions;
    let f_peak = a.peak.map_or(f64::NAN, |p| p.speed_hz);
    let window = Window::around(revs, f_peak);
    let transient = transient(revs, &window);
    let widen = bin_widening(revs.len());
    let points = ramp_points(a, transient.is_some().then_some(&window), widen);
    let seed = seed_points(a, f_peak, widen);
    (
        FitData { points, transient },
        FitData {
            points: seed,
            transient: None,
        },
    )
}

/// A measured Bode point as a point of the fit, weighted by its noise.
fn fit_point(p: &analysis::BodePoint, revolution: Option<u64>) -> FitPoint {
    FitPoint {
        speed_hz: p.speed_hz,
        x2: p.x2,
        weight: if p.variance > 0.0 {
            1.0 / p.variance
        } else {
            1e30
        },
        revolution,
    }
}

/// The stretch of a ramp the transient model simulates, from `start_s` to
/// `end_s`, and from when on it is compared with the data.
struct Window {
    start_s: f64,
    end_s: f64,
    compare_from_s: f64,
}

impl Window {
    /// The whole ramp, or past [`MAX_TRANSIENT_REVOLUTIONS`] that many
    /// revolutions around the apparent peak at `f_peak`.
    fn around(revs: &[RevolutionSummary], f_peak: f64) -> Window {
        let (t_first, t_last) = (
            revs.first().map_or(0.0, |r| r.start_s),
            revs.last().map_or(0.0, |r| r.end_s),
        );
        let (start, end) = if revs.len() <= MAX_TRANSIENT_REVOLUTIONS {
            (t_first, t_last)
        } else {
            let t_peak = revs
                .iter()
                .min_by(|x, y| {
                    (x.speed_hz - f_peak)
                        .abs()
                        .total_cmp(&(y.speed_hz - f_peak).abs())
                })
                .map_or(0.0, |r| 0.5 * (r.start_s + r.end_s));
            let k_peak = revs.partition_point(|r| r.end_s <= t_peak);
            let lo = k_peak
                .saturating_sub(MAX_TRANSIENT_REVOLUTIONS / 2)
                .min(revs.len() - MAX_TRANSIENT_REVOLUTIONS);
            let hi = lo + MAX_TRANSIENT_REVOLUTIONS - 1;
            let start = if lo == 0 {
                t_first
            } else {
                (revs[lo].start_s - TRANSIENT_LEAD_S).max(t_first)
            };
            (start, revs[hi].end_s)
        };
        let compare_from_s = if start <= t_first {
            t_first
        } else {
            start + TRANSIENT_LEAD_S
        };
        Window {
            start_s: start,
            end_s: end,
            compare_from_s,
        }
    }

    /// Whether revolution `r` is compared with the transient model.
    fn compares(&self, r: &RevolutionSummary) -> bool {
        r.start_s >= self.compare_from_s && r.end_s <= self.end_s
    }
}

/// The transient model of `window`: the shaft angle fitted to its pulses,
/// which must be consecutive for the model's revolutions to line up.
fn transient(revs: &[RevolutionSummary], window: &Window) -> Option<Transient> {
    let in_window: Vec<&RevolutionSummary> = revs
        .iter()
        .filter(|r| r.start_s >= window.start_s && r.end_s <= window.end_s)
        .collect();
    let mut pulses: Vec<(u64, f64)> = in_window
        .iter()
        .map(|r| (r.revolution, r.start_s))
        .collect();
    if let Some(last) = in_window.last() {
        pulses.push((last.revolution + 1, last.end_s));
    }
    if !pulses.windows(2).all(|w| w[1].0 == w[0].0 + 1) {
        return None;
    }
    let profile = model::PulseProfile::fit(&pulses, window.start_s)?;
    Some(Transient {
        start_s: window.start_s,
        end_s: window.end_s,
        profile,
        pulses,
        sample_rate_hz: model::MODEL_SAMPLES_PER_REV
            * in_window.iter().map(|r| r.speed_hz).fold(1.0, f64::max),
    })
}

/// A ramp's points: inside the transient `window` one per revolution (the
/// transient model's), outside it bins of the steady model.
fn ramp_points(a: &Analysis, window: Option<&Window>, widen: usize) -> Vec<FitPoint> {
    let pts = &a.bode.points;
    let revs = &a.signals.revolutions;
    let compared = |r: &RevolutionSummary| window.is_some_and(|w| w.compares(r));
    let steady_bin = STEADY_BIN_REVOLUTIONS * widen;
    let mut points = Vec::new();
    let mut k = 0;
    while k < pts.len() {
        let r = &revs[k];
        if compared(r) {
            points.push(fit_point(&pts[k], Some(r.revolution)));
            k += 1;
            continue;
        }
        let mut n = 1;
        while n < steady_bin && k + n < pts.len() && !compared(&revs[k + n]) {
            n += 1;
        }
        points.push(binned(&pts[k..k + n], &a.floor));
        k += n;
    }
    points
}

/// The seed: the steady model on bins, finer near the apparent peak.
fn seed_points(a: &Analysis, f_peak: f64, widen: usize) -> Vec<FitPoint> {
    let pts = &a.bode.points;
    let mut seed = Vec::new();
    let mut k = 0;
    while k < pts.len() {
        let near = (pts[k].speed_hz - f_peak).abs() < SEED_NEAR_PEAK_HZ;
        let n = SEED_BIN_REVOLUTIONS[usize::from(!near)] * widen;
        let chunk = &pts[k..(k + n).min(pts.len())];
        seed.push(binned(chunk, &a.floor));
        k += n;
    }
    seed
}

/// The mean of consecutive revolutions as one steady-model point.
fn binned(chunk: &[analysis::BodePoint], floor: &analysis::NoiseFloor) -> FitPoint {
    let m = chunk.len() as f64;
    let (xi, eta) = chunk.iter().fold(
        (
            nalgebra::Complex::<f64>::default(),
            nalgebra::Complex::<f64>::default(),
        ),
        |(a, b), p| (a + p.x2.xi, b + p.x2.eta),
    );
    let speed = chunk.iter().map(|p| p.speed_hz).sum::<f64>() / m;
    let revolutions: usize = chunk.iter().map(|p| p.revolutions).sum();
    let var = floor.phasor_variance(speed, revolutions);
    FitPoint {
        speed_hz: speed,
        x2: crate::dynamics::harmonic::Harmonic {
            xi: xi / m,
            eta: eta / m,
        },
        weight: if var > 0.0 { 1.0 / var } else { 1e30 },
        revolution: None,
    }
}
