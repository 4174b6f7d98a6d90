//! The checks behind crackrig's fuzz targets, in one place so that the
//! libFuzzer targets (`fuzz_targets/*.rs`) and the normal test that replays
//! the committed corpus (`tests/io/fuzz_corpus.rs`, which includes this file by
//! path) run exactly the same code on an input.
//!
//! Each check feeds hostile bytes to a path the tools share and panics only
//! when the library breaks a promise: a panic or an overflow inside the
//! library, a huge allocation (libFuzzer's `-rss_limit_mb`), a hang
//! (`-timeout`), an error that does not say what is wrong and where, or an
//! accepted input that is not what the library says it is (a scenario that
//! does not survive its own round trip, an "intact prefix" that fails to
//! read, a JSON line that is not JSON). Errors themselves are fine: most
//! inputs are rejected, and rejecting them clearly is the point.

use std::cell::RefCell;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use crackrig::record::{FILE_DESCRIPTOR_SET, Recording, SCHEMA_PROBES};
use crackrig::replay::stdout::{CsvSink, NdjsonSink};
use crackrig::replay::{Channel, Sink};
use crackrig::scenario::{Scenario, parse_override};

/// What a check made of an input.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Outcome {
    /// The input was accepted (and everything accepted was checked).
    Accepted,
    /// The input was rejected with this error message.
    Rejected(String),
    /// The input is not for this check (a scenario that is not UTF-8).
    Skipped,
}

/// A valid scenario that `--set` lines are applied to.
const BASE_SCENARIO: &str = include_str!("../../fixtures/tiny-gfc.toml");

/// At most this many `--set` lines per input, so that one input stays cheap.
const MAX_OVERRIDES: usize = 16;

/// At most this many messages are decoded per recording: a fuzzed chunk can
/// legitimately hold millions of empty messages (a 256 MiB chunk of 31-byte
/// records), which would only slow the fuzzer down without reaching new code.
const MAX_MESSAGES: usize = 20_000;

/// Scenario files and `--set` overrides: the whole input as a scenario
/// file, then each of its lines as a `--set key=value` on a valid base
/// scenario. An accepted scenario must survive `to_toml`/`from_toml`
/// unchanged, and its truth (the rotor model at its crack) must be
/// computable without a panic.
pub fn scenario(data: &[u8]) -> Outcome {
    let Ok(text) = std::str::from_utf8(data) else {
        return Outcome::Skipped;
    };
    let whole = match Scenario::from_toml(text, "fuzz.toml", &[]) {
        Ok(s) => {
            check_scenario(&s);
            Outcome::Accepted
        }
        Err(e) => Outcome::Rejected(checked_error(&e.to_string(), &[])),
    };
    let mut overrides = Vec::new();
    for line in text.lines().take(MAX_OVERRIDES) {
        match parse_override(line) {
            Ok(o) => overrides.push(o),
            Err(e) => {
                checked_error(&e.to_string(), &["--set"]);
            }
        }
    }
    if !overrides.is_empty() {
        match Scenario::from_toml(BASE_SCENARIO, "tiny-gfc.toml", &overrides) {
            Ok(s) => check_scenario(&s),
            Err(e) => {
                checked_error(&e.to_string(), &[]);
            }
        }
    }
    whole
}

/// An accepted scenario: the round trip through its effective TOML, the
/// limits validation promises, and the model behind its truth.
fn check_scenario(s: &Scenario) {
    let text = s.to_toml();
    let mut back = Scenario::from_toml(&text, "round trip", &[]).unwrap_or_else(|e| {
        panic!("to_toml wrote a scenario that does not read back: {e}\n{text}")
    });
    assert_eq!(back.to_toml(), text, "to_toml is not a fixed point");
    back.text = s.text.clone();
    back.overrides = s.overrides.clone();
    assert_eq!(&back, s, "the round trip changed the scenario:\n{text}");
    let duration = s.duration_s();
    assert!(
        duration.is_finite() && duration > 0.0 && duration <= crackrig::scenario::MAX_DURATION_S,
        "validated duration {duration} s"
    );
    let profile = s.profile();
    assert!(
        s.daq.sample_rate >= crackrig::scenario::MIN_SAMPLES_PER_REV * profile.max_speed_hz(),
        "sample rate below 10 x the highest speed"
    );
    // The truth of a valid scenario may be an error (a rotor the model
    // cannot handle) but never a panic; the stability scan is what
    // `simulate` does first.
    if let Ok(t) = crackrig::simulate::truth(s) {
        assert!(t.depth_pct.is_finite() && t.location_mm.is_finite());
    }
    if let Ok(rotor) = crackrig::dynamics::Rotor::new(&s.rig, &s.crack) {
        let _ = crackrig::simulate::first_unstable_speed(&rotor, s);
    }
}

