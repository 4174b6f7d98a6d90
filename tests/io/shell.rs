//! `completions SHELL` and `man` of both tools: the scripts and pages are
//! made from the command tree, so each is checked against the subcommands
//! the tool's own `--help` lists (never a list written here); the bash
//! script parses and completes, the fish script parses where fish is
//! installed; the man pages follow the rule for output files; a closed
//! stdout ends quietly.

use std::collections::BTreeSet;
use std::path::Path;
use std::process::Command;

use crate::common::{
    self, CRACKDIAG, CRACKRIG, FAILURE, USAGE, quiet_when_stdout_closed, run, run_command,
};

const TOOLS: [(&str, &str); 2] = [("crackrig", CRACKRIG), ("crackdiag", CRACKDIAG)];

const SHELLS: [&str; 5] = ["bash", "zsh", "fish", "elvish", "powershell"];

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// The subcommands `BIN --help` lists, with their about text, in order
/// (`help` included: clap adds it).
fn subcommands(bin: &str) -> Vec<(String, String)> {
    let help = run(bin, &["--help"]).succeeded("--help");
    let listed: Vec<(String, String)> = help
        .lines()
        .skip_while(|l| *l != "Commands:")
        .skip(1)
        .take_while(|l| !l.trim().is_empty())
        .map(|l| {
            let l = l.trim();
            let (name, about) = l.split_once(char::is_whitespace).unwrap_or((l, ""));
            (name.to_string(), about.trim().to_string())
        })
        .collect();
    assert!(listed.len() > 3, "no Commands: section in\n{help}");
    assert!(listed.iter().any(|(n, _)| n == "completions"), "{help}");
    assert!(listed.iter().any(|(n, _)| n == "man"), "{help}");
    listed
}

fn script(bin: &str, shell: &str) -> String {
    run(bin, &["completions", shell]).succeeded(&format!("{bin} completions {shell}"))
}

/// Writes `text` into `dir/name` and gives the path.
fn file_with(dir: &Path, name: &str, text: &str) -> std::path::PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn bash_script_names_every_subcommand_parses_and_completes() {
    let dir = tempfile::tempdir().unwrap();
    for (name, bin) in TOOLS {
        let text = script(bin, "bash");
        let words: BTreeSet<&str> = text
            .split(|c: char| !(c.is_ascii_alphanumeric() || c == '-' || c == '_'))
            .collect();
        for (sub, _) in subcommands(bin) {
            assert!(
                words.contains(sub.as_str()),
                "{name}'s bash script does not name `{sub}`"
            );
        }
        let path = file_with(dir.path(), &format!("{name}.bash"), &text);
        run_command(Command::new("bash").arg("-n").arg(&path))
            .succeeded(&format!("bash -n on {name}'s script"));
        // Sourced, it completes the tool's name: `NAME comp<TAB>` gives
        // `completions`, through the function it registers.
        let complete = format!(
            "source {script}; spec=$(complete -p {name}) || exit 1; f=${{spec#*-F }}; f=${{f%% *}}; \
             COMP_WORDS=({name} comp); COMP_CWORD=1; COMP_LINE='{name} comp'; COMP_POINT=${{#COMP_LINE}}; \
             \"$f\" {name} comp {name}; printf '%s\\n' \"${{COMPREPLY[@]}}\"",
            script = s(&path)
        );
        let got = run_command(Command::new("bash").arg("-c").arg(&complete))
            .succeeded(&format!("completing `{name} comp` in bash"));
        assert_eq!(got.trim(), "completions", "{name}");
    }
}

#[test]
fn every_shell_gets_a_script_for_the_tool() {
    let dir = tempfile::tempdir().unwrap();
    let fish = Command::new("fish")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    let fish = fish || {
        eprintln!("fish is not installed: its scripts are not syntax-checked");
        false
    };
    for (name, bin) in TOOLS {
        for shell in SHELLS {
            let text = script(bin, shell);
            assert!(text.contains(name), "{name} {shell}: {text}");
            assert!(text.contains("completions"), "{name} {shell}: {text}");
        }
        assert!(script(bin, "zsh").starts_with(&format!("#compdef {name}")));
        if fish {
            let path = file_with(dir.path(), &format!("{name}.fish"), &script(bin, "fish"));
            run_command(Command::new("fish").arg("--no-execute").arg(&path))
                .succeeded(&format!("fish --no-execute on {name}'s script"));
        }
    }
}

