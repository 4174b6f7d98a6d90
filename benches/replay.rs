//! Replay's decoding throughput on the bundled GFC run-up (100 s at 10 kHz,
//! simulated once into target/bench-data/): protobuf to NDJSON lines as
//! `crackrig replay --max-rate` writes them, from messages already in
//! memory, in messages/s and MB/s of input and output; the reader's own
//! pass over the file beside it; and, when `MCAP_CLI` names the official
//! MCAP CLI's binary, whole-process wall times of `crackrig replay
//! --max-rate` against `mcap cat --format=ndjson` (both to /dev/null and
//! both into a pipe that is read), alternated run by run, as medians and
//! their ratio. Nothing is asserted: it prints.
//!
//! `cargo bench --bench replay`; `MCAP_CLI=/path/to/mcap cargo bench
//! --bench replay` for the comparison.

use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use crackrig::record::{RecordMessage, Recording};
use crackrig::replay::stdout::NdjsonSink;
use crackrig::replay::{Channel, Sink, is_truth};
use crackrig::scenario::Scenario;
use prost_reflect::{DescriptorPool, DynamicMessage, MessageDescriptor, SerializeOptions};

const SCENARIO: &str = "gfc-40pct-6mm-runup";
/// Passes of each measurement; the median is printed.
const PASSES: usize = 7;
/// Whole-process runs of each command.
const RUNS: usize = 5;

fn bench_file() -> PathBuf {
    let target = std::env::var_os("CARGO_TARGET_DIR").map_or_else(
        || Path::new(env!("CARGO_MANIFEST_DIR")).join("target"),
        PathBuf::from,
    );
    let dir = target.join("bench-data");
    let file = dir.join(format!("{SCENARIO}.mcap"));
    if !file.exists() {
        std::fs::create_dir_all(&dir).unwrap();
        let s = Scenario::from_file(Path::new(&format!("scenarios/{SCENARIO}.toml")), &[]).unwrap();
        crackrig::simulate::simulate(&s, &file, &crackrig::simulate::Options::default()).unwrap();
    }
    file
}

fn median(mut v: Vec<Duration>) -> Duration {
    v.sort();
    v[v.len() / 2]
}

/// The channels replay plays by default: all but ground truth.
fn channels(rec: &Recording) -> Vec<Channel> {
    let schemas = rec.schemas().unwrap();
    rec.channels()
        .into_iter()
        .filter(|c| !is_truth(&c.topic))
        .map(|c| {
            let s = schemas.iter().find(|s| s.name == c.schema_name).unwrap();
            Channel {
                id: c.id,
                topic: c.topic,
                schema_name: c.schema_name,
                schema_encoding: s.encoding.clone(),
                schema_data: s.data.clone(),
                message_encoding: c.message_encoding,
            }
        })
        .collect()
}

fn decode_and_format(rec: &Recording) {
    let channels = channels(rec);
    let messages: Vec<(usize, RecordMessage)> = rec
        .messages()
        .map(Result::unwrap)
        .filter_map(|m| {
            let i = channels.iter().position(|c| c.topic == m.topic)?;
            Some((i, m))
        })
        .collect();
    let in_bytes: usize = messages.iter().map(|(_, m)| m.data.len()).sum();
    let mut sink = NdjsonSink::new(std::io::sink(), &channels, false).unwrap();
    let mut line = Vec::new();
    let mut out_bytes = 0;
    let times: Vec<Duration> = (0..PASSES)
        .map(|_| {
            out_bytes = 0;
            let t = Instant::now();
            for (i, m) in &messages {
                line.clear();
                sink.encode(*i, &channels[*i], m, &mut line).unwrap();
                out_bytes += line.len();
                sink.send(&channels[*i], &line).unwrap();
            }
            t.elapsed()
        })
        .collect();
    let t = median(times).as_secs_f64();
    let reference = reference_decode(&channels, &messages);
    println!(
        "decode+format: {} messages ({:.2} MB protobuf -> {:.2} MB NDJSON) in {:.1} ms: {:.0} k messages/s, {:.0} MB/s in, {:.0} MB/s out (median of {PASSES})",
        messages.len(),
        in_bytes as f64 / 1e6,
        out_bytes as f64 / 1e6,
        t * 1e3,
        messages.len() as f64 / t / 1e3,
        in_bytes as f64 / t / 1e6,
        out_bytes as f64 / t / 1e6
    );
    println!(
        "  the same messages through prost-reflect's DynamicMessage (the fallback, and every message before the direct path): {:.1} ms, {:.1}x the time",
        reference * 1e3,
        reference / t
    );
}

