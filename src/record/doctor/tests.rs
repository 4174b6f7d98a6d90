//! The doctor's tests: clean files of this crate's writer and of other
//! layouts, and each check finding what an edit of a clean file breaks.

use std::collections::{BTreeMap, BTreeSet};

use mcap::records::{self, Record, op};

use super::*;
use crate::record::testutil;

fn sample_bytes(n: usize) -> Vec<u8> {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.mcap");
    testutil::write_sample(&path, n).unwrap();
    std::fs::read(&path).unwrap()
}

fn checks(d: &DoctorReport) -> BTreeSet<Check> {
    d.problems.iter().map(|p| p.check).collect()
}

/// The checks that found problems are exactly `want`.
fn assert_checks(d: &DoctorReport, want: &[Check]) {
    let want: BTreeSet<Check> = want.iter().copied().collect();
    assert_eq!(checks(d), want, "{:#?}", d.problems);
}

fn u64_at(b: &[u8], at: usize) -> u64 {
    u64::from_le_bytes(b[at..at + 8].try_into().unwrap())
}

fn add_u64(b: &mut [u8], at: usize, delta: u64) {
    let v = u64_at(b, at).wrapping_add(delta);
    b[at..at + 8].copy_from_slice(&v.to_le_bytes());
}

/// Offset of the first summary record of `opcode`, from the summary
/// offsets (read with the mcap crate's reader).
fn group_start(b: &[u8], opcode: u8) -> usize {
    let footer = mcap::read::footer(b).unwrap();
    let start = footer.summary_offset_start as usize;
    let end = b.len() - mcap::MAGIC.len();
    for r in mcap::read::LinearReader::sans_magic(&b[start..end]) {
        if let Record::SummaryOffset(so) = r.unwrap()
            && so.group_opcode == opcode
        {
            return so.group_start as usize;
        }
    }
    panic!("no {} group", record_name(opcode));
}

/// Zeroes the data-section and summary CRCs (0 = not computed), so that
/// an edit is left for the check under test to find.
fn unseal(b: &mut [u8]) {
    let footer = mcap::read::footer(b).unwrap();
    let data_end_crc = footer.summary_start as usize - 4;
    b[data_end_crc..data_end_crc + 4].fill(0);
    let summary_crc = b.len() - mcap::MAGIC.len() - 4;
    b[summary_crc..summary_crc + 4].fill(0);
}

/// The index of the first chunk with messages.
fn first_chunk_index(b: &[u8]) -> records::ChunkIndex {
    let summary = mcap::read::Summary::read(b).unwrap().unwrap();
    summary
        .chunk_indexes
        .into_iter()
        .find(|c| !c.message_index_offsets.is_empty())
        .unwrap()
}

/// A file written by the mcap crate with `options`: a schema'd and a
/// schemaless channel, messages at `times`.
fn other_writer(options: mcap::WriteOptions, times: &[u64]) -> Vec<u8> {
    let mut out = std::io::Cursor::new(Vec::new());
    {
        let mut w = options.library("test").create(&mut out).unwrap();
        let schema = w.add_schema("s", "raw", b"{}").unwrap();
        let a = w
            .add_channel(schema, "/a", "raw", &BTreeMap::new())
            .unwrap();
        let b = w.add_channel(0, "/b", "raw", &BTreeMap::new()).unwrap();
        for (k, &t) in times.iter().enumerate() {
            let header = records::MessageHeader {
                channel_id: if k % 3 == 0 { b } else { a },
                sequence: k as u32,
                log_time: t,
                publish_time: t,
            };
            w.write_to_known_channel(&header, &[k as u8; 40]).unwrap();
        }
        w.attach(&mcap::Attachment {
            log_time: 0,
            create_time: 0,
            name: "x".into(),
            media_type: "text/plain".into(),
            data: std::borrow::Cow::Borrowed(b"attached"),
        })
        .unwrap();
        w.write_metadata(&records::Metadata {
            name: "m".into(),
            metadata: BTreeMap::from([("k".to_string(), "v".to_string())]),
        })
        .unwrap();
        w.finish().unwrap();
    }
    out.into_inner()
}

#[test]
fn a_sample_recording_is_clean() {
    let d = doctor(&sample_bytes(3000));
    assert!(d.clean, "{:#?}", d.problems);
    assert_eq!(d.total(), 0);
}

