//! Slow-roll runout: what each probe reads at a speed so low that the rotor
//! hardly responds, order-tracked against the keyphasor, is the runout of
//! the target surface under that probe (mechanical and electrical), locked
//! to the shaft angle. A monitoring system records it once and subtracts it,
//! per probe and per order, from everything it tracks later (slow-roll
//! compensation).
//!
//! The estimate is made in the monitoring system's own units: volts to gaps
//! by the nominal calibration, as the signals it compensates are made, so
//! that a probe sensitivity off from its nominal scales the runout and the
//! at-speed signal alike. Per revolution each probe's gap is tracked by
//! [`RevolutionTracker`] (the tracker of the tilts, given gaps as its two
//! channels), and the per-revolution phasors are averaged; their
//! revolution-to-revolution scatter gives the standard error.
//!
//! What a slow roll holds besides runout: the rotor's response to forces
//! that grow with speed, whose size relative to the static response is
//! about `(speed / first natural frequency)^2` ([`RunoutVectors::dynamic_fraction`]).
//! The 1X vector therefore also holds the imbalance's quasi-static
//! response. Gravity gives an uncracked rotor no 2X at all (docs/design.md,
//! convention 1), so on a healthy machine the 2X vector is runout alone; on a
//! cracked one it also holds the crack's quasi-static 2X, which does not
//! vanish at low speed, and a blind subtraction removes part of the crack's
//! signal.

use nalgebra::Complex;

use crate::analysis::Calibration;
use crate::analysis::signals::collect;
use crate::daq::{FITTED_ORDERS, ProbeArray, RevolutionSummary, RevolutionTracker};
use crate::dynamics::Rotor;
use crate::dynamics::harmonic::Harmonic;
use crate::error::{Error, Result};
use crate::record::Recording;
use crate::rig::round_edge;

type C64 = Complex<f64>;

/// Orders estimated: the tracker fits 0X to [`FITTED_ORDERS`] jointly but
/// reports 1X and 2X, which is what diagnosis uses.
pub const ORDERS: [u32; 2] = [1, 2];
/// Probe names in the order of the recording's channels.
pub const PROBE_NAMES: [&str; 3] = ["probe_a", "probe_b", "probe_c"];
/// Highest relative spread of the per-revolution speed, (max - min) / mean,
/// that is still one constant speed. A ramp changes the dynamic part of the
/// response across the record and is not the single slow speed the
/// estimate assumes; drive jitter on a real rig is a tenth of this.
pub const SPEED_SPREAD: f64 = 0.01;
/// Fastest slow roll, as a fraction of the first natural frequency at rest:
/// at 20 % the dynamic response is 4 % of the static, beyond which the
/// vectors would hold more rotor response than a compensation can afford.
pub const MAX_SPEED_RATIO: f64 = 0.2;
/// Fewest revolutions the estimate takes: the standard error comes from
/// their scatter, which needs a few.
pub const MIN_REVOLUTIONS: usize = 5;

/// One order of one probe's runout: `gap(theta) = Re(gap_m e^{i order theta})`
/// added to the gap, i.e. `a cos(order theta + phi)` is `a e^{i phi}`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunoutTerm {
    pub order: u32,
    /// Phasor of the gap [m].
    pub gap_m: C64,
    /// 1-sigma of each of the real and imaginary parts of `gap_m` [m]; for
    /// a small error also of the amplitude, and `std_m / |gap_m|` of the
    /// phase [rad].
    pub std_m: f64,
}

impl RunoutTerm {
    /// A term from its edge values: amplitude [um], phase [deg], 1-sigma [um].
    pub fn from_edge(order: u32, um: f64, phase_deg: f64, um_std: f64) -> RunoutTerm {
        RunoutTerm {
            order,
            gap_m: C64::from_polar(um * 1e-6, phase_deg.to_radians()),
            std_m: um_std * 1e-6,
        }
    }