/// Seconds (median) to decode and serialise the message bodies as
/// prost-reflect does, with replay's options.
fn reference_decode(channels: &[Channel], messages: &[(usize, RecordMessage)]) -> f64 {
    let descs: Vec<MessageDescriptor> = channels
        .iter()
        .map(|c| {
            DescriptorPool::decode(c.schema_data.as_slice())
                .unwrap()
                .get_message_by_name(&c.schema_name)
                .unwrap()
        })
        .collect();
    let options = SerializeOptions::new()
        .use_proto_field_name(true)
        .skip_default_fields(false)
        .stringify_64_bit_integers(false);
    let mut out = Vec::new();
    let times: Vec<Duration> = (0..PASSES)
        .map(|_| {
            let t = Instant::now();
            for (i, m) in messages {
                out.clear();
                let d = DynamicMessage::decode(descs[*i].clone(), m.data.as_slice()).unwrap();
                d.serialize_with_options(&mut serde_json::Serializer::new(&mut out), &options)
                    .unwrap();
            }
            t.elapsed()
        })
        .collect();
    median(times).as_secs_f64()
}

fn read_file(rec: &Recording) {
    let times: Vec<Duration> = (0..PASSES)
        .map(|_| {
            let t = Instant::now();
            let n = rec.messages().map(Result::unwrap).count();
            assert!(n > 0);
            t.elapsed()
        })
        .collect();
    println!(
        "reader: every message of the file once (Recording::messages) in {:.1} ms (median of {PASSES}); replay reads the file twice (its plan, then the pass)",
        median(times).as_secs_f64() * 1e3
    );
}

/// Wall time of one run, its stdout to /dev/null or into a pipe read here.
fn run(cmd: &mut Command, pipe: bool) -> Duration {
    cmd.stderr(Stdio::null());
    let t = Instant::now();
    if pipe {
        let mut child = cmd.stdout(Stdio::piped()).spawn().unwrap();
        let mut out = child.stdout.take().unwrap();
        let mut buf = vec![0; 1 << 16];
        while out.read(&mut buf).unwrap() > 0 {}
        assert!(child.wait().unwrap().success());
    } else {
        let null = std::fs::File::create("/dev/null").unwrap();
        assert!(cmd.stdout(null).status().unwrap().success());
    }
    t.elapsed()
}

fn whole_process(file: &Path, mcap: &str) {
    let ours = || {
        let mut c = Command::new(env!("CARGO_BIN_EXE_crackrig"));
        c.arg("replay").arg(file).args(["--max-rate", "--quiet"]);
        c
    };
    let theirs = |topics: bool| {
        let mut c = Command::new(mcap);
        c.arg("cat").arg(file).arg("--format=ndjson");
        if topics {
            c.args(["--topics", "/rig/probes,/rig/keyphasor,/rig/revolution"]);
        }
        c
    };
    for pipe in [false, true] {
        let (mut a, mut b, mut s) = (Vec::new(), Vec::new(), Vec::new());
        for _ in 0..RUNS {
            a.push(run(&mut ours(), pipe));
            b.push(run(&mut theirs(false), pipe));
            s.push(run(&mut theirs(true), pipe));
        }
        let (a, b, s) = (median(a), median(b), median(s));
        let to = if pipe { "a pipe" } else { "/dev/null" };
        println!(
            "whole process to {to}, medians of {RUNS} alternated: crackrig replay --max-rate {:.3} s; mcap cat --format=ndjson {:.3} s (ratio {:.2}), the same topics only {:.3} s (ratio {:.2})",
            a.as_secs_f64(),
            b.as_secs_f64(),
            a.as_secs_f64() / b.as_secs_f64(),
            s.as_secs_f64(),
            a.as_secs_f64() / s.as_secs_f64()
        );
    }
}

fn main() {
    // `cargo bench` passes `--bench`; a filter is not used.
    let file = bench_file();
    let rec = Recording::open(&file).unwrap();
    println!(
        "{}: {} bytes",
        file.display(),
        std::fs::metadata(&file).unwrap().len()
    );
    decode_and_format(&rec);
    read_file(&rec);
    match std::env::var("MCAP_CLI") {
        Ok(mcap) => whole_process(&file, &mcap),
        Err(_) => println!("MCAP_CLI not set: no comparison with the official mcap binary"),
    }
    let _ = std::io::stdout().flush();
}
