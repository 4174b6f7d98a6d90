//! Output that cannot be written: a directory without write permission, a
//! full disk, and an output that already exists. Cases that need
//! privileges the machine may not give (a second user, a mount namespace)
//! say why they are skipped instead of passing silently.

use std::path::Path;
use std::process::{Command, Stdio};

use super::{BIN, assert_complete, listing, s};
use crate::common::{DEADLINE, FAILURE, Run, crackrig, finish, spawn};

/// Whether this process runs as root (for whom permission bits do not
/// stop a write).
fn is_root() -> bool {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("Uid:"))
                .map(|l| l.split_whitespace().nth(1) == Some("0"))
        })
        .unwrap_or(false)
}

/// A command that runs crackrig as a user the permission bits apply to:
/// itself if not root, else `nobody` through setpriv; None if there is no
/// way to drop root here.
fn unprivileged() -> Option<Command> {
    if !is_root() {
        return Some(Command::new(BIN));
    }
    // The probe runs the binary itself: a checkout under a directory that
    // only root may enter (a 0700 home) would make every later run fail for
    // a reason that is not the one under test.
    let probe = Command::new("setpriv")
        .args([
            "--reuid=65534",
            "--regid=65534",
            "--clear-groups",
            BIN,
            "--version",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status();
    if !probe.is_ok_and(|s| s.success()) {
        return None;
    }
    let mut c = Command::new("setpriv");
    c.args(["--reuid=65534", "--regid=65534", "--clear-groups", BIN]);
    Some(c)
}

/// Makes `path` and its parents up to the temp root traversable (a
/// tempfile directory is 0700) so that another user can read inputs.
fn open_up(path: &Path) {
    use std::os::unix::fs::PermissionsExt;
    let mut p = Some(path);
    while let Some(d) = p {
        if d == std::env::temp_dir() || d == Path::new("/") {
            break;
        }
        let mode = if d.is_dir() { 0o755 } else { 0o644 };
        std::fs::set_permissions(d, std::fs::Permissions::from_mode(mode)).unwrap();
        p = d.parent();
    }
}

#[test]
fn an_unwritable_output_directory_is_a_clear_error() {
    use std::os::unix::fs::PermissionsExt;
    let Some(mut cmd) = unprivileged() else {
        println!(
            "skipped: running as root, and the binary cannot be run as nobody (no setpriv, or its \
             directory is closed to other users), so permission bits would not stop a write"
        );
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let locked = dir.path().join("locked");
    std::fs::create_dir(&locked).unwrap();
    let scenario = dir.path().join("tiny-gfc.toml");
    std::fs::copy("fixtures/tiny-gfc.toml", &scenario).unwrap();
    open_up(&scenario);
    std::fs::set_permissions(&locked, std::fs::Permissions::from_mode(0o555)).unwrap();
    let out = locked.join("run.mcap");
    let run = finish(
        spawn(cmd.args(["simulate", s(&scenario), "-o", s(&out)])),
        "simulate into a read-only directory",
        DEADLINE,
    );
    let msg = run.failed_with(FAILURE, "simulate into a read-only directory");
    assert!(
        msg.contains(s(&locked)) && msg.contains("Permission denied"),
        "names the place and the reason: {msg}"
    );
    assert_eq!(
        std::fs::read_dir(&locked).unwrap().count(),
        0,
        "nothing is left"
    );

    // A sweep into it fails the same way, before any case runs.
    let Some(mut cmd) = unprivileged() else {
        unreachable!()
    };
    let sweep = dir.path().join("tiny-sweep.toml");
    std::fs::write(
        &sweep,
        std::fs::read_to_string("fixtures/tiny-sweep.toml").unwrap(),
    )
    .unwrap();
    open_up(&sweep);
    let data = locked.join("dataset");
    let run = finish(
        spawn(cmd.args(["sweep", s(&sweep), "-o", s(&data)])),
        "sweep into a read-only directory",
        DEADLINE,
    );
    let msg = run.failed_with(FAILURE, "sweep into a read-only directory");
    assert!(msg.contains("Permission denied"), "{msg}");
    assert!(!data.exists());
    std::fs::set_permissions(&locked, std::fs::Permissions::from_mode(0o755)).unwrap();
}

/// Runs `script` (sh) in a private mount namespace with a tmpfs of
/// `size_kib` mounted on `mount_at`, or None if this machine does not allow
/// it (not root, no unshare, or mounts refused).
fn in_small_tmpfs(mount_at: &Path, size_kib: u32, script: &str) -> Option<Run> {
    if !is_root() {
        return None;
    }
    let probe = Command::new("unshare")
        .args(["-m", "--propagation", "private", "sh", "-c"])
        .arg(format!(
            "mount -t tmpfs -o size=16k tmpfs {} && umount {}",
            s(mount_at),
            s(mount_at)
        ))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status();
    if !probe.is_ok_and(|st| st.success()) {
        return None;
    }
    let full = format!(
        "mount -t tmpfs -o size={size_kib}k tmpfs {} || exit 99\n{script}",
        s(mount_at)
    );
    let mut c = Command::new("unshare");
    c.args(["-m", "--propagation", "private", "sh", "-c", &full]);
    Some(finish(spawn(&mut c), "a run on a small tmpfs", DEADLINE))
}

#[test]
fn a_full_disk_is_a_clear_error_and_leaves_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let mnt = dir.path().join("small");
    std::fs::create_dir(&mnt).unwrap();
    let scenario = std::fs::canonicalize("fixtures/tiny-gfc.toml").unwrap();
    // The 120 s run writes about 8 MB; the disk holds 256 KiB. After the
    // run, the shell lists what is left (the mount vanishes with the
    // namespace).
    let script = format!(
        "{BIN} simulate {} --set speed.duration_s=120 --set daq.sample_rate_hz=10000 -o {}/run.mcap\n\
         echo \"exit=$?\"\nls -A {}\n",
        s(&scenario),
        s(&mnt),
        s(&mnt)
    );
    let run = match in_small_tmpfs(&mnt, 256, &script) {
        Some(r) => r,
        None => {
            // Fall back to a file size limit: the kernel then fails the
            // write with EFBIG, through the same error path as ENOSPC.
            println!("no tmpfs mount here: limiting the file size instead (ulimit -f)");
            let script = format!(
                "trap '' XFSZ\nulimit -f 256\n{BIN} simulate {} --set speed.duration_s=120 \
                 --set daq.sample_rate_hz=10000 -o {}/run.mcap\necho \"exit=$?\"\nls -A {}\n",
                s(&scenario),
                s(&mnt),
                s(&mnt)
            );
            let mut c = Command::new("sh");
            c.args(["-c", &script]);
            finish(spawn(&mut c), "a run with a file size limit", DEADLINE)
        }
    };
    run.no_panic("simulate onto a full disk");
    let out = run.stdout_text();
    assert!(out.contains("exit=1\n"), "{out}\n{}", run.stderr);
    let left: Vec<&str> = out
        .lines()
        .skip_while(|l| !l.starts_with("exit="))
        .skip(1)
        .collect();
    assert!(left.is_empty(), "left on the disk: {left:?}");
    assert!(
        run.stderr.contains("error: ")
            && (run.stderr.contains("No space left on device")
                || run.stderr.contains("File too large")),
        "{}",
        run.stderr
    );
    assert!(
        run.stderr.contains(s(&mnt)),
        "names the file: {}",
        run.stderr
    );
}

#[test]
fn an_existing_output_is_refused_unless_forced() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run.mcap");
    std::fs::write(&out, "precious").unwrap();
    let run = crackrig(&["simulate", "fixtures/tiny-gfc.toml", "-o", s(&out)]);
    let msg = run.failed_with(FAILURE, "simulate onto an existing file");
    assert!(msg.contains("exists") && msg.contains("--force"), "{msg}");
    assert_eq!(std::fs::read_to_string(&out).unwrap(), "precious");

    crackrig(&[
        "simulate",
        "fixtures/tiny-gfc.toml",
        "-o",
        s(&out),
        "--force",
    ])
    .succeeded("simulate --force");
    assert_complete(&out, "simulate --force");
    let (finals, others) = listing(dir.path());
    assert_eq!((finals.len(), others.len()), (1, 0), "{others:?}");

    // An output that is not a regular file (here a directory) is refused
    // even with --force: the rename that puts a recording in place would
    // otherwise fail late or replace something that is not a recording.
    let not_file = dir.path().join("dir.mcap");
    std::fs::create_dir(&not_file).unwrap();
    let run = crackrig(&[
        "simulate",
        "fixtures/tiny-gfc.toml",
        "-o",
        s(&not_file),
        "--force",
    ]);
    let msg = run.failed_with(FAILURE, "simulate --force onto a directory");
    assert!(msg.contains(s(&not_file)), "{msg}");
    assert!(not_file.is_dir());
    let (_, others) = listing(dir.path());
    assert!(
        others.iter().all(|o| !o.contains(".partial-")),
        "{others:?}"
    );
}
