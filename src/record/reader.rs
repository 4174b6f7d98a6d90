//! Reads a recording back: channels, metadata, attachments and messages in
//! file order. Shared by `crackdiag`, `crackrig info` and `crackrig replay`.
//!
//! The file is read into memory and walked record by record with checked
//! arithmetic; chunks are decompressed one at a time by the mcap crate's
//! sans-io reader, with their CRC checked before any record inside is used.
//! Corrupt or truncated input gives an error that names the byte offset and
//! the record, never a panic or a hang: every length read from the file is
//! checked against the bytes that are really there before the mcap crate
//! parses (and allocates for) a record. A file that is not MCAP at all is an
//! [`Error::Parse`]; a record that fails its framing or CRC is
//! [`Error::Damaged`].
//!
//! A file without a valid footer (still being written, or cut short) is
//! refused by [`Recording::open`] with [`Error::Incomplete`];
//! [`Recording::open_prefix`] reads its intact prefix instead, up to the last
//! intact chunk.

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use mcap::records::{Record, op};
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
use prost::Message as _;
use serde::Serialize;

use super::proto::{KeyphasorPulse, ProbeBlock, Revolution, TruthCrack, TruthState};
use super::{
    SCHEMA_KEYPHASOR, SCHEMA_PROBES, SCHEMA_REVOLUTION, SCHEMA_TRUTH_CRACK, SCHEMA_TRUTH_STATE,
};
use crate::error::{Error, Result};

/// Largest compressed or uncompressed chunk, and largest record inside a
/// chunk, that the reader accepts (our writer's chunks are about 1 MiB).
pub const CHUNK_LIMIT: usize = 256 * 1024 * 1024;

const MAGIC: &[u8] = mcap::MAGIC;
/// Opcode byte and u64 length that precede every record body.
const RECORD_HEAD: usize = 9;
/// Footer record (head + summary start, summary offset start, CRC) and end magic.
const FOOTER_RECORD: usize = RECORD_HEAD + 8 + 8 + 4;

/// One channel of a recording.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct ChannelInfo {
    pub id: u16,
    pub topic: String,
    /// Schema name (package-qualified message name); empty without a schema.
    pub schema_name: String,
    pub message_encoding: String,
    pub message_count: u64,
}

/// One attachment of a recording.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct AttachmentInfo {
    pub name: String,
    pub media_type: String,
    pub data: Vec<u8>,
}

/// One schema record: how the messages of the channels that name it are
/// encoded (for protobuf, `data` is a serialized FileDescriptorSet).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SchemaInfo {
    pub id: u16,
    pub name: String,
    pub encoding: String,
    pub data: Vec<u8>,
}

/// A message decoded by its schema name.
#[derive(Debug, Clone, PartialEq)]
pub enum Decoded {
    Probes(ProbeBlock),
    Keyphasor(KeyphasorPulse),
    Revolution(Revolution),
    TruthState(TruthState),
    TruthCrack(TruthCrack),
    /// A schema this crate does not know (the raw bytes are in the message).
    Other,
}

/// One message, with its raw bytes (for replay) and where it was published.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RecordMessage {
    pub topic: String,
    pub log_time_ns: u64,
    pub publish_time_ns: u64,
    pub sequence: u32,
    /// The serialized message, exactly as stored.
    pub data: Vec<u8>,
    pub schema_name: String,
}

impl RecordMessage {
    /// Decodes the message by its schema name; unknown schemas give
    /// [`Decoded::Other`].
    pub fn decode(&self) -> Result<Decoded> {
        let bytes = self.data.as_slice();
        let decoded = match self.schema_name.as_str() {
            SCHEMA_PROBES => ProbeBlock::decode(bytes).map(Decoded::Probes),
            SCHEMA_KEYPHASOR => KeyphasorPulse::decode(bytes).map(Decoded::Keyphasor),
            SCHEMA_REVOLUTION => Revolution::decode(bytes).map(Decoded::Revolution),
            SCHEMA_TRUTH_STATE => TruthState::decode(bytes).map(Decoded::TruthState),
            SCHEMA_TRUTH_CRACK => TruthCrack::decode(bytes).map(Decoded::TruthCrack),
            _ => return Ok(Decoded::Other),
        };
        decoded.map_err(|e| Error::Parse {
            context: format!("{} message {}", self.topic, self.sequence),
            message: format!(
                "not a valid {} (log time {} ns, {} bytes): {e}",
                self.schema_name,
                self.log_time_ns,
                self.data.len()
            ),
        })
    }
}

/// A recording opened for reading. See the module documentation.
pub struct Recording {
    path: PathBuf,
    data: Vec<u8>,
    /// End (exclusive) of the records that are read: the data end record of a
    /// complete file, or the end of the intact prefix.
    data_end: usize,
    complete: bool,
    /// Why the file is not complete (or what was cut off), if it is not.
    problem: Option<String>,
    library: String,
    profile: String,
    /// Channel definitions known before reading the data section (from the
    /// summary), by id.
    known: HashMap<u16, Arc<ChannelDef>>,
    channels: Vec<ChannelInfo>,
    /// (first, last) log time, or None without messages.
    bounds: Option<(u64, u64)>,
}

#[derive(Debug, Clone, PartialEq, Eq)]
struct ChannelDef {
    topic: String,
    schema_name: String,
    message_encoding: String,
}

impl std::fmt::Debug for Recording {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        // Without the file's bytes.
        f.debug_struct("Recording")
            .field("path", &self.path)
            .field("bytes", &self.data.len())
            .field("data_end", &self.data_end)
            .field("complete", &self.complete)
            .field("problem", &self.problem)
            .field("library", &self.library)
            .field("channels", &self.channels)
            .field("bounds", &self.bounds)
            .finish_non_exhaustive()
    }
}

impl Recording {
    /// Opens a complete recording: reads the file, checks the magic, the
    /// record framing, the footer and the summary (if present).
    pub fn open(path: &Path) -> Result<Recording> {
        Self::load(path, false)
    }

    /// Opens a recording that may be incomplete (still being written, or
    /// truncated): reads the messages up to the last intact chunk. A complete
    /// file opens as with [`Self::open`]. Only a file that is not MCAP at all
    /// is an error.
    pub fn open_prefix(path: &Path) -> Result<Recording> {
        Self::load(path, true)
    }

    /// The path the recording was read from.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Size of the file in bytes.
    pub fn bytes(&self) -> u64 {
        self.data.len() as u64
    }

    /// The whole file, as read (for [`super::doctor`]).
    pub fn file_bytes(&self) -> &[u8] {
        &self.data
    }

    /// The channels, by id, with their message counts.
    pub fn channels(&self) -> Vec<ChannelInfo> {
        self.channels.clone()
    }

    /// Messages over all channels.
    pub fn message_count(&self) -> u64 {
        self.channels.iter().map(|c| c.message_count).sum()
    }

