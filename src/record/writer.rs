//! Writes a recording: one MCAP file per run, streamed through a
//! `BufWriter<File>` so memory does not grow with the run (the MCAP writer
//! holds one chunk at a time).
//!
//! The file is written under a temporary sibling name and renamed into place
//! by [`RecordWriter::finish`]; a writer dropped without `finish` removes its
//! temporary file, so a reader never sees a half-written file under the final
//! name. The output is a function of the calls alone: zstd at a fixed level,
//! fixed chunk size, single-threaded compression, run-time timestamps.
//! Messages are checked and encoded here, on the caller's thread; the mcap
//! writer and its compression run on a thread of their own
//! ([`super::sink`]), which writes exactly what this thread decided.
//!
//! Messages are written in log-time order: a message logged before the one
//! written ahead of it is refused, so that readers that play a file in file
//! order (and `mcap doctor`) see time run forward. A chunk is closed by this
//! writer, not by the mcap crate's size trigger, and only between two
//! messages of different log times, so no two chunks share a log time and
//! their time ranges never overlap.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use serde::Serialize;

use super::CHANNELS;
use super::proto::{self, KeyphasorPulse, ProbeBlock, Revolution, TruthCrack, TruthState};
use super::sink::Sink;
use crate::error::{Error, Result};

/// zstd level of every chunk.
pub const ZSTD_LEVEL: u32 = 3;
/// Target size of the message records of a chunk (uncompressed), in bytes:
/// a chunk closes at the first change of log time once it holds this much.
pub const CHUNK_SIZE: u64 = 1024 * 1024;
/// Bytes of a message record besides its data: opcode, record length,
/// channel id, sequence, log time and publish time.
const MESSAGE_RECORD_OVERHEAD: u64 = 1 + 8 + 2 + 4 + 8 + 8;
/// Library string written to the MCAP header.
pub const LIBRARY: &str = concat!("crackrig/", env!("CARGO_PKG_VERSION"));

/// Channel indices into [`CHANNELS`].
const PROBES: usize = 0;
const KEYPHASOR: usize = 1;
const REVOLUTION: usize = 2;
const TRUTH_STATE: usize = 3;
const TRUTH_CRACK: usize = 4;

/// Writes one recording. See the module documentation.
pub struct RecordWriter {
    /// The writing thread; None once finished (or after a failed finish).
    sink: Option<Sink>,
    /// The final path.
    path: PathBuf,
    /// The temporary sibling the file is written to; removed on drop unless
    /// the file was renamed into place.
    tmp: PathBuf,
    renamed: bool,
    /// Whether the channels are registered (see [`Self::register_channels`]).
    channels_registered: bool,
    counts: [u64; 5],
    /// Log time of the last message written, in ns.
    last_log_time: Option<u64>,
    /// Bytes of message records in the open chunk.
    chunk_bytes: u64,
}

/// What [`RecordWriter::finish`] wrote.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct WriteSummary {
    /// The final path of the file.
    pub path: PathBuf,
    /// Messages written per topic (every topic, including those with none).
    pub messages: BTreeMap<String, u64>,
    /// Size of the file in bytes.
    pub bytes: u64,
}

impl WriteSummary {
    /// Messages over all topics.
    pub fn total_messages(&self) -> u64 {
        self.messages.values().sum()
    }
}

impl RecordWriter {
    /// Creates the file under a temporary sibling name
    /// ([`crate::output::claim_temp_sibling`]); the schemas and channels are
    /// registered with the first message.
    pub fn create(path: &Path) -> Result<RecordWriter> {
        crate::output::check_output_dir(path)?;
        // The finished file is renamed onto `path`: refuse at once what
        // that rename would fail on (a directory) or should not replace (a
        // device such as /dev/full, a FIFO), rather than after the run.
        if let Ok(m) = std::fs::metadata(path)
            && !m.is_file()
        {
            return Err(Error::io(
                path,
                std::io::Error::new(
                    std::io::ErrorKind::AlreadyExists,
                    "exists and is not a regular file: a recording is written under a temporary \
                     name and renamed into place, which would replace it; choose a file path",
                ),
            ));
        }
        let tmp = crate::output::claim_temp_sibling(path);
        let file = File::create(&tmp).map_err(|e| Error::io(&tmp, e))?;
        // From here on, Drop removes `tmp` on any error.
        let mut w = RecordWriter {
            sink: None,
            path: path.to_path_buf(),
            tmp,
            renamed: false,
            channels_registered: false,
            counts: [0; 5],
            last_log_time: None,
            chunk_bytes: 0,
        };
        let options = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .compression_level(ZSTD_LEVEL)
            .compression_threads(0)
            // Chunks are closed by `write` (see the module documentation).
            .chunk_size(None)
            .library(LIBRARY)
            .profile("");
        let mcap = options
            .create(BufWriter::with_capacity(256 * 1024, file))
            .map_err(|e| w.mcap_err(e))?;
        w.sink = Some(Sink::start(mcap, w.tmp.clone())?);
        Ok(w)
    }