    /// The edge values (amplitude [um], phase [deg] in [0, 360), 1-sigma
    /// [um]), rounded to 12 significant digits (the phase to 1e-10 deg), so
    /// that a term made by [`from_edge`](Self::from_edge) of these gives
    /// them back exactly: the polar conversion is off by an ulp or two,
    /// which the rounding absorbs.
    pub fn edge(&self) -> (f64, f64, f64) {
        let um = round_edge(self.gap_m.norm() * 1e6);
        let mut phase: f64 = format!("{:.10}", self.gap_m.arg().to_degrees().rem_euclid(360.0))
            .parse()
            .unwrap_or(0.0);
        if phase >= 360.0 {
            phase -= 360.0;
        }
        (um, phase, round_edge(self.std_m * 1e6))
    }

    /// The term its edge values stand for: what a file written and read
    /// back holds, so an estimate and its file compare equal.
    pub fn canonical(&self) -> RunoutTerm {
        let (um, phase, std) = self.edge();
        RunoutTerm::from_edge(self.order, um, phase, std)
    }
}

/// The runout of the three probes, as a slow roll shows it.
#[derive(Debug, Clone, PartialEq)]
pub struct RunoutVectors {
    /// Per probe (A, B, C), terms in increasing order.
    pub probes: [Vec<RunoutTerm>; 3],
    /// Mean shaft speed of the slow roll [Hz].
    pub speed_hz: f64,
    /// Revolutions averaged.
    pub revolutions: usize,
    /// Lowest natural frequency of the nominal rotor at rest [Hz].
    pub first_natural_hz: f64,
}

impl RunoutVectors {
    /// `(speed / first natural frequency)^2`: the rotor's response to
    /// speed-driven forces at the slow roll relative to its static
    /// response, which the 1X vector holds beside the runout (the
    /// imbalance's 1X is this fraction of its force's static deflection at
    /// the first natural frequency).
    pub fn dynamic_fraction(&self) -> f64 {
        (self.speed_hz / self.first_natural_hz).powi(2)
    }

    /// The gap phasor of probe `k` at `order` (zero if not estimated).
    pub fn gap(&self, probe: usize, order: u32) -> C64 {
        self.term(probe, order).map_or(C64::ZERO, |t| t.gap_m)
    }

    fn term(&self, probe: usize, order: u32) -> Option<&RunoutTerm> {
        self.probes[probe].iter().find(|t| t.order == order)
    }

    /// The tilt harmonic this runout puts into the reconstructed tilts at
    /// `order`: the runout gaps through the least squares of
    /// [`ProbeArray::tilts_from_gaps`] (all three probes valid), which is
    /// linear in the gap deviations, so it maps phasors to phasors.
    pub fn tilt_harmonic(&self, probes: &ProbeArray, order: u32) -> Harmonic {
        let rows = tilt_rows(probes);
        let a = [0, 1, 2].map(|k| self.gap(k, order));
        let comp = |c: usize| (0..3).map(|k| rows[k][c] * a[k]).sum::<C64>();
        Harmonic {
            xi: comp(0),
            eta: comp(1),
        }
    }

    /// 1-sigma of each of the real and imaginary parts of the
    /// [`tilt_harmonic`](Self::tilt_harmonic)'s xi and eta [rad], from the
    /// probes' standard errors (independent between probes).
    pub fn tilt_std(&self, probes: &ProbeArray, order: u32) -> [f64; 2] {
        let rows = tilt_rows(probes);
        let s = [0, 1, 2].map(|k| self.term(k, order).map_or(0.0, |t| t.std_m));
        [0, 1].map(|c| {
            (0..3)
                .map(|k| (rows[k][c] * s[k]).powi(2))
                .sum::<f64>()
                .sqrt()
        })
    }

    /// Subtracts the runout's 1X and 2X from per-revolution summaries
    /// (slow-roll compensation). Exact for revolutions whose tilts came
    /// from all three probes; a revolution with clipped samples solved
    /// from two probes keeps a small part of the runout.
    pub fn compensate(&self, probes: &ProbeArray, revs: &mut [RevolutionSummary]) {
        let h1 = self.tilt_harmonic(probes, 1);
        let h2 = self.tilt_harmonic(probes, 2);
        for r in revs {
            r.x1.xi -= h1.xi;
            r.x1.eta -= h1.eta;
            r.x2.xi -= h2.xi;
            r.x2.eta -= h2.eta;
        }
    }
}

