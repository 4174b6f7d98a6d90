//! A doctor-style check of an MCAP file: what the official MCAP CLI's
//! `mcap doctor` checks, and the indexes it leaves out. The records are
//! walked in file order with the mcap crate's sans-io linear reader (chunks
//! whole, then each chunk decompressed by a reader of its own, CRC first);
//! nothing here parses the framing by hand. Checked: the bytes (magic,
//! framing, chunk, data-section, summary and attachment CRCs), the records
//! (header, schema and channel definitions before use and consistent, only
//! schemas, channels and messages inside chunks, data end and footer),
//! log times that never go back in file order, each chunk's message time
//! range, each chunk's message indexes against the messages they point at,
//! the chunk, attachment and metadata indexes against the records they
//! point at, the summary offsets and footer offsets, and the statistics.
//!
//! A recording of this crate is written in log-time order, so a message
//! logged before one earlier in the file is a problem here (`mcap doctor`
//! warns of it, and errs with `--strict-message-order`). Every finding is a
//! [`Problem`]; a file is clean when there is none.

use std::collections::{BTreeMap, BTreeSet};
use std::fmt;
use std::path::Path;

use mcap::records::{self, Record, op};
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
use serde::Serialize;

use super::reader::chunk_reader;
use crate::error::{Error, Result};

/// Problems kept per [`Check`]; the rest are counted in
/// [`DoctorReport::omitted`] (a file out of order has one per message).
pub const MAX_PER_CHECK: usize = 20;

/// What a [`Problem`] is about.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Check {
    /// The bytes: magic, framing, compression, a CRC (chunk, data section,
    /// summary section, attachment). The walk stops at a framing error.
    Integrity,
    /// A record that does not parse, is missing, misplaced or contradicts
    /// another (header, schemas and channels, records inside chunks,
    /// messages on unknown channels, data end, footer).
    Records,
    /// A message logged before a message earlier in the file.
    LogTimeOrder,
    /// A chunk whose message start or end time is not that of its messages.
    ChunkTimes,
    /// A message index entry that does not point at a message of its
    /// channel and log time in the chunk before it, or a chunk's message
    /// indexes that miss some of its messages.
    MessageIndex,
    /// A chunk index that does not describe the chunk it points at, or a
    /// chunk without a chunk index.
    ChunkIndex,
    /// Attachment and metadata indexes, summary offsets and the footer's
    /// offsets against the records they point at.
    SummaryIndex,
    /// Statistics that do not count what the file holds.
    Statistics,
}

impl Check {
    /// The check's name, as in JSON.
    pub fn name(self) -> &'static str {
        match self {
            Check::Integrity => "integrity",
            Check::Records => "records",
            Check::LogTimeOrder => "log_time_order",
            Check::ChunkTimes => "chunk_times",
            Check::MessageIndex => "message_index",
            Check::ChunkIndex => "chunk_index",
            Check::SummaryIndex => "summary_index",
            Check::Statistics => "statistics",
        }
    }
}

/// One finding.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Problem {
    pub check: Check,
    pub message: String,
}

impl fmt::Display for Problem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.check.name(), self.message)
    }
}

/// What the doctor found.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct DoctorReport {
    /// No problem at all.
    pub clean: bool,
    /// The problems, in the order found, at most [`MAX_PER_CHECK`] per check.
    pub problems: Vec<Problem>,
    /// Problems found beyond those kept.
    pub omitted: u64,
}

impl DoctorReport {
    /// Problems found in all, kept or not.
    pub fn total(&self) -> u64 {
        self.problems.len() as u64 + self.omitted
    }
}

/// Checks the MCAP file in `bytes`. See the module documentation.
pub fn doctor(bytes: &[u8]) -> DoctorReport {
    let mut d = Doctor::new(bytes);
    // After an error that stops the walk, what was not read is unknown,
    // not missing: the checks against the summary would only repeat it.
    if d.walk() {
        d.close_chunk();
        d.check_presence();
        d.check_chunk_indexes();
        d.check_summary_indexes();
        d.check_statistics();
    }
    let clean = d.problems.is_empty() && d.omitted == 0;
    DoctorReport {
        clean,
        problems: d.problems,
        omitted: d.omitted,
    }
}

/// Reads the file at `path` and checks it.
pub fn doctor_file(path: &Path) -> Result<DoctorReport> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    Ok(doctor(&bytes))
}

/// A chunk as found in the data section.
struct ChunkSeen {
    /// Record length including opcode and length prefix.
    length: u64,
    header: records::ChunkHeader,
    /// Channels with messages in the chunk.
    channels: BTreeSet<u16>,
    /// Message index records after the chunk: channel -> file offset.
    message_index_offsets: BTreeMap<u16, u64>,
    message_index_length: u64,
}

/// The chunk whose message indexes are being read (they follow it).
struct OpenChunk {
    offset: u64,
    /// Whether its records could be read (else its indexes are not checked).
    readable: bool,
    /// Offset inside the decompressed records -> (channel, log time).
    messages: BTreeMap<u64, (u16, u64)>,
    /// Messages per channel.
    counts: BTreeMap<u16, u64>,
    /// Offsets indexed so far, per channel.
    indexed: BTreeMap<u16, BTreeSet<u64>>,
}

