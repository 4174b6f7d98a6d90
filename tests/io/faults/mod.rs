//! Fault injection against the built `crackrig` binary: runs killed with
//! SIGKILL at random moments, recordings cut short at every record boundary
//! and at random offsets, bytes flipped inside chunks, files that are empty
//! or not MCAP at all, an output directory that cannot be written, a full
//! disk, and an output that already exists. Each case checks what the tool
//! promises (docs/robustness.md): a non-zero exit with a message that says
//! what is wrong and where, never a panic (exit 101, "panicked at") and
//! never a hang (every run has a deadline), and never a file under its
//! final name that is not a complete recording.
//!
//! Randomness comes from a fixed seed, so a failure reproduces. Cases that
//! need privileges the machine may not give (a second user, a mount
//! namespace) say why they are skipped instead of passing silently.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use common::{CRACKRIG as BIN, DAMAGED, DEADLINE, FAILURE, Run, crackrig, finish, spawn};
use crackrig::record::Recording;

const FIXTURE: &str = "fixtures/tiny-gfc.mcap";

/// SplitMix64: a fixed-seed generator for kill times and offsets, so that
/// the cases are the same on every run.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `lo..hi`.
    fn range(&mut self, lo: u64, hi: u64) -> u64 {
        lo + self.next() % (hi - lo)
    }
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// The top-level records of an MCAP file as (offset, opcode, end), walked
/// by the framing: 8 bytes of magic, then opcode u8 and length u64 LE before
/// each record body.
fn records(data: &[u8]) -> Vec<(usize, u8, usize)> {
    let mut out = Vec::new();
    let mut pos = 8;
    while pos + 9 <= data.len() {
        let len = u64::from_le_bytes(data[pos + 1..pos + 9].try_into().unwrap()) as usize;
        let end = pos + 9 + len;
        if end > data.len() {
            break;
        }
        out.push((pos, data[pos], end));
        pos = end;
    }
    out
}

const OP_CHUNK: u8 = 0x06;

/// A 15 s recording at 10 kHz (three chunks), simulated once per test run.
fn three_chunks() -> &'static Path {
    static PATH: OnceLock<PathBuf> = OnceLock::new();
    PATH.get_or_init(|| {
        let path = Path::new(env!("CARGO_TARGET_TMPDIR")).join("faults-15s.mcap");
        crackrig(&[
            "simulate",
            "fixtures/tiny-gfc.toml",
            "-o",
            s(&path),
            "--set",
            "speed.duration_s=15",
            "--set",
            "daq.sample_rate_hz=10000",
            "--force",
        ])
        .succeeded("simulating the 15 s recording");
        path
    })
}

/// Messages that replay sends by default (truth is withheld) from what the
/// library reads of a file's intact prefix.
fn replayable_in_prefix(path: &Path) -> usize {
    let rec = Recording::open_prefix(path).unwrap();
    rec.messages()
        .map(Result::unwrap)
        .filter(|m| !m.topic.starts_with("/truth/"))
        .count()
}

