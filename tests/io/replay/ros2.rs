//! The habits of `ros2 bag play` that replay keeps: `-r`/`--rate`,
//! `-l`/`--loop`, `--topics` with several values after one flag as well as
//! commas, `-d`/`--delay` as the wait before the first message (the wait
//! between loops is `--loop-delay`), and `--playback-duration` as another
//! name for `--duration`.

use std::time::{Duration, Instant};

use super::{FIXTURE, lines, ok};
use crate::common::{CRACKRIG, USAGE, crackrig, with_closed_stdout};

fn topics_of(args: &[&str]) -> Vec<serde_json::Value> {
    let mut all = vec!["replay", FIXTURE, "--max-rate", "-q"];
    all.extend_from_slice(args);
    lines(&ok(&all))
}

#[test]
fn topics_take_several_values_commas_or_repeats_alike() {
    let spaced = topics_of(&["--topics", "/rig/keyphasor", "/rig/probes"]);
    let commas = topics_of(&["--topics", "/rig/keyphasor,/rig/probes"]);
    let repeated = topics_of(&["--topics", "/rig/keyphasor", "--topics", "/rig/probes"]);
    assert!(spaced.iter().any(|v| v["topic"] == "/rig/probes"));
    assert!(spaced.iter().any(|v| v["topic"] == "/rig/keyphasor"));
    assert!(spaced.iter().all(|v| v["topic"] != "/rig/revolution"));
    assert_eq!(spaced, commas);
    assert_eq!(spaced, repeated);
    let excluded = topics_of(&["--exclude-topics", "/rig/keyphasor", "/rig/probes"]);
    assert!(!excluded.is_empty());
    assert!(excluded.iter().all(|v| v["topic"] == "/rig/revolution"));
}

#[test]
fn short_flags_and_aliases_mean_what_ros2_means() {
    let max = topics_of(&[]);
    // -r paces (here 100x over the 2 s fixture) and sends the same messages.
    let paced = lines(&ok(&["replay", FIXTURE, "-r", "100", "-q"]));
    assert_eq!(paced, max);
    let d = lines(&ok(&[
        "replay",
        FIXTURE,
        "--max-rate",
        "-q",
        "--duration",
        "1",
    ]));
    let pd = lines(&ok(&[
        "replay",
        FIXTURE,
        "--max-rate",
        "-q",
        "--playback-duration",
        "1",
    ]));
    assert!(!d.is_empty() && d.len() < max.len());
    assert_eq!(d, pd);
    // -l loops until the consumer goes: into a closed pipe it ends at once,
    // quietly, as --loop does.
    let looped = with_closed_stdout(CRACKRIG, &["replay", FIXTURE, "--max-rate", "-l", "-q"]);
    assert_eq!(looped.code(), Some(0), "{}", looped.stderr);
    // The wait between loops has its own name, and needs a loop.
    let run = crackrig(&["replay", FIXTURE, "--loop-delay", "1"]);
    assert_eq!(run.code(), Some(USAGE), "{}", run.stderr);
    assert!(run.stderr.contains("--loop"), "{}", run.stderr);
}

#[test]
fn delay_waits_before_the_first_message() {
    // A lower bound only: the wait is asked for, the rest is the machine's.
    let t0 = Instant::now();
    let delayed = lines(&ok(&["replay", FIXTURE, "--max-rate", "-q", "-d", "0.5"]));
    assert!(
        t0.elapsed() >= Duration::from_millis(500),
        "{:?}",
        t0.elapsed()
    );
    assert_eq!(delayed, topics_of(&[]));
    let e = crackrig(&["replay", FIXTURE, "--delay", "5000"]);
    assert!(
        e.failed_with(1, "--delay 5000")
            .contains("--delay = 5000 is out of range: must be between 0 and 3600 s"),
        "{}",
        e.stderr
    );
}