struct Doctor<'a> {
    bytes: &'a [u8],
    problems: Vec<Problem>,
    kept: BTreeMap<Check, usize>,
    omitted: u64,
    records_seen: u64,
    in_summary: bool,
    saw_data_end: bool,
    footer: Option<(u64, records::Footer)>,
    /// Schema and channel definitions of the data section, by id.
    schemas: BTreeMap<u16, (records::SchemaHeader, Vec<u8>)>,
    channels: BTreeMap<u16, records::Channel>,
    summary_schemas: BTreeSet<u16>,
    summary_channels: BTreeSet<u16>,
    latest_log_time: Option<u64>,
    log_time_range: Option<(u64, u64)>,
    message_count: u64,
    channel_counts: BTreeMap<u16, u64>,
    chunks: BTreeMap<u64, ChunkSeen>,
    open_chunk: Option<OpenChunk>,
    /// Attachments: offset -> (record length, header, data size), None if
    /// it does not parse (already reported).
    attachments: BTreeMap<u64, Option<(u64, records::AttachmentHeader, u64)>>,
    /// Metadata: offset -> (record length, name), None if it does not parse.
    metadata: BTreeMap<u64, Option<(u64, String)>>,
    chunk_indexes: Vec<records::ChunkIndex>,
    attachment_indexes: Vec<records::AttachmentIndex>,
    metadata_indexes: Vec<records::MetadataIndex>,
    summary_offsets: Vec<records::SummaryOffset>,
    statistics: Option<records::Statistics>,
    /// Records between data end and footer: (offset, record length, opcode).
    summary_records: Vec<(u64, u64, u8)>,
}

impl<'a> Doctor<'a> {
    fn new(bytes: &'a [u8]) -> Self {
        Doctor {
            bytes,
            problems: Vec::new(),
            kept: BTreeMap::new(),
            omitted: 0,
            records_seen: 0,
            in_summary: false,
            saw_data_end: false,
            footer: None,
            schemas: BTreeMap::new(),
            channels: BTreeMap::new(),
            summary_schemas: BTreeSet::new(),
            summary_channels: BTreeSet::new(),
            latest_log_time: None,
            log_time_range: None,
            message_count: 0,
            channel_counts: BTreeMap::new(),
            chunks: BTreeMap::new(),
            open_chunk: None,
            attachments: BTreeMap::new(),
            metadata: BTreeMap::new(),
            chunk_indexes: Vec::new(),
            attachment_indexes: Vec::new(),
            metadata_indexes: Vec::new(),
            summary_offsets: Vec::new(),
            statistics: None,
            summary_records: Vec::new(),
        }
    }

    fn report(&mut self, check: Check, message: String) {
        let kept = self.kept.entry(check).or_default();
        if *kept < MAX_PER_CHECK {
            *kept += 1;
            self.problems.push(Problem { check, message });
        } else {
            self.omitted += 1;
        }
    }

    /// Reads the top-level records in file order; false if an error (the
    /// framing, the data-section or summary CRC, a cut) stopped it.
    fn walk(&mut self) -> bool {
        let bytes = self.bytes;
        let mut reader = LinearReader::new_with_options(
            LinearReaderOptions::default()
                .with_emit_chunks(true)
                .with_validate_data_section_crc(true)
                .with_validate_summary_section_crc(true)
                .with_check_finishes_after_end_magic(true)
                .with_record_length_limit(bytes.len()),
        );
        let mut remaining = bytes;
        let mut offset = mcap::MAGIC.len() as u64;
        while let Some(event) = reader.next_event() {
            match event {
                Err(e) => {
                    // The reader cannot resynchronise after this.
                    self.report(
                        Check::Integrity,
                        format!("at byte {offset}: {e} (the check stops here)"),
                    );
                    return false;
                }
                Ok(LinearReadEvent::ReadRequest(need)) => {
                    let n = need.min(remaining.len());
                    reader.insert(n).copy_from_slice(&remaining[..n]);
                    reader.notify_read(n);
                    remaining = &remaining[n..];
                }
                Ok(LinearReadEvent::Record { opcode, data }) => {
                    let at = offset;
                    let length = 9 + data.len() as u64;
                    offset += length;
                    self.top_level(opcode, data, at, length);
                }
            }
        }
        true
    }

    fn top_level(&mut self, opcode: u8, body: &[u8], at: u64, length: u64) {
        self.records_seen += 1;
        if opcode != op::MESSAGE_INDEX {
            self.close_chunk();
        }
        if self.in_summary && opcode != op::FOOTER {
            self.summary_records.push((at, length, opcode));
        }
        let record = match mcap::parse_record(opcode, body) {
            Ok(r) => r,
            Err(e) => {
                // Known to be there, so that its index is not reported too.
                match opcode {
                    op::ATTACHMENT => drop(self.attachments.insert(at, None)),
                    op::METADATA => drop(self.metadata.insert(at, None)),
                    _ => {}
                }
                let check = match e {
                    mcap::McapError::BadAttachmentCrc { .. } => Check::Integrity,
                    _ => Check::Records,
                };
                let name = op_name(opcode);
                return self.report(
                    check,
                    format!("{name} record at byte {at} does not parse: {e}"),
                );
            }
        };
        if self.records_seen == 1 && opcode != op::HEADER {
            self.report(
                Check::Records,
                format!("the first record is a {}, not a Header", op_name(opcode)),
            );
        }
        match record {
            Record::Header(h) => {
                if self.records_seen != 1 {
                    self.report(Check::Records, format!("a second Header at byte {at}"));
                }
                if h.library.is_empty() {
                    self.report(
                        Check::Records,
                        "Header.library is empty: it should name the software that wrote the file"
                            .into(),
                    );
                }
                if !matches!(h.profile.as_str(), "" | "ros1" | "ros2") {
                    self.report(
                        Check::Records,
                        format!("Header.profile {:?} is not a well-known profile", h.profile),
                    );
                }
            }
            Record::Schema { header, data } => self.schema(header, &data, at),
            Record::Channel(c) => self.channel(c, at),
            Record::Message { header, .. } => {
                if self.in_summary {
                    self.report(
                        Check::Records,
                        format!("a Message record in the summary section at byte {at}"),
                    );
                }
                self.message(&header, format!("at byte {at}"));
            }
            Record::Chunk { header, .. } => self.chunk(header, at, length),
            Record::MessageIndex(index) => self.message_index(index, at, length),
            Record::ChunkIndex(index) => self.chunk_indexes.push(index),
            Record::Attachment { header, data, .. } => {
                // The mcap crate has checked its CRC.
                let size = data.len() as u64;
                self.attachments.insert(at, Some((length, header, size)));
            }
            Record::AttachmentIndex(index) => self.attachment_indexes.push(index),
            Record::Metadata(m) => {
                self.metadata.insert(at, Some((length, m.name)));
            }
            Record::MetadataIndex(index) => self.metadata_indexes.push(index),
            Record::Statistics(s) => {
                if self.statistics.is_some() {
                    self.report(Check::Statistics, "more than one Statistics record".into());
                }
                self.statistics = Some(s);
            }
            Record::SummaryOffset(s) => self.summary_offsets.push(s),
            Record::DataEnd(_) => {
                self.saw_data_end = true;
                self.in_summary = true;
            }
            Record::Footer(f) => self.footer = Some((at, f)),
            Record::Unknown { opcode, .. } => self.report(
                Check::Records,
                format!("unknown record opcode 0x{opcode:02x} at byte {at}"),
            ),
        }
    }

