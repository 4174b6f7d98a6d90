//! `crackrig replay`: plays a recording back as if the rig were running, so
//! that a monitoring pipeline under test receives the probe stream live.
//! This module owns the options (modelled on `ros2 bag play`), the choice of
//! topics and time window, the order of playback and the pacing loop; the
//! sinks ([`stdout`], [`udp`], [`ws`]) say how a message leaves.
//!
//! Playback is in log-time order. Our writer stores a probe block when it is
//! full, stamped with its first sample, so file order is not log-time
//! order. The [`plan`] bounds how far any message comes after a
//! later-stamped one (the reorder lag: from the summary's chunk indexes, at
//! most a chunk's span of log time for our files; measured by a first pass
//! over a file without a summary or with `--check`); each pass then streams
//! the file through a heap that holds only the messages within that lag.
//! Memory stays at one reorder window, not the whole recording.
//!
//! Every chunk's CRC is checked before any of its records is used. Without
//! `--check` a damaged chunk met during the replay ends it with
//! [`Error::Damaged`] naming the chunk's byte offset, after what came before
//! it was sent; with `--check` every chunk is read before the first message
//! is sent, so a damaged file sends nothing.
//!
//! Ground truth (`/truth/...`) is withheld unless `--include-truth`: the
//! pipeline under test must not see the answer. A file without a footer
//! (still being written, cut short) is refused unless `--allow-incomplete`,
//! which plays its intact prefix and says so.

pub mod decode;
pub mod pacing;
mod plan;
pub mod stats;
pub mod stdout;
pub mod udp;
pub mod ws;

use std::collections::BinaryHeap;
use std::fmt;
use std::io::Write;
use std::net::{SocketAddr, ToSocketAddrs};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};
use std::time::{Duration, Instant};

pub use stats::{Ending, Report, TopicCount};

use crate::error::{Error, Result, check_positive, check_range};
use crate::record::{RecordMessage, Recording};
use pacing::Pacer;
use plan::{Plan, plan};
use stats::Lateness;

/// Slowest and fastest `--rate`.
pub const RATE_MIN: f64 = 0.01;
pub const RATE_MAX: f64 = 1000.0;
/// Longest `--delay` between loops, in seconds.
pub const DELAY_MAX_S: f64 = 3600.0;
/// Longest `--duration`, in seconds (about 30 years).
pub const DURATION_MAX_S: f64 = 1e9;
/// Port of `--to ws` without one (the Foxglove app's default).
pub const DEFAULT_WS_PORT: u16 = 8765;
/// Port of `--to udp` without one.
pub const DEFAULT_UDP_PORT: u16 = 8766;
/// Messages the reader thread may read ahead of the pacing loop.
const READ_AHEAD: usize = 256;
/// Messages the reader hands over at a time: one hand-over per message
/// cost a tenth of a replay at `--max-rate` in waking the other thread.
const BATCH: usize = 64;
/// Topics under this prefix are ground truth.
pub const TRUTH_PREFIX: &str = "/truth/";

/// One channel as replayed: what a sink needs to describe and decode it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Channel {
    /// Channel id in the recording.
    pub id: u16,
    pub topic: String,
    /// Package-qualified message name (empty without a schema).
    pub schema_name: String,
    /// `protobuf` for ours.
    pub schema_encoding: String,
    /// The schema as embedded in the file (a FileDescriptorSet for protobuf).
    pub schema_data: Vec<u8>,
    pub message_encoding: String,
}

/// What a sink made of a message.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Delivery {
    /// Delivered, queued or (for lossy sinks) counted as dropped.
    Sent,
    /// The consumer has gone for good (a closed pipe): the replay ends.
    Closed,
}

