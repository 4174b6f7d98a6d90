//! The pacing loop of a replay: one pass plays the plan's window in
//! log-time order. A reader thread walks the file and hands the selected
//! messages over a bounded channel; a heap holds them until no message still
//! to come can be earlier (the plan's reorder lag), then each is encoded,
//! held until its deadline and sent.

use std::collections::BinaryHeap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use super::pacing::{self, Pacer};
use super::plan::Plan;
use super::stats::{Ending, Lateness, TopicCount};
use super::{Delivery, Sink};
use crate::error::Result;
use crate::record::{RecordMessage, Recording};

/// Messages the reader thread may read ahead of the pacing loop.
const READ_AHEAD: usize = 256;
/// Messages the reader hands over at a time: one hand-over per message
/// cost a tenth of a replay at full speed in waking the other thread.
const BATCH: usize = 64;

/// Selected messages as the reader thread hands them over, with their
/// channel index.
type Batch = Vec<(usize, RecordMessage)>;

/// When a pass starts.
#[derive(Debug, Clone, Copy)]
enum Start {
    /// As soon as its first message has been read (the first pass).
    FirstMessage,
    /// On the schedule of the loop (later passes).
    At(Instant),
}

/// A message waiting in the reorder heap; the heap pops the earliest log
/// time first, and file order among equal times.
struct Pending {
    t: u64,
    n: u64,
    index: usize,
    m: RecordMessage,
}

impl PartialEq for Pending {
    fn eq(&self, o: &Self) -> bool {
        (self.t, self.n) == (o.t, o.n)
    }
}
impl Eq for Pending {}
impl PartialOrd for Pending {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Pending {
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        (o.t, o.n).cmp(&(self.t, self.n))
    }
}

/// The state of a replay in progress.
pub(super) struct Player<'a> {
    plan: &'a Plan,
    sink: &'a mut dyn Sink,
    pacer: Pacer,
    stop: &'a AtomicBool,
    counts: Vec<TopicCount>,
    lateness: Lateness,
    /// The message being sent, as the sink encoded it.
    encoded: Vec<u8>,
}

/// What the passes of a replay did.
pub(super) struct Played {
    /// Passes over the window started.
    pub passes: u64,
    /// When the first pass started (when the replay ended, if none did).
    pub started: Instant,
    pub ending: Ending,
    /// Messages and bytes sent per channel of the plan.
    pub counts: Vec<TopicCount>,
    pub lateness: Lateness,
}

impl<'a> Player<'a> {
    /// A player of `plan` into `sink` at `rate` (None: no pacing) that
    /// stops when `stop` is set.
    pub fn new(
        plan: &'a Plan,
        sink: &'a mut dyn Sink,
        rate: Option<f64>,
        stop: &'a AtomicBool,
    ) -> Self {
        let counts = plan
            .channels
            .iter()
            .map(|ch| TopicCount {
                topic: ch.topic.clone(),
                messages: 0,
                bytes: 0,
            })
            .collect();
        Player {
            plan,
            sink,
            pacer: Pacer::new(rate, plan.window_start),
            stop,
            counts,
            lateness: Lateness::default(),
            encoded: Vec::new(),
        }
    }

    /// Plays the window once, or with `looping` again `delay` after each
    /// pass's last message, until the replay ends; then finishes the sink.
    /// Only a replay asked to wait holds back for a subscriber; otherwise it
    /// plays on schedule whether or not anyone is listening.
    pub fn play_passes(
        mut self,
        rec: &Recording,
        wait_for_subscriber: bool,
        looping: bool,
        start_delay: Duration,
        loop_delay: Duration,
    ) -> Result<Played> {
        let mut passes = 0u64;
        let mut started = None;
        let mut ending = Ending::Interrupted;
        if (!wait_for_subscriber || self.sink.wait_ready(self.stop))
            && pacing::sleep_until(Instant::now() + start_delay, self.stop)
        {
            ending = Ending::Finished;
            let mut start = Start::FirstMessage;
            loop {
                passes += 1;
                let end = self.pass(rec, start)?;
                started.get_or_insert(self.pacer.pass_start());
                if let Some(end) = end {
                    ending = end;
                    break;
                }
                if !looping {
                    break;
                }
                start = Start::At(self.pacer.next_pass_start(
                    self.plan.last_ns,
                    loop_delay,
                    Instant::now(),
                ));
            }
        }
        let started = started.unwrap_or_else(Instant::now);
        if self.sink.finish()? == Delivery::Closed {
            ending = Ending::OutputClosed;
        }
        Ok(Played {
            passes,
            started,
            ending,
            counts: self.counts,
            lateness: self.lateness,
        })
    }

