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

mod chunks;
mod findings;
mod summary;
#[cfg(test)]
mod tests;
mod walk;

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

use mcap::records;

pub use findings::{Check, DoctorReport, MAX_PER_CHECK, Problem};

use crate::error::{Error, Result};
use crate::record::reader::record_name;
use chunks::{ChunkSeen, OpenChunk};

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

/// What the walk has seen so far, and the problems found.
#[derive(Default)]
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
            ..Doctor::default()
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
}