    /// Registers every schema and channel on first use. Registered with
    /// the first message (or at the finish), they go into its chunk:
    /// registered earlier, they would fill a chunk of their own, closed by
    /// the metadata that follows, whose time range (0 to 0, no messages)
    /// `mcap info` counts as overlapping the first real chunk.
    fn register_channels(&mut self) -> Result<()> {
        if !self.channels_registered {
            self.writer()?.channels()?;
            self.channels_registered = true;
        }
        Ok(())
    }

    /// The final path of the file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Writes a block of probe voltages, logged at its last sample: a
    /// recorder has a block when it is complete (its `timestamp` and
    /// `first_sample` still say when it began).
    pub fn probes(&mut self, b: &ProbeBlock) -> Result<()> {
        timestamp_ns("ProbeBlock.timestamp", &b.timestamp)?;
        let time = block_log_time(b)?;
        self.write(PROBES, "ProbeBlock log time (its last sample)", time, b)
    }

    /// Writes a keyphasor pulse (log time = the pulse).
    pub fn keyphasor(&mut self, p: &KeyphasorPulse) -> Result<()> {
        let field = "KeyphasorPulse.timestamp";
        self.write(KEYPHASOR, field, timestamp_ns(field, &p.timestamp)?, p)
    }

    /// Writes the tracking result of one revolution (log time = its end).
    pub fn revolution(&mut self, r: &Revolution) -> Result<()> {
        let field = "Revolution.timestamp";
        self.write(REVOLUTION, field, timestamp_ns(field, &r.timestamp)?, r)
    }

    /// Writes a true rotor state.
    pub fn truth_state(&mut self, s: &TruthState) -> Result<()> {
        let field = "TruthState.timestamp";
        self.write(TRUTH_STATE, field, timestamp_ns(field, &s.timestamp)?, s)
    }

    /// Writes the true crack.
    pub fn truth_crack(&mut self, c: &TruthCrack) -> Result<()> {
        let field = "TruthCrack.timestamp";
        self.write(TRUTH_CRACK, field, timestamp_ns(field, &c.timestamp)?, c)
    }

    /// Writes a metadata record `name` with string entries. This closes the
    /// current chunk, so write metadata before or after the messages, not
    /// between them.
    pub fn metadata(&mut self, name: &str, entries: &BTreeMap<String, String>) -> Result<()> {
        let record = mcap::records::Metadata {
            name: name.to_string(),
            metadata: entries.clone(),
        };
        self.writer()?.metadata(record)
    }

    /// Attaches a file (log and create time 0). Like [`Self::metadata`],
    /// this closes the current chunk.
    pub fn attachment(&mut self, name: &str, media_type: &str, data: &[u8]) -> Result<()> {
        self.writer()?.attachment(name, media_type, data)
    }

    /// Finishes the file (summary, footer), fsyncs it and renames it to the
    /// final path.
    pub fn finish(mut self) -> Result<WriteSummary> {
        // A file without messages still lists its channels.
        self.register_channels()?;
        let sink = self.sink.take().ok_or_else(|| self.failed())?;
        let mut mcap = sink.finish()?;
        mcap.finish().map_err(|e| self.mcap_err(e))?;
        let file = mcap
            .into_inner()
            .into_inner()
            .map_err(|e| Error::io(&self.tmp, e.into_error()))?;
        file.sync_all().map_err(|e| Error::io(&self.tmp, e))?;
        let bytes = file.metadata().map_err(|e| Error::io(&self.tmp, e))?.len();
        drop(file);
        std::fs::rename(&self.tmp, &self.path).map_err(|e| Error::io(&self.path, e))?;
        self.renamed = true;
        sync_parent_dir(&self.path);
        let messages = CHANNELS
            .iter()
            .zip(self.counts)
            .map(|((topic, _), n)| (topic.to_string(), n))
            .collect();
        Ok(WriteSummary {
            path: self.path.clone(),
            messages,
            bytes,
        })
    }

