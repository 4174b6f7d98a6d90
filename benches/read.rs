//! Reading a one-hour recording (scenarios/hour-runup.toml: 3600 s at
//! 10 kHz, about 240 MB): how long `Recording::open` plus the summary-only
//! `info` takes, how long until the first message comes out (what replay
//! waits for), the streaming throughput of `messages()`, and how far each
//! step raises the process's peak resident memory (VmHWM) above what it
//! was before reading, against the file's size. The recording is made once
//! and kept in target/bench-data/ (delete it to make it again).
//!
//!   cargo bench --bench read
//!
//! It prints; it asserts nothing about time (the machine is shared).

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use crackrig::record::{Recording, info_with};
use crackrig::scenario::Scenario;
use crackrig::simulate::{Options, simulate};

/// Runs of the quick steps, of which the median is shown.
const RUNS: usize = 5;

fn main() {
    let path = recording();
    let size = std::fs::metadata(&path).unwrap().len();
    let mb = |bytes: u64| bytes as f64 / 1e6;
    println!("{}: {:.1} MB", path.display(), mb(size));
    let hwm0 = vm_hwm_bytes();

    let info = median(|| {
        let t = Instant::now();
        let i = info_with(&path, false).unwrap();
        assert!(i.complete && i.messages > 0);
        t.elapsed()
    });
    let hwm_info = vm_hwm_bytes();
    println!(
        "open + info (summary only):  {:>9.3} ms   peak RSS +{:.1} MB ({:.4} of the file)",
        ms(info),
        mb(hwm_info - hwm0),
        (hwm_info - hwm0) as f64 / size as f64
    );

    let first = median(|| {
        let t = Instant::now();
        let rec = Recording::open(&path).unwrap();
        let _schemas = rec.schemas().unwrap();
        let m = rec.messages().next().unwrap().unwrap();
        assert_eq!(m.log_time_ns, rec.start_ns());
        t.elapsed()
    });
    let hwm_first = vm_hwm_bytes();
    println!(
        "open to the first message:   {:>9.3} ms   peak RSS +{:.1} MB ({:.4} of the file)",
        ms(first),
        mb(hwm_first - hwm0),
        (hwm_first - hwm0) as f64 / size as f64
    );

    let rec = Recording::open(&path).unwrap();
    let t = Instant::now();
    let (mut n, mut payload) = (0u64, 0u64);
    for m in rec.messages() {
        let m = m.unwrap();
        n += 1;
        payload += m.data.len() as u64;
    }
    let all = t.elapsed();
    assert_eq!(n, rec.message_count());
    let hwm_all = vm_hwm_bytes();
    println!(
        "messages(), every one:       {:>9.3} s    {:.0} MB/s of file, {:.0} MB/s of message data ({n} messages, {:.1} MB)   peak RSS +{:.1} MB ({:.4} of the file)",
        all.as_secs_f64(),
        mb(size) / all.as_secs_f64(),
        mb(payload) / all.as_secs_f64(),
        mb(payload),
        mb(hwm_all - hwm0),
        (hwm_all - hwm0) as f64 / size as f64
    );
}

/// The one-hour recording, made if it is missing.
fn recording() -> PathBuf {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/bench-data");
    let path = dir.join("hour-runup.mcap");
    if !path.exists() {
        std::fs::create_dir_all(&dir).unwrap();
        let s = Scenario::from_file(
            &Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/hour-runup.toml"),
            &[],
        )
        .unwrap();
        eprintln!("making {} once (about a minute)", path.display());
        // Written beside and renamed, so that an interrupted run leaves no
        // partial file to be taken for the recording.
        let tmp = dir.join("hour-runup.mcap.part");
        simulate(&s, &tmp, &Options::default()).unwrap();
        std::fs::rename(&tmp, &path).unwrap();
    }
    path
}

fn median(mut f: impl FnMut() -> Duration) -> Duration {
    let mut t: Vec<Duration> = (0..RUNS).map(|_| f()).collect();
    t.sort();
    t[RUNS / 2]
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

/// Peak resident memory of this process so far (VmHWM), in bytes.
fn vm_hwm_bytes() -> u64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap();
    let kb: u64 = status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        .expect("VmHWM in /proc/self/status");
    kb * 1024
}
