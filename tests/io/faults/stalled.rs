//! Replay into a consumer that stops reading: a stdout pipe never read, or
//! a WebSocket client that subscribes and then never reads; replay's
//! memory stays bounded.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use super::{BIN, FIXTURE, s};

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