    /// Writes a message logged (and published) at `time` ns; `field` names
    /// where that time comes from, for the error if it goes back.
    fn write<M: prost::Message>(
        &mut self,
        channel: usize,
        field: &str,
        time: u64,
        message: &M,
    ) -> Result<()> {
        if let Some(last) = self.last_log_time
            && time < last
        {
            return Err(Error::range(
                field,
                format!("{time} ns"),
                format!(
                    "must not be before the log time of the message written before it ({last} ns): a \
                     recording is written in log-time order"
                ),
            ));
        }
        self.register_channels()?;
        let flush_first =
            self.chunk_bytes >= CHUNK_SIZE && self.last_log_time.is_some_and(|last| time > last);
        let tmp = &self.tmp;
        let sink = self.sink.as_mut().ok_or_else(|| failed(tmp))?;
        let bytes = sink.message(
            channel,
            // Per channel, counting from 0.
            self.counts[channel] as u32,
            time,
            flush_first,
            |buf| {
                message
                    .encode(buf)
                    .map_err(|e| Error::io(tmp, std::io::Error::other(e)))
            },
        )?;
        if flush_first {
            self.chunk_bytes = 0;
        }
        self.chunk_bytes += MESSAGE_RECORD_OVERHEAD + bytes as u64;
        self.last_log_time = Some(time);
        self.counts[channel] += 1;
        Ok(())
    }

    fn writer(&mut self) -> Result<&mut Sink> {
        let tmp = &self.tmp;
        self.sink.as_mut().ok_or_else(|| failed(tmp))
    }

    fn failed(&self) -> Error {
        failed(&self.tmp)
    }

    fn mcap_err(&self, e: mcap::McapError) -> Error {
        mcap_error(&self.tmp, e)
    }
}