/// Checks `crackrig info` and `crackrig replay` on a recording cut to
/// `cut` bytes.
fn check_truncated(original: &[u8], cut: usize, dir: &Path) {
    let path = dir.join(format!("cut-{cut}.mcap"));
    std::fs::write(&path, &original[..cut]).unwrap();
    let where_ = format!("truncated at byte {cut}");

    // info describes an incomplete file from its intact prefix (marked
    // INCOMPLETE with the offset) but exits 3 (damaged or incomplete data)
    // saying so, and refuses one that is not MCAP yet (shorter than the
    // magic), also with 3: it is a recording cut short.
    let info = crackrig(&["info", s(&path)]);
    if cut < 8 {
        assert!(
            info.failed_with(DAMAGED, "info").contains(&where_),
            "{}",
            info.stderr
        );
    } else {
        let msg = info.failed_with(DAMAGED, &format!("info on a file cut at {cut}"));
        assert!(
            msg.contains(&where_) && msg.contains("intact prefix"),
            "cut at {cut}: {msg}"
        );
        let text = info.stdout_text();
        assert!(
            text.contains("Status:            INCOMPLETE: ") && text.contains(&where_),
            "cut at {cut}: {text}"
        );
    }

    // replay refuses it, saying where and what to do.
    let refused = crackrig(&["replay", s(&path), "--max-rate", "-q"]);
    let msg = refused.failed_with(DAMAGED, &format!("replay of a file cut at {cut}"));
    assert!(msg.contains(&where_), "cut at {cut}: {msg}");
    if cut >= 8 {
        assert!(msg.contains("--allow-incomplete"), "cut at {cut}: {msg}");
    }
    assert!(
        refused.stdout.is_empty(),
        "nothing is sent before the refusal"
    );

    // With --allow-incomplete it plays exactly the intact prefix and says so.
    if cut < 8 {
        return;
    }
    let played = crackrig(&["replay", s(&path), "--max-rate", "--allow-incomplete"]);
    let expected = replayable_in_prefix(&path);
    if expected == 0 {
        let msg = played.failed_with(
            FAILURE,
            &format!("replay --allow-incomplete of an empty prefix ({cut})"),
        );
        assert!(msg.contains("nothing to replay"), "cut at {cut}: {msg}");
        return;
    }
    played.succeeded(&format!("replay --allow-incomplete, cut at {cut}"));
    assert!(
        played.stderr.contains(&where_)
            && played.stderr.contains("replaying its intact prefix")
            && played.stderr.contains("(--allow-incomplete)"),
        "cut at {cut}: {}",
        played.stderr
    );
    let text = played.stdout_text();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), expected, "cut at {cut}: messages played");
    for l in lines {
        serde_json::from_str::<serde_json::Value>(l).unwrap();
    }
}

#[test]
fn truncated_files_are_refused_or_played_as_their_intact_prefix() {
    let dir = tempfile::tempdir().unwrap();
    let mut rng = Rng(0x5eed_0001);
    // The small fixture at every record boundary and ~20 random offsets;
    // the three-chunk recording (whose prefixes hold whole chunks) at the
    // ends and middles of its chunks and a few random offsets.
    for (source, every_boundary, random) in
        [(Path::new(FIXTURE), true, 20), (three_chunks(), false, 5)]
    {
        let data = std::fs::read(source).unwrap();
        let recs = records(&data);
        assert!(
            recs.last().is_some_and(|r| r.2 + 8 == data.len()),
            "{}: the framing walk reaches the footer",
            source.display()
        );
        // Record boundaries (the end of the magic is the first), the
        // middle of every chunk, the last byte before the closing magic.
        let mut cuts: Vec<usize> = recs
            .iter()
            .filter(|r| every_boundary || r.1 == OP_CHUNK)
            .flat_map(|r| [r.0, r.2])
            .collect();
        cuts.extend(
            recs.iter()
                .filter(|r| r.1 == OP_CHUNK)
                .map(|r| (r.0 + r.2) / 2),
        );
        cuts.push(data.len() - 8);
        cuts.push(data.len() - 1);
        cuts.extend((0..random).map(|_| rng.range(1, data.len() as u64) as usize));
        cuts.push(3);
        cuts.sort_unstable();
        cuts.dedup();
        for cut in cuts {
            check_truncated(&data, cut, dir.path());
        }
    }
}

/// Messages that replay sends by default (truth withheld) from the chunks
/// that start before byte `at`, read by the library chunk by chunk.
fn replayable_before(path: &Path, at: usize) -> usize {
    let rec = Recording::open(path).unwrap();
    let mut n = 0;
    for span in rec.chunk_spans().unwrap() {
        if span.offset as usize >= at {
            break;
        }
        n += rec
            .chunk_messages(&span)
            .unwrap()
            .map(Result::unwrap)
            .filter(|m| !m.topic.starts_with("/truth/"))
            .count();
    }
    n
}