    /// The library string of the MCAP header (who wrote the file).
    pub fn library(&self) -> &str {
        &self.library
    }

    /// The profile string of the MCAP header.
    pub fn profile(&self) -> &str {
        &self.profile
    }

    /// Whether the file has a valid footer and summary. A file still being
    /// written, or truncated, is not complete.
    pub fn is_complete(&self) -> bool {
        self.complete
    }

    /// Why the file is not complete, or None if it is.
    pub fn problem(&self) -> Option<&str> {
        self.problem.as_deref()
    }

    /// Log time of the first message in ns from t = 0 (0 without messages).
    pub fn start_ns(&self) -> u64 {
        self.bounds.map_or(0, |b| b.0)
    }

    /// Log time of the last message in ns from t = 0 (0 without messages).
    pub fn end_ns(&self) -> u64 {
        self.bounds.map_or(0, |b| b.1)
    }

    /// Time from the first to the last message, in seconds.
    pub fn duration_s(&self) -> f64 {
        (self.end_ns() - self.start_ns()) as f64 * 1e-9
    }

    /// The metadata records, in file order, as (name, entries).
    pub fn metadata(&self) -> Result<Vec<(String, BTreeMap<String, String>)>> {
        let mut out = Vec::new();
        self.top_level(op::METADATA, |rec| {
            if let Record::Metadata(m) = rec {
                out.push((m.name, m.metadata));
            }
        })?;
        Ok(out)
    }

    /// The attachments, in file order (their CRCs are checked).
    pub fn attachments(&self) -> Result<Vec<AttachmentInfo>> {
        let mut out = Vec::new();
        self.top_level(op::ATTACHMENT, |rec| {
            if let Record::Attachment { header, data, .. } = rec {
                out.push(AttachmentInfo {
                    name: header.name,
                    media_type: header.media_type,
                    data: data.into_owned(),
                });
            }
        })?;
        Ok(out)
    }

    /// The schema records of the channels, by schema id, with their data:
    /// what a reader needs to decode the messages without this crate's
    /// types (replay decodes and re-advertises them). Reads the data section
    /// only as far as it takes to meet the schema of every channel; schemas
    /// that no channel names may be missing.
    pub fn schemas(&self) -> Result<Vec<SchemaInfo>> {
        let wanted: std::collections::BTreeSet<&str> = self
            .channels
            .iter()
            .map(|c| c.schema_name.as_str())
            .filter(|n| !n.is_empty())
            .collect();
        let mut walker = Walker::new(self, self.data_end);
        walker.collected = Some(BTreeMap::new());
        let have_all = |w: &Walker<'_>| {
            let found = w.collected.as_ref().map_or(0, |c| {
                c.values()
                    .filter(|s| wanted.contains(s.name.as_str()))
                    .count()
            });
            found >= wanted.len()
        };
        while !have_all(&walker) {
            match walker.next() {
                Some(Ok(_)) => {}
                Some(Err(e)) => return Err(e),
                None => break,
            }
        }
        Ok(walker.collected.unwrap_or_default().into_values().collect())
    }

    /// The messages in file order. A decode or framing error is an `Err`
    /// item and ends the iteration.
    pub fn messages(&self) -> impl Iterator<Item = Result<RecordMessage>> + '_ {
        Walker::new(self, self.data_end).filter_map(|item| match item {
            Ok(Item::Message(m, _)) => Some(Ok(m)),
            Ok(Item::RecordDone) => None,
            Err(e) => Some(Err(e)),
        })
    }

    fn load(path: &Path, allow_prefix: bool) -> Result<Recording> {
        let data = std::fs::read(path).map_err(|e| Error::io(path, e))?;
        check_magic(path, &data)?;

        let mut rec = Recording {
            path: path.to_path_buf(),
            data_end: MAGIC.len(),
            complete: false,
            problem: None,
            library: String::new(),
            profile: String::new(),
            known: HashMap::new(),
            channels: Vec::new(),
            bounds: None,
            data,
        };
        let len = rec.data.len();

        // The data section: framing only, chunks are not decompressed here.
        let walk = walk_data_section(&rec.data);
        rec.data_end = walk.end;
        let has_header = walk.header.is_some();
        if let Some((profile, library)) = walk.header {
            rec.profile = profile;
            rec.library = library;
        }
        let footer = find_footer(&rec.data);
        let mut problem = match (&walk.problem, &footer) {
            (Some(p), _) => Some(p.clone()),
            (None, None) => Some(truncated_message(len)),
            (None, Some(_)) if !walk.saw_data_end => Some(format!(
                "no data end record before the footer at byte {}",
                walk.end
            )),
            _ => None,
        };
        // The summary, if the framing and the footer are sound.
        let mut summary = None;
        if let (None, Some((footer_at, footer))) = (&problem, footer) {
            match read_summary(&rec.data, footer_at, &footer, walk.end) {
                Ok(s) => summary = s,
                Err(message) => problem = Some(message),
            }
        }
        if !has_header && problem.is_none() {
            problem = Some("no header record at byte 8".into());
        }
        if let Some(p) = &problem
            && !allow_prefix
        {
            let hint = if p.starts_with("truncated") {
                String::new()
            } else {
                format!(
                    " ({} bytes, the intact records end at byte {})",
                    len, rec.data_end
                )
            };
            return Err(Error::Incomplete {
                path: path.display().to_string(),
                problem: format!("{p}{hint}"),
            });
        }
        rec.complete = problem.is_none();
        rec.problem = problem;

        match summary {
            // Statistics count the messages, unless the summary does not
            // list the channels they count.
            Some(s)
                if s.stats
                    .as_ref()
                    .is_some_and(|st| st.counts.keys().all(|id| s.channels.contains_key(id))) =>
            {
                let stats = s.stats.unwrap_or_default();
                rec.known = s.channels.clone();
                rec.channels = channel_infos(&s.channels, &stats.counts);
                rec.bounds = (stats.message_count > 0).then_some((stats.start, stats.end));
            }
            other => {
                if let Some(s) = other {
                    rec.known = s.channels;
                }
                rec.scan(allow_prefix)?;
            }
        }
        Ok(rec)
    }

    /// Reads every message to count them (no usable summary). For a prefix,
    /// the readable part ends before the first record that fails.
    fn scan(&mut self, allow_prefix: bool) -> Result<()> {
        let mut defs = self.known.clone();
        let mut counts: BTreeMap<u16, u64> = BTreeMap::new();
        let mut bounds: Option<(u64, u64)> = None;
        // Counts of the top-level record being read, committed when it ends.
        let mut pending: Vec<(u16, u64)> = Vec::new();
        let mut failed = None;
        {
            let mut walker = Walker::new(self, self.data_end);
            while let Some(item) = walker.next() {
                match item {
                    Ok(Item::Message(_, in_chunk)) => {
                        pending.push(walker.last);
                        if !in_chunk {
                            commit(&mut pending, &mut counts, &mut bounds);
                        }
                    }
                    Ok(Item::RecordDone) => {
                        commit(&mut pending, &mut counts, &mut bounds);
                        defs.clone_from(&walker.channels);
                    }
                    Err(e) => {
                        failed = Some((walker.record_at, e));
                        break;
                    }
                }
            }
        }
        if let Some((at, e)) = failed {
            if !allow_prefix {
                // What precedes the fault is readable as a prefix.
                return Err(match e {
                    Error::Damaged { path, problem } => Error::Incomplete { path, problem },
                    other => other,
                });
            }
            let why = format!("the intact prefix ends at byte {at}: {e}");
            self.problem = Some(match self.problem.take() {
                Some(p) => format!("{p}; {why}"),
                None => why,
            });
            self.complete = false;
            self.data_end = at;
        }
        self.channels = channel_infos(&defs, &counts);
        self.bounds = bounds;
        Ok(())
    }

    /// Parses every top-level record with `opcode` in the data section.
    fn top_level(&self, opcode: u8, mut f: impl FnMut(Record<'_>)) -> Result<()> {
        let mut pos = MAGIC.len();
        let mut index = 0u64;
        while pos < self.data_end {
            let (op_here, body, next) = frame(&self.data, pos, self.data_end)
                .map_err(|m| self.parse_err(format!("{m} (record #{index})")))?;
            if op_here == opcode {
                f(parse(op_here, body).map_err(|m| {
                    self.parse_err(format!(
                        "{} record at byte {pos} (record #{index}): {m}",
                        op_name(op_here)
                    ))
                })?);
            }
            pos = next;
            index += 1;
        }
        Ok(())
    }

    /// A record of the data section that fails its framing or checks.
    fn parse_err(&self, message: String) -> Error {
        Error::Damaged {
            path: self.path.display().to_string(),
            problem: message,
        }
    }
}