#[test]
fn well_formed_files_of_other_layouts_are_clean() {
    let times: Vec<u64> = (0..500).map(|k| 1000 + k / 2).collect();
    for (i, options) in [
        mcap::WriteOptions::new(),
        mcap::WriteOptions::new().chunk_size(Some(64)),
        mcap::WriteOptions::new().compression(None),
        mcap::WriteOptions::new().use_chunks(false),
        mcap::WriteOptions::new().emit_statistics(false),
        mcap::WriteOptions::new().emit_message_indexes(false),
        mcap::WriteOptions::new().emit_chunk_indexes(false),
        mcap::WriteOptions::new().emit_summary_offsets(false),
        mcap::WriteOptions::new().emit_attachment_indexes(false),
        // Not calculate_chunk_crcs(false): mcap 0.26 then writes a wrong
        // data-section CRC, which the doctor rightly reports.
    ]
    .into_iter()
    .enumerate()
    {
        let d = doctor(&other_writer(options.compression_threads(0), &times));
        assert!(d.clean, "layout {i}: {:#?}", d.problems);
    }
    // No messages at all.
    let d = doctor(&other_writer(mcap::WriteOptions::new(), &[]));
    assert!(d.clean, "{:#?}", d.problems);
}

#[test]
fn messages_that_go_back_in_time_are_found_and_counted() {
    let d = doctor(&other_writer(mcap::WriteOptions::new(), &[20, 10, 30]));
    assert_checks(&d, &[Check::LogTimeOrder]);
    assert_eq!(d.total(), 1);
    assert!(
        d.problems[0]
            .message
            .starts_with("Message.log_time 10 on \"/a\" (sequence 1) in the chunk at byte"),
        "{}",
        d.problems[0]
    );
    // Outside chunks too, and only MAX_PER_CHECK are kept.
    let times: Vec<u64> = (0..100).flat_map(|k| [2 * k + 5, 2 * k]).collect();
    let d = doctor(&other_writer(
        mcap::WriteOptions::new().use_chunks(false),
        &times,
    ));
    assert!(!d.clean);
    assert_eq!(checks(&d), BTreeSet::from([Check::LogTimeOrder]));
    assert_eq!(d.problems.len(), MAX_PER_CHECK);
    assert_eq!(d.total(), 100);
    assert!(
        d.problems[0].message.contains(" at byte "),
        "{}",
        d.problems[0]
    );
}

#[test]
fn indexed_chunks_need_their_channels_and_schemas_in_the_summary() {
    let options = mcap::WriteOptions::new()
        .repeat_channels(false)
        .repeat_schemas(false);
    let d = doctor(&other_writer(options, &[1, 2, 3]));
    assert_checks(&d, &[Check::ChunkIndex]);
    let text: Vec<String> = d.problems.iter().map(|p| p.to_string()).collect();
    assert!(text.iter().any(|m| m.contains("channel 1,")), "{text:#?}");
    assert!(text.iter().any(|m| m.contains("schema 1,")), "{text:#?}");
}

#[test]
fn a_damaged_chunk_fails_its_crc() {
    let mut b = sample_bytes(3000);
    let ci = first_chunk_index(&b);
    let at = (ci.chunk_start_offset + ci.chunk_length / 2) as usize;
    b[at] ^= 0x5a;
    unseal(&mut b);
    let d = doctor(&b);
    assert!(checks(&d).contains(&Check::Integrity), "{:#?}", d.problems);
    let text = d.problems[0].to_string();
    assert!(
        text.starts_with(&format!(
            "integrity: chunk at byte {}",
            ci.chunk_start_offset
        )),
        "{text}"
    );
    // The data-section CRC catches the same byte.
    let mut b = sample_bytes(3000);
    b[at] ^= 0x5a;
    let d = doctor(&b);
    assert!(
        d.problems
            .iter()
            .any(|p| p.check == Check::Integrity && p.message.contains("Data section CRC failed")),
        "{:#?}",
        d.problems
    );
}

#[test]
fn a_cut_file_lacks_its_end() {
    let b = sample_bytes(3000);
    let cut = b.len() * 2 / 3;
    let d = doctor(&b[..cut]);
    assert_eq!(d.total(), 1, "{:#?}", d.problems);
    assert_eq!(d.problems[0].check, Check::Integrity);
    assert!(
        d.problems[0].message.ends_with("(the check stops here)"),
        "{}",
        d.problems[0]
    );
    // Whole records, but no summary and no footer.
    let d = doctor(&b[..first_chunk_index(&b).chunk_start_offset as usize]);
    assert!(checks(&d).contains(&Check::Integrity), "{:#?}", d.problems);
}

#[test]
fn a_chunk_time_range_that_is_not_its_messages_is_found() {
    let mut b = sample_bytes(3000);
    let ci = first_chunk_index(&b);
    // Chunk record: opcode, length, message_start_time, message_end_time.
    add_u64(&mut b, ci.chunk_start_offset as usize + 17, 1);
    unseal(&mut b);
    let d = doctor(&b);
    assert_checks(&d, &[Check::ChunkTimes, Check::ChunkIndex]);
    assert!(
        d.problems[0].message.contains("message_end_time"),
        "{}",
        d.problems[0]
    );
}

