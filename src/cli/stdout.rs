//! Standard output of the command-line tools' reports and tables. A reader
//! that stops early (`| head`) closes the pipe, and `println!` would panic on
//! the next write; through a [`Printer`] the rest of the text is dropped
//! without a word instead, and the command goes on: the files it was asked
//! for are still written and its exit status is what it would have been.
//! Any other write error (`> /dev/full`) is an [`Error::Io`]. `replay`, whose
//! output is the stream itself, ends when its pipe closes instead
//! ([`crate::replay`]).

use std::fmt;
use std::io::{self, Write};

use crate::error::{Error, Result};

/// Where a command prints. `writeln!(printer, ...)?` works as on a writer.
pub struct Printer<W: Write = io::Stdout> {
    w: W,
    closed: bool,
}

impl Printer {
    /// A printer on standard output.
    pub fn stdout() -> Self {
        Printer::to(io::stdout())
    }
}

impl<W: Write> Printer<W> {
    /// A printer on `w`.
    pub fn to(w: W) -> Self {
        Printer { w, closed: false }
    }

    /// Writes formatted text (the target of `write!` and `writeln!`).
    pub fn write_fmt(&mut self, args: fmt::Arguments<'_>) -> Result<()> {
        if self.closed {
            return Ok(());
        }
        let written = self.w.write_fmt(args);
        self.settle(written)
    }

    /// Flushes what is buffered.
    pub fn flush(&mut self) -> Result<()> {
        if self.closed {
            return Ok(());
        }
        let flushed = self.w.flush();
        self.settle(flushed)
    }

    /// Whether the reader has closed the output.
    pub fn is_closed(&self) -> bool {
        self.closed
    }

    fn settle(&mut self, r: io::Result<()>) -> Result<()> {
        match r {
            Ok(()) => Ok(()),
            Err(e) if e.kind() == io::ErrorKind::BrokenPipe => {
                self.closed = true;
                Ok(())
            }
            Err(e) => Err(Error::io("standard output", e)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Takes `room` bytes, then fails every write with `kind`.
    struct FailsAfter {
        room: usize,
        kind: io::ErrorKind,
        got: Vec<u8>,
    }

    impl Write for FailsAfter {
        fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
            if self.got.len() + buf.len() > self.room {
                return Err(io::Error::from(self.kind));
            }
            self.got.extend_from_slice(buf);
            Ok(buf.len())
        }
        fn flush(&mut self) -> io::Result<()> {
            Ok(())
        }
    }

    fn printer(room: usize, kind: io::ErrorKind) -> Printer<FailsAfter> {
        Printer::to(FailsAfter {
            room,
            kind,
            got: Vec::new(),
        })
    }

    #[test]
    fn a_closed_pipe_drops_the_rest_quietly() {
        let mut p = printer(6, io::ErrorKind::BrokenPipe);
        writeln!(p, "line1").unwrap();
        assert!(!p.is_closed());
        writeln!(p, "line2").unwrap();
        assert!(p.is_closed());
        // Nothing more reaches the writer, even what would fit.
        writeln!(p).unwrap();
        p.flush().unwrap();
        assert_eq!(p.w.got, b"line1\n");
    }

    #[test]
    fn other_write_errors_are_errors() {
        let mut p = printer(0, io::ErrorKind::StorageFull);
        let e = writeln!(p, "x").unwrap_err();
        assert!(matches!(e, Error::Io { .. }), "{e:?}");
        assert!(e.to_string().starts_with("standard output: "), "{e}");
        assert!(!p.is_closed());
    }
}
