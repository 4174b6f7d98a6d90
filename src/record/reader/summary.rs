//! The end of a recording: its footer, the data end record before the
//! summary, and the summary section itself (schemas, channels, statistics,
//! the chunk indexes and the metadata and attachment indexes), read without touching the data
//! section.
//!
//! The mcap crate's `SummaryReader` is not used for the summary: it neither
//! checks the summary CRC nor bounds the fields inside a record before its
//! parser reserves their declared lengths (see [`super::parse`]). The
//! section is read whole (it is small: a few records per chunk, and it is
//! bounded by [`CHUNK_LIMIT`]), its CRC checked, and its records framed by
//! the crate's linear reader and parsed with [`parse`].

use std::collections::HashMap;
use std::fs::File;
use std::sync::Arc;

use mcap::records::{Record, op};
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};

use super::feed::read_at;
use super::parse::{op_name, parse};
use super::{CHUNK_LIMIT, ChannelDef, ChunkSpan, MAGIC, SchemaInfo};

/// Opcode byte and u64 length that precede every record body.
pub(super) const RECORD_HEAD: usize = 9;
/// Footer record (head + summary start, summary offset start, CRC).
const FOOTER_RECORD: usize = RECORD_HEAD + 8 + 8 + 4;
/// Data end record (head + data section CRC).
const DATA_END_RECORD: u64 = RECORD_HEAD as u64 + 4;

/// The footer record and its offset, if the file ends with one and the magic.
pub(super) fn footer(
    file: &mut File,
    size: u64,
) -> std::io::Result<Option<(u64, mcap::records::Footer)>> {
    let Some(at) = size.checked_sub((FOOTER_RECORD + MAGIC.len()) as u64) else {
        return Ok(None);
    };
    if at < MAGIC.len() as u64 {
        return Ok(None);
    }
    let b = read_at(file, at, FOOTER_RECORD + MAGIC.len())?;
    if b.len() < FOOTER_RECORD + MAGIC.len()
        || b[0] != op::FOOTER
        || !b.ends_with(MAGIC)
        || u64_at(&b, 1) != 20
    {
        return Ok(None);
    }
    Ok(Some((
        at,
        mcap::records::Footer {
            summary_start: u64_at(&b, 9),
            summary_offset_start: u64_at(&b, 17),
            summary_crc: u32::from_le_bytes([b[25], b[26], b[27], b[28]]),
        },
    )))
}

fn u64_at(b: &[u8], at: usize) -> u64 {
    let mut x = [0; 8];
    x.copy_from_slice(&b[at..at + 8]);
    u64::from_le_bytes(x)
}

/// Offset of the data end record that must sit right before the summary
/// (or before the footer, without a summary), or why it is not there.
pub(super) fn data_end(
    file: &mut File,
    footer_at: u64,
    footer: &mcap::records::Footer,
) -> std::io::Result<std::result::Result<u64, String>> {
    let before = if footer.summary_start == 0 {
        footer_at
    } else {
        footer.summary_start
    };
    let lowest = MAGIC.len() as u64 + DATA_END_RECORD;
    if before > footer_at || before < lowest {
        return Ok(Err(format!(
            "the footer's summary start {} is outside the file's records (bytes {lowest}..{footer_at})",
            footer.summary_start
        )));
    }
    let at = before - DATA_END_RECORD;
    let b = read_at(file, at, DATA_END_RECORD as usize)?;
    if b.len() == DATA_END_RECORD as usize && b[0] == op::DATA_END && u64_at(&b, 1) == 4 {
        Ok(Ok(at))
    } else {
        Ok(Err(format!(
            "no data end record before the {} at byte {before}",
            if footer.summary_start == 0 {
                "footer"
            } else {
                "summary"
            }
        )))
    }
}

/// What the summary section holds that the reader uses.
#[derive(Default)]
pub(super) struct Summary {
    pub channels: HashMap<u16, Arc<ChannelDef>>,
    /// Every schema, by id, with its data.
    pub schemas: Vec<SchemaInfo>,
    pub stats: Option<mcap::records::Statistics>,
    pub metadata_indexes: Vec<mcap::records::MetadataIndex>,
    pub attachment_indexes: Vec<mcap::records::AttachmentIndex>,
    /// The chunk indexes, in the order the summary lists them.
    pub chunks: Vec<ChunkSpan>,
}

