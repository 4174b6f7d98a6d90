//! Output files that appear whole or not at all: each is written under a
//! temporary name in its own directory and renamed into place when complete,
//! so that an interrupted run never leaves a half-written file under the
//! final name; and the overwrite policy of outputs ([`check_outputs`]),
//! applied before a command starts work.
//!
//! A run killed outright (SIGKILL, a power cut) cannot remove its temporary
//! file. The first time a process writes into a directory it therefore
//! removes the temporary files there whose writer process no longer exists
//! ([`claim_temp_sibling`]), so that repeated interruptions of a resumable
//! sweep do not pile up partial recordings.

use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// A temporary sibling of `path` that keeps its extension (plot backends
/// choose the format by extension).
pub fn temp_sibling(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    let ext = path
        .extension()
        .map(|e| format!(".{}", e.to_string_lossy()))
        .unwrap_or_default();
    let tmp = format!(".{name}{PARTIAL}{}{ext}", std::process::id());
    path.with_file_name(tmp)
}

/// The marker between a file's name and the writer's process id in
/// [`temp_sibling`] names.
const PARTIAL: &str = ".partial-";

/// [`temp_sibling`] of `path`, after removing, once per directory and
/// process, the temporary files in its directory that were left by
/// processes that are gone. Writers call this instead of `temp_sibling`.
pub fn claim_temp_sibling(path: &Path) -> PathBuf {
    static CLEANED: std::sync::Mutex<Vec<PathBuf>> = std::sync::Mutex::new(Vec::new());
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let first = {
        let mut done = CLEANED.lock().unwrap_or_else(|e| e.into_inner());
        let first = !done.contains(&dir);
        if first {
            done.push(dir.clone());
        }
        first
    };
    if first {
        remove_stale_partials(&dir);
    }
    temp_sibling(path)
}

/// Removes `.NAME.partial-PID...` files in `dir` whose process PID is not
/// running. Liveness is read from /proc; where there is no /proc nothing is
/// removed. Best effort: a file that cannot be removed stays.
fn remove_stale_partials(dir: &Path) {
    let proc_root = Path::new("/proc/self");
    if !proc_root.exists() {
        return;
    }
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    let own = std::process::id();
    for entry in entries.flatten() {
        let name = entry.file_name();
        let Some(name) = name.to_str() else { continue };
        let Some(pid) = partial_pid(name) else {
            continue;
        };
        let alive = pid == own || Path::new("/proc").join(pid.to_string()).exists();
        if !alive && entry.file_type().is_ok_and(|t| t.is_file()) {
            let _ = std::fs::remove_file(entry.path());
        }
    }
}

/// The writer's process id in a [`temp_sibling`] name, or None if `name`
/// is not one.
fn partial_pid(name: &str) -> Option<u32> {
    let rest = name.strip_prefix('.')?;
    let at = rest.rfind(PARTIAL)?;
    let digits: String = rest[at + PARTIAL.len()..]
        .chars()
        .take_while(char::is_ascii_digit)
        .collect();
    digits.parse().ok()
}

/// Fails with a clear error if the directory `path` would be written in
/// does not exist (rather than the bare "No such file" of the create).
pub fn check_output_dir(path: &Path) -> Result<()> {
    match path.parent().filter(|d| !d.as_os_str().is_empty()) {
        Some(dir) if !dir.is_dir() => Err(Error::io(
            dir,
            std::io::Error::new(
                std::io::ErrorKind::NotFound,
                "output directory does not exist",
            ),
        )),
        _ => Ok(()),
    }
}

/// The overwrite policy of every command that writes files: an output that
/// exists is refused unless `force`, with all of them named
/// ([`Error::OutputExists`]). One that is not a regular file (a directory, a
/// device) is refused even with `force`, since the rename that puts a
/// complete file in place would replace it. Commands call this with every
/// path they may write before they start work, so that a refused command
/// writes nothing.
pub fn check_outputs<P: AsRef<Path>>(paths: &[P], force: bool) -> Result<()> {
    let mut existing = Vec::new();
    for path in paths {
        let path = path.as_ref();
        match std::fs::metadata(path) {
            Ok(m) if !m.is_file() => {
                return Err(Error::io(
                    path,
                    std::io::Error::new(
                        std::io::ErrorKind::AlreadyExists,
                        "exists and is not a regular file: an output is written under a \
                         temporary name and renamed into place, which would replace it; \
                         choose a file path",
                    ),
                ));
            }
            Ok(_) => existing.push(path.display().to_string()),
            Err(_) => {}
        }
    }
    if existing.is_empty() || force {
        Ok(())
    } else {
        Err(Error::OutputExists { paths: existing })
    }
}