#[test]
fn flipped_bytes_inside_chunks_are_errors_that_name_the_chunk() {
    let dir = tempfile::tempdir().unwrap();
    let mut rng = Rng(0x5eed_0002);
    let mut tried = 0;
    for source in [Path::new(FIXTURE), three_chunks()] {
        let data = std::fs::read(source).unwrap();
        let chunks: Vec<_> = records(&data)
            .into_iter()
            .filter(|r| r.1 == OP_CHUNK)
            .collect();
        assert!(!chunks.is_empty());
        let intact = crackrig(&["replay", s(source), "--max-rate", "-q"])
            .succeeded("replay of the intact file");
        for &(at, _, end) in &chunks {
            let before = replayable_before(source, at);
            // The chunk body after its two timestamps (which are only an
            // index: nothing checks them): the uncompressed size and CRC,
            // the compression name, the records' length and the zstd data.
            let first = at + 9 + 16;
            let mut offsets: Vec<usize> = (first..first + 20).collect();
            offsets.extend((0..4).map(|_| rng.range(first as u64 + 20, end as u64) as usize));
            for off in offsets {
                let mut bad = data.clone();
                bad[off] ^= 1 << (rng.next() % 8);
                let path = dir.path().join("flipped.mcap");
                std::fs::write(&path, &bad).unwrap();
                let where_ = format!("at byte {at}");
                // info reads chunks only with --check; replay --check reads
                // them all before it sends anything.
                for args in [
                    vec!["info", "--check"],
                    vec!["replay", "--max-rate", "-q", "--check"],
                    vec!["replay", "--max-rate", "-q"],
                ] {
                    let mut a = args.clone();
                    a.insert(1, s(&path));
                    let run = crackrig(&a);
                    let what = format!(
                        "{} with byte {off} of the chunk at {at} flipped",
                        args.join(" ")
                    );
                    let msg = run.failed_with(DAMAGED, &what);
                    assert!(
                        msg.contains("chunk") && msg.contains(&where_),
                        "{what}: {msg}"
                    );
                    if args[0] == "info" {
                        continue;
                    }
                    let sent = run.stdout_text();
                    if args.contains(&"--check") {
                        assert!(sent.is_empty(), "{what}: replay --check sent data");
                        continue;
                    }
                    // Without --check the replay plays on until the damaged
                    // chunk: what it sent is the start of the intact replay,
                    // and nothing of the damaged chunk or after it.
                    assert!(intact.starts_with(&sent), "{what}: not the intact start");
                    let lines = sent.lines().count();
                    assert!(
                        lines <= before,
                        "{what}: {lines} messages sent, {before} are before the chunk"
                    );
                }
                tried += 1;
            }
        }
    }
    assert!(tried >= 4 * 24);
}

#[test]
fn random_damage_anywhere_never_panics_or_hangs() {
    let dir = tempfile::tempdir().unwrap();
    let mut rng = Rng(0x5eed_0003);
    let data = std::fs::read(FIXTURE).unwrap();
    for i in 0..30 {
        let mut bad = data.clone();
        // One to four flipped bytes anywhere: metadata values carry no CRC,
        // so some damage is undetectable and the run may succeed; what is
        // checked is that it ends, cleanly, and that an error says where.
        for _ in 0..rng.range(1, 5) {
            let off = rng.range(0, bad.len() as u64) as usize;
            bad[off] ^= 1 << (rng.next() % 8);
        }
        let path = dir.path().join(format!("damaged-{i}.mcap"));
        std::fs::write(&path, &bad).unwrap();
        for run in [
            crackrig(&["info", s(&path)]),
            crackrig(&["replay", s(&path), "--max-rate", "-q"]),
        ] {
            run.no_panic(&format!("damaged file {i}"));
            match run.code() {
                Some(0) => {}
                // A flipped magic makes it no recording at all (1); any
                // other detected damage is 3.
                Some(FAILURE | DAMAGED) => assert!(
                    run.stderr.contains("byte") || run.stderr.contains("message"),
                    "damaged file {i}: {}",
                    run.stderr
                ),
                other => panic!("damaged file {i}: exit {other:?}: {}", run.stderr),
            }
        }
    }
}