impl Drop for RecordWriter {
    fn drop(&mut self) {
        // The sink's drop ends its thread and drops the stream without a
        // summary, before the file is removed.
        drop(self.sink.take());
        if !self.renamed {
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

fn failed(tmp: &Path) -> Error {
    Error::io(
        tmp,
        std::io::Error::other("the recording was already finished or failed"),
    )
}

/// A message timestamp in ns from t = 0, or an error naming `field`.
fn timestamp_ns(field: &str, timestamp: &Option<proto::Timestamp>) -> Result<u64> {
    timestamp
        .as_ref()
        .and_then(proto::timestamp_ns)
        .ok_or_else(|| {
            Error::range(
                field,
                format!("{timestamp:?}"),
                "must be set, at or after t = 0 of the run, with nanos in 0..1e9",
            )
        })
}

/// The log time of a block: its last sample, `(first_sample + len - 1) /
/// sample_rate_hz`, rounded to the ns as every other run time is, so that it
/// equals the log time of a truth state or pulse at that sample.
pub fn block_log_time(b: &ProbeBlock) -> Result<u64> {
    let fs = b.sample_rate_hz;
    if !(fs.is_finite() && fs > 0.0) {
        return Err(Error::range(
            "ProbeBlock.sample_rate_hz",
            fs,
            "must be finite and greater than 0 Hz",
        ));
    }
    let n = b.probe_a.len();
    if n == 0 || b.probe_b.len() != n || b.probe_c.len() != n {
        return Err(Error::range(
            "ProbeBlock.probe_a/probe_b/probe_c",
            format!("{}/{}/{} samples", n, b.probe_b.len(), b.probe_c.len()),
            "must hold the same number of samples, at least 1",
        ));
    }
    let last = b.first_sample.saturating_add(n as u64 - 1);
    Ok(proto::ns_from_s(last as f64 / fs))
}

pub(super) fn mcap_error(path: &Path, e: mcap::McapError) -> Error {
    match e {
        mcap::McapError::Io(io) => Error::io(path, io),
        other => Error::io(
            path,
            std::io::Error::other(format!("writing MCAP: {other}")),
        ),
    }
}

/// Makes the rename durable where the platform allows it (best effort).
fn sync_parent_dir(path: &Path) {
    #[cfg(unix)]
    {
        let dir = match path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d,
            _ => Path::new("."),
        };
        if let Ok(d) = File::open(dir) {
            let _ = d.sync_all();
        }
    }
    #[cfg(not(unix))]
    let _ = path;
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::record::testutil;

    #[test]
    fn same_input_gives_identical_bytes() {
        let dir = tempfile::tempdir().unwrap();
        let a = dir.path().join("a.mcap");
        let b = dir.path().join("b.mcap");
        let sa = testutil::write_sample(&a, 300).unwrap();
        let sb = testutil::write_sample(&b, 300).unwrap();
        assert_eq!(sa.messages, sb.messages);
        let (ba, bb) = (std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
        assert_eq!(ba.len() as u64, sa.bytes);
        assert!(ba == bb, "two writes of the same input differ");
    }

    #[test]
    fn summary_counts_every_topic() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("run.mcap");
        let s = testutil::write_sample(&path, 200).unwrap();
        assert_eq!(s.path, path);
        for (topic, _) in CHANNELS {
            assert!(s.messages[topic] > 0, "{topic}: {:?}", s.messages);
        }
        assert_eq!(s.messages[super::super::TOPIC_TRUTH_CRACK], 1);
        // Only the final file remains.
        let names: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, vec![std::ffi::OsString::from("run.mcap")]);
    }

    #[test]
    fn drop_without_finish_leaves_no_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("run.mcap");
        {
            let mut w = RecordWriter::create(&path).unwrap();
            let tmp = crate::output::temp_sibling(&path);
            assert!(tmp.exists());
            for b in testutil::probe_blocks(50) {
                w.probes(&b).unwrap();
            }
            assert!(!path.exists());
        }
        assert!(!path.exists());
        assert!(!crate::output::temp_sibling(&path).exists());
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    }

