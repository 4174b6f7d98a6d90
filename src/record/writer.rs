//! Writes a recording: one MCAP file per run, streamed through a
//! `BufWriter<File>` so memory does not grow with the run (the MCAP writer
//! holds one chunk at a time).
//!
//! The file is written under a temporary sibling name and renamed into place
//! by [`RecordWriter::finish`]; a writer dropped without `finish` removes its
//! temporary file, so a reader never sees a half-written file under the final
//! name. The output is a function of the calls alone: zstd at a fixed level,
//! fixed chunk size, single-threaded compression, run-time timestamps.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use serde::Serialize;

use super::proto::{self, KeyphasorPulse, ProbeBlock, Revolution, TruthCrack, TruthState};
use super::{CHANNELS, FILE_DESCRIPTOR_SET, MESSAGE_ENCODING, SCHEMA_ENCODING};
use crate::error::{Error, Result};

/// zstd level of every chunk.
pub const ZSTD_LEVEL: u32 = 3;
/// Target uncompressed size of a chunk, in bytes.
pub const CHUNK_SIZE: u64 = 1024 * 1024;
/// Library string written to the MCAP header.
pub const LIBRARY: &str = concat!("crackrig/", env!("CARGO_PKG_VERSION"));

type McapWriter = mcap::Writer<BufWriter<File>>;

/// Channel indices into [`CHANNELS`].
const PROBES: usize = 0;
const KEYPHASOR: usize = 1;
const REVOLUTION: usize = 2;
const TRUTH_STATE: usize = 3;
const TRUTH_CRACK: usize = 4;

/// Writes one recording. See the module documentation.
pub struct RecordWriter {
    /// None once finished (or after a failed finish).
    mcap: Option<McapWriter>,
    /// The final path.
    path: PathBuf,
    /// The temporary sibling the file is written to; removed on drop unless
    /// the file was renamed into place.
    tmp: PathBuf,
    renamed: bool,
    channel_ids: [u16; 5],
    counts: [u64; 5],
    /// Reused encoding buffer.
    buf: Vec<u8>,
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
    /// ([`crate::cli::claim_temp_sibling`]) and registers all schemas and
    /// channels.
    pub fn create(path: &Path) -> Result<RecordWriter> {
        crate::cli::check_output_dir(path)?;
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
        let tmp = crate::cli::claim_temp_sibling(path);
        let file = File::create(&tmp).map_err(|e| Error::io(&tmp, e))?;
        // From here on, Drop removes `tmp` on any error.
        let mut w = RecordWriter {
            mcap: None,
            path: path.to_path_buf(),
            tmp,
            renamed: false,
            channel_ids: [0; 5],
            counts: [0; 5],
            buf: Vec::with_capacity(16 * 1024),
        };
        let options = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .compression_level(ZSTD_LEVEL)
            .compression_threads(0)
            .chunk_size(Some(CHUNK_SIZE))
            .library(LIBRARY)
            .profile("");
        let mut mcap = options
            .create(BufWriter::with_capacity(256 * 1024, file))
            .map_err(|e| w.mcap_err(e))?;
        for (i, (topic, schema)) in CHANNELS.iter().enumerate() {
            let schema_id = mcap
                .add_schema(schema, SCHEMA_ENCODING, FILE_DESCRIPTOR_SET)
                .map_err(|e| w.mcap_err(e))?;
            w.channel_ids[i] = mcap
                .add_channel(schema_id, topic, MESSAGE_ENCODING, &BTreeMap::new())
                .map_err(|e| w.mcap_err(e))?;
        }
        w.mcap = Some(mcap);
        Ok(w)
    }

    /// The final path of the file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Writes a block of probe voltages (log time = its first sample).
    pub fn probes(&mut self, b: &ProbeBlock) -> Result<()> {
        self.write(PROBES, "ProbeBlock.timestamp", &b.timestamp, b)
    }

    /// Writes a keyphasor pulse.
    pub fn keyphasor(&mut self, p: &KeyphasorPulse) -> Result<()> {
        self.write(KEYPHASOR, "KeyphasorPulse.timestamp", &p.timestamp, p)
    }

