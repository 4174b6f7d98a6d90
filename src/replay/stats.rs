//! What a replay sent and how well it kept time: messages and bytes per
//! topic, the lateness of each message against its deadline (worst and
//! percentiles, from a fixed-size histogram so that a looping replay that
//! runs for days does not grow), and the tally printed at the end and on
//! Ctrl-C.

use std::fmt::Write as _;
use std::time::Duration;

use serde::Serialize;

/// Sub-buckets per power of two of the lateness histogram: 32 gives a
/// resolution of about 3 % at any scale from nanoseconds to hours.
const SUB_BITS: u32 = 5;
const SUB: u64 = 1 << SUB_BITS;
const BUCKETS: usize = (SUB + (64 - SUB_BITS as u64) * SUB) as usize;

/// A histogram of lateness in nanoseconds with about 3 % resolution and a
/// fixed footprint (about 15 kB), whatever the number of samples.
#[derive(Debug, Clone)]
pub struct Lateness {
    counts: Vec<u64>,
    n: u64,
    worst_ns: u64,
    sum_ns: u128,
}

impl Default for Lateness {
    fn default() -> Self {
        Lateness {
            counts: vec![0; BUCKETS],
            n: 0,
            worst_ns: 0,
            sum_ns: 0,
        }
    }
}

fn bucket(v: u64) -> usize {
    if v < SUB {
        return v as usize;
    }
    let e = 63 - v.leading_zeros();
    let sub = (v >> (e - SUB_BITS)) & (SUB - 1);
    (SUB + u64::from(e - SUB_BITS) * SUB + sub) as usize
}

/// The largest value that falls in bucket `i`.
fn bucket_top(i: usize) -> u64 {
    let i = i as u64;
    if i < SUB {
        return i;
    }
    let e = (i - SUB) / SUB + u64::from(SUB_BITS);
    let sub = (i - SUB) % SUB;
    let shift = e - u64::from(SUB_BITS);
    let low = (SUB + sub) << shift;
    low.saturating_add((1u64 << shift) - 1)
}

impl Lateness {
    /// Adds one message that was handed to the sink `late` after its deadline.
    pub fn record(&mut self, late: Duration) {
        let ns = u64::try_from(late.as_nanos()).unwrap_or(u64::MAX);
        self.counts[bucket(ns)] += 1;
        self.n += 1;
        self.worst_ns = self.worst_ns.max(ns);
        self.sum_ns += u128::from(ns);
    }

    /// Messages recorded.
    pub fn count(&self) -> u64 {
        self.n
    }

    /// The largest lateness, exactly.
    pub fn worst(&self) -> Duration {
        Duration::from_nanos(self.worst_ns)
    }

    /// The mean lateness.
    pub fn mean(&self) -> Duration {
        if self.n == 0 {
            return Duration::ZERO;
        }
        Duration::from_nanos((self.sum_ns / u128::from(self.n)) as u64)
    }

    /// The `q`-quantile (0 < q <= 1): a value that at least a fraction `q`
    /// of the messages did not exceed, overestimated by at most one bucket
    /// (3 %) and never above the worst.
    pub fn quantile(&self, q: f64) -> Duration {
        if self.n == 0 {
            return Duration::ZERO;
        }
        let rank = ((q.clamp(0.0, 1.0) * self.n as f64).ceil() as u64).clamp(1, self.n);
        let mut seen = 0;
        for (i, &c) in self.counts.iter().enumerate() {
            seen += c;
            if seen >= rank {
                return Duration::from_nanos(bucket_top(i).min(self.worst_ns));
            }
        }
        self.worst()
    }
}

/// Messages and bytes sent on one topic.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct TopicCount {
    pub topic: String,
    pub messages: u64,
    /// Bytes of the messages as stored (serialized protobuf), whatever the
    /// sink made of them.
    pub bytes: u64,
}

/// How a replay ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Ending {
    /// Every message of the window was sent (once, or the last loop ended).
    Finished,
    /// Ctrl-C.
    Interrupted,
    /// The consumer closed stdout (`| head`).
    OutputClosed,
}

/// What a replay sent and how well it kept time: the tally printed at its end.
#[derive(Debug, Clone, Serialize)]
pub struct Tally {
    pub file: String,
    /// Where the messages went, e.g. `stdout (ndjson)` or `ws://127.0.0.1:8765`.
    pub target: String,
    /// Playback rate, or None for `--max-rate`.
    pub rate: Option<f64>,
    /// Per selected topic, in channel order (topics with nothing sent too).
    pub topics: Vec<TopicCount>,
    /// Passes over the window started (more than one with `--loop`).
    pub passes: u64,
    /// Wall time from the start of the first pass to the end.
    pub elapsed_s: f64,
    /// Worst, 99th-percentile and mean lateness in ms; None at `--max-rate`
    /// (there are no deadlines) or when nothing was sent.
    pub lateness_worst_ms: Option<f64>,
    pub lateness_p99_ms: Option<f64>,
    pub lateness_mean_ms: Option<f64>,
    /// The sink's own account: drops, clients, datagrams.
    pub sink: Vec<String>,
    /// Ground-truth topics of the file that were not sent.
    pub withheld_truth: Vec<String>,
    pub ending: Ending,
}

impl Tally {
    /// Messages over all topics.
    pub fn messages(&self) -> u64 {
        self.topics.iter().map(|t| t.messages).sum()
    }

    /// Stored bytes over all topics.
    pub fn bytes(&self) -> u64 {
        self.topics.iter().map(|t| t.bytes).sum()
    }