    /// Plays the window once; Some(ending) if the replay must end.
    ///
    /// A reader thread walks the file (decompressing chunks) and hands the
    /// selected messages over a bounded channel, so that a chunk being
    /// decompressed never delays a message that is due.
    fn pass(&mut self, rec: &Recording, start: Start) -> Result<Option<Ending>> {
        let p = self.plan;
        let cancel = AtomicBool::new(false);
        std::thread::scope(|scope| {
            let (tx, rx) = std::sync::mpsc::sync_channel::<Result<Batch>>(READ_AHEAD / BATCH);
            let cancel = &cancel;
            scope.spawn(move || {
                let mut batch = Vec::with_capacity(BATCH);
                for m in rec.messages() {
                    if cancel.load(Ordering::Relaxed) {
                        return;
                    }
                    match m {
                        Ok(m) => match p.by_topic.get(&m.topic) {
                            Some(&index) => batch.push((index, m)),
                            None => continue,
                        },
                        Err(e) => {
                            // What came before the error is played first.
                            let _ = tx.send(Ok(std::mem::take(&mut batch)));
                            let _ = tx.send(Err(e));
                            return;
                        }
                    }
                    if batch.len() == BATCH {
                        let full = std::mem::replace(&mut batch, Vec::with_capacity(BATCH));
                        if tx.send(Ok(full)).is_err() {
                            return;
                        }
                    }
                }
                let _ = tx.send(Ok(batch));
            });
            let played = self.play(rx, start);
            // Ends the reader at its next message if this pass ended early.
            cancel.store(true, Ordering::Relaxed);
            played
        })
    }

    /// The reorder heap and the pacing of one pass (see the module
    /// documentation).
    fn play(
        &mut self,
        rx: std::sync::mpsc::Receiver<Result<Batch>>,
        start: Start,
    ) -> Result<Option<Ending>> {
        let p = self.plan;
        // The clock starts once the first message is read, so that opening
        // the first chunk is not counted against it.
        let first = rx.recv().ok();
        match start {
            Start::FirstMessage => self.pacer.start_pass(Instant::now()),
            Start::At(at) => {
                if !pacing::sleep_until(at, self.stop) {
                    return Ok(Some(Ending::Interrupted));
                }
                self.pacer.start_pass(at);
            }
        }
        let mut heap = BinaryHeap::new();
        let mut n = 0u64;
        let mut max_seen = 0u64;
        'read: for batch in first.into_iter().chain(rx.iter()) {
            for (index, m) in batch? {
                let t = m.log_time_ns;
                max_seen = max_seen.max(t);
                if t >= p.window_start && t < p.window_end {
                    heap.push(Pending { t, n, index, m });
                    n += 1;
                }
                // Nothing still to come can be earlier than max_seen - lag.
                while heap
                    .peek()
                    .is_some_and(|top: &Pending| top.t.saturating_add(p.lag) <= max_seen)
                {
                    if let Some(end) = self.dispatch(heap.pop().expect("peeked"))? {
                        return Ok(Some(end));
                    }
                }
                if max_seen.saturating_sub(p.lag) >= p.window_end {
                    break 'read;
                }
            }
        }
        while let Some(next) = heap.pop() {
            if let Some(end) = self.dispatch(next)? {
                return Ok(Some(end));
            }
        }
        Ok(None)
    }

    fn dispatch(&mut self, p: Pending) -> Result<Option<Ending>> {
        let channel = &self.plan.channels[p.index];
        self.encoded.clear();
        self.sink
            .encode(p.index, channel, &p.m, &mut self.encoded)?;
        if let Some(deadline) = self.pacer.deadline(p.t) {
            if !pacing::sleep_until(deadline, self.stop) {
                return Ok(Some(Ending::Interrupted));
            }
            self.lateness
                .record(Instant::now().saturating_duration_since(deadline));
        } else if self.stop.load(Ordering::Relaxed) {
            return Ok(Some(Ending::Interrupted));
        }
        match self.sink.send(channel, &self.encoded)? {
            Delivery::Sent => {
                let c = &mut self.counts[p.index];
                c.messages += 1;
                c.bytes += p.m.data.len() as u64;
                Ok(None)
            }
            Delivery::Closed => Ok(Some(Ending::OutputClosed)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_heap_pops_in_log_time_then_file_order() {
        let m = |t: u64, n: u64| Pending {
            t,
            n,
            index: 0,
            m: RecordMessage {
                topic: String::new(),
                log_time_ns: t,
                publish_time_ns: t,
                sequence: 0,
                data: vec![],
                schema_name: String::new(),
            },
        };
        let mut h: BinaryHeap<Pending> = [m(5, 0), m(1, 1), m(5, 2), m(3, 3)].into_iter().collect();
        let mut order = vec![];
        while let Some(p) = h.pop() {
            order.push((p.t, p.n));
        }
        assert_eq!(order, [(1, 1), (3, 3), (5, 0), (5, 2)]);
    }
}