fn truncated_message(len: usize) -> String {
    format!("truncated at byte {len} (no footer): the file is incomplete or still being written")
}

/// A file that does not open with the MCAP magic is not a recording (bad
/// input); one that holds only part of the magic is one cut short.
fn check_magic(path: &Path, data: &[u8]) -> Result<()> {
    let shown = || path.display().to_string();
    if data.is_empty() {
        return Err(Error::Parse {
            context: shown(),
            message: "empty file (0 bytes): not an MCAP file".into(),
        });
    }
    if data.len() < MAGIC.len() && MAGIC.starts_with(data) {
        return Err(Error::Incomplete {
            path: shown(),
            problem: truncated_message(data.len()),
        });
    }
    if !data.starts_with(MAGIC) {
        let shown: String = data
            .iter()
            .take(8)
            .map(|b| format!("{b:02x}"))
            .collect::<Vec<_>>()
            .join(" ");
        return Err(Error::Parse {
            context: path.display().to_string(),
            message: format!(
                "not an MCAP file: bad magic at byte 0 (found {shown}, expected 89 4d 43 41 50 30 0d 0a)"
            ),
        });
    }
    Ok(())
}

/// The framing of one record at `pos`: (opcode, body, offset of the next
/// record), or why it does not fit before `end`.
fn frame(data: &[u8], pos: usize, end: usize) -> std::result::Result<(u8, &[u8], usize), String> {
    let end = end.min(data.len());
    if end.saturating_sub(pos) < RECORD_HEAD {
        return Err(format!(
            "record at byte {pos} is cut off: {} of its 9 header bytes are present",
            end.saturating_sub(pos)
        ));
    }
    let opcode = data[pos];
    let len = u64::from_le_bytes(
        data[pos + 1..pos + RECORD_HEAD]
            .try_into()
            .unwrap_or([0; 8]),
    );
    let body_start = pos + RECORD_HEAD;
    let next = usize::try_from(len)
        .ok()
        .and_then(|l| body_start.checked_add(l))
        .filter(|&n| n <= end);
    match next {
        Some(next) => Ok((opcode, &data[body_start..next], next)),
        None => Err(format!(
            "{} record at byte {pos} is cut off: its length {len} runs past byte {end}",
            op_name(opcode)
        )),
    }
}

struct DataWalk {
    /// (profile, library) of the header record.
    header: Option<(String, String)>,
    /// Offset of the data end record, or of the first record that is not intact.
    end: usize,
    saw_data_end: bool,
    /// Why the walk stopped early.
    problem: Option<String>,
}

/// Walks the data section's framing from the header to the data end record.
fn walk_data_section(data: &[u8]) -> DataWalk {
    let mut walk = DataWalk {
        header: None,
        end: MAGIC.len(),
        saw_data_end: false,
        problem: None,
    };
    let mut pos = MAGIC.len();
    let mut index = 0u64;
    loop {
        if pos == data.len() {
            break;
        }
        let (opcode, body, next) = match frame(data, pos, data.len()) {
            Ok(f) => f,
            Err(m) => {
                // Cut off at the end of the file: an incomplete file; the
                // caller reports the missing footer.
                if find_footer(data).is_some() {
                    walk.problem = Some(format!("corrupt record framing: {m} (record #{index})"));
                }
                break;
            }
        };
        if index == 0 {
            if opcode != op::HEADER {
                walk.problem = Some(format!(
                    "the first record (byte 8) is a {} record, not a header",
                    op_name(opcode)
                ));
                break;
            }
            match parse(opcode, body) {
                Ok(Record::Header(h)) => walk.header = Some((h.profile, h.library)),
                Ok(_) => {}
                Err(m) => {
                    walk.problem = Some(format!("header record at byte 8: {m}"));
                    break;
                }
            }
        }
        if opcode == 0 {
            walk.problem = Some(format!(
                "corrupt record framing: opcode 0x00 at byte {pos} (record #{index})"
            ));
            break;
        }
        if opcode == op::DATA_END || opcode == op::FOOTER {
            walk.saw_data_end = opcode == op::DATA_END;
            break;
        }
        pos = next;
        index += 1;
        walk.end = pos;
    }
    walk.end = pos;
    walk
}

/// The footer record and its offset, if the file ends with one and the magic.
fn find_footer(data: &[u8]) -> Option<(usize, mcap::records::Footer)> {
    let at = data.len().checked_sub(FOOTER_RECORD + MAGIC.len())?;
    if at < MAGIC.len() || !data.ends_with(MAGIC) || data[at] != op::FOOTER {
        return None;
    }
    let len = u64::from_le_bytes(data[at + 1..at + RECORD_HEAD].try_into().ok()?);
    if len != 20 {
        return None;
    }
    let b = &data[at + RECORD_HEAD..at + FOOTER_RECORD];
    Some((
        at,
        mcap::records::Footer {
            summary_start: u64::from_le_bytes(b[0..8].try_into().ok()?),
            summary_offset_start: u64::from_le_bytes(b[8..16].try_into().ok()?),
            summary_crc: u32::from_le_bytes(b[16..20].try_into().ok()?),
        },
    ))
}