#[test]
fn empty_and_non_mcap_files_are_refused_by_both_tools() {
    let dir = tempfile::tempdir().unwrap();
    let png = std::fs::read("docs/figures/readme-campbell.png").unwrap();
    let cases: [(&str, &[u8], &str); 4] = [
        ("empty.mcap", b"", "empty file (0 bytes)"),
        ("figure.mcap", &png, "not an MCAP file: bad magic at byte 0"),
        (
            "scenario.mcap",
            include_bytes!("../fixtures/tiny-gfc.toml"),
            "not an MCAP file: bad magic at byte 0",
        ),
        ("magic-only.mcap", b"\x89MCAP0\r\n", "truncated at byte 8"),
    ];
    for (name, bytes, needle) in cases {
        let path = dir.path().join(name);
        std::fs::write(&path, bytes).unwrap();
        let info = crackrig(&["info", s(&path)]);
        let replay = crackrig(&["replay", s(&path), "--max-rate", "-q"]);
        for (tool, run) in [("info", &info), ("replay", &replay)] {
            if tool == "info" && name == "magic-only.mcap" {
                // The magic alone is a recording with nothing in it yet:
                // described, and refused as incomplete.
                let msg = run.failed_with(DAMAGED, name);
                assert!(msg.contains(needle), "{msg}");
                assert!(run.stdout_text().contains(needle), "{}", run.stdout_text());
                continue;
            }
            // Bytes that are not MCAP are bad input (1); the magic alone is
            // a recording cut short (3).
            let status = if name == "magic-only.mcap" {
                DAMAGED
            } else {
                FAILURE
            };
            let msg = run.failed_with(status, &format!("{tool} {name}"));
            assert!(msg.contains(needle), "{tool} {name}: {msg}");
            assert!(
                msg.contains(s(&path)),
                "{tool} {name} names the file: {msg}"
            );
        }
    }
}

// ---------------------------------------------------------------------------
// Killed runs.

/// Lists a directory: recordings under their final names, and the rest.
fn listing(dir: &Path) -> (Vec<PathBuf>, Vec<String>) {
    let mut finals = Vec::new();
    let mut others = Vec::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        let name = p.file_name().unwrap().to_string_lossy().into_owned();
        if name.starts_with('.') && name.contains(".partial-") {
            others.push(name);
        } else if name.ends_with(".mcap") {
            finals.push(p);
        } else {
            others.push(name);
        }
    }
    finals.sort();
    others.sort();
    (finals, others)
}

fn assert_complete(path: &Path, what: &str) {
    match Recording::open(path) {
        Ok(r) => assert!(
            r.is_complete(),
            "{what}: {} is not complete",
            path.display()
        ),
        Err(e) => panic!(
            "{what}: {} under its final name is not a recording: {e}",
            path.display()
        ),
    }
}

