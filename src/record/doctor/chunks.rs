//! A chunk and the message indexes that follow it: the chunk decompressed
//! by a reader of its own (CRC first), its records (only schemas, channels
//! and messages), its size and message time range against its header, and
//! each message index entry against the message it points at.

use std::collections::{BTreeMap, BTreeSet};

use mcap::records::{self, Record};
use mcap::sans_io::LinearReadEvent;

use super::{Check, Doctor, record_name};
use crate::record::reader::chunk_reader;

/// A chunk as found in the data section.
pub(super) struct ChunkSeen {
    /// Record length including opcode and length prefix.
    pub(super) length: u64,
    pub(super) header: records::ChunkHeader,
    /// Channels with messages in the chunk.
    pub(super) channels: BTreeSet<u16>,
    /// Message index records after the chunk: channel -> file offset.
    pub(super) message_index_offsets: BTreeMap<u16, u64>,
    pub(super) message_index_length: u64,
}

/// The chunk whose message indexes are being read (they follow it).
pub(super) struct OpenChunk {
    pub(super) offset: u64,
    /// Whether its records could be read (else its indexes are not checked).
    pub(super) readable: bool,
    /// Offset inside the decompressed records -> (channel, log time).
    pub(super) messages: BTreeMap<u64, (u16, u64)>,
    /// Messages per channel.
    pub(super) counts: BTreeMap<u16, u64>,
    /// Offsets indexed so far, per channel.
    pub(super) indexed: BTreeMap<u16, BTreeSet<u64>>,
}

impl<'a> Doctor<'a> {
    /// Decompresses a chunk (CRC first) and checks its records.
    pub(super) fn chunk(&mut self, header: records::ChunkHeader, at: u64, length: u64) {
        let bytes: &'a [u8] = self.bytes;
        let record = &bytes[at as usize..(at + length) as usize];
        // After the opcode and the length (9 bytes, as in `walk`).
        let (open, inner_offset, times) = self.chunk_records(&record[9..], at);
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

    /// Reads the records of the chunk at `at` from its record `body`: the
    /// chunk as its message indexes will be checked against, the bytes of
    /// records it held, and the range of its messages' log times.
    fn chunk_records(&mut self, body: &'a [u8], at: u64) -> (OpenChunk, u64, Option<(u64, u64)>) {
        // The whole chunk record is handed over at once; `input` is what is
        // left to feed (nothing, unless the reader asks past the chunk).
        let mut reader = chunk_reader(body);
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
                        record_name(other.opcode())),
                ),
                Err(e) => self.report(
                    Check::Records,
                    format!("{} record {place} does not parse: {e}", record_name(opcode)),
                ),
            }
        }
        (open, inner_offset, times)
    }

    pub(super) fn message_index(&mut self, index: records::MessageIndex, at: u64, length: u64) {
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
    pub(super) fn close_chunk(&mut self) {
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
}