    /// The tally as printed: one line of totals, a table per topic, the
    /// lateness, the sink's account and what was withheld.
    pub fn text(&self) -> String {
        let mut s = String::new();
        let how = match self.ending {
            Ending::Finished => "replayed",
            Ending::Interrupted => "interrupted (Ctrl-C) after replaying",
            Ending::OutputClosed => "output closed after replaying",
        };
        let rate = match self.rate {
            Some(r) => format!("{}x", trim_float(r)),
            None => "max rate".into(),
        };
        let passes = if self.passes == 1 {
            String::new()
        } else {
            format!(", {} passes", self.passes)
        };
        let _ = writeln!(
            s,
            "{how} {} to {}: {} messages, {} in {:.3} s ({rate}{passes})",
            self.file,
            self.target,
            self.messages(),
            human_bytes(self.bytes()),
            self.elapsed_s
        );
        let width = self
            .topics
            .iter()
            .map(|t| t.topic.len())
            .max()
            .unwrap_or(5)
            .max(5);
        let _ = writeln!(
            s,
            "  {:width$}  {:>9}  {:>10}",
            "topic", "messages", "bytes"
        );
        for t in &self.topics {
            let _ = writeln!(
                s,
                "  {:width$}  {:>9}  {:>10}",
                t.topic,
                t.messages,
                human_bytes(t.bytes)
            );
        }
        match (
            self.lateness_worst_ms,
            self.lateness_p99_ms,
            self.lateness_mean_ms,
        ) {
            (Some(w), Some(p), Some(m)) => {
                let _ = writeln!(
                    s,
                    "lateness: worst {w:.3} ms, p99 {p:.3} ms, mean {m:.3} ms (behind each message's deadline)"
                );
            }
            _ if self.rate.is_none() => {
                let _ = writeln!(s, "lateness: none measured (--max-rate has no deadlines)");
            }
            _ => {}
        }
        for line in &self.sink {
            let _ = writeln!(s, "{line}");
        }
        if !self.withheld_truth.is_empty() {
            let _ = writeln!(
                s,
                "not sent: {} (ground truth; --include-truth sends it)",
                self.withheld_truth.join(", ")
            );
        }
        s
    }
}

/// `1.5` as `1.5`, `10.0` as `10`.
pub(crate) fn trim_float(v: f64) -> String {
    let s = format!("{v}");
    s.strip_suffix(".0").map(str::to_string).unwrap_or(s)
}

/// Bytes in B, kB or MB (decimal, as `crackrig simulate` reports sizes).
pub fn human_bytes(b: u64) -> String {
    if b < 1000 {
        format!("{b} B")
    } else if b < 1_000_000 {
        format!("{:.1} kB", b as f64 / 1e3)
    } else {
        format!("{:.2} MB", b as f64 / 1e6)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn buckets_are_contiguous_and_tight() {
        let mut last_top = None;
        for i in 0..BUCKETS {
            let top = bucket_top(i);
            if let Some(prev) = last_top {
                assert!(top > prev, "bucket {i}");
            }
            assert_eq!(bucket(top), i, "top of bucket {i} = {top}");
            if top < u64::MAX {
                assert_eq!(bucket(top + 1), i + 1);
            }
            last_top = Some(top);
        }
        assert_eq!(bucket_top(BUCKETS - 1), u64::MAX);
        // Relative width of a bucket stays within 1/32.
        for v in [100u64, 12_345, 9_999_999, 1 << 40] {
            let i = bucket(v);
            let low = if i == 0 { 0 } else { bucket_top(i - 1) + 1 };
            assert!((bucket_top(i) - low) as f64 <= v as f64 / 32.0 + 1.0, "{v}");
        }
    }

    #[test]
    fn quantiles_of_a_known_sample() {
        let mut l = Lateness::default();
        assert_eq!(l.quantile(0.99), Duration::ZERO);
        for us in 1..=1000u64 {
            l.record(Duration::from_micros(us));
        }
        assert_eq!(l.count(), 1000);
        assert_eq!(l.worst(), Duration::from_micros(1000));
        let p99 = l.quantile(0.99).as_secs_f64() * 1e6;
        assert!((990.0..=990.0 * 1.032).contains(&p99), "{p99}");
        let p50 = l.quantile(0.5).as_secs_f64() * 1e6;
        assert!((500.0..=500.0 * 1.032).contains(&p50), "{p50}");
        assert_eq!(l.quantile(1.0), l.worst());
        let mean = l.mean().as_secs_f64() * 1e6;
        assert!((mean - 500.5).abs() < 1e-3, "{mean}");
        // One huge outlier moves the worst, not the p99.
        l.record(Duration::from_secs(3600));
        assert_eq!(l.worst(), Duration::from_secs(3600));
        assert!(l.quantile(0.99) < Duration::from_millis(2));
    }

    #[test]
    fn tally_text_names_topics_and_lateness() {
        let r = Tally {
            file: "a.mcap".into(),
            target: "stdout (ndjson)".into(),
            rate: Some(10.0),
            topics: vec![TopicCount {
                topic: "/rig/probes".into(),
                messages: 3,
                bytes: 1500,
            }],
            passes: 1,
            elapsed_s: 1.0,
            lateness_worst_ms: Some(0.5),
            lateness_p99_ms: Some(0.25),
            lateness_mean_ms: Some(0.1),
            sink: vec![],
            withheld_truth: vec!["/truth/state".into()],
            ending: Ending::Finished,
        };
        let t = r.text();
        assert!(
            t.starts_with(
                "replayed a.mcap to stdout (ndjson): 3 messages, 1.5 kB in 1.000 s (10x)"
            ),
            "{t}"
        );
        assert!(t.contains("/rig/probes          3      1.5 kB"), "{t}");
        assert!(t.contains("worst 0.500 ms, p99 0.250 ms"), "{t}");
        assert!(t.contains("not sent: /truth/state"), "{t}");
    }
}
