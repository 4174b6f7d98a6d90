//! The streaming pass behind [`super::Signals`]: messages are read once, in
//! file order, and each probe block is turned into tilts as soon as every
//! keyphasor pulse that falls inside it is in hand, then dropped.
//!
//! Why a short hold is enough: a recording's messages are in log-time order
//! (the MCAP file's order, which the doctor checks), a block is logged at
//! its last sample and a pulse at its own time (the writer's convention,
//! README "info"), so every pulse inside a block is in the file before any
//! message logged after the block. A block is therefore held until a later
//! message's log time passes its own by [`REORDER_WINDOW_NS`], which also
//! absorbs a recorder that logs its pulses up to that late. A pulse or block
//! that still arrives after the samples it concerns were tracked is an
//! error naming it, never a silently different result. At most
//! [`MAX_HELD_SAMPLES`] are held, whatever the log times say.
//!
//! The order tracker runs on its own thread (a two-stage pipeline over a
//! bounded channel): reading, decompressing, decoding and solving the tilts
//! on one core, the per-revolution fits on the other, in batches of one
//! block whose buffers go back to the reader to be reused.

use std::collections::VecDeque;
use std::sync::mpsc::{Receiver, Sender, SyncSender, channel, sync_channel};

use crate::daq::{ProbeArray, RevolutionSummary, RevolutionTracker};
use crate::error::{Error, Result};
use crate::record::proto::{KeyphasorPulse, ProbeBlock};
use crate::record::{Decoded, Recording};

use super::super::calibration::Calibration;
use super::{TiltSeries, probe_or_pulse};

/// How far past a block's log time a later message must be logged before
/// the block is tracked [ns]: 1 s, against 0 in the rig's own files.
pub const REORDER_WINDOW_NS: u64 = 1_000_000_000;
/// Most probe samples held back (12 MB of blocks), for files whose log
/// times do not advance.
pub const MAX_HELD_SAMPLES: usize = 1 << 20;
/// Blocks of tilts queued for the tracker thread.
const BATCHES_IN_FLIGHT: usize = 4;

/// What the pass found, before it becomes [`super::Signals`].
pub(super) struct Tracked {
    pub samples: u64,
    pub clipped_samples: u64,
    pub unusable_samples: u64,
    pub missing_samples: u64,
    pub pulses: Vec<f64>,
    pub revolutions: Vec<RevolutionSummary>,
    pub tilts: Option<TiltSeries>,
    pub blocks_seen: bool,
}

/// Reads `rec` once and order-tracks it on the calibration's probes.
pub(super) fn track(rec: &Recording, cal: &Calibration, keep_tilts: bool) -> Result<Tracked> {
    let (to_tracker, batches) = sync_channel::<Batch>(BATCHES_IN_FLIGHT);
    let (give_back, returned) = channel::<Batch>();
    let capacity = cal.sample_rate_hz as usize;
    std::thread::scope(|scope| {
        let tracker = scope.spawn(move || revolutions(batches, give_back, capacity));
        let read = read(rec, cal, keep_tilts, to_tracker, returned);
        // The sender is gone (moved into `read`), so the tracker has finished.
        let revolutions = tracker
            .join()
            .unwrap_or_else(|panic| std::panic::resume_unwind(panic));
        let mut tracked = read?;
        tracked.revolutions = revolutions;
        Ok(tracked)
    })
}

/// One block's tilts for the tracker: the samples that have a tilt, and
/// the pulses with the number of those samples that precede each.
#[derive(Default)]
struct Batch {
    samples: Vec<(f64, [f64; 2])>,
    pulses: Vec<(usize, u64, f64)>,
}

/// The tracker thread: replays each batch's samples and pulses in the order
/// the reader applied them.
fn revolutions(
    batches: Receiver<Batch>,
    give_back: Sender<Batch>,
    capacity: usize,
) -> Vec<RevolutionSummary> {
    let mut tracker = RevolutionTracker::with_capacity(capacity);
    let mut out = Vec::new();
    for mut b in batches {
        let mut next = 0;
        for &(at, revolution, t) in &b.pulses {
            for &(ts, tilt) in &b.samples[next..at] {
                tracker.push(ts, tilt);
            }
            next = at;
            if let Some(r) = tracker.pulse(revolution, t) {
                out.push(r);
            }
        }
        for &(ts, tilt) in &b.samples[next..] {
            tracker.push(ts, tilt);
        }
        b.samples.clear();
        b.pulses.clear();
        // The reader may be gone (finished or failed): then nothing reuses it.
        let _ = give_back.send(b);
    }
    out
}

