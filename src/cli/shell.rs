//! What `crackrig` and `crackdiag` give the user's system besides their
//! work: a completion script for a shell (`completions SHELL`, by
//! `clap_complete`) and roff man pages (`man`, by `clap_mangen`), one for the
//! tool and one per subcommand (`crackrig.1`, `crackrig-simulate.1`, ...),
//! each with the exit statuses of [`super::exit::HELP`]. Both are made from
//! the tool's own command tree, so they cannot drift from its parser. The
//! text goes to stdout (the binaries' [`super::stdout::Printer`]) or, with
//! `man --out DIR`, into files by [`crate::output`]'s rule (`--force`).

use std::io::Write;
use std::path::PathBuf;

use clap::Args;
use clap_complete::Shell;
use clap_mangen::roff::{Roff, roman};

use super::exit::HELP;
use super::stdout::Printer;
use crate::error::Result;
use crate::output::{check_outputs, create_output_dir, write_text};

/// `completions SHELL`.
#[derive(Args)]
pub struct CompletionsArgs {
    /// The shell the script is for
    #[arg(value_enum)]
    pub shell: Shell,
}

/// `man [--out DIR] [--force]`.
#[derive(Args)]
pub struct ManArgs {
    /// Write every page (the tool's and one per subcommand) into DIR, created if missing; files
    /// there are replaced only with --force [default: the tool's page on stdout]
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Replace output files that exist (without it, a command that would replace one writes nothing)
    #[arg(long, requires = "out")]
    pub force: bool,
}

/// One man page: its file name (`crackrig-simulate.1`) and its roff text.
pub struct ManPage {
    pub file_name: String,
    pub text: String,
}

/// The completion script of `cmd` (a tool's `CommandFactory::command()`)
/// for `shell`.
pub fn completion_script(mut cmd: clap::Command, shell: Shell) -> String {
    let name = cmd.get_name().to_string();
    let mut script = Vec::new();
    clap_complete::generate(shell, &mut cmd, name, &mut script);
    String::from_utf8_lossy(&script).into_owned()
}

/// The man pages of `cmd`: the tool's first, then one per visible
/// subcommand (depth first), without the `help` subcommand.
pub fn man_pages(cmd: clap::Command) -> Vec<ManPage> {
    let mut cmd = cmd.disable_help_subcommand(true);
    // Building names each subcommand for its page (`crackrig-simulate`).
    cmd.build();
    // Every page's footer names the tool and its version, as the top one's
    // does by default (a subcommand has no version of its own).
    let source = format!(
        "{} {}",
        cmd.get_name(),
        cmd.get_version().unwrap_or_default()
    );
    let mut pages = Vec::new();
    add_pages(&cmd, &source, &mut pages);
    pages
}

fn add_pages(cmd: &clap::Command, source: &str, pages: &mut Vec<ManPage>) {
    let man = clap_mangen::Man::new(cmd.clone()).source(source);
    let mut text = Vec::new();
    man.render(&mut text)
        .expect("rendering into memory does not fail");
    text.extend_from_slice(exit_status_section().as_bytes());
    pages.push(ManPage {
        file_name: man.get_filename(),
        text: String::from_utf8_lossy(&text).into_owned(),
    });
    for sub in cmd.get_subcommands().filter(|s| !s.is_hide_set()) {
        add_pages(sub, source, pages);
    }
}

/// `man`: the tool's page on `out`, or with `--out DIR` every page written
/// into DIR (created if missing; nothing written if a page exists there
/// without `--force`), each named on `out` as it is written.
pub fn man<W: Write>(cmd: clap::Command, a: &ManArgs, out: &mut Printer<W>) -> Result<()> {
    let pages = man_pages(cmd);
    let Some(dir) = &a.out else {
        return write!(out, "{}", pages[0].text);
    };
    let paths: Vec<PathBuf> = pages.iter().map(|p| dir.join(&p.file_name)).collect();
    check_outputs(&paths, a.force)?;
    create_output_dir("--out", dir)?;
    for (page, path) in pages.iter().zip(&paths) {
        write_text(path, &page.text)?;
        writeln!(out, "wrote {}", path.display())?;
    }
    Ok(())
}

/// The EXIT STATUS section: [`HELP`]'s table, laid out as it is there (no
/// fill). It follows a rendered page, whose preamble it shares.
fn exit_status_section() -> String {
    let mut roff = Roff::default();
    roff.control("SH", ["EXIT STATUS"]).control("nf", []);
    for line in HELP.lines().skip(1) {
        roff.text([roman(line)]);
    }
    roff.control("fi", []);
    roff.to_roff()
}