/// Starts `args`, kills it with SIGKILL after `after`, and waits for it.
fn kill_after(args: &[&str], after: Duration) -> bool {
    let mut child = Command::new(BIN)
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while start.elapsed() < after {
        if child.try_wait().unwrap().is_some() {
            return false;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    // Child::kill sends SIGKILL on Unix: no handler, no cleanup.
    let _ = child.kill();
    let status = child.wait().unwrap();
    !status.success()
}

/// A scenario whose run takes about half a second: the fixture's GFC held
/// for 60 s at 10 kHz (600 k samples).
const SLOW: [&str; 5] = [
    "fixtures/tiny-gfc.toml",
    "--set",
    "speed.duration_s=60",
    "--set",
    "daq.sample_rate_hz=10000",
];

#[test]
fn simulate_killed_at_random_moments_never_leaves_a_partial_recording() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run.mcap");
    // How long a whole run takes here, to spread the kills over it.
    let t0 = Instant::now();
    let mut args = vec!["simulate"];
    args.extend(SLOW);
    args.extend(["-o", s(&out)]);
    crackrig(&args).succeeded("the whole run");
    let whole = t0.elapsed();
    assert_complete(&out, "the whole run");
    std::fs::remove_file(&out).unwrap();

    let mut rng = Rng(0x5eed_0004);
    let mut killed = 0;
    for i in 0..6 {
        let after = whole.mul_f64(rng.range(5, 95) as f64 / 100.0);
        let mut a = args.clone();
        a.push("--force");
        if kill_after(&a, after) {
            killed += 1;
        }
        let (finals, others) = listing(dir.path());
        for f in &finals {
            assert_complete(f, &format!("kill {i} after {after:?}"));
        }
        // A killed run cannot remove its temporary file; the next run
        // removes those of processes that are gone (docs/robustness.md).
        assert!(
            others.iter().all(|n| n.starts_with(".run.mcap.partial-")),
            "kill {i}: unexpected files {others:?}"
        );
        assert!(
            others.len() <= 1,
            "kill {i}: stale partial files pile up: {others:?}"
        );
    }
    assert!(
        killed >= 3,
        "only {killed} of 6 runs were killed before they ended"
    );
    // A rerun completes and leaves nothing else behind.
    let mut a = args.clone();
    a.push("--force");
    crackrig(&a).succeeded("the rerun");
    let (finals, others) = listing(dir.path());
    assert_eq!(finals, std::slice::from_ref(&out));
    assert_complete(&out, "the rerun");
    assert!(others.is_empty(), "left behind: {others:?}");
}

/// The manifest's rows as (case_id, file).
fn manifest_rows(dir: &Path) -> Vec<(String, String)> {
    let mut r = csv::Reader::from_path(dir.join("manifest.csv")).unwrap();
    let headers = r.headers().unwrap().clone();
    let col = |name: &str| headers.iter().position(|h| h == name).unwrap();
    let (id, file) = (col("case_id"), col("file"));
    r.records()
        .map(|rec| {
            let rec = rec.unwrap();
            (rec[id].to_string(), rec[file].to_string())
        })
        .collect()
}

#[test]
fn sweep_killed_at_random_moments_resumes_to_a_consistent_dataset() {
    let dir = tempfile::tempdir().unwrap();
    let base = std::fs::canonicalize("fixtures/tiny-gfc.toml").unwrap();
    let sweep = dir.path().join("slow-sweep.toml");
    // Six cases of ~0.3 s each on two workers.
    std::fs::write(
        &sweep,
        format!(
            "[sweep]\nbase = {:?}\nname = \"slow\"\nreplicates = 2\n\n[sweep.factors]\n\
             \"crack.depth_pct\" = [20.0, 30.0, 40.0]\n\"speed.duration_s\" = [30.0]\n\
             \"daq.sample_rate_hz\" = [10000.0]\n",
            base.to_str().unwrap()
        ),
    )
    .unwrap();
    let data = dir.path().join("dataset");
    let args = ["sweep", s(&sweep), "-o", s(&data), "--jobs", "2"];
    let t0 = Instant::now();
    let first = crackrig(&args);
    first.succeeded("the whole sweep");
    let whole = t0.elapsed();
    std::fs::remove_dir_all(&data).unwrap();

    let mut rng = Rng(0x5eed_0005);
    for i in 0..6 {
        // Each kill lands somewhere in what is left of the sweep: the
        // cases already complete are skipped, so later runs are shorter.
        let after = whole.mul_f64(rng.range(5, 60) as f64 / 100.0);
        kill_after(&args, after);
        if !data.exists() {
            continue;
        }
        let (finals, others) = listing(&data);
        for f in &finals {
            assert_complete(f, &format!("sweep kill {i} after {after:?}"));
        }
        // Besides recordings: the manifest and the dataset's description
        // (written whole, at the end), and partial files of case recordings.
        for o in &others {
            assert!(
                !o.ends_with(".mcap") || (o.starts_with(".c") && o.contains(".partial-")),
                "sweep kill {i}: unexpected {o}"
            );
        }
        // At most one stale partial per worker: a rerun removes those of
        // processes that are gone before it writes its own.
        let partials = others.iter().filter(|o| o.contains(".partial-")).count();
        assert!(
            partials <= 2,
            "sweep kill {i}: partial files pile up: {others:?}"
        );
    }
    let rerun = crackrig(&args);
    rerun.succeeded("the resumed sweep");
    let rows = manifest_rows(&data);
    assert_eq!(rows.len(), 6, "every case is listed");
    let mut ids: Vec<&str> = rows.iter().map(|r| r.0.as_str()).collect();
    ids.sort_unstable();
    ids.dedup();
    assert_eq!(ids.len(), 6, "no case is listed twice");
    let (finals, others) = listing(&data);
    let mut listed: Vec<PathBuf> = rows.iter().map(|r| data.join(&r.1)).collect();
    listed.sort();
    assert_eq!(finals, listed, "the files on disk are the files listed");
    for f in &finals {
        assert_complete(f, "the resumed sweep");
    }
    assert!(
        others.iter().any(|o| o == "manifest.csv")
            && others.iter().all(|o| !o.contains(".partial-")),
        "no partial file is left: {others:?}"
    );
}

// ---------------------------------------------------------------------------
// Output that cannot be written.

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

// ---------------------------------------------------------------------------
// Replay into a consumer that stops reading.

/// A consumer of replay that takes what it is sent at first and then stops
/// reading for good.
#[derive(Clone, Copy, Debug)]
enum Stalled {
    /// A stdout pipe that is never read.
    Pipe,
    /// A Foxglove WebSocket client that subscribes to every channel and
    /// then never reads.
    Ws,
}

/// Resident memory (VmRSS) and its peak (VmHWM) of a process, in kB.
fn memory_kb(pid: u32) -> Option<(u64, u64)> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let field = |name: &str| -> Option<u64> {
        status
            .lines()
            .find(|l| l.starts_with(name))?
            .split_whitespace()
            .nth(1)?
            .parse()
            .ok()
    };
    Some((field("VmRSS:")?, field("VmHWM:")?))
}