#[derive(Default)]
struct SummaryStats {
    message_count: u64,
    start: u64,
    end: u64,
    counts: BTreeMap<u16, u64>,
}

struct SummaryInfo {
    channels: HashMap<u16, Arc<ChannelDef>>,
    stats: Option<SummaryStats>,
}

/// Reads the summary section (schemas, channels, statistics), checking its
/// CRC. None if the file has no summary.
fn read_summary(
    data: &[u8],
    footer_at: usize,
    footer: &mcap::records::Footer,
    data_end: usize,
) -> std::result::Result<Option<SummaryInfo>, String> {
    if footer.summary_start == 0 {
        return Ok(None);
    }
    let start = usize::try_from(footer.summary_start)
        .ok()
        .filter(|&s| s >= data_end && s <= footer_at)
        .ok_or_else(|| {
            format!(
                "the footer's summary start {} is outside the summary section (bytes {data_end}..{footer_at})",
                footer.summary_start
            )
        })?;
    if footer.summary_crc != 0 {
        let calculated = crc32(&data[start..footer_at + RECORD_HEAD + 16]);
        if calculated != footer.summary_crc {
            return Err(format!(
                "summary section (bytes {start}..{footer_at}) is corrupt: CRC {calculated:08x}, the footer says {:08x}",
                footer.summary_crc
            ));
        }
    }
    let mut schemas: HashMap<u16, String> = HashMap::new();
    let mut channels = HashMap::new();
    let mut stats = None;
    let mut pos = start;
    while pos < footer_at {
        let (opcode, body, next) =
            frame(data, pos, footer_at).map_err(|m| format!("summary section: {m}"))?;
        let wanted = matches!(opcode, op::SCHEMA | op::CHANNEL | op::STATISTICS);
        if wanted {
            let record = parse(opcode, body).map_err(|m| {
                format!(
                    "summary section: {} record at byte {pos}: {m}",
                    op_name(opcode)
                )
            })?;
            match record {
                Record::Schema { header, .. } => {
                    schemas.insert(header.id, header.name);
                }
                Record::Channel(c) => {
                    let schema_name = schema_name_of(&schemas, c.schema_id).ok_or_else(|| {
                        format!(
                            "summary section: channel {} ({}) at byte {pos} refers to schema {}, which is not defined",
                            c.id, c.topic, c.schema_id
                        )
                    })?;
                    channels.insert(
                        c.id,
                        Arc::new(ChannelDef {
                            topic: c.topic,
                            schema_name,
                            message_encoding: c.message_encoding,
                        }),
                    );
                }
                Record::Statistics(s) => {
                    stats = Some(SummaryStats {
                        message_count: s.message_count,
                        start: s.message_start_time,
                        end: s.message_end_time.max(s.message_start_time),
                        counts: s.channel_message_counts,
                    });
                }
                _ => {}
            }
        }
        pos = next;
    }
    Ok(Some(SummaryInfo { channels, stats }))
}

fn schema_name_of(schemas: &HashMap<u16, String>, id: u16) -> Option<String> {
    if id == 0 {
        Some(String::new())
    } else {
        schemas.get(&id).cloned()
    }
}

fn channel_infos(
    defs: &HashMap<u16, Arc<ChannelDef>>,
    counts: &BTreeMap<u16, u64>,
) -> Vec<ChannelInfo> {
    let mut out: Vec<ChannelInfo> = defs
        .iter()
        .map(|(&id, d)| ChannelInfo {
            id,
            topic: d.topic.clone(),
            schema_name: d.schema_name.clone(),
            message_encoding: d.message_encoding.clone(),
            message_count: counts.get(&id).copied().unwrap_or(0),
        })
        .collect();
    out.sort_by_key(|c| c.id);
    out
}

/// What the walker yields: a message (and whether it sits in a chunk that
/// is still being read), or the end of a top-level record.
enum Item {
    Message(RecordMessage, bool),
    RecordDone,
}

/// Counts the messages of a top-level record that was read to its end.
fn commit(
    pending: &mut Vec<(u16, u64)>,
    counts: &mut BTreeMap<u16, u64>,
    bounds: &mut Option<(u64, u64)>,
) {
    for (id, t) in pending.drain(..) {
        *counts.entry(id).or_default() += 1;
        *bounds = Some(bounds.map_or((t, t), |(a, b)| (a.min(t), b.max(t))));
    }
}

/// The chunk being read.
struct ChunkCursor<'a> {
    reader: LinearReader,
    /// The rest of the chunk record's bytes, not yet given to the reader.
    input: &'a [u8],
    /// Offset of the next top-level record.
    next: usize,
}

/// Walks the data section's records from the header to `end`, decompressing
/// chunks one at a time and linking messages to their channels.
struct Walker<'a> {
    rec: &'a Recording,
    end: usize,
    /// Offset of the current (or next) top-level record.
    record_at: usize,
    record_index: u64,
    chunk: Option<ChunkCursor<'a>>,
    schemas: HashMap<u16, String>,
    channels: HashMap<u16, Arc<ChannelDef>>,
    /// Channel id and log time of the message yielded last.
    last: (u16, u64),
    done: bool,
    /// Schema records met so far, with their data, when asked for
    /// ([`Recording::schemas`]); None keeps message reading from copying them.
    collected: Option<BTreeMap<u16, SchemaInfo>>,
}

impl<'a> Walker<'a> {
    fn new(rec: &'a Recording, end: usize) -> Self {
        Walker {
            rec,
            end,
            record_at: MAGIC.len(),
            record_index: 0,
            chunk: None,
            schemas: HashMap::new(),
            channels: rec.known.clone(),
            last: (0, 0),
            done: false,
            collected: None,
        }
    }

    fn fail(&mut self, message: String) -> Option<Result<Item>> {
        self.done = true;
        Some(Err(self.rec.parse_err(message)))
    }

