//! Where a recording's bytes are made: a thread of its own that owns the
//! mcap crate's writer, so that chunk compression (zstd is a quarter of a
//! run-up's CPU time) and the file writes run beside the simulation instead
//! of inside it.
//!
//! [`super::RecordWriter`] validates and encodes each message on the
//! caller's thread and hands the encoded bytes over in batches of about
//! [`BATCH_BYTES`]; the thread applies them to the mcap writer in the order
//! they were sent. The file is therefore the same function of the calls as
//! a writer on one thread would make, byte for byte: the thread changes when
//! the work is done, never what is written. Batches travel through a
//! bounded channel ([`BATCHES_IN_FLIGHT`]) and come back empty to be
//! refilled, so memory stays bounded and nothing is allocated per message
//! once the first batches exist. The thread stops at the first error; the
//! caller sees it on its next hand-over or at the finish.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::PathBuf;
use std::sync::mpsc::{Receiver, SyncSender, sync_channel};
use std::thread::JoinHandle;

use super::{CHANNELS, FILE_DESCRIPTOR_SET, MESSAGE_ENCODING, SCHEMA_ENCODING};
use crate::error::{Error, Result};

/// Encoded bytes of messages gathered before a hand-over: large enough that
/// a hand-over costs nothing per message, small beside a chunk.
pub const BATCH_BYTES: usize = 256 * 1024;
/// Batches queued for the thread before the caller waits: enough to ride
/// over the pause of a chunk's compression at its end.
pub const BATCHES_IN_FLIGHT: usize = 4;

pub(super) type McapWriter = mcap::Writer<BufWriter<File>>;

/// One thing for the mcap writer to do.
enum Op {
    /// Register every schema and channel of [`CHANNELS`] (in that order).
    Channels,
    /// A message on channel index `channel` of [`CHANNELS`], its bytes at
    /// `start..end` of the batch's data; `flush_first` closes the open chunk
    /// before it.
    Message {
        channel: usize,
        sequence: u32,
        log_time: u64,
        start: usize,
        end: usize,
        flush_first: bool,
    },
    Metadata(mcap::records::Metadata),
    Attachment {
        name: String,
        media_type: String,
        data: Vec<u8>,
    },
}

/// Operations and the message bytes they point into.
#[derive(Default)]
struct Batch {
    ops: Vec<Op>,
    data: Vec<u8>,
}

impl Batch {
    fn clear(&mut self) {
        self.ops.clear();
        self.data.clear();
    }
}

/// The caller's end of the writing thread.
pub(super) struct Sink {
    /// The batch being filled.
    open: Batch,
    to_thread: Option<SyncSender<Batch>>,
    /// Emptied batches coming back.
    returned: Receiver<Batch>,
    thread: Option<JoinHandle<Result<McapWriter>>>,
    /// Where the bytes go, for errors.
    tmp: PathBuf,
}

impl Sink {
    /// Starts the thread that owns `mcap`.
    pub(super) fn start(mcap: McapWriter, tmp: PathBuf) -> Result<Sink> {
        let (to_thread, from_caller) = sync_channel::<Batch>(BATCHES_IN_FLIGHT);
        // One more than can be in flight, so the thread never waits to return one.
        let (give_back, returned) = sync_channel::<Batch>(BATCHES_IN_FLIGHT + 2);
        let path = tmp.clone();
        let thread = std::thread::Builder::new()
            .name("mcap-writer".into())
            .spawn(move || run(mcap, &path, &from_caller, &give_back))
            .map_err(|e| Error::io(&tmp, e))?;
        Ok(Sink {
            open: Batch {
                ops: Vec::with_capacity(1024),
                data: Vec::with_capacity(BATCH_BYTES + 64 * 1024),
            },
            to_thread: Some(to_thread),
            returned,
            thread: Some(thread),
            tmp,
        })
    }

    /// Registers the channels.
    pub(super) fn channels(&mut self) -> Result<()> {
        self.open.ops.push(Op::Channels);
        Ok(())
    }

    /// Queues a message whose encoding `encode` appends to the batch's
    /// bytes; returns how many bytes it took.
    pub(super) fn message(
        &mut self,
        channel: usize,
        sequence: u32,
        log_time: u64,
        flush_first: bool,
        encode: impl FnOnce(&mut Vec<u8>) -> Result<()>,
    ) -> Result<usize> {
        let start = self.open.data.len();
        if let Err(e) = encode(&mut self.open.data) {
            self.open.data.truncate(start);
            return Err(e);
        }
        let end = self.open.data.len();
        self.open.ops.push(Op::Message {
            channel,
            sequence,
            log_time,
            start,
            end,
            flush_first,
        });
        if end >= BATCH_BYTES {
            self.hand_over()?;
        }
        Ok(end - start)
    }