/// Every read path the tools share (`crackrig info`, `replay`, the sweep's
/// completeness check), on the input as an MCAP file.
pub fn mcap_read(data: &[u8]) -> Outcome {
    with_file(data, |path| {
        let full = Recording::open(path);
        let prefix = Recording::open_prefix(path);
        if let Err(e) = &full {
            checked_error(&e.to_string(), &["byte"]);
        }
        match (&full, &prefix) {
            (Ok(f), Ok(p)) => {
                assert!(
                    f.is_complete() && p.is_complete(),
                    "open gave an incomplete file"
                );
                assert_eq!(f.channels(), p.channels());
                assert_eq!(f.message_count(), p.message_count());
            }
            (Ok(_), Err(e)) => panic!("open accepts what open_prefix refuses: {e}"),
            _ => {}
        }
        if let Ok(f) = &full {
            read_everything(f);
        }
        let outcome = match &prefix {
            Ok(p) => {
                read_everything(p);
                Outcome::Accepted
            }
            Err(e) => Outcome::Rejected(checked_error(&e.to_string(), &["byte"])),
        };
        // `crackrig info` describes what open_prefix accepts.
        match crackrig::record::info(path) {
            Ok(i) => {
                assert!(prefix.is_ok(), "info accepts what open_prefix refuses");
                let all = crackrig::record::TextOptions {
                    scenario: true,
                    truth: true,
                };
                let text = i.text(&all);
                assert!(text.contains("Status:") && text.contains("Doctor:"));
            }
            Err(e) => {
                checked_error(&e.to_string(), &["byte"]);
            }
        }
        outcome
    })
}

/// The accessors of an opened recording. An incomplete file is read up to
/// its intact prefix, which must then read without an error and hold the
/// messages it was counted with.
fn read_everything(rec: &Recording) {
    let channels = rec.channels();
    let _ = (rec.start_ns(), rec.end_ns(), rec.library(), rec.profile());
    let d = rec.duration_s();
    assert!(d.is_finite() && d >= 0.0, "duration {d}");
    assert!(rec.start_ns() <= rec.end_ns());
    if let Err(e) = rec.metadata() {
        checked_error(&e.to_string(), &["byte"]);
    }
    if let Err(e) = rec.attachments() {
        checked_error(&e.to_string(), &["byte"]);
    }
    if let Err(e) = rec.schemas() {
        checked_error(&e.to_string(), &["byte"]);
    }
    let mut seen = 0usize;
    let mut failed = None;
    for m in rec.messages().take(MAX_MESSAGES) {
        match m {
            Ok(m) => {
                seen += 1;
                assert!(
                    channels.iter().any(|c| c.topic == m.topic),
                    "a message on {} which is not a channel",
                    m.topic
                );
                if let Err(e) = m.decode() {
                    checked_error(&e.to_string(), &["message"]);
                }
            }
            Err(e) => {
                failed = Some(checked_error(&e.to_string(), &["byte"]));
                break;
            }
        }
    }
    if !rec.is_complete() {
        assert_eq!(
            failed, None,
            "the intact prefix of an incomplete file fails to read"
        );
        if seen < MAX_MESSAGES {
            assert_eq!(
                seen as u64,
                rec.message_count(),
                "the intact prefix holds other messages than it was counted with"
            );
        }
    }
}

