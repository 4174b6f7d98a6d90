//! Recordings damaged on disk: cut short at every record boundary and at
//! random offsets, bytes flipped inside chunks or anywhere, files that are
//! empty or not MCAP, and a schema the descriptor library chokes on. Each
//! is refused with a message that says where, or played as its intact
//! prefix; never a panic, never a hang.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use crackrig::record::Recording;
use rand::RngExt;

use super::{FIXTURE, rng, s};
use crate::common::framing;
use crate::common::{DAMAGED, FAILURE, crackrig};
use mcap::records::op;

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
    let mut rng = rng(0x5eed_0001);
    // The small fixture at every record boundary and ~20 random offsets;
    // the three-chunk recording (whose prefixes hold whole chunks) at the
    // ends and middles of its chunks and a few random offsets.
    for (source, every_boundary, random) in
        [(Path::new(FIXTURE), true, 20), (three_chunks(), false, 5)]
    {
        let data = std::fs::read(source).unwrap();
        let recs = framing::records(&data);
        assert!(
            recs.last().is_some_and(|r| r.end + 8 == data.len()),
            "{}: the framing walk reaches the footer",
            source.display()
        );
        // Record boundaries (the end of the magic is the first), the
        // middle of every chunk, the last byte before the closing magic.
        let mut cuts: Vec<usize> = recs
            .iter()
            .filter(|r| every_boundary || r.opcode == op::CHUNK)
            .flat_map(|r| [r.start, r.end])
            .collect();
        cuts.extend(
            recs.iter()
                .filter(|r| r.opcode == op::CHUNK)
                .map(|r| (r.start + r.end) / 2),
        );
        cuts.push(data.len() - 8);
        cuts.push(data.len() - 1);
        cuts.extend((0..random).map(|_| rng.random_range(1..data.len() as u64) as usize));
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
    let mut rng = rng(0x5eed_0002);
    let mut tried = 0;
    for source in [Path::new(FIXTURE), three_chunks()] {
        let data = std::fs::read(source).unwrap();
        let chunks = framing::records_of(&data, op::CHUNK);
        assert!(!chunks.is_empty());
        let intact = crackrig(&["replay", s(source), "--max-rate", "-q"])
            .succeeded("replay of the intact file");
        for &framing::Record { start: at, end, .. } in &chunks {
            let before = replayable_before(source, at);
            // The chunk body after its two timestamps (which are only an
            // index: nothing checks them): the uncompressed size and CRC,
            // the compression name, the records' length and the zstd data.
            let first = at + 9 + 16;
            let mut offsets: Vec<usize> = (first..first + 20).collect();
            offsets
                .extend((0..4).map(|_| rng.random_range(first as u64 + 20..end as u64) as usize));
            for off in offsets {
                let mut bad = data.clone();
                bad[off] ^= 1 << rng.random_range(0..8);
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
    let mut rng = rng(0x5eed_0003);
    let data = std::fs::read(FIXTURE).unwrap();
    for i in 0..30 {
        let mut bad = data.clone();
        // One to four flipped bytes anywhere: metadata values carry no CRC,
        // so some damage is undetectable and the run may succeed; what is
        // checked is that it ends, cleanly, and that an error says where.
        for _ in 0..rng.random_range(1..5) {
            let off = rng.random_range(0..bad.len());
            bad[off] ^= 1 << rng.random_range(0..8);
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
            include_bytes!("../../../fixtures/tiny-gfc.toml"),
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