/// What replay's memory did over a run with a stalled consumer.
#[derive(Debug)]
struct MemoryTrace {
    /// (seconds since start, VmRSS kB), every half second.
    samples: Vec<(f64, u64)>,
    /// VmHWM at the end, kB.
    peak_kb: u64,
}

impl MemoryTrace {
    /// VmRSS at or after `t` seconds.
    fn rss_at(&self, t: f64) -> u64 {
        self.samples
            .iter()
            .find(|(at, _)| *at >= t)
            .or(self.samples.last())
            .map_or(0, |s| s.1)
    }
}

/// Replays `file` (looping, with `pace` as the rate options) into a
/// stalled consumer for `seconds`, sampling replay's memory, then kills it.
fn replay_into_stalled(file: &Path, pace: &[&str], sink: Stalled, seconds: f64) -> MemoryTrace {
    use tungstenite::client::IntoClientRequest as _;
    let mut cmd = Command::new(BIN);
    cmd.args(["replay", s(file), "--loop"]).args(pace);
    let mut child;
    // Kept open and never read: the stall itself.
    let _held_pipe;
    let _held_ws;
    match sink {
        Stalled::Pipe => {
            child = cmd
                .args(["-q"])
                .stdin(Stdio::null())
                .stdout(Stdio::piped())
                .stderr(Stdio::null())
                .spawn()
                .unwrap();
            _held_pipe = child.stdout.take();
            _held_ws = None;
        }
        Stalled::Ws => {
            child = cmd
                .args(["--to", "ws://127.0.0.1:0", "--wait-for-subscriber"])
                .stdin(Stdio::null())
                .stdout(Stdio::null())
                .stderr(Stdio::piped())
                .spawn()
                .unwrap();
            let mut stderr = std::io::BufReader::new(child.stderr.take().unwrap());
            let mut first = String::new();
            std::io::BufRead::read_line(&mut stderr, &mut first).unwrap();
            let url = first
                .split_whitespace()
                .find(|w| w.starts_with("ws://"))
                .unwrap_or_else(|| panic!("no URL in {first:?}"))
                .to_string();
            // Drain the notes so that stderr never blocks replay.
            std::thread::spawn(move || std::io::copy(&mut stderr, &mut std::io::sink()));
            let mut req = url.as_str().into_client_request().unwrap();
            req.headers_mut()
                .insert("Sec-WebSocket-Protocol", "foxglove.sdk.v1".parse().unwrap());
            let (mut ws, _) = tungstenite::connect(req).unwrap();
            let mut ids = Vec::new();
            while ids.is_empty() {
                if let tungstenite::Message::Text(t) = ws.read().unwrap() {
                    let v: serde_json::Value = serde_json::from_str(t.as_str()).unwrap();
                    if v["op"] == "advertise" {
                        ids = v["channels"]
                            .as_array()
                            .unwrap()
                            .iter()
                            .map(|c| c["id"].as_u64().unwrap())
                            .collect();
                    }
                }
            }
            let subs: Vec<_> = ids
                .iter()
                .enumerate()
                .map(|(i, id)| serde_json::json!({"id": i, "channelId": id}))
                .collect();
            ws.send(tungstenite::Message::text(
                serde_json::json!({"op": "subscribe", "subscriptions": subs}).to_string(),
            ))
            .unwrap();
            _held_pipe = None;
            _held_ws = Some(ws);
        }
    }
    let pid = child.id();
    let start = Instant::now();
    let mut samples = Vec::new();
    let mut peak_kb = 0;
    while start.elapsed().as_secs_f64() < seconds {
        std::thread::sleep(Duration::from_millis(500));
        assert!(
            child.try_wait().unwrap().is_none(),
            "replay ended early with a stalled {sink:?}"
        );
        if let Some((rss, hwm)) = memory_kb(pid) {
            samples.push((start.elapsed().as_secs_f64(), rss));
            peak_kb = hwm;
        }
    }
    let _ = child.kill();
    let _ = child.wait();
    MemoryTrace { samples, peak_kb }
}