    #[test]
    fn missing_timestamp_is_an_error_naming_the_field() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("run.mcap");
        let mut w = RecordWriter::create(&path).unwrap();
        let err = w.keyphasor(&KeyphasorPulse::default()).unwrap_err();
        assert!(
            err.to_string().contains("KeyphasorPulse.timestamp"),
            "{err}"
        );
        // The writer still works after a rejected message.
        w.keyphasor(&KeyphasorPulse {
            timestamp: Some(proto::timestamp_from_ns(5)),
            revolution: 0,
            time_s: 5e-9,
        })
        .unwrap();
        let s = w.finish().unwrap();
        assert_eq!(s.total_messages(), 1);
    }

    #[test]
    fn a_block_is_logged_at_its_last_sample() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("run.mcap");
        let blocks = testutil::probe_blocks(3);
        let mut w = RecordWriter::create(&path).unwrap();
        for b in &blocks {
            w.probes(b).unwrap();
        }
        w.finish().unwrap();
        let rec = crate::record::Recording::open(&path).unwrap();
        let times: Vec<_> = rec
            .messages()
            .map(|m| {
                let m = m.unwrap();
                (m.log_time_ns, m.publish_time_ns)
            })
            .collect();
        // Blocks of 100 samples at 10 kHz: samples 99, 199, 299.
        let want: Vec<_> = [9_900_000, 19_900_000, 29_900_000]
            .into_iter()
            .map(|t| (t, t))
            .collect();
        assert_eq!(times, want);
        assert_eq!(block_log_time(&blocks[1]).unwrap(), 19_900_000);
    }

    #[test]
    fn blocks_without_a_rate_or_samples_are_refused_by_field() {
        let dir = tempfile::tempdir().unwrap();
        let mut w = RecordWriter::create(&dir.path().join("run.mcap")).unwrap();
        let good = testutil::probe_blocks(1).remove(0);
        for (b, field) in [
            (
                ProbeBlock {
                    sample_rate_hz: 0.0,
                    ..good.clone()
                },
                "ProbeBlock.sample_rate_hz",
            ),
            (
                ProbeBlock {
                    sample_rate_hz: f64::NAN,
                    ..good.clone()
                },
                "ProbeBlock.sample_rate_hz",
            ),
            (
                ProbeBlock {
                    probe_a: vec![],
                    probe_b: vec![],
                    probe_c: vec![],
                    ..good.clone()
                },
                "ProbeBlock.probe_a/probe_b/probe_c",
            ),
            (
                ProbeBlock {
                    probe_c: vec![1.0],
                    ..good.clone()
                },
                "ProbeBlock.probe_a/probe_b/probe_c",
            ),
        ] {
            let err = w.probes(&b).unwrap_err().to_string();
            assert!(err.starts_with(field), "{err}");
        }
        w.probes(&good).unwrap();
    }

    #[test]
    fn a_message_before_the_last_one_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("run.mcap");
        let mut w = RecordWriter::create(&path).unwrap();
        let pulse = |ns| KeyphasorPulse {
            timestamp: Some(proto::timestamp_from_ns(ns)),
            revolution: 0,
            time_s: ns as f64 * 1e-9,
        };
        w.keyphasor(&pulse(1000)).unwrap();
        // The block's last sample, 9.9 ms, is after; its first, 0, is not.
        w.probes(&testutil::probe_blocks(1)[0]).unwrap();
        let err = w.keyphasor(&pulse(5000)).unwrap_err().to_string();
        assert_eq!(
            err,
            "KeyphasorPulse.timestamp = 5000 ns is out of range: must not be before the log time of \
             the message written before it (9900000 ns): a recording is written in log-time order"
        );
        // Equal times are in order, and the writer goes on.
        w.keyphasor(&pulse(9_900_000)).unwrap();
        let s = w.finish().unwrap();
        assert_eq!(s.total_messages(), 3);
    }

    #[test]
    fn chunks_close_between_log_times_so_they_never_overlap() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("run.mcap");
        let mut w = RecordWriter::create(&path).unwrap();
        // Blocks of 10 000 samples (120 kB), each followed by a state at its
        // last sample: a chunk that fills up on a block must not close
        // before that state.
        let n = 10_000u64;
        for k in 0..40u64 {
            let first = k * n;
            let b = ProbeBlock {
                timestamp: Some(proto::timestamp_from_ns(first * 100_000)),
                first_sample: first,
                sample_rate_hz: 10_000.0,
                probe_a: (0..n).map(|i| (first + i) as f32).collect(),
                probe_b: (0..n).map(|i| -((first + i) as f32)).collect(),
                probe_c: (0..n).map(|i| (i % 17) as f32).collect(),
                clipped_samples: 0,
            };
            w.probes(&b).unwrap();
            w.truth_state(&TruthState {
                timestamp: Some(proto::timestamp_from_ns(block_log_time(&b).unwrap())),
                ..TruthState::default()
            })
            .unwrap();
        }
        w.finish().unwrap();
        let bytes = std::fs::read(&path).unwrap();
        let summary = mcap::read::Summary::read(&bytes).unwrap().unwrap();
        let chunks: Vec<_> = summary
            .chunk_indexes
            .iter()
            .filter(|c| !c.message_index_offsets.is_empty())
            .map(|c| (c.message_start_time, c.message_end_time))
            .collect();
        assert!(chunks.len() >= 4, "{chunks:?}");
        for pair in chunks.windows(2) {
            assert!(pair[0].1 < pair[1].0, "chunks share a log time: {chunks:?}");
        }
        let d = crate::record::doctor(&bytes);
        assert!(d.clean, "{:#?}", d.problems);
    }

    #[test]
    fn missing_directory_is_reported() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("nope").join("run.mcap");
        let err = RecordWriter::create(&path).err().unwrap();
        assert!(err.to_string().contains("does not exist"), "{err}");
    }

    /// Writes a sample recording to the path in CRACKRIG_WRITE_SAMPLE (for
    /// tests/python/check_mcap.py and other readers); does nothing without it.
    #[test]
    fn write_sample_to_env_path() {
        let Some(path) = std::env::var_os("CRACKRIG_WRITE_SAMPLE") else {
            return;
        };
        let s = testutil::write_sample(Path::new(&path), 3000).unwrap();
        eprintln!(
            "wrote {} ({} bytes): {:?}",
            s.path.display(),
            s.bytes,
            s.messages
        );
    }
}