#[test]
fn a_message_index_entry_off_its_message_is_found() {
    let mut b = sample_bytes(3000);
    let ci = first_chunk_index(&b);
    let (_, &at) = ci.message_index_offsets.iter().next().unwrap();
    // MessageIndex: opcode, length, channel id, array length, then
    // (log time, offset) pairs.
    add_u64(&mut b, at as usize + 15 + 8, 1);
    unseal(&mut b);
    let d = doctor(&b);
    assert_checks(&d, &[Check::MessageIndex]);
    // The entry points nowhere, and its message is left unindexed.
    assert_eq!(d.total(), 2, "{:#?}", d.problems);
    // A log time that is not the message's.
    let mut b = sample_bytes(3000);
    add_u64(&mut b, at as usize + 15, 1);
    unseal(&mut b);
    let d = doctor(&b);
    assert_checks(&d, &[Check::MessageIndex]);
    assert!(
        d.problems[0].message.contains("points at a message"),
        "{}",
        d.problems[0]
    );
}

#[test]
fn summary_records_that_do_not_match_the_file_are_found() {
    let b0 = sample_bytes(3000);
    // (group, byte offset in its first record, check)
    for (opcode, field, check) in [
        (op::CHUNK_INDEX, 9 + 16, Check::ChunkIndex),
        (op::CHUNK_INDEX, 9, Check::ChunkIndex),
        (op::STATISTICS, 9, Check::Statistics),
        (op::ATTACHMENT_INDEX, 9, Check::SummaryIndex),
        (op::METADATA_INDEX, 9, Check::SummaryIndex),
    ] {
        let mut b = b0.clone();
        let at = group_start(&b, opcode) + field;
        add_u64(&mut b, at, 1);
        unseal(&mut b);
        let d = doctor(&b);
        assert_eq!(
            checks(&d),
            BTreeSet::from([check]),
            "{} + {field}: {:#?}",
            record_name(opcode),
            d.problems
        );
    }
    // The footer's offsets.
    let mut b = b0.clone();
    unseal(&mut b);
    let footer_at = b.len() - mcap::MAGIC.len() - 20;
    add_u64(&mut b, footer_at, 1);
    let d = doctor(&b);
    assert!(
        d.problems.iter().any(
            |p| p.check == Check::SummaryIndex && p.message.starts_with("Footer.summary_start")
        ),
        "{:#?}",
        d.problems
    );
    // A damaged summary fails its CRC.
    let mut b = b0.clone();
    let at = group_start(&b, op::STATISTICS) + 9;
    add_u64(&mut b, at, 1);
    let d = doctor(&b);
    assert!(checks(&d).contains(&Check::Integrity), "{:#?}", d.problems);
}

#[test]
fn a_damaged_attachment_fails_its_crc() {
    let mut b = sample_bytes(300);
    let summary = mcap::read::Summary::read(&b).unwrap().unwrap();
    let a = &summary.attachment_indexes[0];
    // The last byte of the data, just before the CRC.
    let at = (a.offset + a.length) as usize - 5;
    b[at] ^= 1;
    unseal(&mut b);
    let d = doctor(&b);
    assert_checks(&d, &[Check::Integrity]);
    assert!(
        d.problems[0].message.contains("Attachment CRC failed"),
        "{}",
        d.problems[0]
    );
}

#[test]
fn any_flipped_bit_is_found_without_a_panic_or_a_hang() {
    // Every byte of a recording is under a CRC (data section, summary)
    // or is magic, so no damage may pass as clean. (The official CLI's
    // doctor hangs, aborts or panics on some of these.)
    let b0 = sample_bytes(300);
    let mut state = 0x5eed_d0c7_u64;
    let mut next = |n: usize| {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1);
        ((state >> 33) as usize) % n
    };
    for i in 0..300 {
        let mut b = b0.clone();
        for _ in 0..1 + next(3) {
            let at = next(b.len());
            b[at] ^= 1 << next(8);
        }
        let d = doctor(&b);
        assert!(!d.clean, "damage {i} passed as clean");
    }
    for n in [0, 1, 8, 9, 100, b0.len() / 2, b0.len() - 1] {
        assert!(!doctor(&b0[..n]).clean, "cut at {n}");
    }
}

#[test]
fn the_report_json_names_the_checks() {
    let d = doctor(&other_writer(mcap::WriteOptions::new(), &[20, 10]));
    let v = serde_json::to_value(&d).unwrap();
    assert_eq!(v["clean"], false);
    assert_eq!(v["problems"][0]["check"], "log_time_order");
    assert_eq!(v["omitted"], 0);
}