#[test]
fn replay_memory_stays_bounded_with_a_stalled_consumer() {
    // Four seconds of looping at full speed: a stalled WebSocket client
    // makes replay drop frames as fast as it can read the file; a stalled
    // pipe blocks it in write(). A leak of even 100 bytes per message
    // would grow by far more than the bound below over the millions of
    // messages this reads.
    let runs: Vec<_> = [Stalled::Ws, Stalled::Pipe]
        .into_iter()
        .map(|sink| {
            std::thread::spawn(move || {
                (
                    sink,
                    replay_into_stalled(Path::new(FIXTURE), &["--max-rate"], sink, 4.0),
                )
            })
        })
        .collect();
    for run in runs {
        let (sink, trace) = run.join().unwrap();
        let (early, late) = (trace.rss_at(1.0), trace.rss_at(4.0));
        println!(
            "stalled {sink:?}: VmRSS {early} kB after 1 s, {late} kB after 4 s, peak {} kB",
            trace.peak_kb
        );
        // 16 MB: the WebSocket queue of 1024 frames of the fixture's 6 kB
        // probe blocks is 6 MB once full, plus the allocator's slack; a
        // stalled pipe holds at most the reader's 256 messages.
        assert!(
            late.saturating_sub(early) < 16 * 1024,
            "stalled {sink:?}: VmRSS grew from {early} kB to {late} kB: {trace:?}"
        );
    }
}