/// Creates the output directory `dir` (and its parents), naming the option
/// that gave it in the error.
pub fn create_output_dir(option: &str, dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| {
        Error::io(
            dir,
            std::io::Error::new(
                e.kind(),
                format!("cannot create the {option} directory: {e}"),
            ),
        )
    })
}

/// Writes `path` through `write`, which receives a temporary path; renames
/// it into place on success and removes it on failure.
pub fn write_atomically<T>(path: &Path, write: impl FnOnce(&Path) -> Result<T>) -> Result<T> {
    check_output_dir(path)?;
    let tmp = claim_temp_sibling(path);
    match write(&tmp) {
        Ok(v) => {
            std::fs::rename(&tmp, path).map_err(|e| {
                let _ = std::fs::remove_file(&tmp);
                Error::io(path, e)
            })?;
            Ok(v)
        }
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            Err(e)
        }
    }
}

/// Writes serialisable rows as CSV with a header row, atomically.
pub fn write_csv<T: serde::Serialize>(
    path: &Path,
    rows: impl IntoIterator<Item = T>,
) -> Result<()> {
    write_atomically(path, |tmp| {
        let mut w = csv::Writer::from_path(tmp).map_err(|e| csv_err(tmp, e))?;
        for row in rows {
            w.serialize(row).map_err(|e| csv_err(tmp, e))?;
        }
        w.flush().map_err(|e| Error::io(tmp, e))?;
        Ok(())
    })
}

fn csv_err(path: &Path, e: csv::Error) -> Error {
    match e.into_kind() {
        csv::ErrorKind::Io(io) => Error::io(path, io),
        other => Error::Model(format!("{}: {other:?}", path.display())),
    }
}

/// Writes text atomically.
pub fn write_text(path: &Path, text: &str) -> Result<()> {
    write_atomically(path, |tmp| {
        std::fs::write(tmp, text).map_err(|e| Error::io(tmp, e))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn failed_writes_leave_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.csv");
        let r: Result<()> = write_atomically(&path, |tmp| {
            std::fs::write(tmp, "half").unwrap();
            Err(Error::Model("boom".into()))
        });
        assert!(r.is_err());
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
        write_text(&path, "whole").unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "whole");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn existing_outputs_are_refused_unless_forced() {
        let dir = tempfile::tempdir().unwrap();
        let (a, b, c) = (
            dir.path().join("a.csv"),
            dir.path().join("b.png"),
            dir.path().join("c.png"),
        );
        check_outputs(&[&a, &b], false).unwrap();
        std::fs::write(&a, "kept").unwrap();
        std::fs::write(&c, "kept").unwrap();
        match check_outputs(&[&a, &b, &c], false) {
            Err(Error::OutputExists { paths }) => {
                assert_eq!(paths, [a.display().to_string(), c.display().to_string()])
            }
            other => panic!("{other:?}"),
        }
        check_outputs(&[&a, &b, &c], true).unwrap();
        // A directory is never replaced.
        let sub = dir.path().join("sub.png");
        std::fs::create_dir(&sub).unwrap();
        for force in [false, true] {
            let e = check_outputs(&[&sub], force).unwrap_err().to_string();
            assert!(e.contains("is not a regular file"), "{e}");
        }
    }

    #[test]
    fn stale_partials_of_dead_processes_are_removed_once() {
        assert_eq!(partial_pid(".run.mcap.partial-1234.mcap"), Some(1234));
        assert_eq!(partial_pid(".m.csv.partial-7"), Some(7));
        assert_eq!(partial_pid("run.mcap"), None);
        assert_eq!(partial_pid(".run.partial-x.mcap"), None);
        if !Path::new("/proc/self").exists() {
            return;
        }
        let dir = tempfile::tempdir().unwrap();
        // A pid above the kernel's limit (2^22) is never running.
        let dead = dir.path().join(".a.mcap.partial-4194305.mcap");
        let alive = dir
            .path()
            .join(format!(".b.mcap.partial-{}.mcap", std::process::id()));
        let other = dir.path().join("c.mcap");
        for p in [&dead, &alive, &other] {
            std::fs::write(p, "x").unwrap();
        }
        let tmp = claim_temp_sibling(&dir.path().join("d.mcap"));
        assert_eq!(tmp, temp_sibling(&dir.path().join("d.mcap")));
        assert!(!dead.exists() && alive.exists() && other.exists());
        // Only the first claim in a directory looks.
        std::fs::write(&dead, "x").unwrap();
        claim_temp_sibling(&dir.path().join("e.mcap"));
        assert!(dead.exists());
    }
}