    fn schema(&mut self, header: records::SchemaHeader, data: &[u8], at: u64) {
        let id = header.id;
        if id == 0 {
            self.report(
                Check::Records,
                format!("schema id 0 (reserved) at byte {at}"),
            );
        }
        if header.encoding.is_empty() && !data.is_empty() {
            self.report(
                Check::Records,
                format!("schema {id} has data but no encoding"),
            );
        }
        if let Some((previous, previous_data)) = self.schemas.get(&id) {
            if *previous != header || previous_data != data {
                self.report(
                    Check::Records,
                    format!("schema {id} at byte {at} differs from its first definition"),
                );
            } else if !self.in_summary {
                self.report(
                    Check::Records,
                    format!("schema {id} is defined twice in the data section"),
                );
            }
        } else if self.in_summary {
            self.report(
                Check::Records,
                format!("schema {id} of the summary section is not in the data section"),
            );
        }
        if self.in_summary {
            self.summary_schemas.insert(id);
        } else {
            self.schemas.entry(id).or_insert((header, data.to_vec()));
        }
    }

    fn channel(&mut self, c: records::Channel, at: u64) {
        let id = c.id;
        if c.schema_id != 0 && !self.schemas.contains_key(&c.schema_id) {
            self.report(
                Check::Records,
                format!(
                    "channel {id} ({:?}) refers to schema {}, which is not defined before it",
                    c.topic, c.schema_id
                ),
            );
        }
        if let Some(previous) = self.channels.get(&id) {
            if *previous != c {
                self.report(
                    Check::Records,
                    format!("channel {id} at byte {at} differs from its first definition"),
                );
            } else if !self.in_summary {
                self.report(
                    Check::Records,
                    format!("channel {id} is defined twice in the data section"),
                );
            }
        } else if self.in_summary {
            self.report(
                Check::Records,
                format!("channel {id} of the summary section is not in the data section"),
            );
        }
        if self.in_summary {
            self.summary_channels.insert(id);
        } else {
            self.channels.entry(id).or_insert(c);
        }
    }

    /// Checks a message's channel and log time; `place` says where it is.
    fn message(&mut self, h: &records::MessageHeader, place: String) {
        let topic = match self.channels.get(&h.channel_id) {
            Some(c) => format!("{:?}", c.topic),
            None => {
                self.report(
                    Check::Records,
                    format!(
                        "message {} {place} is on channel {}, which is not defined before it",
                        h.sequence, h.channel_id
                    ),
                );
                "<unknown>".to_string()
            }
        };
        if let Some(latest) = self.latest_log_time
            && h.log_time < latest
        {
            self.report(
                Check::LogTimeOrder,
                format!(
                    "Message.log_time {} on {topic} (sequence {}) {place} is less than the latest log time {latest}",
                    h.log_time, h.sequence
                ),
            );
        }
        self.latest_log_time = Some(
            self.latest_log_time
                .map_or(h.log_time, |t| t.max(h.log_time)),
        );
        self.log_time_range = Some(match self.log_time_range {
            None => (h.log_time, h.log_time),
            Some((lo, hi)) => (lo.min(h.log_time), hi.max(h.log_time)),
        });
        self.message_count += 1;
        *self.channel_counts.entry(h.channel_id).or_default() += 1;
    }