/// Where replayed messages go. Each message is encoded before its deadline
/// and sent at it, so that decoding and formatting (a probe block as JSON)
/// do not count against the clock.
pub trait Sink {
    /// Blocks until the sink wants messages (a WebSocket client has
    /// subscribed, with `--wait-for-subscriber`); false if `stop` was set.
    fn wait_ready(&mut self, _stop: &AtomicBool) -> bool {
        true
    }
    /// Encodes one message of channel `index` into `out` (cleared first).
    fn encode(
        &mut self,
        index: usize,
        channel: &Channel,
        message: &RecordMessage,
        out: &mut Vec<u8>,
    ) -> Result<()>;
    /// Sends what [`Self::encode`] made of the message of `channel`.
    fn send(&mut self, channel: &Channel, encoded: &[u8]) -> Result<Delivery>;
    /// Flushes and lets consumers receive what is queued.
    fn finish(&mut self) -> Result<Delivery>;
    /// The sink's own account for the report (drops, clients, bytes).
    fn account(&self) -> Vec<String>;
}

/// Where `--to` sends the replay.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Target {
    Stdout,
    Udp(SocketAddr),
    Ws(SocketAddr),
}

impl Target {
    /// Parses `stdout`, `udp://HOST:PORT` or `ws://HOST:PORT`. A missing
    /// host is loopback (127.0.0.1), a missing port the default
    /// ([`DEFAULT_UDP_PORT`], [`DEFAULT_WS_PORT`]); `udp` and `ws` alone
    /// take both defaults.
    pub fn parse(s: &str) -> Result<Target> {
        let bad = || Error::unknown("--to", s, &["stdout", "udp://HOST:PORT", "ws://HOST:PORT"]);
        let (scheme, rest) = match s {
            "stdout" | "-" => return Ok(Target::Stdout),
            "udp" | "ws" => (s, ""),
            _ => s.split_once("://").ok_or_else(bad)?,
        };
        let rest = rest.strip_suffix('/').unwrap_or(rest);
        match scheme {
            "udp" => {
                let addr = resolve(s, rest, DEFAULT_UDP_PORT)?;
                if addr.port() == 0 {
                    return Err(Error::range(
                        "--to udp port",
                        0,
                        "must be between 1 and 65535 (the receiver's port)",
                    ));
                }
                Ok(Target::Udp(addr))
            }
            "ws" => Ok(Target::Ws(resolve(s, rest, DEFAULT_WS_PORT)?)),
            _ => Err(bad()),
        }
    }
}

impl fmt::Display for Target {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Target::Stdout => write!(f, "stdout"),
            Target::Udp(a) => write!(f, "udp://{a}"),
            Target::Ws(a) => write!(f, "ws://{a}"),
        }
    }
}

/// `HOST:PORT`, `[V6]:PORT`, `HOST`, `:PORT` or nothing, to one address.
fn resolve(whole: &str, hostport: &str, default_port: u16) -> Result<SocketAddr> {
    let (host, port) = if let Some(r) = hostport.strip_prefix('[') {
        let (h, after) = r.split_once(']').ok_or_else(|| Error::Parse {
            context: format!("--to = {whole:?}"),
            message: "an IPv6 address in [...] lacks its closing ]".into(),
        })?;
        (h, after.strip_prefix(':'))
    } else {
        match hostport.rsplit_once(':') {
            Some((h, p)) => (h, Some(p)),
            None => (hostport, None),
        }
    };
    let port = match port {
        None | Some("") => default_port,
        Some(p) => p.parse::<u16>().map_err(|_| {
            Error::range("--to port", p, "must be a whole number between 0 and 65535")
        })?,
    };
    let host = if host.is_empty() { "127.0.0.1" } else { host };
    let mut addrs = (host, port).to_socket_addrs().map_err(|e| Error::Parse {
        context: format!("--to = {whole:?}"),
        message: format!("cannot resolve host {host:?}: {e}"),
    })?;
    addrs.next().ok_or_else(|| Error::Parse {
        context: format!("--to = {whole:?}"),
        message: format!("host {host:?} has no address"),
    })
}

/// How `--to stdout` writes messages.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// One JSON object per message.
    Ndjson,
    /// One row per probe sample.
    Csv,
}

