//! Feeds one byte range of a recording's file to the mcap crate's sans-io
//! [`LinearReader`], which frames the records, and hands them out one at a
//! time. What it adds to the crate is the bound on memory: the reader asks
//! for the bytes a record's declared length needs, and a request that runs
//! past the end of the range is refused before anything is read or
//! allocated (the record is cut off), so a hostile length costs nothing.
//! Bytes are read in blocks of [`BLOCK`], into the crate's own buffer, which
//! it compacts as records are consumed: memory is the largest record plus a
//! block, whatever the file's size.

use std::fs::File;
use std::io::{Read, Seek, SeekFrom};
use std::path::Path;

use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};

use super::CHUNK_LIMIT;

/// Bytes read from the file at a time (more than the reader asks for when
/// it asks for a record's 9-byte head, so that small records cost no
/// system call each).
const BLOCK: usize = 256 * 1024;

/// Why [`Feed::next_with`] stopped.
#[derive(Debug)]
pub(super) enum FeedError {
    /// The record that starts here needs bytes beyond the end of the range:
    /// `present` bytes of it are there.
    CutOff {
        present: u64,
    },
    Io(std::io::Error),
    Mcap(mcap::McapError),
}

/// The records of the bytes `start..end` of a file, framed by the mcap crate.
pub(super) struct Feed {
    file: File,
    reader: LinearReader,
    /// Offset of the next byte to read from the file.
    fed: u64,
    end: u64,
    /// Offset of the next record to come out.
    at: u64,
}

impl Feed {
    /// Opens `path` to read the records of `start..end`. Chunks come out
    /// whole, as chunk records (the caller decompresses them, so that it
    /// knows where each one starts).
    pub(super) fn open(path: &Path, start: u64, end: u64) -> std::io::Result<Feed> {
        let mut file = File::open(path)?;
        file.seek(SeekFrom::Start(start))?;
        let reader = LinearReader::new_with_options(
            LinearReaderOptions::default()
                .with_skip_start_magic(true)
                .with_skip_end_magic(true)
                .with_emit_chunks(true)
                .with_record_length_limit(CHUNK_LIMIT),
        );
        Ok(Feed {
            file,
            reader,
            fed: start,
            end,
            at: start,
        })
    }

    /// Offset of the next record (of the one that failed, after an error).
    pub(super) fn at(&self) -> u64 {
        self.at
    }

    /// Whether every record of the range has come out.
    pub(super) fn done(&self) -> bool {
        self.at >= self.end
    }

    /// Hands the next record's opcode and body to `f` and returns what it
    /// returns; None at the end of the range (or after the reader's data end
    /// record or footer, which the caller sees first).
    pub(super) fn next_with<T>(
        &mut self,
        f: impl FnOnce(u8, &[u8]) -> T,
    ) -> std::result::Result<Option<T>, FeedError> {
        if self.done() {
            return Ok(None);
        }
        loop {
            match self.reader.next_event() {
                None => return Ok(None),
                Some(Err(e)) => return Err(FeedError::Mcap(e)),
                Some(Ok(LinearReadEvent::Record { opcode, data })) => {
                    self.at += 9 + data.len() as u64;
                    return Ok(Some(f(opcode, data)));
                }
                Some(Ok(LinearReadEvent::ReadRequest(need))) => {
                    let left = self.end.saturating_sub(self.fed);
                    if need as u64 > left {
                        return Err(FeedError::CutOff {
                            present: self.end.saturating_sub(self.at),
                        });
                    }
                    let want = need.max(BLOCK).min(left as usize);
                    let buf = self.reader.insert(want);
                    let got = read_full(&mut self.file, buf).map_err(FeedError::Io)?;
                    self.reader.notify_read(got);
                    self.fed += got as u64;
                    if got < need {
                        // The file shrank under us.
                        return Err(FeedError::CutOff {
                            present: self.fed - self.at,
                        });
                    }
                }
            }
        }
    }
}

/// Reads until `buf` is full or the file ends; the bytes read.
pub(super) fn read_full(file: &mut File, buf: &mut [u8]) -> std::io::Result<usize> {
    let mut got = 0;
    while got < buf.len() {
        match file.read(&mut buf[got..]) {
            Ok(0) => break,
            Ok(n) => got += n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(got)
}

/// Reads up to `len` bytes at `offset` (fewer if the file ends first).
pub(super) fn read_at(file: &mut File, offset: u64, len: usize) -> std::io::Result<Vec<u8>> {
    file.seek(SeekFrom::Start(offset))?;
    let mut buf = vec![0; len];
    let got = read_full(file, &mut buf)?;
    buf.truncate(got);
    Ok(buf)
}