    /// Decompresses a chunk (CRC first) and checks its records.
    fn chunk(&mut self, header: records::ChunkHeader, at: u64, length: u64) {
        let bytes: &'a [u8] = self.bytes;
        let record = &bytes[at as usize..(at + length) as usize];
        // The whole chunk record is handed over at once; `input` is what is
        // left to feed (nothing, unless the reader asks past the chunk).
        // After the opcode and the length (9 bytes, as in `walk`).
        let mut reader = chunk_reader(&record[9..]);
        let mut input: &[u8] = &[];
        let mut inner_offset = 0u64;
        let mut open = OpenChunk {
            offset: at,
            readable: true,
            messages: BTreeMap::new(),
            counts: BTreeMap::new(),
            indexed: BTreeMap::new(),
        };
        let mut times: Option<(u64, u64)> = None;
        while let Some(event) = reader.next_event() {
            let (opcode, body) = match event {
                Ok(LinearReadEvent::ReadRequest(need)) => {
                    let n = need.min(input.len());
                    reader.insert(n).copy_from_slice(&input[..n]);
                    reader.notify_read(n);
                    input = &input[n..];
                    continue;
                }
                Ok(LinearReadEvent::Record { opcode, data }) => (opcode, data),
                Err(e) => {
                    open.readable = false;
                    self.report(Check::Integrity, format!("chunk at byte {at}: {e}"));
                    break;
                }
            };
            let here = inner_offset;
            inner_offset += 9 + body.len() as u64;
            let place = format!("in the chunk at byte {at} (offset {here})");
            match mcap::parse_record(opcode, body) {
                Ok(Record::Schema { header, data }) => self.schema(header, &data, at),
                Ok(Record::Channel(c)) => self.channel(c, at),
                Ok(Record::Message { header: h, .. }) => {
                    self.message(&h, place);
                    open.messages.insert(here, (h.channel_id, h.log_time));
                    *open.counts.entry(h.channel_id).or_default() += 1;
                    times = Some(match times {
                        None => (h.log_time, h.log_time),
                        Some((lo, hi)) => (lo.min(h.log_time), hi.max(h.log_time)),
                    });
                }
                Ok(other) => self.report(
                    Check::Records,
                    format!("a {} record {place}: only schemas, channels and messages belong in a chunk",
                        op_name(other.opcode())),
                ),
                Err(e) => self.report(
                    Check::Records,
                    format!("{} record {place} does not parse: {e}", op_name(opcode)),
                ),
            }
        }
        if open.readable && inner_offset != header.uncompressed_size {
            self.report(
                Check::Integrity,
                format!(
                    "chunk at byte {at} holds {inner_offset} bytes of records, its header says {}",
                    header.uncompressed_size
                ),
            );
        }
        if let Some((lo, hi)) = times {
            if lo != header.message_start_time {
                self.report(
                    Check::ChunkTimes,
                    format!(
                        "chunk at byte {at}: message_start_time {} is not its earliest message log time {lo}",
                        header.message_start_time
                    ),
                );
            }
            if hi != header.message_end_time {
                self.report(
                    Check::ChunkTimes,
                    format!(
                        "chunk at byte {at}: message_end_time {} is not its latest message log time {hi}",
                        header.message_end_time
                    ),
                );
            }
        }
        self.chunks.insert(
            at,
            ChunkSeen {
                length,
                header,
                channels: open.counts.keys().copied().collect(),
                message_index_offsets: BTreeMap::new(),
                message_index_length: 0,
            },
        );
        self.open_chunk = Some(open);
    }

    fn message_index(&mut self, index: records::MessageIndex, at: u64, length: u64) {
        let Some(open) = self.open_chunk.as_mut() else {
            return self.report(
                Check::MessageIndex,
                format!("message index at byte {at} does not follow a chunk"),
            );
        };
        let chunk_at = open.offset;
        let channel = index.channel_id;
        let mut found = Vec::new();
        if open.indexed.contains_key(&channel) {
            found.push(format!(
                "a second message index for channel {channel} after the chunk at byte {chunk_at}"
            ));
        }
        let seen = open.indexed.entry(channel).or_default();
        if open.readable {
            for e in &index.records {
                match open.messages.get(&e.offset) {
                    Some(&(c, t)) if c == channel && t == e.log_time => {
                        if !seen.insert(e.offset) {
                            found.push(format!(
                                "channel {channel}'s message index after the chunk at byte {chunk_at} lists offset {} twice",
                                e.offset
                            ));
                        }
                    }
                    Some(&(c, t)) => found.push(format!(
                        "channel {channel}'s message index after the chunk at byte {chunk_at}: the entry (log time {}, offset {}) points at a message of channel {c} at log time {t}",
                        e.log_time, e.offset
                    )),
                    None => found.push(format!(
                        "channel {channel}'s message index after the chunk at byte {chunk_at}: no message starts at offset {} (log time {})",
                        e.offset, e.log_time
                    )),
                }
            }
        }
        if let Some(c) = self.chunks.get_mut(&chunk_at) {
            c.message_index_offsets.entry(channel).or_insert(at);
            c.message_index_length += length;
        }
        for m in found {
            self.report(Check::MessageIndex, m);
        }
    }

    /// Ends the message indexes of the open chunk: if it has any, they must
    /// cover every message in it.
    fn close_chunk(&mut self) {
        let Some(open) = self.open_chunk.take() else {
            return;
        };
        if !open.readable || open.indexed.is_empty() {
            return;
        }
        for (channel, &n) in &open.counts {
            let indexed = open.indexed.get(channel).map_or(0, |s| s.len() as u64);
            if indexed != n {
                self.report(
                    Check::MessageIndex,
                    format!(
                        "the chunk at byte {} has {n} messages on channel {channel}, its message indexes list {indexed}",
                        open.offset
                    ),
                );
            }
        }
    }

    fn check_presence(&mut self) {
        if !self.saw_data_end {
            self.report(Check::Records, "the file has no DataEnd record".into());
        }
        if self.footer.is_none() {
            self.report(Check::Records, "the file has no Footer record".into());
        }
    }

