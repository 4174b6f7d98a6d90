//! The plan of a replay: which channels play, the log-time window, and what
//! the pacing loop must know before the first message is sent (the reorder
//! lag, the first and last log time played, how many messages). A complete
//! file whose summary indexes its chunks is planned from the summary and at
//! most a few chunks at the window's ends, so that a replay of a 1 GB file
//! starts at once; a file without one (incomplete, a prefix), or a replay
//! asked to `--check`, is planned by a first pass that reads every chunk,
//! which also refuses a damaged file before anything is sent.

use std::collections::HashMap;

use super::options::check_start_offset;
use super::{Channel, Format, ReplayOptions, Selection};
use crate::error::{Error, Result};
use crate::record::{ChunkSpan, Recording, SCHEMA_PROBES};

/// The channels to play and what the plan found.
pub(super) struct Plan {
    pub channels: Vec<Channel>,
    pub by_topic: HashMap<String, usize>,
    pub withheld: Vec<String>,
    pub window_start: u64,
    /// Exclusive; u64::MAX without `--duration`.
    pub window_end: u64,
    /// See the module documentation of `replay`.
    pub lag: u64,
    pub messages: u64,
    /// Whether `messages` is an estimate (see [`from_summary`]).
    pub estimated: bool,
    pub first_ns: u64,
    pub last_ns: u64,
    /// The largest message played, if the plan read them all (the first
    /// pass); without it the UDP sink checks each message as it goes.
    pub max_message: Option<usize>,
}

impl Plan {
    /// The message count for the note line.
    pub fn messages_text(&self) -> String {
        if self.estimated {
            format!(
                "about {} messages (estimated from the summary; --check counts them)",
                self.messages
            )
        } else {
            format!("{} messages", self.messages)
        }
    }
}

pub(super) fn plan(rec: &Recording, opts: &ReplayOptions) -> Result<Plan> {
    let (channels, withheld, counted) = select_channels(rec, opts)?;
    let (window_start, window_end) = window(rec, opts)?;
    let by_topic: HashMap<String, usize> = channels
        .iter()
        .enumerate()
        .map(|(i, c)| (c.topic.clone(), i))
        .collect();
    let mut p = Plan {
        channels,
        by_topic,
        withheld,
        window_start,
        window_end,
        lag: 0,
        messages: 0,
        estimated: false,
        first_ns: u64::MAX,
        last_ns: 0,
        max_message: None,
    };
    match rec.chunk_spans() {
        // A file with messages but no chunk may hold them outside chunks,
        // where no index finds them.
        Some(spans) if !opts.check && (counted == 0 || !spans.is_empty()) => {
            from_summary(rec, &mut p, &spans, counted)?
        }
        _ => first_pass(rec, &mut p)?,
    }
    if p.messages == 0 {
        return Err(nothing_in_window(rec, &p));
    }
    Ok(p)
}

