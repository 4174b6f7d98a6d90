//! The exit status of `crackrig` and `crackdiag`, chosen in one place from
//! the error a command ended with, so that a script can tell apart what to
//! fix: its command line (2), its input or environment (1), or its data (3).
//! Clap exits with 2 on a command line it cannot parse; the tools use 2 for
//! nothing else. The status follows the first crackrig [`Error`] in the
//! error's chain, by variant; errors of other kinds are failures (1).

use std::process::ExitCode;

use super::stdout::Printer;
use crate::error::Error;

/// What a command's exit status says.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    /// Done as asked (also when the reader of stdout left early).
    Success,
    /// Bad input or a failed operation: a value out of range, a file that
    /// does not parse or is not a recording, an I/O error, an output that
    /// exists without `--force`.
    Failure,
    /// The command line does not parse (clap's own status).
    Usage,
    /// Damaged or incomplete data: a recording cut short or failing a CRC, a
    /// dataset whose files do not match its manifest.
    Damaged,
    /// Stopped by Ctrl-C (128 + SIGINT, as shells report it).
    Interrupted,
}

/// The statuses, for `--help` (`after_help`); the README has the same table.
pub const HELP: &str = "\
Exit status:
  0    success; also when the reader of standard output closes it early (| head)
  1    failure: bad input (a value out of range, a file that does not parse or is
       not a recording), an I/O error, or an output that exists (without --force)
  2    usage: the command line does not parse (unknown option, missing argument)
  3    damaged or incomplete data: a recording cut short or failing a check, or a
       dataset that does not match its manifest
  130  interrupted by Ctrl-C (replay)";

impl Status {
    /// The process exit status.
    pub fn code(self) -> u8 {
        match self {
            Status::Success => 0,
            Status::Failure => 1,
            Status::Usage => 2,
            Status::Damaged => 3,
            Status::Interrupted => 130,
        }
    }

    /// The status of a command that failed with `e`.
    pub fn of(e: &anyhow::Error) -> Status {
        e.chain()
            .find_map(|cause| cause.downcast_ref::<Error>())
            .map_or(Status::Failure, Status::of_error)
    }

    /// The status of a crackrig error. No catch-all: a new variant must
    /// choose its status here.
    pub fn of_error(e: &Error) -> Status {
        match e {
            Error::Incomplete { .. } | Error::Damaged { .. } => Status::Damaged,
            Error::OutOfRange { .. }
            | Error::UnknownName { .. }
            | Error::Toml { .. }
            | Error::Syntax { .. }
            | Error::Conflict { .. }
            | Error::Unsuitable { .. }
            | Error::Io { .. }
            | Error::OutputExists { .. }
            | Error::RigMismatch { .. }
            | Error::Model(_) => Status::Failure,
        }
    }
}

impl From<Status> for ExitCode {
    fn from(s: Status) -> ExitCode {
        ExitCode::from(s.code())
    }
}

/// Parses the command line of a tool, with [`HELP`] after the help of the
/// tool and of each of its subcommands. Exits as clap does (2) on a command
/// line that does not parse, and 0 after `--help` or `--version`.
pub fn parse_args<C: clap::Parser>() -> C {
    let command = C::command()
        .after_help(HELP)
        .mut_subcommands(|sub| sub.after_help(HELP));
    let matches = command.get_matches();
    C::from_arg_matches(&matches).unwrap_or_else(|e| e.exit())
}

/// Ends a command: flushes its output, prints its error (if any) once on
/// stderr after `prefix`, and returns its exit status.
pub fn finish(result: anyhow::Result<Status>, out: &mut Printer, prefix: &str) -> ExitCode {
    let result = result.and_then(|status| {
        out.flush()?;
        Ok(status)
    });
    match result {
        Ok(status) => status.into(),
        Err(e) => {
            // What was printed before the failure comes first.
            let _ = out.flush();
            eprintln!("{prefix}{e:#}");
            Status::of(&e).into()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn statuses_follow_the_variant_anywhere_in_the_chain() {
        let damaged = Error::Damaged {
            path: "d".into(),
            problem: "chunk CRC".into(),
        };
        assert_eq!(Status::of(&damaged.into()), Status::Damaged);
        let cut = anyhow::Error::from(Error::Incomplete {
            path: "f.mcap".into(),
            problem: "truncated".into(),
        })
        .context("while diagnosing");
        assert_eq!(Status::of(&cut), Status::Damaged);
        let range = Error::range("crack.depth_pct", 75, "must be between 0 and 60");
        assert_eq!(Status::of(&range.into()), Status::Failure);
        assert_eq!(Status::of(&anyhow::anyhow!("plain")), Status::Failure);
        let codes: Vec<u8> = [
            Status::Success,
            Status::Failure,
            Status::Usage,
            Status::Damaged,
            Status::Interrupted,
        ]
        .map(Status::code)
        .to_vec();
        assert_eq!(codes, [0, 1, 2, 3, 130]);
    }

    #[test]
    fn the_help_lists_every_status() {
        for code in ["0 ", "1 ", "2 ", "3 ", "130 "] {
            assert!(HELP.contains(&format!("\n  {code}")), "{code}");
        }
    }
}