    fn check_chunk_indexes(&mut self) {
        let mut indexed = BTreeSet::new();
        let indexes = std::mem::take(&mut self.chunk_indexes);
        for ci in &indexes {
            let at = ci.chunk_start_offset;
            if !indexed.insert(at) {
                self.report(
                    Check::ChunkIndex,
                    format!("two chunk indexes for the chunk at byte {at}"),
                );
                continue;
            }
            let Some(c) = self.chunks.get(&at) else {
                self.report(
                    Check::ChunkIndex,
                    format!("a chunk index points at byte {at}, where no chunk starts"),
                );
                continue;
            };
            let h = &c.header;
            let mut found = Vec::new();
            let mut compare = |what: &str, index: String, chunk: String| {
                if index != chunk {
                    found.push(format!(
                        "the chunk index of the chunk at byte {at} says {what} {index}, the chunk has {chunk}"
                    ));
                }
            };
            compare("length", ci.chunk_length.to_string(), c.length.to_string());
            compare(
                "message start time",
                ci.message_start_time.to_string(),
                h.message_start_time.to_string(),
            );
            compare(
                "message end time",
                ci.message_end_time.to_string(),
                h.message_end_time.to_string(),
            );
            compare(
                "compression",
                format!("{:?}", ci.compression),
                format!("{:?}", h.compression),
            );
            compare(
                "compressed size",
                ci.compressed_size.to_string(),
                h.compressed_size.to_string(),
            );
            compare(
                "uncompressed size",
                ci.uncompressed_size.to_string(),
                h.uncompressed_size.to_string(),
            );
            compare(
                "message index offsets",
                format!("{:?}", ci.message_index_offsets),
                format!("{:?}", c.message_index_offsets),
            );
            compare(
                "message index length",
                ci.message_index_length.to_string(),
                c.message_index_length.to_string(),
            );
            for channel in &c.channels {
                if !self.summary_channels.contains(channel) {
                    found.push(format!(
                        "the indexed chunk at byte {at} has messages on channel {channel}, which the summary section does not repeat"
                    ));
                }
                let schema = self.channels.get(channel).map_or(0, |ch| ch.schema_id);
                if schema != 0 && !self.summary_schemas.contains(&schema) {
                    found.push(format!(
                        "the indexed chunk at byte {at} has messages of schema {schema}, which the summary section does not repeat"
                    ));
                }
            }
            for m in found {
                self.report(Check::ChunkIndex, m);
            }
        }
        if !indexes.is_empty() {
            let missing: Vec<u64> = self
                .chunks
                .keys()
                .filter(|at| !indexed.contains(at))
                .copied()
                .collect();
            for at in missing {
                self.report(
                    Check::ChunkIndex,
                    format!("the chunk at byte {at} has no chunk index"),
                );
            }
        }
    }

    fn check_summary_indexes(&mut self) {
        let mut found = Vec::new();
        for ai in &self.attachment_indexes {
            match self.attachments.get(&ai.offset) {
                None => found.push(format!(
                    "an attachment index ({:?}) points at byte {}, where no attachment starts",
                    ai.name, ai.offset
                )),
                Some(None) => {}
                Some(Some((length, h, size))) => {
                    let index = (
                        ai.length,
                        &ai.name,
                        &ai.media_type,
                        ai.log_time,
                        ai.create_time,
                        ai.data_size,
                    );
                    let record = (
                        *length,
                        &h.name,
                        &h.media_type,
                        h.log_time,
                        h.create_time,
                        *size,
                    );
                    if index != record {
                        found.push(format!(
                            "the attachment index of the attachment at byte {} says (length, name, media type, log time, create time, data size) = {index:?}, the attachment has {record:?}",
                            ai.offset
                        ));
                    }
                }
            }
        }
        if !self.attachment_indexes.is_empty()
            && self.attachment_indexes.len() != self.attachments.len()
        {
            found.push(format!(
                "{} attachment indexes for {} attachments",
                self.attachment_indexes.len(),
                self.attachments.len()
            ));
        }
        for mi in &self.metadata_indexes {
            match self.metadata.get(&mi.offset) {
                None => found.push(format!(
                    "a metadata index ({:?}) points at byte {}, where no metadata record starts",
                    mi.name, mi.offset
                )),
                Some(None) => {}
                Some(Some((length, name))) => {
                    if (mi.length, &mi.name) != (*length, name) {
                        found.push(format!(
                            "the metadata index of the metadata at byte {} says length {} and name {:?}, the record has {length} and {name:?}",
                            mi.offset, mi.length, mi.name
                        ));
                    }
                }
            }
        }
        if !self.metadata_indexes.is_empty() && self.metadata_indexes.len() != self.metadata.len() {
            found.push(format!(
                "{} metadata indexes for {} metadata records",
                self.metadata_indexes.len(),
                self.metadata.len()
            ));
        }
        for so in &self.summary_offsets {
            let end = so.group_start.saturating_add(so.group_length);
            let group: Vec<_> = self
                .summary_records
                .iter()
                .filter(|(at, _, _)| (so.group_start..end).contains(at))
                .collect();
            let name = op_name(so.group_opcode);
            let tiles = group.first().is_some_and(|r| r.0 == so.group_start)
                && group.windows(2).all(|w| w[0].0 + w[0].1 == w[1].0)
                && group.last().is_some_and(|r| r.0 + r.1 == end);
            if !tiles {
                found.push(format!(
                    "the summary offset of the {name} group ({}..{end}) does not span whole summary records",
                    so.group_start
                ));
            } else if let Some(r) = group.iter().find(|r| r.2 != so.group_opcode) {
                found.push(format!(
                    "the summary offset of the {name} group ({}..{end}) covers a {} record at byte {}",
                    so.group_start,
                    op_name(r.2),
                    r.0
                ));
            }
        }
        if let Some((_, f)) = &self.footer {
            let summary_start = self.summary_records.first().map_or(0, |r| r.0);
            if f.summary_start != summary_start {
                found.push(format!(
                    "Footer.summary_start is {}, the summary section starts at {summary_start}",
                    f.summary_start
                ));
            }
            let offsets_start = self
                .summary_records
                .iter()
                .find(|r| r.2 == op::SUMMARY_OFFSET)
                .map_or(0, |r| r.0);
            if f.summary_offset_start != offsets_start {
                found.push(format!(
                    "Footer.summary_offset_start is {}, the summary offsets start at {offsets_start}",
                    f.summary_offset_start
                ));
            }
        }
        for m in found {
            self.report(Check::SummaryIndex, m);
        }
    }