/// The long measurement of docs/robustness.md: a 10-minute replay at
/// `--rate 10` (100 minutes of data) into each kind of stalled consumer,
/// printing replay's memory once a minute. Not part of the normal run:
/// `REPLAY_SOAK_FILE=run.mcap REPLAY_SOAK_S=600 cargo test --release --test
/// faults soak -- --ignored --nocapture`.
#[test]
#[ignore]
fn soak_replay_memory_with_a_stalled_consumer() {
    let file = std::env::var("REPLAY_SOAK_FILE").unwrap_or_else(|_| FIXTURE.into());
    let seconds: f64 = std::env::var("REPLAY_SOAK_S")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(600.0);
    let sinks: Vec<Stalled> = match std::env::var("REPLAY_SOAK_SINK").as_deref() {
        Ok("ws") => vec![Stalled::Ws],
        Ok("pipe") => vec![Stalled::Pipe],
        _ => vec![Stalled::Ws, Stalled::Pipe],
    };
    for sink in sinks {
        let trace = replay_into_stalled(Path::new(&file), &["--rate", "10"], sink, seconds);
        for minute in 0..=(seconds / 60.0) as usize {
            println!(
                "stalled {sink:?}: {minute:>2} min: VmRSS {} kB",
                trace.rss_at(minute as f64 * 60.0)
            );
        }
        println!(
            "stalled {sink:?}: peak (VmHWM) {} kB over {seconds} s",
            trace.peak_kb
        );
        let (early, late) = (trace.rss_at(60.0), trace.rss_at(seconds));
        assert!(late.saturating_sub(early) < 16 * 1024, "{trace:?}");
    }
}

#[test]
fn a_schema_the_descriptor_library_chokes_on_is_a_clear_error() {
    // A FileDescriptorSet whose file declares a syntax other than proto2
    // or proto3 made prost-reflect panic inside replay (found by fuzzing
    // replay_encode); replay must refuse it before sending anything.
    use prost::Message as _;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("odd-schema.mcap");
    let mut set =
        prost_types::FileDescriptorSet::decode(crackrig::record::FILE_DESCRIPTOR_SET).unwrap();
    for f in &mut set.file {
        f.syntax = Some("proto5".into());
    }
    let file = std::io::BufWriter::new(std::fs::File::create(&path).unwrap());
    let mut w = mcap::WriteOptions::new().create(file).unwrap();
    let schema = w
        .add_schema(
            crackrig::record::SCHEMA_KEYPHASOR,
            "protobuf",
            &set.encode_to_vec(),
        )
        .unwrap();
    let ch = w
        .add_channel(schema, "/rig/keyphasor", "protobuf", &Default::default())
        .unwrap();
    let pulse = crackrig::record::KeyphasorPulse {
        timestamp: Some(crackrig::record::proto::timestamp_from_ns(5)),
        revolution: 1,
        time_s: 5e-9,
    };
    let header = mcap::records::MessageHeader {
        channel_id: ch,
        sequence: 0,
        log_time: 5,
        publish_time: 5,
    };
    w.write_to_known_channel(&header, &pulse.encode_to_vec())
        .unwrap();
    w.finish().unwrap();
    drop(w);
    let run = crackrig(&["replay", s(&path), "--max-rate", "-q"]);
    let msg = run.failed_with(FAILURE, "replay of a recording with a proto5 schema");
    assert!(
        msg.contains("topic /rig/keyphasor") && msg.contains("declares syntax \"proto5\""),
        "{msg}"
    );
    assert!(run.stdout.is_empty());
}
