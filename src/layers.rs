//! The layer rule of docs/architecture.md, checked: each top-level module
//! may use only the modules its row allows, so that the data path stays a
//! path. One crate does not get this from the compiler (a crate cannot
//! import upward, a module can), so this test reads every module's
//! `crate::` paths in code (not comments, not test modules) and fails on a
//! use the table does not allow, or a module the table does not place. The
//! paths are found by a regular expression rather than a Rust parser: the
//! crate writes its imports one path per `use` (`rustfmt` keeps them so),
//! and a grouped `crate::{a, b}` is refused here so that stays true.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use regex::Regex;

/// Each module and the modules it may use (`error` is open to all). Keep in
/// step with the table in docs/architecture.md.
const ALLOWED: &[(&str, &[&str])] = &[
    ("error", &[]),
    ("names", &[]),
    ("output", &[]),
    ("quadrature", &[]),
    ("solve", &[]),
    ("rig", &[]),
    ("crack", &["names", "quadrature", "rig"]),
    ("dynamics", &["crack", "rig", "solve"]),
    ("faults", &["crack", "dynamics", "rig"]),
    ("maps", &["crack", "dynamics", "rig", "solve"]),
    ("model_summary", &["crack", "dynamics", "rig"]),
    ("daq", &["dynamics"]),
    (
        "scenario",
        &["crack", "daq", "dynamics", "faults", "names", "rig"],
    ),
    ("record", &["output"]),
    (
        "simulate",
        &[
            "crack", "daq", "dynamics", "faults", "record", "rig", "scenario",
        ],
    ),
    (
        "dataset",
        &["output", "record", "rig", "scenario", "simulate"],
    ),
    ("replay", &["record"]),
    ("analysis", &["daq", "dynamics", "record", "rig", "solve"]),
    (
        "calibrate",
        &["analysis", "daq", "dynamics", "record", "rig", "scenario"],
    ),
    (
        "diagnose",
        &[
            "analysis",
            "calibrate",
            "crack",
            "daq",
            "dynamics",
            "faults",
            "maps",
            "record",
            "rig",
            "solve",
        ],
    ),
    (
        "charts",
        &[
            "analysis", "daq", "diagnose", "dynamics", "maps", "output", "plot", "rig",
        ],
    ),
    ("cli", &["output"]),
];

/// The one file allowed above its module's layer, and what it may use
/// besides: the breathing crack is a load on Eq. (2), so it needs the rotor
/// that the crack's static compliance builds (docs/architecture.md, "The
/// one exception").
const EXCEPTIONS: &[(&str, &[&str])] = &[("crack/breathing.rs", &["dynamics"])];

/// A module's code as the build without tests sees it: lines from the top
/// to the first `#[cfg(test)] mod name {`, without comment lines; and the
/// test-only child modules it declares (`#[cfg(test)] mod name;`).
fn code_of(text: &str) -> (Vec<(usize, &str)>, Vec<String>) {
    let lines: Vec<&str> = text.lines().collect();
    let inline_tests = Regex::new(r"^\s*(pub(\([^)]*\))?\s+)?mod\s+\w+\s*\{").unwrap();
    let child = Regex::new(r"^\s*(pub(\([^)]*\))?\s+)?mod\s+(\w+)\s*;").unwrap();
    let (mut code, mut test_children) = (Vec::new(), Vec::new());
    let mut i = 0;
    while i < lines.len() {
        let line = lines[i];
        if line.trim() == "#[cfg(test)]" {
            let next = lines.get(i + 1).copied().unwrap_or("");
            if inline_tests.is_match(next) {
                break;
            }
            if let Some(c) = child.captures(next) {
                test_children.push(c[3].to_string());
                i += 2;
                continue;
            }
        }
        if !line.trim_start().starts_with("//") {
            code.push((i + 1, line));
        }
        i += 1;
    }
    (code, test_children)
}