    fn check_statistics(&mut self) {
        let Some(s) = self.statistics.clone() else {
            return;
        };
        let mut found = Vec::new();
        let mut compare = |what: &str, stated: String, actual: String| {
            if stated != actual {
                found.push(format!(
                    "Statistics say {what} {stated}, the file has {actual}"
                ));
            }
        };
        compare(
            "message count",
            s.message_count.to_string(),
            self.message_count.to_string(),
        );
        compare(
            "schema count",
            s.schema_count.to_string(),
            self.schemas.len().to_string(),
        );
        compare(
            "channel count",
            s.channel_count.to_string(),
            self.channels.len().to_string(),
        );
        compare(
            "attachment count",
            s.attachment_count.to_string(),
            self.attachments.len().to_string(),
        );
        compare(
            "metadata count",
            s.metadata_count.to_string(),
            self.metadata.len().to_string(),
        );
        compare(
            "chunk count",
            s.chunk_count.to_string(),
            self.chunks.len().to_string(),
        );
        if let Some((lo, hi)) = self.log_time_range {
            compare(
                "message start time",
                s.message_start_time.to_string(),
                lo.to_string(),
            );
            compare(
                "message end time",
                s.message_end_time.to_string(),
                hi.to_string(),
            );
        }
        let stated: BTreeMap<u16, u64> = s
            .channel_message_counts
            .into_iter()
            .filter(|&(_, n)| n > 0)
            .collect();
        compare(
            "message counts per channel",
            format!("{stated:?}"),
            format!("{:?}", self.channel_counts),
        );
        for m in found {
            self.report(Check::Statistics, m);
        }
    }
}