/// The reading stage: messages into the reorder window, released blocks
/// into tilts and batches.
fn read(
    rec: &Recording,
    cal: &Calibration,
    keep_tilts: bool,
    to_tracker: SyncSender<Batch>,
    returned: Receiver<Batch>,
) -> Result<Tracked> {
    let mut window = Window::default();
    let mut stage = Stage::new(rec, &cal.probes, cal.sample_rate_hz, keep_tilts);
    let mut flush = false;
    let mut messages = rec.messages();
    loop {
        if !flush {
            match messages.next() {
                Some(m) => {
                    let m = m?;
                    window.latest_ns = window.latest_ns.max(m.log_time_ns);
                    match probe_or_pulse(rec, &m)? {
                        Some(Decoded::Probes(b)) => {
                            stage.check_block(&b)?;
                            window.hold_block(m.log_time_ns, b);
                        }
                        Some(Decoded::Keyphasor(p)) => {
                            stage.check_pulse(&p)?;
                            window.hold_pulse(p);
                        }
                        _ => {}
                    }
                }
                None => flush = true,
            }
        }
        let mut released = false;
        while let Some(b) = window.release(flush) {
            released = true;
            let mut batch = returned.try_recv().unwrap_or_default();
            stage.block(&b, &mut window.pulses, &mut batch);
            // Fails only if the tracker panicked, which `track` re-raises.
            if to_tracker.send(batch).is_err() {
                break;
            }
        }
        if flush && !released {
            break;
        }
    }
    // Pulses after the last sample complete no revolution but are listed.
    stage
        .out
        .pulses
        .extend(window.pulses.drain(..).map(|p| p.time_s));
    Ok(stage.out)
}

/// Blocks waiting for the pulses inside them, in sample order, and the
/// pulses not yet applied, in time order.
#[derive(Default)]
struct Window {
    blocks: VecDeque<(u64, ProbeBlock)>,
    held_samples: usize,
    pulses: VecDeque<KeyphasorPulse>,
    latest_ns: u64,
}

impl Window {
    fn hold_block(&mut self, log_time_ns: u64, b: ProbeBlock) {
        let at = self
            .blocks
            .partition_point(|(_, x)| x.first_sample <= b.first_sample);
        self.held_samples += b.probe_a.len();
        self.blocks.insert(at, (log_time_ns, b));
    }

    fn hold_pulse(&mut self, p: KeyphasorPulse) {
        let at = self
            .pulses
            .partition_point(|x| x.time_s.total_cmp(&p.time_s).is_le());
        self.pulses.insert(at, p);
    }

    /// The first held block once a later message is logged far enough past
    /// it (or too much is held), or any at the end of the file.
    fn release(&mut self, end_of_file: bool) -> Option<ProbeBlock> {
        let &(log_time_ns, _) = self.blocks.front()?;
        let due = end_of_file
            || log_time_ns.saturating_add(REORDER_WINDOW_NS) < self.latest_ns
            || self.held_samples > MAX_HELD_SAMPLES;
        if !due {
            return None;
        }
        let (_, b) = self.blocks.pop_front()?;
        self.held_samples -= b.probe_a.len();
        Some(b)
    }
}

/// Voltages to tilts, block by block, with the counts and the pulses in
/// the order they were applied.
struct Stage<'a> {
    file: String,
    probes: &'a ProbeArray,
    fs: f64,
    /// The next sample the blocks so far lead to.
    expected: Option<u64>,
    /// The first sample of the last block tracked, and the time of its last
    /// sample [s].
    last_block: Option<u64>,
    last_t: f64,
    out: Tracked,
}