/// The tilts (gamma_xi, gamma_eta) per metre of gap deviation at each
/// probe, read off [`ProbeArray::tilts_from_gaps`] itself (one home for the
/// least squares). The deviation is the static gap, so `2 gap - gap` is
/// exact and the rows carry no cancellation error.
fn tilt_rows(probes: &ProbeArray) -> [[f64; 2]; 3] {
    let g = probes.gap;
    [0, 1, 2].map(|k| {
        let mut gaps = [g; 3];
        gaps[k] = 2.0 * g;
        probes
            .tilts_from_gaps(gaps, [true; 3])
            .map_or([f64::NAN; 2], |t| t.map(|x| x / g))
    })
}

/// Estimates the runout from a slow roll: a recording at one low, constant
/// speed. `cal` is the recording's nominal calibration
/// ([`Calibration::from_recording`]). Refuses, naming the file, a
/// recording whose speed is not constant, too fast to be a slow roll, or
/// too short.
pub fn slow_roll(rec: &Recording, cal: &Calibration) -> Result<RunoutVectors> {
    let file = rec.path().display().to_string();
    let (blocks, pulses) = collect(rec)?;
    let probes = &cal.probes;
    let fs = cal.sample_rate_hz;
    // The tracker follows two channels; probes A and B share one, C has
    // its own (its second channel is unused).
    let mut ab = RevolutionTracker::new();
    let mut c = RevolutionTracker::new();
    let (mut revs_ab, mut revs_c) = (Vec::new(), Vec::new());
    let mut next_pulse = 0usize;
    for b in &blocks {
        let n = b.probe_a.len().min(b.probe_b.len()).min(b.probe_c.len());
        for i in 0..n {
            let t = (b.first_sample + i as u64) as f64 / fs;
            // As in analysis::signals: a pulse is applied before the
            // samples at or after it.
            while let Some(p) = pulses.get(next_pulse).filter(|p| p.time_s <= t) {
                revs_ab.extend(ab.pulse(p.revolution, p.time_s));
                revs_c.extend(c.pulse(p.revolution, p.time_s));
                next_pulse += 1;
            }
            let gaps = [b.probe_a[i], b.probe_b[i], b.probe_c[i]]
                .map(|v| probes.gap_from_voltage(f64::from(v)));
            let ok = gaps.map(|g| probes.in_linear_range(g));
            let d = gaps.map(|g| g - probes.gap);
            if ok[0] && ok[1] {
                ab.push(t, [d[0], d[1]]);
            }
            if ok[2] {
                c.push(t, [d[2], 0.0]);
            }
        }
    }
    // Revolutions every probe saw.
    let mut joined: Vec<(RevolutionSummary, RevolutionSummary)> = Vec::new();
    let mut ci = revs_c.iter().peekable();
    for r in &revs_ab {
        while ci.next_if(|s| s.revolution < r.revolution).is_some() {}
        if let Some(s) = ci.next_if(|s| s.revolution == r.revolution) {
            joined.push((*r, *s));
        }
    }
    let n = joined.len();
    if n < MIN_REVOLUTIONS {
        return Err(Error::range(
            &format!("{file}: slow-roll revolutions"),
            n,
            format!(
                "must be at least {MIN_REVOLUTIONS} complete revolutions with every probe in range \
                 (the first one after the start gives none): record for longer"
            ),
        ));
    }

    let speeds: Vec<f64> = joined.iter().map(|(r, _)| r.speed_hz).collect();
    let speed_hz = speeds.iter().sum::<f64>() / n as f64;
    let (lo, hi) = speeds
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &s| {
            (lo.min(s), hi.max(s))
        });
    if hi - lo > SPEED_SPREAD * speed_hz {
        return Err(Error::range(
            &format!("{file}: slow-roll speed"),
            format!("{lo:.4} to {hi:.4} Hz"),
            format!(
                "must be one constant speed, within {} % of its mean: this recording's speed changes by \
                 {:.1} % (a run-up or coast-down is not a slow roll)",
                100.0 * SPEED_SPREAD,
                100.0 * (hi - lo) / speed_hz
            ),
        ));
    }
    let first_natural_hz = Rotor::undamaged(&cal.rig)?.natural_frequencies_at_rest()[0];
    if speed_hz > MAX_SPEED_RATIO * first_natural_hz {
        return Err(Error::range(
            &format!("{file}: slow-roll speed"),
            format!("{speed_hz:.4} Hz"),
            format!(
                "must be at most {:.3} Hz, {} % of the rotor's first natural frequency at rest \
                 ({first_natural_hz:.3} Hz), where the dynamic response is under {} % of the static",
                MAX_SPEED_RATIO * first_natural_hz,
                100.0 * MAX_SPEED_RATIO,
                100.0 * MAX_SPEED_RATIO * MAX_SPEED_RATIO
            ),
        ));
    }

    // Quantisation and the file's f32 repeat every revolution instead of
    // averaging out: one revolution's phasor error from them is a floor
    // under the standard error.
    let gap_resolution = cal.resolution_tilt_rms() / probes.tilt_noise_per_gap_noise();
    let floor = gap_resolution * (2.0 * speed_hz / fs).sqrt();
    let phasor = |(ab, c): &(RevolutionSummary, RevolutionSummary), probe: usize, order: u32| {
        let h = if order == 1 { &ab.x1 } else { &ab.x2 };
        let hc = if order == 1 { &c.x1 } else { &c.x2 };
        match probe {
            0 => h.xi,
            1 => h.eta,
            _ => hc.xi,
        }
    };
    let probes_out = [0, 1, 2].map(|k| {
        ORDERS
            .iter()
            .map(|&order| {
                let zs: Vec<C64> = joined.iter().map(|r| phasor(r, k, order)).collect();
                let mean = zs.iter().sum::<C64>() / n as f64;
                let scatter: f64 = zs.iter().map(|z| (z - mean).norm_sqr()).sum();
                // Per component: half the scatter of the complex value.
                let sem = (scatter / (2.0 * (n - 1) as f64 * n as f64)).sqrt();
                RunoutTerm {
                    order,
                    gap_m: mean,
                    std_m: sem.max(floor),
                }
                .canonical()
            })
            .collect()
    });
    debug_assert!(ORDERS.iter().all(|&o| o as usize <= FITTED_ORDERS));
    Ok(RunoutVectors {
        probes: probes_out,
        speed_hz,
        revolutions: n,
        first_natural_hz,
    })
}