impl Format {
    pub fn parse(s: &str) -> Result<Format> {
        match s {
            "ndjson" => Ok(Format::Ndjson),
            "csv" => Ok(Format::Csv),
            _ => Err(Error::unknown("--format", s, &["ndjson", "csv"])),
        }
    }
}

/// The options of `crackrig replay`, as given on the command line; [`run`]
/// checks them.
#[derive(Debug, Clone)]
pub struct ReplayOptions {
    pub file: PathBuf,
    /// Log seconds per wall second ([`RATE_MIN`] to [`RATE_MAX`]).
    pub rate: f64,
    /// No pacing: as fast as the sink takes the messages.
    pub max_rate: bool,
    /// Start again at the end, `delay_s` later.
    pub looping: bool,
    pub delay_s: f64,
    /// Seconds of log time skipped from the recording's first message.
    pub start_offset_s: f64,
    /// Seconds of log time played from the start offset (None: to the end).
    pub duration_s: Option<f64>,
    /// Topics to play (globs, or regexes after `re:`); empty: all.
    pub topics: Vec<String>,
    /// Topics not to play, same syntax.
    pub exclude_topics: Vec<String>,
    /// Also play `/truth/...`.
    pub include_truth: bool,
    /// Play the intact prefix of a file that is not complete.
    pub allow_incomplete: bool,
    /// Read every chunk before sending anything, so that a damaged file
    /// sends nothing (see [`plan`]).
    pub check: bool,
    /// `stdout`, `udp://HOST:PORT` or `ws://HOST:PORT`.
    pub to: String,
    /// `ndjson` or `csv` (stdout only).
    pub format: String,
    /// With `--to ws`: start once a client has subscribed.
    pub wait_for_subscriber: bool,
    /// No notes and no report on stderr.
    pub quiet: bool,
}

impl Default for ReplayOptions {
    fn default() -> Self {
        ReplayOptions {
            file: PathBuf::new(),
            rate: 1.0,
            max_rate: false,
            looping: false,
            delay_s: 0.0,
            start_offset_s: 0.0,
            duration_s: None,
            topics: Vec::new(),
            exclude_topics: Vec::new(),
            include_truth: false,
            allow_incomplete: false,
            check: false,
            to: "stdout".into(),
            format: "ndjson".into(),
            wait_for_subscriber: false,
            quiet: false,
        }
    }
}

/// A topic pattern: a glob (`/rig/*`, where `*` stays within one level and
/// `**` crosses levels) or, after `re:`, a regular expression searched in
/// the topic (anchor it with `^...$`).
#[derive(Debug, Clone)]
struct Pattern {
    option: &'static str,
    text: String,
    matcher: Matcher,
}

#[derive(Debug, Clone)]
enum Matcher {
    Glob(globset::GlobMatcher),
    Regex(regex::Regex),
}

impl Pattern {
    fn parse(option: &'static str, text: &str) -> Result<Pattern> {
        let bad = |kind: &str, e: String| Error::Parse {
            context: format!("{option} = {text:?}"),
            message: format!("not a valid {kind}: {e}"),
        };
        let matcher = match text.strip_prefix("re:") {
            Some(re) => Matcher::Regex(
                regex::Regex::new(re).map_err(|e| bad("regular expression", e.to_string()))?,
            ),
            None => Matcher::Glob(
                globset::GlobBuilder::new(text)
                    .literal_separator(true)
                    .build()
                    .map_err(|e| bad("glob", e.kind().to_string()))?
                    .compile_matcher(),
            ),
        };
        Ok(Pattern {
            option,
            text: text.to_string(),
            matcher,
        })
    }

    fn matches(&self, topic: &str) -> bool {
        match &self.matcher {
            Matcher::Glob(g) => g.is_match(topic),
            Matcher::Regex(r) => r.is_match(topic),
        }
    }
}