/// The channels the topic options and the format select, the truth topics
/// withheld, and the messages of the selected channels in the whole file;
/// an error when the selection is empty or CSV would get more than one.
fn select_channels(
    rec: &Recording,
    opts: &ReplayOptions,
) -> Result<(Vec<Channel>, Vec<String>, u64)> {
    let csv = opts.to.format() == Some(Format::Csv);
    let infos = rec.channels();
    let topics: Vec<&str> = infos.iter().map(|i| i.topic.as_str()).collect();
    let listing = || topics.join(", ");
    if let Some(p) = opts.topics.unmatched_include(&topics) {
        return Err(Error::Unsuitable {
            path: p.quoted(),
            problem: format!(
                "matches no topic of {} (its topics: {})",
                rec.path().display(),
                listing()
            ),
        });
    }
    let schemas = rec.schemas()?;
    let mut channels = Vec::new();
    let mut withheld = Vec::new();
    // Messages of the played channels in the whole file (the statistics').
    let mut counted = 0u64;
    for info in &infos {
        match opts.topics.select(&info.topic) {
            Selection::Played => {}
            Selection::Withheld => {
                withheld.push(info.topic.clone());
                continue;
            }
            Selection::NotListed | Selection::Excluded => continue,
        }
        if csv && info.schema_name != SCHEMA_PROBES {
            continue;
        }
        counted += info.message_count;
        let schema = schemas.iter().find(|s| s.name == info.schema_name);
        channels.push(Channel {
            id: info.id,
            topic: info.topic.clone(),
            schema_name: info.schema_name.clone(),
            schema_encoding: schema.map(|s| s.encoding.clone()).unwrap_or_default(),
            schema_data: schema.map(|s| s.data.clone()).unwrap_or_default(),
            message_encoding: info.message_encoding.clone(),
        });
    }
    if channels.is_empty() {
        let why = if csv {
            format!("--format csv writes {SCHEMA_PROBES} channels and none is selected")
        } else if !withheld.is_empty()
            && (!opts.topics.include.is_empty() || infos.len() == withheld.len())
        {
            format!(
                "only ground truth ({}) is selected; --include-truth sends it",
                withheld.join(", ")
            )
        } else {
            "the topic options select none of them".into()
        };
        return Err(Error::Unsuitable {
            path: rec.path().display().to_string(),
            problem: format!("nothing to replay: {why} (its topics: {})", listing()),
        });
    }
    if csv && channels.len() > 1 {
        return Err(Error::Conflict {
            settings: "--format csv".into(),
            message: format!(
                "writes one probe topic and {} are selected ({}): choose one with --topics",
                channels.len(),
                channels
                    .iter()
                    .map(|c| c.topic.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        });
    }

    Ok((channels, withheld, counted))
}

/// The log-time window played: from the start plus `--start-offset`, for
/// `--duration` (exclusive end; `u64::MAX` without one).
fn window(rec: &Recording, opts: &ReplayOptions) -> Result<(u64, u64)> {
    let length_s = rec.duration_s();
    let offset = check_start_offset(opts.start_offset_s, Some(length_s))?;
    let window_start = rec
        .start_ns()
        .saturating_add(crate::record::proto::ns_from_s(offset));
    let window_end = opts.duration_s.map_or(u64::MAX, |d| {
        window_start.saturating_add(crate::record::proto::ns_from_s(d))
    });

    Ok((window_start, window_end))
}

/// Why a plan with no message in its window replays nothing.
fn nothing_in_window(rec: &Recording, p: &Plan) -> Error {
    Error::Unsuitable {
        path: rec.path().display().to_string(),
        problem: format!(
            "nothing to replay: no message of {} has a log time from {:.3} s to {}",
            p.channels
                .iter()
                .map(|c| c.topic.as_str())
                .collect::<Vec<_>>()
                .join(", "),
            p.window_start as f64 * 1e-9,
            if p.window_end == u64::MAX {
                "the end".to_string()
            } else {
                format!("{:.3} s", p.window_end as f64 * 1e-9)
            }
        ),
    }
}

/// Reads every message: exact counts, bounds, lag and largest message, and
/// every chunk's CRC checked, so a damaged file fails here, before anything
/// is sent.
fn first_pass(rec: &Recording, p: &mut Plan) -> Result<()> {
    let mut max_seen: Option<u64> = None;
    let mut max_message = 0;
    for m in rec.messages() {
        let m = m?;
        if !p.by_topic.contains_key(&m.topic) {
            continue;
        }
        let t = m.log_time_ns;
        if let Some(seen) = max_seen {
            p.lag = p.lag.max(seen.saturating_sub(t));
        }
        max_seen = Some(max_seen.map_or(t, |s| s.max(t)));
        if t >= p.window_start && t < p.window_end {
            p.messages += 1;
            p.first_ns = p.first_ns.min(t);
            p.last_ns = p.last_ns.max(t);
            max_message = max_message.max(m.data.len());
        }
    }
    p.max_message = Some(max_message);
    Ok(())
}

/// Plans from the summary without reading the data section, but for the
/// chunks that hold the first and last message played.
///
/// - The lag is bounded by the chunk indexes: a message of chunk i is at
///   least its chunk's start time, and every message before it in file order
///   is at most the latest end time of the chunks up to i, so
///   lag <= max_i (max_{j<=i} end_j - start_i), which also covers disorder
///   within a chunk (j = i). A bound larger than the true lag only holds
///   messages in the heap longer (at most that much log time, about one
///   chunk for our files, which are in log-time order chunk to chunk); the
///   order they leave in is the same.
/// - The first and last log time played must be exact: the loop schedule
///   starts the next pass `loop_delay_s` after `last_ns`, and the note states
///   them. The chunk indexes span all channels, so the chunks are read in
///   order of their start (end) times until no unread chunk can hold an
///   earlier (later) played message: for our files, the first and the last
///   chunk.
/// - The count of the whole file is the statistics'. A window's count would
///   need a message index read per chunk and channel, thousands of reads on
///   a long file; the note only shows it, so it is estimated from the
///   window's share of the recording's log time, and says so.
fn from_summary(rec: &Recording, p: &mut Plan, spans: &[ChunkSpan], counted: u64) -> Result<()> {
    let mut latest_end: Option<u64> = None;
    for s in spans {
        let end = latest_end.map_or(s.end_ns, |e| e.max(s.end_ns));
        latest_end = Some(end);
        p.lag = p.lag.max(end.saturating_sub(s.start_ns));
    }
    let (ws, we) = (p.window_start, p.window_end);
    let overlaps = |s: &&ChunkSpan| s.end_ns >= ws && s.start_ns < we;
    let played = |t: u64, topic: &str| t >= ws && t < we && p.by_topic.contains_key(topic);

    let mut by_start: Vec<&ChunkSpan> = spans.iter().filter(overlaps).collect();
    by_start.sort_by_key(|s| s.start_ns);
    let mut first: Option<u64> = None;
    for s in by_start {
        if first.is_some_and(|f| s.start_ns >= f) {
            break;
        }
        for m in rec.chunk_messages(s)? {
            let m = m?;
            if played(m.log_time_ns, &m.topic) {
                first = Some(first.map_or(m.log_time_ns, |f| f.min(m.log_time_ns)));
            }
        }
    }
    let Some(first) = first else {
        // No played message in the window: plan() says so.
        return Ok(());
    };
    let mut by_end: Vec<&ChunkSpan> = spans.iter().filter(overlaps).collect();
    by_end.sort_by_key(|s| std::cmp::Reverse(s.end_ns));
    let mut last = first;
    for s in by_end {
        if s.end_ns <= last {
            break;
        }
        for m in rec.chunk_messages(s)? {
            let m = m?;
            if played(m.log_time_ns, &m.topic) {
                last = last.max(m.log_time_ns);
            }
        }
    }
    p.first_ns = first;
    p.last_ns = last;
    let (start, end) = (rec.start_ns(), rec.end_ns());
    if ws <= start && we > end {
        p.messages = counted;
    } else {
        // The window's share of the recording's log time, at least the one
        // message found in it.
        let share =
            (we.min(end).saturating_sub(ws)) as f64 / end.saturating_sub(start).max(1) as f64;
        p.messages = ((counted as f64 * share).round() as u64).clamp(1, counted.max(1));
        p.estimated = true;
    }
    Ok(())
}