/// The files of `src/` outside the binaries and `lib.rs`, test-only
/// modules left out, each with its top-level module and its path below
/// `src/`.
fn module_files(src: &Path) -> Vec<(String, String, PathBuf)> {
    let mut found = Vec::new();
    let mut stack = vec![src.to_path_buf()];
    let mut test_only: BTreeSet<PathBuf> = BTreeSet::new();
    let mut files = Vec::new();
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                stack.push(path);
            } else if path.extension().is_some_and(|e| e == "rs") {
                files.push(path);
            }
        }
    }
    files.sort();
    for path in &files {
        let (_, children) = code_of(&std::fs::read_to_string(path).unwrap());
        // A child of `a/mod.rs` or `a.rs` lives in `a/`, of `lib.rs` in `src/`.
        let dir = match path.file_stem().and_then(|s| s.to_str()) {
            Some("mod") => path.parent().unwrap().to_path_buf(),
            Some("lib") if path.parent() == Some(src) => src.to_path_buf(),
            _ => path.with_extension(""),
        };
        for c in children {
            test_only.insert(dir.join(format!("{c}.rs")));
            test_only.insert(dir.join(&c));
        }
    }
    for path in files {
        let rel = path.strip_prefix(src).unwrap();
        let rel_text = rel.to_string_lossy().replace('\\', "/");
        let top = rel_text.split('/').next().unwrap().trim_end_matches(".rs");
        if top == "bin" || top == "lib" || test_only.iter().any(|t| path.starts_with(t)) {
            continue;
        }
        found.push((top.to_string(), rel_text, path));
    }
    found
}

#[test]
fn each_module_uses_only_what_its_layer_allows() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let allowed: BTreeMap<&str, BTreeSet<&str>> = ALLOWED
        .iter()
        .map(|(m, deps)| (*m, deps.iter().copied().chain(["error"]).collect()))
        .collect();
    let path_re = Regex::new(r"\bcrate::(\w+)").unwrap();
    let mut wrong = Vec::new();
    let mut modules = BTreeSet::new();
    for (module, rel, path) in module_files(&src) {
        modules.insert(module.clone());
        let Some(may) = allowed.get(module.as_str()) else {
            wrong.push(format!(
                "{rel}: module `{module}` has no row in layers::ALLOWED"
            ));
            continue;
        };
        let extra: BTreeSet<&str> = EXCEPTIONS
            .iter()
            .filter(|(file, _)| *file == rel)
            .flat_map(|(_, deps)| deps.iter().copied())
            .collect();
        let text = std::fs::read_to_string(&path).unwrap();
        for (n, line) in code_of(&text).0 {
            if line.contains("crate::{") {
                wrong.push(format!(
                    "{rel}:{n}: grouped `crate::{{..}}` import; write one path per use"
                ));
            }
            for c in path_re.captures_iter(line) {
                let used = &c[1];
                // Items re-exported at the root (`crate::Error`) are types, not modules.
                if used == module || used.starts_with(char::is_uppercase) {
                    continue;
                }
                if !may.contains(used) && !extra.contains(used) {
                    wrong.push(format!("{rel}:{n}: `{module}` uses `crate::{used}`"));
                }
            }
        }
    }
    for (m, _) in ALLOWED {
        assert!(
            modules.contains(*m),
            "layers::ALLOWED names `{m}`, which src/ no longer has"
        );
    }
    assert!(
        wrong.is_empty(),
        "uses against docs/architecture.md:\n{}",
        wrong.join("\n")
    );
}

#[test]
fn the_check_sees_a_use_across_layers_and_ignores_tests_and_comments() {
    let text = "use crate::rig::Rig;\n// crate::replay in a comment\n#[cfg(test)]\nmod helpers;\n\
                fn f() { crate::record::x(); }\n#[cfg(test)]\nmod tests {\n    use crate::simulate;\n}\n";
    let (code, children) = code_of(text);
    let seen: Vec<&str> = code.iter().map(|(_, l)| *l).collect();
    assert_eq!(
        seen,
        ["use crate::rig::Rig;", "fn f() { crate::record::x(); }"]
    );
    assert_eq!(children, ["helpers"]);
}