/// Why a topic is or is not played.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Selection {
    Played,
    /// No `--topics` pattern matches it.
    NotListed,
    /// An `--exclude-topics` pattern matches it.
    Excluded,
    /// Ground truth, without `--include-truth`.
    Withheld,
}

/// `--topics`, `--exclude-topics` and `--include-truth` together.
#[derive(Debug, Clone)]
pub struct TopicFilter {
    include: Vec<Pattern>,
    exclude: Vec<Pattern>,
    include_truth: bool,
}

impl TopicFilter {
    pub fn new(include: &[String], exclude: &[String], include_truth: bool) -> Result<TopicFilter> {
        Ok(TopicFilter {
            include: include
                .iter()
                .map(|p| Pattern::parse("--topics", p))
                .collect::<Result<_>>()?,
            exclude: exclude
                .iter()
                .map(|p| Pattern::parse("--exclude-topics", p))
                .collect::<Result<_>>()?,
            include_truth,
        })
    }

    pub fn select(&self, topic: &str) -> Selection {
        if !self.include.is_empty() && !self.include.iter().any(|p| p.matches(topic)) {
            Selection::NotListed
        } else if self.exclude.iter().any(|p| p.matches(topic)) {
            Selection::Excluded
        } else if is_truth(topic) && !self.include_truth {
            Selection::Withheld
        } else {
            Selection::Played
        }
    }

    /// The first `--topics` pattern that matches none of `topics`.
    fn unmatched_include<'a>(&'a self, topics: &[&str]) -> Option<&'a Pattern> {
        self.include
            .iter()
            .find(|p| !topics.iter().any(|t| p.matches(t)))
    }
}

/// Whether a topic is ground truth.
pub fn is_truth(topic: &str) -> bool {
    topic.starts_with(TRUTH_PREFIX) || topic == "/truth"
}

/// The Ctrl-C flag, installed once per process: the first Ctrl-C asks the
/// replay to stop and report, a second one exits at once (for a replay
/// stuck writing to a consumer that does not read).
pub fn ctrl_c_flag() -> Arc<AtomicBool> {
    static FLAG: OnceLock<Arc<AtomicBool>> = OnceLock::new();
    FLAG.get_or_init(|| {
        let flag = Arc::new(AtomicBool::new(false));
        let f = flag.clone();
        // Without a handler (one already installed) Ctrl-C keeps its default.
        let _ = ctrlc::set_handler(move || {
            if f.swap(true, Ordering::SeqCst) {
                std::process::exit(130);
            }
        });
        flag
    })
    .clone()
}

/// Replays `opts.file` with Ctrl-C handling, writing notes and the final
/// report to `notes` (stderr in the binary). See the module documentation.
pub fn run(opts: &ReplayOptions, notes: &mut dyn Write) -> Result<Report> {
    let stop = ctrl_c_flag();
    run_until(opts, notes, &stop)
}

/// Checked options: everything that can be said before the file is read.
struct Checked {
    rate: Option<f64>,
    delay: Duration,
    target: Target,
    format: Format,
    filter: TopicFilter,
}

fn check(opts: &ReplayOptions) -> Result<Checked> {
    let rate = if opts.max_rate {
        None
    } else {
        Some(check_range("--rate", opts.rate, RATE_MIN, RATE_MAX, "")?)
    };
    let delay = check_range("--delay", opts.delay_s, 0.0, DELAY_MAX_S, "s")?;
    if let Some(d) = opts.duration_s {
        check_positive("--duration", d, DURATION_MAX_S, "s")?;
    }
    if !(opts.start_offset_s.is_finite() && opts.start_offset_s >= 0.0) {
        return Err(Error::range(
            "--start-offset",
            opts.start_offset_s,
            "must be 0 or more seconds (and within the recording)",
        ));
    }
    let target = Target::parse(&opts.to)?;
    let format = Format::parse(&opts.format)?;
    if format == Format::Csv && target != Target::Stdout {
        return Err(Error::Parse {
            context: "--format csv".into(),
            message: format!(
                "applies to --to stdout only; {target} sends each message's stored protobuf bytes"
            ),
        });
    }
    if opts.wait_for_subscriber && !matches!(target, Target::Ws(_)) {
        return Err(Error::Parse {
            context: "--wait-for-subscriber".into(),
            message: format!("applies to --to ws only, not to {target}"),
        });
    }
    Ok(Checked {
        rate,
        delay: Duration::from_secs_f64(delay),
        target,
        format,
        filter: TopicFilter::new(&opts.topics, &opts.exclude_topics, opts.include_truth)?,
    })
}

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
struct Player<'a> {
    plan: &'a Plan,
    sink: &'a mut dyn Sink,
    pacer: Pacer,
    stop: &'a AtomicBool,
    counts: Vec<TopicCount>,
    lateness: Lateness,
    /// The message being sent, as the sink encoded it.
    encoded: Vec<u8>,
}