impl<'a> Stage<'a> {
    fn new(rec: &Recording, probes: &'a ProbeArray, fs: f64, keep_tilts: bool) -> Stage<'a> {
        Stage {
            file: rec.path().display().to_string(),
            probes,
            fs,
            expected: None,
            last_block: None,
            last_t: f64::NEG_INFINITY,
            out: Tracked {
                samples: 0,
                clipped_samples: 0,
                unusable_samples: 0,
                missing_samples: 0,
                pulses: Vec::new(),
                revolutions: Vec::new(),
                tilts: keep_tilts.then(|| TiltSeries {
                    t0: 0.0,
                    sample_rate_hz: fs,
                    xi: Vec::new(),
                    eta: Vec::new(),
                }),
                blocks_seen: false,
            },
        }
    }

    /// A block that would sort before one already tracked is refused.
    fn check_block(&mut self, b: &ProbeBlock) -> Result<()> {
        self.out.blocks_seen = true;
        match self.last_block {
            Some(last) if b.first_sample < last => Err(self.out_of_order(format!(
                "a probe block from sample {} comes after the block from sample {last} was tracked",
                b.first_sample
            ))),
            _ => Ok(()),
        }
    }

    /// A pulse at or before a sample already tracked is refused.
    fn check_pulse(&self, p: &KeyphasorPulse) -> Result<()> {
        if p.time_s <= self.last_t {
            return Err(self.out_of_order(format!(
                "keyphasor pulse {} at {} s comes after the probe samples up to {} s were tracked",
                p.revolution, p.time_s, self.last_t
            )));
        }
        Ok(())
    }

    fn out_of_order(&self, what: String) -> Error {
        Error::Unsuitable {
            path: self.file.clone(),
            problem: format!(
                "{what}: the messages are more than {} s out of log-time order (a block is logged at \
                 its last sample, a pulse at its time)",
                REORDER_WINDOW_NS as f64 * 1e-9
            ),
        }
    }

    /// Tracks block `b`, applying the held `pulses` up to each sample's
    /// time before it, into `batch`.
    fn block(&mut self, b: &ProbeBlock, pulses: &mut VecDeque<KeyphasorPulse>, batch: &mut Batch) {
        let fs = self.fs;
        let out = &mut self.out;
        let expected = *self.expected.get_or_insert_with(|| {
            if let Some(ts) = out.tilts.as_mut() {
                ts.t0 = b.first_sample as f64 / fs;
            }
            b.first_sample
        });
        if b.first_sample > expected {
            let gap = b.first_sample - expected;
            out.missing_samples += gap;
            if let Some(ts) = out.tilts.as_mut() {
                ts.xi.extend(std::iter::repeat_n(f32::NAN, gap as usize));
                ts.eta.extend(std::iter::repeat_n(f32::NAN, gap as usize));
            }
        }
        let n = b.probe_a.len().min(b.probe_b.len()).min(b.probe_c.len());
        for i in 0..n {
            let t = (b.first_sample + i as u64) as f64 / fs;
            while pulses.front().is_some_and(|p| p.time_s <= t) {
                if let Some(p) = pulses.pop_front() {
                    batch
                        .pulses
                        .push((batch.samples.len(), p.revolution, p.time_s));
                    out.pulses.push(p.time_s);
                }
            }
            let volts = [b.probe_a[i], b.probe_b[i], b.probe_c[i]];
            let gaps = volts.map(|v| self.probes.gap_from_voltage(f64::from(v)));
            let valid = gaps.map(|g| self.probes.in_linear_range(g));
            out.samples += 1;
            if valid.iter().any(|v| !v) {
                out.clipped_samples += 1;
            }
            let tilt = self.probes.tilts_from_gaps(gaps, valid);
            match tilt {
                Some(tilt) => batch.samples.push((t, tilt)),
                None => out.unusable_samples += 1,
            }
            if let Some(ts) = out.tilts.as_mut() {
                let [x, e] = tilt.unwrap_or([f64::NAN; 2]);
                ts.xi.push(x as f32);
                ts.eta.push(e as f32);
            }
            self.last_t = t;
        }
        self.expected = Some(expected.max(b.first_sample + n as u64));
        self.last_block = Some(b.first_sample);
    }
}