    pub(super) fn metadata(&mut self, record: mcap::records::Metadata) -> Result<()> {
        self.open.ops.push(Op::Metadata(record));
        self.hand_over()
    }

    pub(super) fn attachment(&mut self, name: &str, media_type: &str, data: &[u8]) -> Result<()> {
        self.open.ops.push(Op::Attachment {
            name: name.to_string(),
            media_type: media_type.to_string(),
            data: data.to_vec(),
        });
        self.hand_over()
    }

    /// Sends the open batch to the thread and takes an empty one.
    fn hand_over(&mut self) -> Result<()> {
        let Some(to_thread) = &self.to_thread else {
            return Err(finished(&self.tmp));
        };
        let next = match self.returned.try_recv() {
            Ok(mut b) => {
                b.clear();
                b
            }
            Err(_) => Batch {
                ops: Vec::with_capacity(self.open.ops.capacity()),
                data: Vec::with_capacity(self.open.data.capacity()),
            },
        };
        let full = std::mem::replace(&mut self.open, next);
        if to_thread.send(full).is_err() {
            // The thread stopped: its error says why.
            return Err(self.stop().err().unwrap_or_else(|| finished(&self.tmp)));
        }
        Ok(())
    }

    /// Sends what is left, waits for the thread and takes back the writer.
    pub(super) fn finish(mut self) -> Result<McapWriter> {
        if !self.open.ops.is_empty() {
            self.hand_over()?;
        }
        self.stop()
    }

    fn stop(&mut self) -> Result<McapWriter> {
        self.to_thread = None;
        match self.thread.take() {
            Some(t) => t.join().unwrap_or_else(|_| {
                Err(Error::io(
                    &self.tmp,
                    std::io::Error::other("the MCAP writing thread panicked"),
                ))
            }),
            None => Err(finished(&self.tmp)),
        }
    }
}

impl Drop for Sink {
    fn drop(&mut self) {
        // An unfinished recording: let the thread end, and drop its writer
        // without a summary (the caller removes the file).
        if let Ok(mcap) = self.stop() {
            drop(mcap.into_inner());
        }
    }
}

fn finished(tmp: &std::path::Path) -> Error {
    Error::io(
        tmp,
        std::io::Error::other("the recording was already finished or failed"),
    )
}

/// The thread: applies each batch in order, hands it back empty.
fn run(
    mut mcap: McapWriter,
    tmp: &std::path::Path,
    batches: &Receiver<Batch>,
    give_back: &SyncSender<Batch>,
) -> Result<McapWriter> {
    let mut ids = [0u16; CHANNELS.len()];
    let err = |e| super::writer::mcap_error(tmp, e);
    for mut batch in batches.iter() {
        for op in batch.ops.drain(..) {
            match op {
                Op::Channels => {
                    for (i, (topic, schema)) in CHANNELS.iter().enumerate() {
                        let schema_id = mcap
                            .add_schema(schema, SCHEMA_ENCODING, FILE_DESCRIPTOR_SET)
                            .map_err(err)?;
                        ids[i] = mcap
                            .add_channel(schema_id, topic, MESSAGE_ENCODING, &BTreeMap::new())
                            .map_err(err)?;
                    }
                }
                Op::Message {
                    channel,
                    sequence,
                    log_time,
                    start,
                    end,
                    flush_first,
                } => {
                    if flush_first {
                        mcap.flush().map_err(err)?;
                    }
                    let header = mcap::records::MessageHeader {
                        channel_id: ids[channel],
                        sequence,
                        log_time,
                        // The source publishes a message when the recorder logs it.
                        publish_time: log_time,
                    };
                    mcap.write_to_known_channel(&header, &batch.data[start..end])
                        .map_err(err)?;
                }
                Op::Metadata(record) => mcap.write_metadata(&record).map_err(err)?,
                Op::Attachment {
                    name,
                    media_type,
                    data,
                } => mcap
                    .attach(&mcap::Attachment {
                        log_time: 0,
                        create_time: 0,
                        name,
                        media_type,
                        data: std::borrow::Cow::Owned(data),
                    })
                    .map_err(err)?,
            }
        }
        batch.data.clear();
        // The caller may have stopped taking them back; then it allocates.
        let _ = give_back.try_send(batch);
    }
    Ok(mcap)
}