impl Player<'_> {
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

fn open_sink(
    c: &Checked,
    plan: &Plan,
    opts: &ReplayOptions,
    notes: &mut dyn Write,
) -> Result<Box<dyn Sink>> {
    let flush_each = c.rate.is_some();
    Ok(match c.target {
        Target::Stdout => match c.format {
            Format::Ndjson => Box::new(stdout::NdjsonSink::new(
                std::io::stdout().lock(),
                &plan.channels,
                flush_each,
            )?),
            Format::Csv => Box::new(stdout::CsvSink::new(std::io::stdout().lock(), flush_each)),
        },
        Target::Udp(addr) => Box::new(udp::UdpSink::new(addr, &plan.channels, plan.max_message)?),
        Target::Ws(addr) => {
            let name = format!(
                "crackrig replay {}",
                opts.file
                    .file_name()
                    .map_or_else(String::new, |n| n.to_string_lossy().into_owned())
            );
            let sink = ws::WsSink::start(addr, &plan.channels, &name)?;
            let url = format!("ws://{}", sink.local_addr());
            note(
                notes,
                opts,
                &format!(
                    "Foxglove WebSocket server on {url} (subprotocol {}): in Foxglove, Open connection > Foxglove WebSocket > {url}",
                    ws::SUBPROTOCOL
                ),
            );
            Box::new(sink)
        }
    })
}

fn note(notes: &mut dyn Write, opts: &ReplayOptions, text: &str) {
    if !opts.quiet {
        let _ = writeln!(notes, "{text}");
        let _ = notes.flush();
    }
}