/// Reads the summary section (from `start` to the footer at `footer_at`),
/// checking its CRC. None if the file has no summary.
pub(super) fn read(
    file: &mut File,
    footer_at: u64,
    footer: &mcap::records::Footer,
) -> std::io::Result<std::result::Result<Option<Summary>, String>> {
    if footer.summary_start == 0 {
        return Ok(Ok(None));
    }
    let start = footer.summary_start;
    // The CRC covers the summary and the footer up to its CRC field.
    let crc_end = footer_at + RECORD_HEAD as u64 + 16;
    let len = crc_end - start;
    if len > CHUNK_LIMIT as u64 {
        return Ok(Err(format!(
            "the summary section (bytes {start}..{footer_at}) is {len} bytes, more than the {CHUNK_LIMIT} a reader accepts"
        )));
    }
    let bytes = read_at(file, start, len as usize)?;
    if bytes.len() as u64 != len {
        return Ok(Err(format!(
            "the summary section (bytes {start}..{footer_at}) is cut off"
        )));
    }
    if footer.summary_crc != 0 {
        let calculated = crc32fast::hash(&bytes);
        if calculated != footer.summary_crc {
            return Ok(Err(format!(
                "summary section (bytes {start}..{footer_at}) is corrupt: CRC {calculated:08x}, the footer says {:08x}",
                footer.summary_crc
            )));
        }
    }
    let records = &bytes[..(footer_at - start) as usize];
    Ok(parse_section(records, start).map(Some))
}

fn parse_section(records: &[u8], start: u64) -> std::result::Result<Summary, String> {
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_skip_start_magic(true)
            .with_skip_end_magic(true)
            .with_record_length_limit(records.len()),
    );
    reader.insert(records.len()).copy_from_slice(records);
    reader.notify_read(records.len());
    let mut fed_eof = false;
    let mut out = Summary::default();
    let mut schema_names: HashMap<u16, String> = HashMap::new();
    let mut pos = start;
    while let Some(event) = reader.next_event() {
        let (opcode, body) = match event {
            Ok(LinearReadEvent::ReadRequest(_)) if !fed_eof => {
                fed_eof = true;
                reader.notify_read(0);
                continue;
            }
            Ok(LinearReadEvent::ReadRequest(_)) | Err(_) => {
                return Err(format!(
                    "summary section: the record at byte {pos} is cut off or corrupt"
                ));
            }
            Ok(LinearReadEvent::Record { opcode, data }) => (opcode, data),
        };
        let at = pos;
        pos += (RECORD_HEAD + body.len()) as u64;
        let wanted = matches!(
            opcode,
            op::SCHEMA
                | op::CHANNEL
                | op::STATISTICS
                | op::CHUNK_INDEX
                | op::METADATA_INDEX
                | op::ATTACHMENT_INDEX
        );
        if !wanted {
            continue;
        }
        let record = parse(opcode, body).map_err(|m| {
            format!(
                "summary section: {} record at byte {at}: {m}",
                op_name(opcode)
            )
        })?;
        match record {
            Record::Schema { header, data } => {
                schema_names.insert(header.id, header.name.clone());
                out.schemas.push(SchemaInfo {
                    id: header.id,
                    name: header.name,
                    encoding: header.encoding,
                    data: data.into_owned(),
                });
            }
            Record::Channel(c) => {
                let schema_name = super::schema_name_of(&schema_names, c.schema_id).ok_or_else(|| {
                    format!(
                        "summary section: channel {} ({}) at byte {at} refers to schema {}, which is not defined",
                        c.id, c.topic, c.schema_id
                    )
                })?;
                out.channels.insert(
                    c.id,
                    Arc::new(ChannelDef {
                        topic: c.topic,
                        schema_name,
                        message_encoding: c.message_encoding,
                    }),
                );
            }
            Record::Statistics(s) => out.stats = Some(s),
            Record::MetadataIndex(m) => out.metadata_indexes.push(m),
            Record::AttachmentIndex(a) => out.attachment_indexes.push(a),
            Record::ChunkIndex(c) => out.chunks.push(ChunkSpan {
                offset: c.chunk_start_offset,
                length: c.chunk_length,
                start_ns: c.message_start_time,
                end_ns: c.message_end_time,
            }),
            _ => {}
        }
    }
    out.schemas.sort_by_key(|s| s.id);
    out.schemas.dedup_by_key(|s| s.id);
    Ok(out)
}