/// The stdout encoders of `crackrig replay` (NDJSON and CSV). An input that
/// starts with the MCAP magic is read as a recording and every message of
/// it is encoded with the schemas embedded in the file, as replay does.
/// Any other input is one message: its first byte picks a channel (one of
/// the five schemas of `FILE_DESCRIPTOR_SET`, or a JSON channel) and the
/// rest is the message. Every line the encoders produce must parse back.
pub fn replay_encode(data: &[u8]) -> Outcome {
    if data.starts_with(b"\x89MCAP") {
        return with_file(data, encode_recording);
    }
    let Some((&pick, body)) = data.split_first() else {
        return Outcome::Skipped;
    };
    let schemas = crackrig::record::CHANNELS;
    let channel = match usize::from(pick) % (schemas.len() + 1) {
        i if i < schemas.len() => Channel {
            id: 1,
            topic: schemas[i].0.to_string(),
            schema_name: schemas[i].1.to_string(),
            schema_encoding: "protobuf".into(),
            schema_data: FILE_DESCRIPTOR_SET.to_vec(),
            message_encoding: "protobuf".into(),
        },
        _ => Channel {
            id: 1,
            topic: "/json".into(),
            schema_name: String::new(),
            schema_encoding: String::new(),
            schema_data: Vec::new(),
            message_encoding: "json".into(),
        },
    };
    let message = crackrig::record::RecordMessage {
        topic: channel.topic.clone(),
        log_time_ns: u64::from(pick) << 40,
        publish_time_ns: 0,
        sequence: u32::from(pick),
        data: body.to_vec(),
        schema_name: channel.schema_name.clone(),
    };
    let channels = [channel];
    let mut ndjson = NdjsonSink::new(Vec::new(), &channels, false)
        .unwrap_or_else(|e| panic!("the bundled schema does not load: {e}"));
    let mut csv = CsvSink::new(Vec::new(), false);
    encode_one(&mut ndjson, &mut csv, &channels, 0, &message)
}

fn encode_recording(path: &Path) -> Outcome {
    let rec = match Recording::open_prefix(path) {
        Ok(r) => r,
        Err(e) => return Outcome::Rejected(checked_error(&e.to_string(), &["byte"])),
    };
    let schemas = match rec.schemas() {
        Ok(s) => s,
        Err(e) => return Outcome::Rejected(checked_error(&e.to_string(), &["byte"])),
    };
    // The channels as replay builds them (src/replay/mod.rs, `plan`).
    let channels: Vec<Channel> = rec
        .channels()
        .into_iter()
        .map(|info| {
            let schema = schemas.iter().find(|s| s.name == info.schema_name);
            Channel {
                id: info.id,
                topic: info.topic,
                schema_name: info.schema_name,
                schema_encoding: schema.map(|s| s.encoding.clone()).unwrap_or_default(),
                schema_data: schema.map(|s| s.data.clone()).unwrap_or_default(),
                message_encoding: info.message_encoding,
            }
        })
        .collect();
    // Replay refuses a channel it cannot decode before it starts; so do we,
    // one channel at a time, to reach the others. The outcome is the first
    // error met.
    let mut first_error = None;
    let decodable: Vec<Channel> = channels
        .into_iter()
        .filter(
            |c| match NdjsonSink::new(Vec::new(), std::slice::from_ref(c), false) {
                Ok(_) => true,
                Err(e) => {
                    let msg = checked_error(&e.to_string(), &["topic"]);
                    first_error.get_or_insert(msg);
                    false
                }
            },
        )
        .collect();
    let Ok(mut ndjson) = NdjsonSink::new(Vec::new(), &decodable, false) else {
        panic!("channels that load one by one do not load together");
    };
    let mut csv = CsvSink::new(Vec::new(), false);
    for m in rec.messages().take(MAX_MESSAGES) {
        let m = match m {
            Ok(m) => m,
            Err(e) => {
                let msg = checked_error(&e.to_string(), &["byte"]);
                first_error.get_or_insert(msg);
                break;
            }
        };
        if let Some(index) = decodable.iter().position(|c| c.topic == m.topic)
            && let Outcome::Rejected(msg) = encode_one(&mut ndjson, &mut csv, &decodable, index, &m)
        {
            first_error.get_or_insert(msg);
        }
    }
    first_error.map_or(Outcome::Accepted, Outcome::Rejected)
}