#[cfg(test)]
pub(crate) mod tests {
    use std::f64::consts::TAU;
    use std::path::Path;

    use super::*;
    use crate::analysis::{ReadOptions, Signals};
    use crate::daq::{Adc, BlockBuilder, Keyphasor, NoiseSource};
    use crate::record::RecordWriter;
    use crate::record::proto::{self, KeyphasorPulse, ProbeBlock};
    use crate::scenario::Scenario;

    /// A scenario whose metadata the synthetic recordings carry.
    /// `adc_bits` 0 leaves only the f32 of the file as resolution.
    pub(crate) fn scenario(
        speed_hz: f64,
        duration_s: f64,
        gap_um_rms: f64,
        adc_bits: u32,
    ) -> Scenario {
        let text = format!(
            "name = \"slow-roll\"\nseed = 3\n[crack]\nmodel = \"none\"\n[speed]\nprofile = \"constant\"\n\
             start_hz = {speed_hz}\nduration_s = {duration_s}\n[noise]\ngap_um_rms = {gap_um_rms}\n\
             adc_bits = {adc_bits}\n"
        );
        Scenario::from_toml(&text, "slow-roll test", &[]).unwrap()
    }

    /// What the synthetic rig does: the shaft angle, the rotor's tilt and
    /// each probe's runout as functions of the angle.
    pub(crate) struct Synthetic<'a> {
        pub scenario: &'a Scenario,
        /// theta(t) [rad].
        pub angle: &'a dyn Fn(f64) -> f64,
        /// Tilt harmonics (order, harmonic) of the rotor's response.
        pub tilt: Vec<(u32, Harmonic)>,
        /// Per probe (order, gap phasor [m]).
        pub runout: [Vec<(u32, C64)>; 3],
    }

    /// Writes the volts a rig would record: the gaps of the tilt plus the
    /// runout, the scenario's noise and ADC, blocks and keyphasor pulses
    /// in the order the simulator writes them, and its metadata record.
    pub(crate) fn write_synthetic(path: &Path, syn: &Synthetic) {
        let s = syn.scenario;
        let fs = s.daq.sample_rate;
        let probes = ProbeArray::new(
            s.probes.radius,
            s.probes.angles,
            s.probes.gap,
            s.probes.sensitivity,
            s.probes.linear_range,
        )
        .unwrap();
        let adc = Adc::new(s.noise.adc_bits, s.noise.adc_range).unwrap();
        let nf = crate::simulate::noise_figures(s).unwrap();
        let mut noise = NoiseSource::new(s.seed, nf.voltage_v_rms);
        let mut w = RecordWriter::create(path).unwrap();
        w.metadata("crackrig", &crate::simulate::rig_metadata(s).unwrap())
            .unwrap();
        let mut blocks = BlockBuilder::new(s.daq.block_size, 0);
        let mut kp = Keyphasor::new();
        let total = (s.duration_s() * fs) as u64;
        let write_block = |w: &mut RecordWriter, b: crate::daq::Block| {
            w.probes(&ProbeBlock {
                timestamp: Some(proto::timestamp_from_s(b.first_sample as f64 / fs)),
                first_sample: b.first_sample,
                sample_rate_hz: fs,
                probe_a: b.probe_a,
                probe_b: b.probe_b,
                probe_c: b.probe_c,
                clipped_samples: b.clipped,
            })
            .unwrap();
        };
        let mut prev = (0.0, 0.0);
        for k in 0..total {
            let t = k as f64 / fs;
            let th = (syn.angle)(t);
            let mut tilt = [0.0; 2];
            for (h, x) in &syn.tilt {
                let e = C64::from_polar(1.0, f64::from(*h) * th);
                tilt[0] += (x.xi * e).re;
                tilt[1] += (x.eta * e).re;
            }
            let mut gaps = probes.gaps(tilt, 0.0);
            for (g, terms) in gaps.iter_mut().zip(&syn.runout) {
                for (h, a) in terms {
                    *g += (a * C64::from_polar(1.0, f64::from(*h) * th)).re;
                }
            }
            let nv = noise.sample();
            let mut volts = [0f32; 3];
            let mut clipped = [false; 3];
            for p in 0..3 {
                let (v, c) = adc.convert(probes.voltage(gaps[p]) + nv[p]);
                volts[p] = v as f32;
                clipped[p] = c || !probes.in_linear_range(gaps[p]);
            }
            if k > 0
                && let Some((rev, tp)) = kp.push(prev.0, prev.1, t, th)
            {
                w.keyphasor(&KeyphasorPulse {
                    timestamp: Some(proto::timestamp_from_s(tp)),
                    revolution: rev,
                    time_s: tp,
                })
                .unwrap();
            }
            if let Some(b) = blocks.push(volts, clipped) {
                write_block(&mut w, b);
            }
            prev = (t, th);
        }
        if let Some(b) = blocks.flush() {
            write_block(&mut w, b);
        }
        w.finish().unwrap();
    }

    fn deg(x: f64) -> f64 {
        x.to_radians()
    }

    /// A runout of the size the issue describes, different on each probe.
    pub(crate) fn runout_in() -> [Vec<(u32, C64)>; 3] {
        [
            vec![
                (1, C64::from_polar(3.0e-6, deg(20.0))),
                (2, C64::from_polar(0.8e-6, deg(75.0))),
            ],
            vec![
                (1, C64::from_polar(1.5e-6, deg(-130.0))),
                (2, C64::from_polar(1.0e-6, deg(200.0))),
            ],
            vec![(2, C64::from_polar(0.3e-6, deg(10.0)))],
        ]
    }

    fn vectors_of(runout: &[Vec<(u32, C64)>; 3]) -> RunoutVectors {
        RunoutVectors {
            probes: runout.clone().map(|terms| {
                terms
                    .into_iter()
                    .map(|(order, gap_m)| RunoutTerm {
                        order,
                        gap_m,
                        std_m: 0.0,
                    })
                    .collect()
            }),
            speed_hz: 3.0,
            revolutions: 10,
            first_natural_hz: 90.0,
        }
    }

    fn read(path: &Path) -> (Recording, Calibration) {
        let rec = Recording::open(path).unwrap();
        let cal = Calibration::from_recording(&rec).unwrap();
        (rec, cal)
    }

    #[test]
    fn estimates_the_runout_put_in_within_its_sigma() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("slowroll.mcap");
        let gap_noise = 0.2e-6;
        let s = scenario(3.0, 12.0, gap_noise * 1e6, 16);
        let angle = |t: f64| TAU * 3.0 * t;
        let runout = runout_in();
        write_synthetic(
            &path,
            &Synthetic {
                scenario: &s,
                angle: &angle,
                tilt: vec![],
                runout: runout.clone(),
            },
        );
        let (rec, cal) = read(&path);
        let v = slow_roll(&rec, &cal).unwrap();
        // 35 pulses in 12 s; the first two complete no summary.
        assert_eq!(v.revolutions, 33);
        assert!((v.speed_hz - 3.0).abs() < 1e-9, "{}", v.speed_hz);
        let f1 = Rotor::undamaged(&s.rig)
            .unwrap()
            .natural_frequencies_at_rest()[0];
        assert!((v.first_natural_hz / f1 - 1.0).abs() < 1e-12);
        assert!((v.dynamic_fraction() - (3.0 / f1).powi(2)).abs() < 1e-15);
        // White gap noise sigma over N samples gives each component of one
        // revolution's phasor a sigma of sigma sqrt(2 / N).
        let per_rev = s.daq.sample_rate / 3.0;
        let expected_std = gap_noise * (2.0 / per_rev / v.revolutions as f64).sqrt();
        let mut chi2 = 0.0;
        for (k, terms) in v.probes.iter().enumerate() {
            assert_eq!(terms.iter().map(|t| t.order).collect::<Vec<_>>(), [1, 2]);
            for t in terms {
                let truth = runout[k]
                    .iter()
                    .find(|(o, _)| *o == t.order)
                    .map_or(C64::ZERO, |x| x.1);
                let err = t.gap_m - truth;
                for e in [err.re, err.im] {
                    assert!(
                        e.abs() < 4.0 * t.std_m,
                        "probe {k} order {}: error {e:e} m, sigma {:e}",
                        t.order,
                        t.std_m
                    );
                    chi2 += (e / t.std_m).powi(2);
                }
                let r = t.std_m / expected_std;
                assert!((0.65..1.35).contains(&r), "probe {k}: std ratio {r}");
            }
        }
        // 12 components: chi-square with 12 degrees of freedom (99.9 %: 32.9).
        assert!(chi2 < 32.9, "chi2 {chi2}");
    }

    #[test]
    fn the_estimate_is_canonical_and_stays_so() {
        // What a file gives back equals the estimate (see rig_file).
        let mut z = C64::new(1.234567e-6, -3.3e-7);
        for i in 0..2000 {
            let t = RunoutTerm {
                order: 1,
                gap_m: z,
                std_m: 1.1e-9 * (i as f64 + 0.3),
            }
            .canonical();
            assert_eq!(t.canonical(), t, "{z}");
            let (um, phase, _) = t.edge();
            assert!((0.0..360.0).contains(&phase), "{phase}");
            assert!((um - z.norm() * 1e6).abs() < 1e-10 * um);
            z *= C64::from_polar(1.0007, 0.37);
        }
        let zero = RunoutTerm {
            order: 2,
            gap_m: C64::ZERO,
            std_m: 0.0,
        };
        assert_eq!(zero.canonical(), zero);
    }

    #[test]
    fn a_healthy_simulated_slow_roll_shows_the_imbalance_at_1x_and_nothing_at_2x() {
        // The real simulator, no runout, no noise: 2X is zero (gravity gives
        // an uncracked rotor none) and 1X is the imbalance's quasi-static
        // response, the gaps of the model's own imbalance tilt.
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("sim.mcap");
        let mut s = scenario(3.0, 4.0, 0.0, 0);
        s.imbalance.mass_eccentricity = 1e-4;
        // Off the axes, so that every probe sees a phase other than 0 or 180.
        s.imbalance.phase = 40f64.to_radians();
        crate::simulate::simulate(&s, &path, &Default::default()).unwrap();
        let (rec, cal) = read(&path);
        let v = slow_roll(&rec, &cal).unwrap();
        let rotor = Rotor::undamaged(&s.rig).unwrap();
        let tilt = rotor.imbalance_tilt(3.0, 1e-4, s.imbalance.phase.to_degrees());
        let p = &cal.probes;
        let floor = cal.resolution_tilt_rms() / p.tilt_noise_per_gap_noise();
        for k in 0..3 {
            let (sa, ca) = p.angles[k].sin_cos();
            let expect = p.radius * (tilt.xi * sa - tilt.eta * ca);
            let got = v.gap(k, 1);
            assert!(
                (got - expect).norm() < 0.01 * expect.norm() + floor,
                "probe {k}: {got} vs {expect}"
            );
            assert!(v.gap(k, 2).norm() < floor, "probe {k}: {}", v.gap(k, 2));
        }
        // Small, as the dynamic fraction says: at 3 Hz it is a few 1e-4 of
        // the imbalance's static response at the natural frequency.
        assert!(v.dynamic_fraction() < 2e-3, "{}", v.dynamic_fraction());
    }

    /// The error of a slow roll written as `name`: a scenario at
    /// `speed_hz` for `duration_s` whose shaft turns by `angle(t)`.
    fn refusal(
        dir: &Path,
        name: &str,
        speed_hz: f64,
        duration_s: f64,
        angle: &dyn Fn(f64) -> f64,
    ) -> Error {
        let path = dir.join(name);
        let s = scenario(speed_hz, duration_s, 0.1, 16);
        write_synthetic(
            &path,
            &Synthetic {
                scenario: &s,
                angle,
                tilt: vec![],
                runout: runout_in(),
            },
        );
        let (rec, cal) = read(&path);
        slow_roll(&rec, &cal).unwrap_err()
    }

    #[test]
    fn a_ramp_is_refused_naming_the_file_and_the_speeds() {
        let dir = tempfile::tempdir().unwrap();
        let ramp = |t: f64| TAU * (3.0 * t + 0.5 * 0.2 * t * t);
        let e = refusal(dir.path(), "ramp.mcap", 3.0, 8.0, &ramp);
        let msg = e.to_string();
        assert!(matches!(e, Error::OutOfRange { .. }), "{e:?}");
        assert!(
            msg.contains("ramp.mcap") && msg.contains("slow-roll speed"),
            "{msg}"
        );
        assert!(
            msg.contains("3.16") && msg.contains("to 4.56") && msg.contains("1 %"),
            "{msg}"
        );
    }

    #[test]
    fn a_speed_near_the_natural_frequency_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let msg = refusal(dir.path(), "fast.mcap", 30.0, 1.0, &|t| TAU * 30.0 * t).to_string();
        assert!(
            msg.contains("fast.mcap") && msg.contains("30.0000 Hz"),
            "{msg}"
        );
        assert!(msg.contains("first natural frequency"), "{msg}");
        // And too short a record says so.
        let msg = refusal(dir.path(), "short.mcap", 3.0, 1.5, &|t| TAU * 3.0 * t).to_string();
        assert!(
            msg.contains("short.mcap") && msg.contains("at least 5"),
            "{msg}"
        );
    }

    #[test]
    fn compensation_removes_a_known_runout_from_revolution_summaries() {
        // A rotor response at 1X and 2X plus the runout, noise-free: the
        // tracked summaries hold both, and compensating with the runout put
        // in leaves the response, to the file's f32 resolution.
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("at-speed.mcap");
        let s = scenario(37.3, 1.0, 0.0, 0);
        let angle = |t: f64| TAU * 37.3 * t;
        let x1 = Harmonic {
            xi: C64::new(2e-5, -1e-5),
            eta: C64::new(1e-5, 2e-5),
        };
        let x2 = Harmonic {
            xi: C64::new(-3e-6, 4e-6),
            eta: C64::new(4e-6, 3e-6),
        };
        let runout = runout_in();
        write_synthetic(
            &path,
            &Synthetic {
                scenario: &s,
                angle: &angle,
                tilt: vec![(1, x1), (2, x2)],
                runout: runout.clone(),
            },
        );
        let sig = Signals::read(&path, ReadOptions::default()).unwrap();
        let mut revs = sig.revolutions.clone();
        assert!(revs.len() > 30);
        let v = vectors_of(&runout);
        let probes = &sig.calibration.probes;
        let n = s.daq.sample_rate / 37.3;
        let tol = 5.0 * sig.calibration.resolution_tilt_rms() * (2.0 / n).sqrt();
        let dist = |a: &Harmonic, b: &Harmonic| (a.xi - b.xi).norm().max((a.eta - b.eta).norm());
        // Before: the runout is there, far above the tolerance.
        assert!(dist(&revs[0].x2, &x2) > 1e3 * tol);
        v.compensate(probes, &mut revs);
        for (r, before) in revs.iter().zip(&sig.revolutions) {
            assert!(dist(&r.x1, &x1) < tol, "{:?} vs {x1:?} (tol {tol:e})", r.x1);
            assert!(dist(&r.x2, &x2) < tol, "{:?} vs {x2:?} (tol {tol:e})", r.x2);
            assert_eq!(r.mean_tilt, before.mean_tilt);
            assert_eq!(r.speed_hz, before.speed_hz);
        }
    }

    #[test]
    fn tilt_harmonic_is_the_runout_through_tilts_from_gaps() {
        let runout = runout_in();
        let v = vectors_of(&runout);
        for probes in [
            ProbeArray::api670(0.03).unwrap(),
            ProbeArray::new(0.025, [0.3, 1.9, 4.0], 1.27e-3, 7870.0, (0.25e-3, 2.29e-3)).unwrap(),
        ] {
            let h = [1, 2].map(|o| v.tilt_harmonic(&probes, o));
            for i in 0..97 {
                let th = TAU * i as f64 / 97.0;
                let gaps = [0, 1, 2].map(|k| {
                    probes.gap
                        + runout[k]
                            .iter()
                            .map(|(o, a)| (a * C64::from_polar(1.0, f64::from(*o) * th)).re)
                            .sum::<f64>()
                });
                let direct = probes.tilts_from_gaps(gaps, [true; 3]).unwrap();
                let mut via = [0.0; 2];
                for (o, hh) in [1.0, 2.0].iter().zip(&h) {
                    let e = C64::from_polar(1.0, o * th);
                    via[0] += (hh.xi * e).re;
                    via[1] += (hh.eta * e).re;
                }
                for c in 0..2 {
                    // The direct path rounds gap + runout (1 ulp of 1.27 mm).
                    assert!(
                        (via[c] - direct[c]).abs() < 1e-15,
                        "theta {th}: {via:?} vs {direct:?}"
                    );
                }
            }
            // The uncertainty maps through the same rows: one probe's sigma
            // alone gives sigma times that probe's row.
            let mut one = v.clone();
            one.probes[1][1].std_m = 1e-8;
            let rows = tilt_rows(&probes);
            let s = one.tilt_std(&probes, 2);
            for c in 0..2 {
                assert!((s[c] - 1e-8 * rows[1][c].abs()).abs() < 1e-22, "{s:?}");
            }
        }
    }
}