    fn step(&mut self) -> Option<Result<Item>> {
        loop {
            if let Some(chunk) = self.chunk.as_mut() {
                let event = match chunk.reader.next_event() {
                    None => {
                        self.record_at = chunk.next;
                        self.record_index += 1;
                        self.chunk = None;
                        return Some(Ok(Item::RecordDone));
                    }
                    Some(event) => event,
                };
                let (opcode, body) = match event {
                    Ok(LinearReadEvent::ReadRequest(need)) => {
                        let n = need.min(chunk.input.len());
                        chunk.reader.insert(n).copy_from_slice(&chunk.input[..n]);
                        chunk.reader.notify_read(n);
                        chunk.input = &chunk.input[n..];
                        continue;
                    }
                    Ok(LinearReadEvent::Record { opcode, data }) => (opcode, data),
                    Err(e) => {
                        let at = self.record_at;
                        let index = self.record_index;
                        return self.fail(format!("chunk at byte {at} (record #{index}): {e}"));
                    }
                };
                let at = self.record_at;
                let index = self.record_index;
                collect_schema(&mut self.collected, opcode, body);
                match link(&mut self.schemas, &mut self.channels, opcode, body) {
                    Ok(Some((id, m))) => {
                        self.last = (id, m.log_time_ns);
                        return Some(Ok(Item::Message(m, true)));
                    }
                    Ok(None) => continue,
                    Err(m) => {
                        return self.fail(format!(
                            "{} record inside the chunk at byte {at} (record #{index}): {m}",
                            op_name(opcode)
                        ));
                    }
                }
            }

            if self.record_at >= self.end {
                return None;
            }
            let at = self.record_at;
            let index = self.record_index;
            let (opcode, body, next) = match frame(&self.rec.data, at, self.end) {
                Ok(f) => f,
                Err(m) => return self.fail(format!("{m} (record #{index})")),
            };
            match opcode {
                op::CHUNK => {
                    let reader = LinearReader::new_with_options(
                        LinearReaderOptions::default()
                            .with_skip_start_magic(true)
                            .with_skip_end_magic(true)
                            .with_prevalidate_chunk_crcs(true)
                            .with_record_length_limit(CHUNK_LIMIT),
                    );
                    self.chunk = Some(ChunkCursor {
                        reader,
                        input: &self.rec.data[at..next],
                        next,
                    });
                }
                op::DATA_END | op::FOOTER => return None,
                _ => {
                    self.record_at = next;
                    self.record_index += 1;
                    collect_schema(&mut self.collected, opcode, body);
                    match link(&mut self.schemas, &mut self.channels, opcode, body) {
                        Ok(Some((id, m))) => {
                            self.last = (id, m.log_time_ns);
                            return Some(Ok(Item::Message(m, false)));
                        }
                        Ok(None) => return Some(Ok(Item::RecordDone)),
                        Err(m) => {
                            self.record_at = at;
                            return self.fail(format!(
                                "{} record at byte {at} (record #{index}): {m}",
                                op_name(opcode)
                            ));
                        }
                    }
                }
            }
        }
    }
}

impl Iterator for Walker<'_> {
    type Item = Result<Item>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.done {
            return None;
        }
        let item = self.step();
        if item.is_none() {
            self.done = true;
        }
        item
    }
}

/// Keeps a copy of a schema record's data, if schemas are being collected.
fn collect_schema(collected: &mut Option<BTreeMap<u16, SchemaInfo>>, opcode: u8, body: &[u8]) {
    let Some(collected) = collected.as_mut() else {
        return;
    };
    if opcode != op::SCHEMA {
        return;
    }
    // A schema that does not parse is reported by `link` right after.
    if let Ok(Record::Schema { header, data }) = parse(opcode, body) {
        collected.insert(
            header.id,
            SchemaInfo {
                id: header.id,
                name: header.name,
                encoding: header.encoding,
                data: data.into_owned(),
            },
        );
    }
}

/// Registers schema and channel records and turns message records into
/// [`RecordMessage`]s (with their channel id); other records give None.
fn link(
    schemas: &mut HashMap<u16, String>,
    channels: &mut HashMap<u16, Arc<ChannelDef>>,
    opcode: u8,
    body: &[u8],
) -> std::result::Result<Option<(u16, RecordMessage)>, String> {
    if !matches!(opcode, op::SCHEMA | op::CHANNEL | op::MESSAGE) {
        return Ok(None);
    }
    match parse(opcode, body)? {
        Record::Schema { header, .. } => {
            if header.id == 0 {
                return Err("schema id 0 is reserved".into());
            }
            schemas.insert(header.id, header.name);
            Ok(None)
        }
        Record::Channel(c) => {
            let schema_name = match schema_name_of(schemas, c.schema_id) {
                Some(name) => name,
                // Known from the summary: keep that definition.
                None if channels.contains_key(&c.id) => return Ok(None),
                None => {
                    return Err(format!(
                        "channel {} ({}) refers to schema {}, which is not defined before it",
                        c.id, c.topic, c.schema_id
                    ));
                }
            };
            channels.insert(
                c.id,
                Arc::new(ChannelDef {
                    topic: c.topic,
                    schema_name,
                    message_encoding: c.message_encoding,
                }),
            );
            Ok(None)
        }
        Record::Message { header, data } => {
            let Some(def) = channels.get(&header.channel_id) else {
                return Err(format!(
                    "message {} refers to channel {}, which is not defined before it",
                    header.sequence, header.channel_id
                ));
            };
            Ok(Some((
                header.channel_id,
                RecordMessage {
                    topic: def.topic.clone(),
                    log_time_ns: header.log_time,
                    publish_time_ns: header.publish_time,
                    sequence: header.sequence,
                    data: data.into_owned(),
                    schema_name: def.schema_name.clone(),
                },
            )))
        }
        _ => Ok(None),
    }
}

/// Parses a record body with the mcap crate, after checking that every
/// length prefix inside it fits the body (so a corrupt length cannot make
/// the parser reserve gigabytes or slice out of bounds).
fn parse(opcode: u8, body: &[u8]) -> std::result::Result<Record<'_>, String> {
    check_layout(opcode, body)?;
    mcap::parse_record(opcode, body).map_err(|e| e.to_string())
}

/// Field layouts of the records whose bodies hold length-prefixed fields.
#[derive(Clone, Copy)]
enum Field {
    /// Fixed-size integers.
    Fixed(usize),
    /// u32 length + UTF-8 bytes.
    Str,
    /// u32 byte length + (string, string) pairs.
    StrMap,
    /// u32 byte length + bytes (schema data, integer maps).
    Bytes32,
    /// u64 byte length + bytes (attachment data).
    Bytes64,
}

fn layout(opcode: u8) -> &'static [Field] {
    use Field::*;
    match opcode {
        op::HEADER => &[Str, Str],
        op::SCHEMA => &[Fixed(2), Str, Str, Bytes32],
        op::CHANNEL => &[Fixed(4), Str, Str, StrMap],
        op::MESSAGE => &[Fixed(22)],
        op::METADATA => &[Str, StrMap],
        op::ATTACHMENT => &[Fixed(16), Str, Str, Bytes64, Fixed(4)],
        op::METADATA_INDEX => &[Fixed(16), Str],
        op::ATTACHMENT_INDEX => &[Fixed(40), Str, Str],
        op::CHUNK_INDEX => &[Fixed(32), Bytes32, Fixed(8), Str, Fixed(16)],
        op::STATISTICS => &[Fixed(42), Bytes32],
        op::MESSAGE_INDEX => &[Fixed(2), Bytes32],
        _ => &[],
    }
}

fn check_layout(opcode: u8, body: &[u8]) -> std::result::Result<(), String> {
    let mut pos = 0usize;
    for &field in layout(opcode) {
        pos = take_field(body, pos, field)?;
    }
    Ok(())
}