fn op_name(opcode: u8) -> String {
    let name = match opcode {
        op::HEADER => "Header",
        op::FOOTER => "Footer",
        op::SCHEMA => "Schema",
        op::CHANNEL => "Channel",
        op::MESSAGE => "Message",
        op::CHUNK => "Chunk",
        op::MESSAGE_INDEX => "MessageIndex",
        op::CHUNK_INDEX => "ChunkIndex",
        op::ATTACHMENT => "Attachment",
        op::ATTACHMENT_INDEX => "AttachmentIndex",
        op::STATISTICS => "Statistics",
        op::METADATA => "Metadata",
        op::METADATA_INDEX => "MetadataIndex",
        op::SUMMARY_OFFSET => "SummaryOffset",
        op::DATA_END => "DataEnd",
        _ => return format!("opcode 0x{opcode:02x}"),
    };
    name.to_string()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::record::testutil;

    fn sample_bytes(n: usize) -> Vec<u8> {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("run.mcap");
        testutil::write_sample(&path, n).unwrap();
        std::fs::read(&path).unwrap()
    }

    fn checks(d: &DoctorReport) -> BTreeSet<Check> {
        d.problems.iter().map(|p| p.check).collect()
    }

    /// The checks that found problems are exactly `want`.
    fn assert_checks(d: &DoctorReport, want: &[Check]) {
        let want: BTreeSet<Check> = want.iter().copied().collect();
        assert_eq!(checks(d), want, "{:#?}", d.problems);
    }

    fn u64_at(b: &[u8], at: usize) -> u64 {
        u64::from_le_bytes(b[at..at + 8].try_into().unwrap())
    }

    fn add_u64(b: &mut [u8], at: usize, delta: u64) {
        let v = u64_at(b, at).wrapping_add(delta);
        b[at..at + 8].copy_from_slice(&v.to_le_bytes());
    }

    /// Offset of the first summary record of `opcode`, from the summary
    /// offsets (read with the mcap crate's reader).
    fn group_start(b: &[u8], opcode: u8) -> usize {
        let footer = mcap::read::footer(b).unwrap();
        let start = footer.summary_offset_start as usize;
        let end = b.len() - mcap::MAGIC.len();
        for r in mcap::read::LinearReader::sans_magic(&b[start..end]) {
            if let Record::SummaryOffset(so) = r.unwrap()
                && so.group_opcode == opcode
            {
                return so.group_start as usize;
            }
        }
        panic!("no {} group", op_name(opcode));
    }

    /// Zeroes the data-section and summary CRCs (0 = not computed), so that
    /// an edit is left for the check under test to find.
    fn unseal(b: &mut [u8]) {
        let footer = mcap::read::footer(b).unwrap();
        let data_end_crc = footer.summary_start as usize - 4;
        b[data_end_crc..data_end_crc + 4].fill(0);
        let summary_crc = b.len() - mcap::MAGIC.len() - 4;
        b[summary_crc..summary_crc + 4].fill(0);
    }

    /// The index of the first chunk with messages.
    fn first_chunk_index(b: &[u8]) -> records::ChunkIndex {
        let summary = mcap::read::Summary::read(b).unwrap().unwrap();
        summary
            .chunk_indexes
            .into_iter()
            .find(|c| !c.message_index_offsets.is_empty())
            .unwrap()
    }

    /// A file written by the mcap crate with `options`: a schema'd and a
    /// schemaless channel, messages at `times`.
    fn other_writer(options: mcap::WriteOptions, times: &[u64]) -> Vec<u8> {
        let mut out = std::io::Cursor::new(Vec::new());
        {
            let mut w = options.library("test").create(&mut out).unwrap();
            let schema = w.add_schema("s", "raw", b"{}").unwrap();
            let a = w
                .add_channel(schema, "/a", "raw", &BTreeMap::new())
                .unwrap();
            let b = w.add_channel(0, "/b", "raw", &BTreeMap::new()).unwrap();
            for (k, &t) in times.iter().enumerate() {
                let header = records::MessageHeader {
                    channel_id: if k % 3 == 0 { b } else { a },
                    sequence: k as u32,
                    log_time: t,
                    publish_time: t,
                };
                w.write_to_known_channel(&header, &[k as u8; 40]).unwrap();
            }
            w.attach(&mcap::Attachment {
                log_time: 0,
                create_time: 0,
                name: "x".into(),
                media_type: "text/plain".into(),
                data: std::borrow::Cow::Borrowed(b"attached"),
            })
            .unwrap();
            w.write_metadata(&records::Metadata {
                name: "m".into(),
                metadata: BTreeMap::from([("k".to_string(), "v".to_string())]),
            })
            .unwrap();
            w.finish().unwrap();
        }
        out.into_inner()
    }

    #[test]
    fn a_sample_recording_is_clean() {
        let d = doctor(&sample_bytes(3000));
        assert!(d.clean, "{:#?}", d.problems);
        assert_eq!(d.total(), 0);
    }

    #[test]
    fn well_formed_files_of_other_layouts_are_clean() {
        let times: Vec<u64> = (0..500).map(|k| 1000 + k / 2).collect();
        for (i, options) in [
            mcap::WriteOptions::new(),
            mcap::WriteOptions::new().chunk_size(Some(64)),
            mcap::WriteOptions::new().compression(None),
            mcap::WriteOptions::new().use_chunks(false),
            mcap::WriteOptions::new().emit_statistics(false),
            mcap::WriteOptions::new().emit_message_indexes(false),
            mcap::WriteOptions::new().emit_chunk_indexes(false),
            mcap::WriteOptions::new().emit_summary_offsets(false),
            mcap::WriteOptions::new().emit_attachment_indexes(false),
            // Not calculate_chunk_crcs(false): mcap 0.26 then writes a wrong
            // data-section CRC, which the doctor rightly reports.
        ]
        .into_iter()
        .enumerate()
        {
            let d = doctor(&other_writer(options.compression_threads(0), &times));
            assert!(d.clean, "layout {i}: {:#?}", d.problems);
        }
        // No messages at all.
        let d = doctor(&other_writer(mcap::WriteOptions::new(), &[]));
        assert!(d.clean, "{:#?}", d.problems);
    }

    #[test]
    fn messages_that_go_back_in_time_are_found_and_counted() {
        let d = doctor(&other_writer(mcap::WriteOptions::new(), &[20, 10, 30]));
        assert_checks(&d, &[Check::LogTimeOrder]);
        assert_eq!(d.total(), 1);
        assert!(
            d.problems[0]
                .message
                .starts_with("Message.log_time 10 on \"/a\" (sequence 1) in the chunk at byte"),
            "{}",
            d.problems[0]
        );
        // Outside chunks too, and only MAX_PER_CHECK are kept.
        let times: Vec<u64> = (0..100).flat_map(|k| [2 * k + 5, 2 * k]).collect();
        let d = doctor(&other_writer(
            mcap::WriteOptions::new().use_chunks(false),
            &times,
        ));
        assert!(!d.clean);
        assert_eq!(checks(&d), BTreeSet::from([Check::LogTimeOrder]));
        assert_eq!(d.problems.len(), MAX_PER_CHECK);
        assert_eq!(d.total(), 100);
        assert!(
            d.problems[0].message.contains(" at byte "),
            "{}",
            d.problems[0]
        );
    }

    #[test]
    fn indexed_chunks_need_their_channels_and_schemas_in_the_summary() {
        let options = mcap::WriteOptions::new()
            .repeat_channels(false)
            .repeat_schemas(false);
        let d = doctor(&other_writer(options, &[1, 2, 3]));
        assert_checks(&d, &[Check::ChunkIndex]);
        let text: Vec<String> = d.problems.iter().map(|p| p.to_string()).collect();
        assert!(text.iter().any(|m| m.contains("channel 1,")), "{text:#?}");
        assert!(text.iter().any(|m| m.contains("schema 1,")), "{text:#?}");
    }

    #[test]
    fn a_damaged_chunk_fails_its_crc() {
        let mut b = sample_bytes(3000);
        let ci = first_chunk_index(&b);
        let at = (ci.chunk_start_offset + ci.chunk_length / 2) as usize;
        b[at] ^= 0x5a;
        unseal(&mut b);
        let d = doctor(&b);
        assert!(checks(&d).contains(&Check::Integrity), "{:#?}", d.problems);
        let text = d.problems[0].to_string();
        assert!(
            text.starts_with(&format!(
                "integrity: chunk at byte {}",
                ci.chunk_start_offset
            )),
            "{text}"
        );
        // The data-section CRC catches the same byte.
        let mut b = sample_bytes(3000);
        b[at] ^= 0x5a;
        let d = doctor(&b);
        assert!(
            d.problems
                .iter()
                .any(|p| p.check == Check::Integrity
                    && p.message.contains("Data section CRC failed")),
            "{:#?}",
            d.problems
        );
    }

    #[test]
    fn a_cut_file_lacks_its_end() {
        let b = sample_bytes(3000);
        let cut = b.len() * 2 / 3;
        let d = doctor(&b[..cut]);
        assert_eq!(d.total(), 1, "{:#?}", d.problems);
        assert_eq!(d.problems[0].check, Check::Integrity);
        assert!(
            d.problems[0].message.ends_with("(the check stops here)"),
            "{}",
            d.problems[0]
        );
        // Whole records, but no summary and no footer.
        let d = doctor(&b[..first_chunk_index(&b).chunk_start_offset as usize]);
        assert!(checks(&d).contains(&Check::Integrity), "{:#?}", d.problems);
    }

    #[test]
    fn a_chunk_time_range_that_is_not_its_messages_is_found() {
        let mut b = sample_bytes(3000);
        let ci = first_chunk_index(&b);
        // Chunk record: opcode, length, message_start_time, message_end_time.
        add_u64(&mut b, ci.chunk_start_offset as usize + 17, 1);
        unseal(&mut b);
        let d = doctor(&b);
        assert_checks(&d, &[Check::ChunkTimes, Check::ChunkIndex]);
        assert!(
            d.problems[0].message.contains("message_end_time"),
            "{}",
            d.problems[0]
        );
    }

    #[test]
    fn a_message_index_entry_off_its_message_is_found() {
        let mut b = sample_bytes(3000);
        let ci = first_chunk_index(&b);
        let (_, &at) = ci.message_index_offsets.iter().next().unwrap();
        // MessageIndex: opcode, length, channel id, array length, then
        // (log time, offset) pairs.
        add_u64(&mut b, at as usize + 15 + 8, 1);
        unseal(&mut b);
        let d = doctor(&b);
        assert_checks(&d, &[Check::MessageIndex]);
        // The entry points nowhere, and its message is left unindexed.
        assert_eq!(d.total(), 2, "{:#?}", d.problems);
        // A log time that is not the message's.
        let mut b = sample_bytes(3000);
        add_u64(&mut b, at as usize + 15, 1);
        unseal(&mut b);
        let d = doctor(&b);
        assert_checks(&d, &[Check::MessageIndex]);
        assert!(
            d.problems[0].message.contains("points at a message"),
            "{}",
            d.problems[0]
        );
    }

    #[test]
    fn summary_records_that_do_not_match_the_file_are_found() {
        let b0 = sample_bytes(3000);
        // (group, byte offset in its first record, check)
        for (opcode, field, check) in [
            (op::CHUNK_INDEX, 9 + 16, Check::ChunkIndex),
            (op::CHUNK_INDEX, 9, Check::ChunkIndex),
            (op::STATISTICS, 9, Check::Statistics),
            (op::ATTACHMENT_INDEX, 9, Check::SummaryIndex),
            (op::METADATA_INDEX, 9, Check::SummaryIndex),
        ] {
            let mut b = b0.clone();
            let at = group_start(&b, opcode) + field;
            add_u64(&mut b, at, 1);
            unseal(&mut b);
            let d = doctor(&b);
            assert_eq!(
                checks(&d),
                BTreeSet::from([check]),
                "{} + {field}: {:#?}",
                op_name(opcode),
                d.problems
            );
        }
        // The footer's offsets.
        let mut b = b0.clone();
        unseal(&mut b);
        let footer_at = b.len() - mcap::MAGIC.len() - 20;
        add_u64(&mut b, footer_at, 1);
        let d = doctor(&b);
        assert!(
            d.problems
                .iter()
                .any(|p| p.check == Check::SummaryIndex
                    && p.message.starts_with("Footer.summary_start")),
            "{:#?}",
            d.problems
        );
        // A damaged summary fails its CRC.
        let mut b = b0.clone();
        let at = group_start(&b, op::STATISTICS) + 9;
        add_u64(&mut b, at, 1);
        let d = doctor(&b);
        assert!(checks(&d).contains(&Check::Integrity), "{:#?}", d.problems);
    }

    #[test]
    fn a_damaged_attachment_fails_its_crc() {
        let mut b = sample_bytes(300);
        let summary = mcap::read::Summary::read(&b).unwrap().unwrap();
        let a = &summary.attachment_indexes[0];
        // The last byte of the data, just before the CRC.
        let at = (a.offset + a.length) as usize - 5;
        b[at] ^= 1;
        unseal(&mut b);
        let d = doctor(&b);
        assert_checks(&d, &[Check::Integrity]);
        assert!(
            d.problems[0].message.contains("Attachment CRC failed"),
            "{}",
            d.problems[0]
        );
    }

    #[test]
    fn any_flipped_bit_is_found_without_a_panic_or_a_hang() {
        // Every byte of a recording is under a CRC (data section, summary)
        // or is magic, so no damage may pass as clean. (The official CLI's
        // doctor hangs, aborts or panics on some of these.)
        let b0 = sample_bytes(300);
        let mut state = 0x5eed_d0c7_u64;
        let mut next = |n: usize| {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1);
            ((state >> 33) as usize) % n
        };
        for i in 0..300 {
            let mut b = b0.clone();
            for _ in 0..1 + next(3) {
                let at = next(b.len());
                b[at] ^= 1 << next(8);
            }
            let d = doctor(&b);
            assert!(!d.clean, "damage {i} passed as clean");
        }
        for n in [0, 1, 8, 9, 100, b0.len() / 2, b0.len() - 1] {
            assert!(!doctor(&b0[..n]).clean, "cut at {n}");
        }
    }

    #[test]
    fn the_report_json_names_the_checks() {
        let d = doctor(&other_writer(mcap::WriteOptions::new(), &[20, 10]));
        let v = serde_json::to_value(&d).unwrap();
        assert_eq!(v["clean"], false);
        assert_eq!(v["problems"][0]["check"], "log_time_order");
        assert_eq!(v["omitted"], 0);
    }
}
