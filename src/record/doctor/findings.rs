//! The doctor's findings: the [`Check`] each is about, the [`Problem`] it
//! states, and the [`DoctorReport`] that holds them, at most
//! [`MAX_PER_CHECK`] per check so that a file out of order (one problem per
//! message) does not bury the rest.

use std::fmt;

use serde::Serialize;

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