    /// Writes the tracking result of one revolution (log time = its end).
    pub fn revolution(&mut self, r: &Revolution) -> Result<()> {
        self.write(REVOLUTION, "Revolution.timestamp", &r.timestamp, r)
    }

    /// Writes a true rotor state.
    pub fn truth_state(&mut self, s: &TruthState) -> Result<()> {
        self.write(TRUTH_STATE, "TruthState.timestamp", &s.timestamp, s)
    }

    /// Writes the true crack.
    pub fn truth_crack(&mut self, c: &TruthCrack) -> Result<()> {
        self.write(TRUTH_CRACK, "TruthCrack.timestamp", &c.timestamp, c)
    }

    /// Writes a metadata record `name` with string entries. This closes the
    /// current chunk, so write metadata before or after the messages, not
    /// between them.
    pub fn metadata(&mut self, name: &str, entries: &BTreeMap<String, String>) -> Result<()> {
        let record = mcap::records::Metadata {
            name: name.to_string(),
            metadata: entries.clone(),
        };
        let result = self.writer()?.write_metadata(&record);
        result.map_err(|e| self.mcap_err(e))
    }

    /// Attaches a file (log and create time 0). Like [`Self::metadata`],
    /// this closes the current chunk.
    pub fn attachment(&mut self, name: &str, media_type: &str, data: &[u8]) -> Result<()> {
        let attachment = mcap::Attachment {
            log_time: 0,
            create_time: 0,
            name: name.to_string(),
            media_type: media_type.to_string(),
            data: std::borrow::Cow::Borrowed(data),
        };
        let result = self.writer()?.attach(&attachment);
        result.map_err(|e| self.mcap_err(e))
    }

    /// Finishes the file (summary, footer), fsyncs it and renames it to the
    /// final path.
    pub fn finish(mut self) -> Result<WriteSummary> {
        let mut mcap = self.mcap.take().ok_or_else(|| self.failed())?;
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

    fn write<M: prost::Message>(
        &mut self,
        channel: usize,
        field: &str,
        timestamp: &Option<proto::Timestamp>,
        message: &M,
    ) -> Result<()> {
        let time = timestamp
            .as_ref()
            .and_then(proto::timestamp_ns)
            .ok_or_else(|| {
                Error::range(
                    field,
                    format!("{timestamp:?}"),
                    "must be set, at or after t = 0 of the run, with nanos in 0..1e9",
                )
            })?;
        self.buf.clear();
        message
            .encode(&mut self.buf)
            .map_err(|e| Error::io(&self.tmp, std::io::Error::other(e)))?;
        let header = mcap::records::MessageHeader {
            channel_id: self.channel_ids[channel],
            // Per channel, counting from 0.
            sequence: self.counts[channel] as u32,
            log_time: time,
            publish_time: time,
        };
        let Some(mcap) = self.mcap.as_mut() else {
            return Err(self.failed());
        };
        mcap.write_to_known_channel(&header, &self.buf)
            .map_err(|e| mcap_error(&self.tmp, e))?;
        self.counts[channel] += 1;
        Ok(())
    }

    fn writer(&mut self) -> Result<&mut McapWriter> {
        match self.mcap.as_mut() {
            Some(w) => Ok(w),
            None => Err(Error::io(
                &self.tmp,
                std::io::Error::other("the recording was already finished or failed"),
            )),
        }
    }

    fn failed(&self) -> Error {
        Error::io(
            &self.tmp,
            std::io::Error::other("the recording was already finished or failed"),
        )
    }

    fn mcap_err(&self, e: mcap::McapError) -> Error {
        mcap_error(&self.tmp, e)
    }
}

impl Drop for RecordWriter {
    fn drop(&mut self) {
        if let Some(mcap) = self.mcap.take() {
            // into_inner() hands back the stream without writing a summary.
            drop(mcap.into_inner());
        }
        if !self.renamed {
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

fn mcap_error(path: &Path, e: mcap::McapError) -> Error {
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
            let tmp = crate::cli::temp_sibling(&path);
            assert!(tmp.exists());
            for b in testutil::probe_blocks(50) {
                w.probes(&b).unwrap();
            }
            assert!(!path.exists());
        }
        assert!(!path.exists());
        assert!(!crate::cli::temp_sibling(&path).exists());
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
