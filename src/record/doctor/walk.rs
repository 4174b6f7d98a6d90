//! The walk of the file's top-level records in file order, with the mcap
//! crate's sans-io linear reader, and the checks of each record as it is
//! met: the header, schema and channel definitions (before use, and the
//! same each time), messages on known channels in log-time order, and
//! records that belong to neither section. Chunks are opened by
//! [`super::chunks`].

use mcap::records::{self, Record, op};
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};

use super::{Check, Doctor, record_name};

impl<'a> Doctor<'a> {
    /// Reads the top-level records in file order; false if an error (the
    /// framing, the data-section or summary CRC, a cut) stopped it.
    pub(super) fn walk(&mut self) -> bool {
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
            Err(e) => return self.unparsed(opcode, at, &e),
        };
        if self.records_seen == 1 && opcode != op::HEADER {
            self.report(
                Check::Records,
                format!(
                    "the first record is a {}, not a Header",
                    record_name(opcode)
                ),
            );
        }
        match record {
            Record::Header(h) => self.header(&h, at),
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

    /// A top-level record that does not parse.
    fn unparsed(&mut self, opcode: u8, at: u64, e: &mcap::McapError) {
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
        let name = record_name(opcode);
        self.report(
            check,
            format!("{name} record at byte {at} does not parse: {e}"),
        );
    }

    fn header(&mut self, h: &records::Header, at: u64) {
        if self.records_seen != 1 {
            self.report(Check::Records, format!("a second Header at byte {at}"));
        }
        if h.library.is_empty() {
            self.report(
                Check::Records,
                "Header.library is empty: it should name the software that wrote the file".into(),
            );
        }
        if !matches!(h.profile.as_str(), "" | "ros1" | "ros2") {
            self.report(
                Check::Records,
                format!("Header.profile {:?} is not a well-known profile", h.profile),
            );
        }
    }

    pub(super) fn schema(&mut self, header: records::SchemaHeader, data: &[u8], at: u64) {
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

    pub(super) fn channel(&mut self, c: records::Channel, at: u64) {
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
    pub(super) fn message(&mut self, h: &records::MessageHeader, place: String) {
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
}
