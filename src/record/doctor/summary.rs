//! The cross-checks made once the whole file is walked: the data end and
//! footer are there, each chunk index describes its chunk, the attachment
//! and metadata indexes, summary offsets and footer offsets point at what
//! they say, and the statistics count what the file holds.

use std::collections::{BTreeMap, BTreeSet};

use mcap::records::{self, op};

use super::chunks::ChunkSeen;
use super::{Check, Doctor, record_name};

impl Doctor<'_> {
    pub(super) fn check_presence(&mut self) {
        if !self.saw_data_end {
            self.report(Check::Records, "the file has no DataEnd record".into());
        }
        if self.footer.is_none() {
            self.report(Check::Records, "the file has no Footer record".into());
        }
    }

    pub(super) fn check_chunk_indexes(&mut self) {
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
            let found = self.chunk_index_findings(ci, c);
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

    /// What is wrong with the chunk index `ci` of the chunk `c`.
    fn chunk_index_findings(&self, ci: &records::ChunkIndex, c: &ChunkSeen) -> Vec<String> {
        let at = ci.chunk_start_offset;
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
        found
    }

    pub(super) fn check_summary_indexes(&mut self) {
        let found = [
            self.attachment_index_findings(),
            self.metadata_index_findings(),
            self.summary_offset_findings(),
            self.footer_findings(),
        ]
        .concat();
        for m in found {
            self.report(Check::SummaryIndex, m);
        }
    }

    /// The attachment indexes against the attachments.
    fn attachment_index_findings(&self) -> Vec<String> {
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
        found
    }

    /// The metadata indexes against the metadata records.
    fn metadata_index_findings(&self) -> Vec<String> {
        let mut found = Vec::new();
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
        found
    }

    /// The summary offsets against the summary records they span.
    fn summary_offset_findings(&self) -> Vec<String> {
        let mut found = Vec::new();
        for so in &self.summary_offsets {
            let end = so.group_start.saturating_add(so.group_length);
            let group: Vec<_> = self
                .summary_records
                .iter()
                .filter(|(at, _, _)| (so.group_start..end).contains(at))
                .collect();
            let name = record_name(so.group_opcode);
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
                    record_name(r.2),
                    r.0
                ));
            }
        }
        found
    }

    /// The footer's offsets against the summary section.
    fn footer_findings(&self) -> Vec<String> {
        let mut found = Vec::new();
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
        found
    }

    pub(super) fn check_statistics(&mut self) {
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