fn take_field(body: &[u8], pos: usize, field: Field) -> std::result::Result<usize, String> {
    let need = |pos: usize, n: u64, what: &str| -> std::result::Result<usize, String> {
        usize::try_from(n)
            .ok()
            .and_then(|n| pos.checked_add(n))
            .filter(|&e| e <= body.len())
            .ok_or_else(|| {
                format!(
                    "{what} of {n} bytes at offset {pos} runs past the end of the {}-byte record",
                    body.len()
                )
            })
    };
    let read_u32 = |pos: usize| -> std::result::Result<(u64, usize), String> {
        let end = need(pos, 4, "a length field")?;
        Ok((
            u32::from_le_bytes([body[pos], body[pos + 1], body[pos + 2], body[pos + 3]]) as u64,
            end,
        ))
    };
    match field {
        Field::Fixed(n) => need(pos, n as u64, "a fixed field"),
        Field::Str => {
            let (n, p) = read_u32(pos)?;
            need(p, n, "a string")
        }
        Field::Bytes32 => {
            let (n, p) = read_u32(pos)?;
            need(p, n, "a field")
        }
        Field::Bytes64 => {
            let p = need(pos, 8, "a length field")?;
            let n = u64::from_le_bytes(body[pos..p].try_into().unwrap_or([0; 8]));
            need(p, n, "the data")
        }
        Field::StrMap => {
            let (n, p) = read_u32(pos)?;
            let end = need(p, n, "a map")?;
            let mut q = p;
            while q < end {
                let (k, after_k) = read_u32(q)?;
                let k_end = need(after_k, k, "a map key")?;
                let (v, after_v) = read_u32(k_end)?;
                q = need(after_v, v, "a map value")?;
                if q > end {
                    return Err(format!(
                        "a map entry runs past the map's end at offset {end}"
                    ));
                }
            }
            Ok(end)
        }
    }
}

fn op_name(opcode: u8) -> String {
    let name = match opcode {
        op::HEADER => "header",
        op::FOOTER => "footer",
        op::SCHEMA => "schema",
        op::CHANNEL => "channel",
        op::MESSAGE => "message",
        op::CHUNK => "chunk",
        op::MESSAGE_INDEX => "message index",
        op::CHUNK_INDEX => "chunk index",
        op::ATTACHMENT => "attachment",
        op::ATTACHMENT_INDEX => "attachment index",
        op::STATISTICS => "statistics",
        op::METADATA => "metadata",
        op::METADATA_INDEX => "metadata index",
        op::SUMMARY_OFFSET => "summary offset",
        op::DATA_END => "data end",
        _ => return format!("opcode 0x{opcode:02x}"),
    };
    name.to_string()
}