/// Encodes one message with both stdout sinks and checks what they wrote.
/// The outcome is the NDJSON encoder's error, else the CSV encoder's for a
/// probe channel (the only kind CSV takes), else acceptance.
fn encode_one(
    ndjson: &mut NdjsonSink<Vec<u8>>,
    csv: &mut CsvSink<Vec<u8>>,
    channels: &[Channel],
    index: usize,
    m: &crackrig::record::RecordMessage,
) -> Outcome {
    let channel = &channels[index];
    let mut line = Vec::new();
    let mut outcome = match ndjson.encode(index, channel, m, &mut line) {
        Ok(()) => {
            assert_eq!(
                line.last(),
                Some(&b'\n'),
                "an NDJSON line ends with a newline"
            );
            assert!(
                !line[..line.len() - 1].contains(&b'\n'),
                "one message is one line"
            );
            let v: serde_json::Value = serde_json::from_slice(&line).unwrap_or_else(|e| {
                panic!(
                    "NDJSON line is not JSON ({e}): {}",
                    String::from_utf8_lossy(&line)
                )
            });
            assert_eq!(v["topic"], channel.topic.as_str());
            assert_eq!(v["log_time_ns"], m.log_time_ns);
            Outcome::Accepted
        }
        Err(e) => Outcome::Rejected(checked_error(&e.to_string(), &[&channel.topic])),
    };
    let mut rows = Vec::new();
    match csv.encode(index, channel, m, &mut rows) {
        Ok(()) => {
            assert_eq!(
                channel.schema_name, SCHEMA_PROBES,
                "CSV of a non-probe channel"
            );
            let text = std::str::from_utf8(&rows).expect("CSV is UTF-8");
            for row in text.lines() {
                if row == crackrig::replay::stdout::CSV_HEADER {
                    continue;
                }
                let fields: Vec<&str> = row.split(',').collect();
                assert_eq!(fields.len(), 4, "CSV row {row:?}");
                for f in fields {
                    f.parse::<f64>()
                        .unwrap_or_else(|_| panic!("CSV field {f:?} of {row:?} is not a number"));
                }
            }
        }
        Err(e) => {
            let msg = checked_error(&e.to_string(), &[&channel.topic]);
            if outcome == Outcome::Accepted && channel.schema_name == SCHEMA_PROBES {
                outcome = Outcome::Rejected(msg);
            }
        }
    }
    outcome
}

/// Checks that an error message says what is wrong (it is not empty, and
/// not a bare library message) and where: it must mention one of `where_`
/// (a byte offset, the topic, the option) when given. Returns the message.
fn checked_error(message: &str, where_: &[&str]) -> String {
    assert!(!message.trim().is_empty(), "an empty error message");
    assert!(!message.contains("panicked"), "{message}");
    if !where_.is_empty() {
        assert!(
            where_.iter().any(|w| message.contains(w)),
            "the error {message:?} does not say where (none of {where_:?})"
        );
    }
    message.to_string()
}

thread_local! {
    /// One scratch file per thread (the corpus test runs checks in
    /// parallel threads; libFuzzer runs one per process).
    static SCRATCH: RefCell<Option<PathBuf>> = const { RefCell::new(None) };
}

/// Runs `f` on `data` written to a scratch file: the reader opens files by
/// path (it reads the whole file into memory first), so this is the real
/// entry point. The file lives in /dev/shm where there is one, so that the
/// write costs no disk I/O.
fn with_file(data: &[u8], f: impl FnOnce(&Path) -> Outcome) -> Outcome {
    let path = SCRATCH.with(|s| {
        s.borrow_mut()
            .get_or_insert_with(|| {
                static NEXT: std::sync::atomic::AtomicUsize =
                    std::sync::atomic::AtomicUsize::new(0);
                let n = NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                let dir = Path::new("/dev/shm");
                let dir = if dir.is_dir() {
                    dir.to_path_buf()
                } else {
                    std::env::temp_dir()
                };
                dir.join(format!("crackrig-fuzz-{}-{n}.mcap", std::process::id()))
            })
            .clone()
    });
    let mut file = std::fs::File::create(&path).expect("scratch file");
    file.write_all(data).expect("scratch write");
    drop(file);
    let outcome = f(&path);
    let _ = std::fs::remove_file(&path);
    outcome
}