/// [`run`] with a stop flag of the caller's (tests, embedding).
pub fn run_until(opts: &ReplayOptions, notes: &mut dyn Write, stop: &AtomicBool) -> Result<Report> {
    let c = check(opts)?;
    let rec = Recording::open_prefix(&opts.file)?;
    let shown = opts.file.display().to_string();
    if !rec.is_complete() {
        let problem = rec.problem().unwrap_or("no footer");
        if !opts.allow_incomplete {
            return Err(Error::Incomplete {
                path: shown,
                problem: format!(
                    "{problem}; replay refuses an incomplete file: --allow-incomplete plays its intact prefix (up to the last intact chunk)"
                ),
            });
        }
        note(
            notes,
            opts,
            &format!(
                "warning: {shown} is not complete ({problem}): replaying its intact prefix, which holds {} messages up to {:.3} s (--allow-incomplete)",
                rec.message_count(),
                rec.end_ns() as f64 * 1e-9
            ),
        );
    }
    let plan = plan(&rec, &c, opts)?;
    let mut sink = open_sink(&c, &plan, opts, notes)?;
    let rate = match c.rate {
        Some(r) => format!("{}x", stats::trim_float(r)),
        None => "max rate".into(),
    };
    let target = match (&c.target, c.format) {
        (Target::Stdout, Format::Ndjson) => "stdout (ndjson)".to_string(),
        (Target::Stdout, Format::Csv) => "stdout (csv)".to_string(),
        (t, _) => t.to_string(),
    };
    note(
        notes,
        opts,
        &format!(
            "replaying {shown}: {} of {} topics, {}, log time {:.3} to {:.3} s, at {rate}{} to {target}",
            plan.channels.len(),
            rec.channels().len(),
            plan.messages_text(),
            plan.first_ns as f64 * 1e-9,
            plan.last_ns as f64 * 1e-9,
            if opts.looping { ", looping" } else { "" },
        ),
    );
    if opts.wait_for_subscriber {
        note(
            notes,
            opts,
            "waiting for a client to subscribe (--wait-for-subscriber)",
        );
    }

    let mut player = Player {
        plan: &plan,
        sink: sink.as_mut(),
        pacer: Pacer::new(c.rate, plan.window_start),
        stop,
        counts: plan
            .channels
            .iter()
            .map(|ch| TopicCount {
                topic: ch.topic.clone(),
                messages: 0,
                bytes: 0,
            })
            .collect(),
        lateness: Lateness::default(),
        encoded: Vec::new(),
    };
    let mut passes = 0u64;
    let mut t0 = None;
    let mut ending = Ending::Interrupted;
    // Only a replay asked to wait holds back for a subscriber; otherwise it
    // plays on schedule whether or not anyone is listening.
    if !opts.wait_for_subscriber || player.sink.wait_ready(stop) {
        ending = Ending::Finished;
        let mut start = Start::FirstMessage;
        loop {
            passes += 1;
            let end = player.pass(&rec, start)?;
            t0.get_or_insert(player.pacer.pass_start());
            if let Some(end) = end {
                ending = end;
                break;
            }
            if !opts.looping {
                break;
            }
            start = Start::At(
                player
                    .pacer
                    .next_pass_start(plan.last_ns, c.delay, Instant::now()),
            );
        }
    }
    let t0 = t0.unwrap_or_else(Instant::now);
    if player.sink.finish()? == Delivery::Closed {
        ending = Ending::OutputClosed;
    }
    let account = player.sink.account();
    let l = &player.lateness;
    let measured = |d: Duration| (l.count() > 0).then_some(d.as_secs_f64() * 1e3);
    let report = Report {
        file: shown,
        target,
        rate: c.rate,
        topics: player.counts,
        passes,
        elapsed_s: t0.elapsed().as_secs_f64(),
        lateness_worst_ms: measured(l.worst()),
        lateness_p99_ms: measured(l.quantile(0.99)),
        lateness_mean_ms: measured(l.mean()),
        sink: account,
        withheld_truth: plan.withheld.clone(),
        ending,
    };
    // A closed pipe ends quietly, as `yes | head` does.
    if ending != Ending::OutputClosed {
        note(notes, opts, report.text().trim_end());
    }
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn targets_default_to_loopback() {
        assert_eq!(Target::parse("stdout").unwrap(), Target::Stdout);
        let ws = |s: &str| match Target::parse(s).unwrap() {
            Target::Ws(a) => a.to_string(),
            t => panic!("{t:?}"),
        };
        assert_eq!(ws("ws"), "127.0.0.1:8765");
        assert_eq!(ws("ws://:9000"), "127.0.0.1:9000");
        assert_eq!(ws("ws://127.0.0.1:0/"), "127.0.0.1:0");
        assert_eq!(ws("ws://0.0.0.0:8765"), "0.0.0.0:8765");
        assert_eq!(ws("ws://[::1]:8765"), "[::1]:8765");
        assert_eq!(ws("ws://[::1]"), "[::1]:8765");
        match Target::parse("udp://127.0.0.1:5000").unwrap() {
            Target::Udp(a) => assert_eq!(a.to_string(), "127.0.0.1:5000"),
            t => panic!("{t:?}"),
        }
        match Target::parse("udp").unwrap() {
            Target::Udp(a) => assert_eq!(a.to_string(), "127.0.0.1:8766"),
            t => panic!("{t:?}"),
        }
    }

    #[test]
    fn bad_targets_name_the_option() {
        let e = Target::parse("tcp://x:1").unwrap_err().to_string();
        assert!(
            e.starts_with("--to = \"tcp://x:1\" is not known: use one of stdout"),
            "{e}"
        );
        let e = Target::parse("ws://127.0.0.1:99999")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("--to port = 99999 is out of range"), "{e}");
        let e = Target::parse("udp://127.0.0.1:0").unwrap_err().to_string();
        assert!(e.contains("must be between 1 and 65535"), "{e}");
        let e = Target::parse("ws://[::1:80").unwrap_err().to_string();
        assert!(e.contains("closing ]"), "{e}");
    }

    #[test]
    fn topic_patterns_globs_regexes_and_truth() {
        let f = TopicFilter::new(&["/rig/*".into()], &[], false).unwrap();
        assert_eq!(f.select("/rig/probes"), Selection::Played);
        assert_eq!(
            f.select("/rig/a/b"),
            Selection::NotListed,
            "* stays in one level"
        );
        assert_eq!(f.select("/truth/state"), Selection::NotListed);
        let f = TopicFilter::new(&[], &["re:^/rig/(key|rev)".into()], false).unwrap();
        assert_eq!(f.select("/rig/probes"), Selection::Played);
        assert_eq!(f.select("/rig/keyphasor"), Selection::Excluded);
        assert_eq!(f.select("/truth/crack"), Selection::Withheld);
        let f = TopicFilter::new(&["/**".into()], &[], true).unwrap();
        assert_eq!(f.select("/truth/crack"), Selection::Played);
        assert_eq!(f.select("/a/b/c"), Selection::Played);
        let e = TopicFilter::new(&["/rig/[".into()], &[], false)
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("--topics = \"/rig/[\": not a valid glob"),
            "{e}"
        );
        let e = TopicFilter::new(&[], &["re:(".into()], false)
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("--exclude-topics = \"re:(\": not a valid regular expression"),
            "{e}"
        );
    }

    #[test]
    fn options_are_checked_with_their_ranges() {
        let err = |o: ReplayOptions| check(&o).err().expect("an error").to_string();
        let e = err(ReplayOptions {
            rate: 0.0,
            ..Default::default()
        });
        assert_eq!(
            e,
            "--rate = 0 is out of range: must be between 0.01 and 1000"
        );
        let e = err(ReplayOptions {
            rate: f64::NAN,
            ..Default::default()
        });
        assert!(e.starts_with("--rate = NaN is out of range"), "{e}");
        let e = err(ReplayOptions {
            delay_s: -1.0,
            ..Default::default()
        });
        assert_eq!(
            e,
            "--delay = -1 is out of range: must be between 0 and 3600 s"
        );
        let e = err(ReplayOptions {
            duration_s: Some(0.0),
            ..Default::default()
        });
        assert!(
            e.starts_with("--duration = 0 is out of range: must be greater than 0"),
            "{e}"
        );
        let e = err(ReplayOptions {
            start_offset_s: -0.5,
            ..Default::default()
        });
        assert!(
            e.starts_with("--start-offset = -0.5 is out of range"),
            "{e}"
        );
        let e = err(ReplayOptions {
            format: "xml".into(),
            ..Default::default()
        });
        assert!(
            e.starts_with("--format = \"xml\" is not known: use one of ndjson, csv"),
            "{e}"
        );
        let e = err(ReplayOptions {
            format: "csv".into(),
            to: "udp://127.0.0.1:9".into(),
            ..Default::default()
        });
        assert!(
            e.starts_with("--format csv: applies to --to stdout only"),
            "{e}"
        );
        let e = err(ReplayOptions {
            wait_for_subscriber: true,
            ..Default::default()
        });
        assert!(e.contains("applies to --to ws only"), "{e}");
        // At --max-rate the rate is not looked at.
        assert!(
            check(&ReplayOptions {
                rate: 0.0,
                max_rate: true,
                ..Default::default()
            })
            .is_ok()
        );
    }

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