/// CRC-32 (IEEE, as MCAP uses).
fn crc32(bytes: &[u8]) -> u32 {
    const TABLE: [u32; 256] = {
        let mut table = [0u32; 256];
        let mut i = 0;
        while i < 256 {
            let mut c = i as u32;
            let mut k = 0;
            while k < 8 {
                c = if c & 1 != 0 {
                    0xEDB8_8320 ^ (c >> 1)
                } else {
                    c >> 1
                };
                k += 1;
            }
            table[i] = c;
            i += 1;
        }
        table
    };
    let mut crc = !0u32;
    for &b in bytes {
        crc = TABLE[((crc ^ b as u32) & 0xFF) as usize] ^ (crc >> 8);
    }
    !crc
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::record::testutil::{self, Sample};
    use crate::record::{CHANNELS, proto, writer::RecordWriter};

    /// Every message of a sample, in the order `testutil::write` writes them.
    fn expected_messages(s: &Sample) -> Vec<(String, Decoded, u64)> {
        testutil::in_log_time_order(s)
            .into_iter()
            .map(|(ns, m)| {
                let channel = match m {
                    Decoded::Probes(_) => 0,
                    Decoded::Keyphasor(_) => 1,
                    Decoded::Revolution(_) => 2,
                    Decoded::TruthState(_) => 3,
                    Decoded::TruthCrack(_) => 4,
                    Decoded::Other => unreachable!(),
                };
                (CHANNELS[channel].0.to_string(), m, ns)
            })
            .collect()
    }

    fn all_messages(rec: &Recording) -> Vec<RecordMessage> {
        rec.messages().collect::<Result<Vec<_>>>().unwrap()
    }

    /// Offsets of every record (and of the end magic) of a file.
    fn record_boundaries(data: &[u8]) -> Vec<usize> {
        let mut out = vec![0, MAGIC.len()];
        let mut pos = MAGIC.len();
        while pos + MAGIC.len() < data.len() {
            let (_, _, next) = frame(data, pos, data.len()).unwrap();
            pos = next;
            out.push(pos);
        }
        assert_eq!(pos + MAGIC.len(), data.len());
        out.push(data.len());
        out
    }

    /// A small deterministic generator (tests only need spread, not quality).
    struct Lcg(u64);
    impl Lcg {
        fn next(&mut self) -> u64 {
            self.0 = self
                .0
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            self.0 >> 33
        }
        fn below(&mut self, n: usize) -> usize {
            (self.next() % n as u64) as usize
        }
    }

    /// Everything a caller can do with a recording; must not panic or hang.
    fn exercise(rec: &Recording) -> usize {
        let _ = rec.channels();
        let _ = rec.metadata();
        let _ = rec.attachments();
        let _ = rec.duration_s();
        let mut n = 0;
        for m in rec.messages() {
            n += 1;
            match m {
                Ok(m) => {
                    let _ = m.decode();
                }
                Err(_) => break,
            }
        }
        n
    }

    #[test]
    fn round_trip_every_field() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("run.mcap");
        let sample = testutil::sample(300);
        let written = testutil::write(&path, &sample).unwrap();
        let rec = Recording::open(&path).unwrap();
        assert!(rec.is_complete());
        assert_eq!(rec.problem(), None);
        assert_eq!(rec.bytes(), written.bytes);
        assert!(rec.library().starts_with("crackrig/"), "{}", rec.library());

        let channels = rec.channels();
        assert_eq!(channels.len(), 5);
        for (i, c) in channels.iter().enumerate() {
            assert_eq!(c.id as usize, i + 1);
            assert_eq!((c.topic.as_str(), c.schema_name.as_str()), CHANNELS[i]);
            assert_eq!(c.message_encoding, "protobuf");
            assert_eq!(c.message_count, written.messages[&c.topic]);
        }

        let expected = expected_messages(&sample);
        let got = all_messages(&rec);
        assert_eq!(got.len(), expected.len());
        let mut sequences: BTreeMap<String, u32> = BTreeMap::new();
        for (m, (topic, decoded, ns)) in got.iter().zip(&expected) {
            assert_eq!(&m.topic, topic);
            assert_eq!(m.log_time_ns, *ns);
            assert_eq!(m.publish_time_ns, *ns);
            let seq = sequences.entry(topic.clone()).or_default();
            assert_eq!(m.sequence, *seq, "{topic}");
            *seq += 1;
            assert_eq!(&m.decode().unwrap(), decoded);
        }
        let max_ns = expected.iter().map(|e| e.2).max().unwrap();
        assert_eq!(rec.start_ns(), 0);
        assert_eq!(rec.end_ns(), max_ns);
        assert!((rec.duration_s() - max_ns as f64 * 1e-9).abs() < 1e-12);

        assert_eq!(rec.metadata().unwrap(), sample.metadata);
        let attachments: Vec<_> = rec
            .attachments()
            .unwrap()
            .into_iter()
            .map(|a| (a.name, a.media_type, a.data))
            .collect();
        assert_eq!(attachments, sample.attachments);

        // Reading without the summary (as for a prefix) gives the same.
        let prefix = Recording::open_prefix(&path).unwrap();
        assert!(prefix.is_complete());
        assert_eq!(prefix.channels(), channels);
        assert_eq!(all_messages(&prefix), got);
    }

    #[test]
    fn a_file_being_written_is_incomplete_but_its_prefix_reads() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("run.mcap");
        let mut w = RecordWriter::create(&path).unwrap();
        let blocks = testutil::probe_blocks(3000);
        for b in &blocks {
            w.probes(b).unwrap();
        }
        let tmp = crate::cli::temp_sibling(&path);
        let err = Recording::open(&tmp).unwrap_err().to_string();
        assert!(
            err.contains("(no footer): the file is incomplete or still being written"),
            "{err}"
        );
        let rec = Recording::open_prefix(&tmp).unwrap();
        assert!(!rec.is_complete());
        let got = all_messages(&rec);
        assert!(!got.is_empty() && got.len() < blocks.len(), "{}", got.len());
        assert_eq!(rec.message_count(), got.len() as u64);
        for (m, b) in got.iter().zip(&blocks) {
            assert_eq!(m.decode().unwrap(), Decoded::Probes(b.clone()));
        }
        drop(w);
    }

    #[test]
    fn truncation_at_every_record_boundary_and_random_offsets() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("run.mcap");
        testutil::write_sample(&path, 3000).unwrap();
        let data = std::fs::read(&path).unwrap();
        let full = all_messages(&Recording::open(&path).unwrap());
        let boundaries = record_boundaries(&data);
        let chunks = {
            let mut n = 0;
            let mut pos = MAGIC.len();
            while pos + MAGIC.len() < data.len() {
                let (op, _, next) = frame(&data, pos, data.len()).unwrap();
                n += usize::from(op == op::CHUNK);
                pos = next;
            }
            n
        };
        assert!(
            chunks >= 3,
            "{chunks} chunks: the sample should span several"
        );

        let mut rng = Lcg(7);
        let mut cuts: Vec<usize> = boundaries.clone();
        cuts.extend(boundaries.iter().map(|b| b + 1));
        cuts.extend((0..150).map(|_| rng.below(data.len())));
        cuts.retain(|&c| c < data.len());
        cuts.sort_unstable();
        cuts.dedup();
        let cut_path = dir.path().join("cut.mcap");
        let mut last_count = 0;
        for &cut in &cuts {
            std::fs::write(&cut_path, &data[..cut]).unwrap();
            let err = Recording::open(&cut_path).unwrap_err().to_string();
            if cut == 0 {
                assert!(err.contains("empty file"), "{err}");
                continue;
            }
            assert!(
                err.contains(&format!("truncated at byte {cut} (no footer)")),
                "cut at {cut}: {err}"
            );
            let rec = match Recording::open_prefix(&cut_path) {
                Ok(rec) => rec,
                Err(e) => {
                    // Only a cut inside the magic or the header record fails.
                    assert!(cut < boundaries[2], "cut at {cut}: {e}");
                    continue;
                }
            };
            assert!(!rec.is_complete());
            let got = all_messages(&rec);
            assert_eq!(rec.message_count(), got.len() as u64, "cut at {cut}");
            assert!(got.len() >= last_count, "cut at {cut}");
            assert_eq!(got[..], full[..got.len()], "cut at {cut}");
            last_count = got.len();
            let _ = exercise(&rec);
        }
        assert_eq!(
            last_count,
            full.len(),
            "a cut in the summary keeps every message"
        );
    }

    #[test]
    fn flipped_bytes_never_panic() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("run.mcap");
        testutil::write_sample(&path, 300).unwrap();
        let data = std::fs::read(&path).unwrap();
        let full = all_messages(&Recording::open(&path).unwrap()).len();
        // The chunk records' extents.
        let mut chunks = Vec::new();
        let mut pos = MAGIC.len();
        while pos + MAGIC.len() < data.len() {
            let (op, _, next) = frame(&data, pos, data.len()).unwrap();
            if op == op::CHUNK {
                chunks.push(pos..next);
            }
            pos = next;
        }
        let bad = dir.path().join("bad.mcap");
        let mut rng = Lcg(11);
        let mut errors = 0;
        for i in 0..1200 {
            let mut copy = data.clone();
            let flips = 1 + rng.below(3);
            for _ in 0..flips {
                let at = if i % 3 == 0 {
                    // Anywhere in the file.
                    rng.below(copy.len())
                } else if i % 3 == 1 {
                    // Inside a chunk's header or its first bytes.
                    let c = &chunks[rng.below(chunks.len())];
                    c.start + rng.below(64.min(c.len()))
                } else {
                    let c = &chunks[rng.below(chunks.len())];
                    c.start + rng.below(c.len())
                };
                copy[at] ^= 1 << rng.below(8);
            }
            std::fs::write(&bad, &copy).unwrap();
            for rec in [Recording::open(&bad), Recording::open_prefix(&bad)] {
                match rec {
                    Ok(rec) => {
                        let n = exercise(&rec);
                        if n != full {
                            errors += 1;
                        }
                    }
                    Err(e) => {
                        errors += 1;
                        assert!(!e.to_string().is_empty());
                    }
                }
            }
        }
        assert!(errors > 0);
    }

    #[test]
    fn corrupt_chunk_is_an_error_item_that_ends_the_iteration() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("run.mcap");
        testutil::write_sample(&path, 3000).unwrap();
        let mut data = std::fs::read(&path).unwrap();
        let mut pos = MAGIC.len();
        let mut chunk_starts = Vec::new();
        while pos + MAGIC.len() < data.len() {
            let (op, _, next) = frame(&data, pos, data.len()).unwrap();
            if op == op::CHUNK {
                chunk_starts.push((pos, next));
            }
            pos = next;
        }
        // Damage the middle of the second chunk's compressed data.
        let (start, end) = chunk_starts[1];
        data[(start + end) / 2] ^= 0x5a;
        let bad = dir.path().join("bad.mcap");
        std::fs::write(&bad, &data).unwrap();
        let rec = Recording::open(&bad).unwrap();
        assert!(rec.is_complete(), "the summary is intact");
        let items: Vec<_> = rec.messages().collect();
        let err = items.last().unwrap().as_ref().unwrap_err().to_string();
        assert!(err.contains(&format!("chunk at byte {start}")), "{err}");
        assert_eq!(items.iter().filter(|i| i.is_err()).count(), 1);
        // A complete file opens the same way as a prefix.
        let prefix = Recording::open_prefix(&bad).unwrap();
        assert!(prefix.is_complete());
        assert_eq!(prefix.messages().count(), items.len());

        // Without its footer, the prefix ends before the damaged chunk.
        let (last_chunk_start, _) = *chunk_starts.last().unwrap();
        std::fs::write(&bad, &data[..last_chunk_start + 100]).unwrap();
        let prefix = Recording::open_prefix(&bad).unwrap();
        assert!(!prefix.is_complete());
        let problem = prefix.problem().unwrap();
        assert!(problem.starts_with("truncated at byte"), "{problem}");
        assert!(
            problem.contains(&format!("the intact prefix ends at byte {start}")),
            "{problem}"
        );
        let got = all_messages(&prefix);
        assert_eq!(got.len(), items.len() - 1);
        assert_eq!(prefix.message_count(), got.len() as u64);
    }

    #[test]
    fn not_mcap_inputs_are_errors() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("x.mcap");
        let cases: [(&[u8], &str); 5] = [
            (b"", "empty file (0 bytes)"),
            (
                b"[rig]\npreset = \"paper\"\n",
                "not an MCAP file: bad magic at byte 0",
            ),
            (b"\x89MC", "truncated at byte 3"),
            (mcap::MAGIC, "truncated at byte 8"),
            (b"\x89MCAP0\r\n\x05garbage", "truncated at byte 16"),
        ];
        for (bytes, needle) in cases {
            std::fs::write(&path, bytes).unwrap();
            let err = Recording::open(&path).unwrap_err().to_string();
            assert!(err.contains(needle), "{needle:?} not in {err:?}");
            assert!(err.starts_with(&path.display().to_string()), "{err}");
        }
        for bytes in [&b""[..], b"hello world, not a recording"] {
            std::fs::write(&path, bytes).unwrap();
            assert!(Recording::open_prefix(&path).is_err());
        }
        let missing = dir.path().join("missing.mcap");
        assert!(matches!(Recording::open(&missing), Err(Error::Io { .. })));
    }

    #[test]
    fn files_from_other_writers_without_statistics_or_chunks() {
        let dir = tempfile::tempdir().unwrap();
        for (i, options) in [
            mcap::WriteOptions::new().emit_statistics(false),
            mcap::WriteOptions::new().use_chunks(false),
            // Statistics without the channels they count.
            mcap::WriteOptions::new()
                .emit_summary_records(false)
                .emit_statistics(true),
            mcap::WriteOptions::new()
                .emit_summary_records(false)
                .emit_summary_offsets(false),
        ]
        .into_iter()
        .enumerate()
        {
            let path = dir.path().join(format!("other{i}.mcap"));
            let file = std::io::BufWriter::new(std::fs::File::create(&path).unwrap());
            let mut w = options.compression_threads(0).create(file).unwrap();
            let schema = w
                .add_schema(
                    crate::record::SCHEMA_KEYPHASOR,
                    "protobuf",
                    crate::record::FILE_DESCRIPTOR_SET,
                )
                .unwrap();
            let ch = w
                .add_channel(schema, "/rig/keyphasor", "protobuf", &BTreeMap::new())
                .unwrap();
            let other = w
                .add_channel(0, "/raw", "application/octet-stream", &BTreeMap::new())
                .unwrap();
            for k in 0..50u64 {
                let p = KeyphasorPulse {
                    timestamp: Some(proto::timestamp_from_ns(1000 + k)),
                    revolution: k,
                    time_s: (1000 + k) as f64 * 1e-9,
                };
                let header = mcap::records::MessageHeader {
                    channel_id: ch,
                    sequence: k as u32,
                    log_time: 1000 + k,
                    publish_time: 1000 + k,
                };
                w.write_to_known_channel(&header, &p.encode_to_vec())
                    .unwrap();
                let header = mcap::records::MessageHeader {
                    channel_id: other,
                    ..header
                };
                w.write_to_known_channel(&header, b"raw").unwrap();
            }
            w.finish().unwrap();
            drop(w);
            let rec = Recording::open(&path).unwrap();
            assert!(rec.is_complete(), "case {i}");
            let counts: Vec<_> = rec
                .channels()
                .iter()
                .map(|c| (c.topic.clone(), c.message_count))
                .collect();
            assert_eq!(
                counts,
                [("/rig/keyphasor".to_string(), 50), ("/raw".to_string(), 50)],
                "case {i}"
            );
            assert_eq!((rec.start_ns(), rec.end_ns()), (1000, 1049), "case {i}");
            let got = all_messages(&rec);
            assert_eq!(got.len(), 100);
            assert!(matches!(got[0].decode().unwrap(), Decoded::Keyphasor(p) if p.revolution == 0));
            assert_eq!(got[1].decode().unwrap(), Decoded::Other);
            assert_eq!(got[1].schema_name, "");
        }
    }

    #[test]
    fn undecodable_message_names_its_topic() {
        let m = RecordMessage {
            topic: "/rig/probes".into(),
            log_time_ns: 5,
            publish_time_ns: 5,
            sequence: 3,
            data: vec![0xff, 0xff, 0xff],
            schema_name: crate::record::SCHEMA_PROBES.into(),
        };
        let err = m.decode().unwrap_err().to_string();
        assert!(err.contains("/rig/probes message 3"), "{err}");
        assert!(err.contains("crackrig.v1.ProbeBlock"), "{err}");
    }

    #[test]
    fn schemas_carry_their_data_in_complete_files_and_prefixes() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("run.mcap");
        testutil::write_sample(&path, 3000).unwrap();
        let check = |rec: &Recording| {
            let schemas = rec.schemas().unwrap();
            for (_, name) in CHANNELS {
                let s = schemas
                    .iter()
                    .find(|s| s.name == name)
                    .unwrap_or_else(|| panic!("{name} in {schemas:?}"));
                assert_eq!(s.encoding, "protobuf");
                assert_eq!(s.data, crate::record::FILE_DESCRIPTOR_SET);
            }
        };
        check(&Recording::open(&path).unwrap());
        let data = std::fs::read(&path).unwrap();
        let cut = dir.path().join("cut.mcap");
        std::fs::write(&cut, &data[..data.len() * 2 / 3]).unwrap();
        let prefix = Recording::open_prefix(&cut).unwrap();
        assert!(!prefix.is_complete());
        check(&prefix);
    }

    #[test]
    fn crc32_matches_the_reference_value() {
        assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
    }
}