#[test]
fn an_unknown_shell_is_a_usage_error_listing_the_choices() {
    for (name, bin) in TOOLS {
        let err = run(bin, &["completions", "tcsh"])
            .failed_with(USAGE, &format!("{name} completions tcsh"))
            .to_string();
        assert!(err.contains("tcsh"), "{err}");
        for shell in SHELLS {
            assert!(err.contains(shell), "{name}: {shell} not among\n{err}");
        }
    }
    // --force is for --out.
    common::crackrig(&["man", "--force"]).failed_with(USAGE, "man --force without --out");
}

/// The text of a roff source with the escapes clap_mangen's text uses
/// undone, so that it compares with the help's.
fn unroff(page: &str) -> String {
    page.replace("\\-", "-")
        .replace("\\*(Aq", "'")
        .replace("\\(aq", "'")
        .replace("\\(ga", "`")
        .replace("\\\\", "\\")
        .replace("\\e", "\\")
}

#[test]
fn man_out_writes_a_page_per_subcommand() {
    let dir = tempfile::tempdir().unwrap();
    for (name, bin) in TOOLS {
        // Created if missing, as a fresh ~/.local/share/man/man1 is.
        let out = dir.path().join(name).join("man1");
        let printed = run(bin, &["man", "--out", s(&out)]).succeeded(&format!("{name} man --out"));
        let subs: Vec<(String, String)> = subcommands(bin)
            .into_iter()
            .filter(|(sub, _)| sub != "help")
            .collect();
        let mut want: BTreeSet<String> = subs
            .iter()
            .map(|(sub, _)| format!("{name}-{sub}.1"))
            .collect();
        want.insert(format!("{name}.1"));
        let got: BTreeSet<String> = std::fs::read_dir(&out)
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .collect();
        assert_eq!(got, want, "{name}: the pages written");
        assert_eq!(printed.lines().count(), want.len(), "{printed}");
        let top_about = run(bin, &["--help"]).succeeded("--help");
        let top_about = top_about.lines().next().unwrap();
        for (page, about) in std::iter::once((name.to_string(), top_about.to_string())).chain(
            subs.iter()
                .map(|(sub, a)| (format!("{name}-{sub}"), a.clone())),
        ) {
            let text = std::fs::read_to_string(out.join(format!("{page}.1"))).unwrap();
            // Before .TH only clap_mangen's definition of the apostrophe
            // string (`.ie \n(.g .ds Aq ...`, `.el .ds Aq '`).
            let th = text
                .lines()
                .position(|l| l.starts_with(".TH "))
                .unwrap_or_else(|| panic!("{page}: no .TH"));
            assert!(
                text.lines().take(th).all(|l| l.contains(".ds Aq")),
                "{page}: .TH is not the first macro:\n{text}"
            );
            let th_line = text.lines().nth(th).unwrap();
            assert!(th_line.starts_with(&format!(".TH {page} 1 ")), "{th_line}");
            let plain = unroff(&text);
            assert!(
                plain.contains(&about),
                "{page}: about {about:?} not in\n{plain}"
            );
            assert!(plain.contains(".SH \"EXIT STATUS\""), "{page}: {plain}");
            assert!(
                plain.contains("usage: the command line does not parse"),
                "{page}"
            );
        }
        // Without --out, the tool's page on stdout: the same as its file.
        let stdout = run(bin, &["man"]).succeeded(&format!("{name} man"));
        let top = std::fs::read_to_string(out.join(format!("{name}.1"))).unwrap();
        assert_eq!(stdout, top, "{name} man on stdout");
    }
}

#[test]
fn man_out_replaces_pages_only_with_force() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("man1");
    for (name, bin) in TOOLS {
        run(bin, &["man", "--out", s(&out)]).succeeded("first man --out");
        let page = out.join(format!("{name}-completions.1"));
        std::fs::write(&page, "kept").unwrap();
        let err = run(bin, &["man", "--out", s(&out)])
            .failed_with(FAILURE, &format!("{name} man --out again"))
            .to_string();
        assert!(err.contains(s(&page)), "{err}");
        assert!(err.contains("--force"), "{err}");
        assert_eq!(std::fs::read_to_string(&page).unwrap(), "kept");
        run(bin, &["man", "--out", s(&out), "--force"]).succeeded("man --out --force");
        assert!(std::fs::read_to_string(&page).unwrap().contains(".TH "));
    }
}

#[test]
fn closed_stdout_completions_and_man() {
    let dir = tempfile::tempdir().unwrap();
    for (name, bin) in TOOLS {
        for shell in SHELLS {
            quiet_when_stdout_closed(bin, &["completions", shell]);
        }
        quiet_when_stdout_closed(bin, &["man"]);
        let out = dir.path().join(name);
        quiet_when_stdout_closed(bin, &["man", "--out", s(&out)]);
        assert!(
            out.join(format!("{name}.1")).is_file(),
            "the pages are written all the same"
        );
    }
}
