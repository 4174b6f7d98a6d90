//! Whether a recording's bytes are exactly the bytes its writer wrote, as far
//! as the file itself can tell: every CRC it carries is checked by the mcap
//! crate's linear reader in one pass (the data section CRC, which covers
//! every byte from the start magic to the data end record, chunks and
//! message indexes included; each chunk's CRC after decompressing it; and
//! the summary CRC, which covers the summary and the footer), and the file
//! must end with the closing magic and nothing after it. A reader only needs
//! the chunk CRCs, but a dataset that keeps a file it did not just write
//! (a resumed sweep) must know that no byte changed: a flipped byte in a
//! message index, outside every chunk, breaks only the data section CRC.
//! crackrig's writer fills in all of these CRCs, so a file without them
//! cannot be shown intact and is refused.

use mcap::records::{Record, op};
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};

use super::reader::CHUNK_LIMIT;

/// What [`check`] found wrong with a file, as a sentence.
pub type Damage = String;

/// Checks every CRC of the MCAP file `bytes` (see the module documentation).
/// Decompresses every chunk once; reads nothing into records.
pub fn check(bytes: &[u8]) -> std::result::Result<(), Damage> {
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_check_finishes_after_end_magic(true)
            .with_prevalidate_chunk_crcs(true)
            .with_validate_data_section_crc(true)
            .with_validate_summary_section_crc(true)
            .with_record_length_limit(CHUNK_LIMIT),
    );
    let mut fed = 0usize;
    let (mut data_crc, mut summary_crc) = (None, None);
    while let Some(event) = reader.next_event() {
        let event = event.map_err(|e| format!("{e}, within its first {fed} bytes"))?;
        match event {
            LinearReadEvent::ReadRequest(want) => {
                let n = want.min(bytes.len() - fed);
                reader.insert(n).copy_from_slice(&bytes[fed..fed + n]);
                reader.notify_read(n);
                fed += n;
            }
            LinearReadEvent::Record { opcode, data }
                if matches!(opcode, op::DATA_END | op::FOOTER) =>
            {
                match mcap::parse_record(opcode, data) {
                    Ok(Record::DataEnd(d)) => data_crc = Some(d.data_section_crc),
                    Ok(Record::Footer(f)) => summary_crc = Some(f.summary_crc),
                    Ok(_) => {}
                    Err(e) => return Err(format!("{e}, within its first {fed} bytes")),
                }
            }
            LinearReadEvent::Record { .. } => {}
        }
    }
    match (data_crc, summary_crc) {
        (None, _) => Err("no data end record: the file is cut short".into()),
        (_, None) => Err("no footer: the file is cut short".into()),
        (Some(0), _) => Err("the data end record carries no data section CRC".into()),
        (_, Some(0)) => Err("the footer carries no summary CRC".into()),
        _ => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fixture() -> Vec<u8> {
        std::fs::read("fixtures/tiny-gfc.mcap").unwrap()
    }

    /// Top-level records as (opcode, start, end) in file order.
    fn records(b: &[u8]) -> Vec<(u8, usize, usize)> {
        let mut out = Vec::new();
        let mut at = 8;
        while at + 9 <= b.len() {
            let len = u64::from_le_bytes(b[at + 1..at + 9].try_into().unwrap()) as usize;
            out.push((b[at], at, at + 9 + len));
            if b[at] == op::FOOTER {
                break;
            }
            at += 9 + len;
        }
        out
    }

    #[test]
    fn an_intact_file_passes() {
        check(&fixture()).unwrap();
    }

    #[test]
    fn a_flipped_byte_anywhere_is_found() {
        let good = fixture();
        let recs = records(&good);
        // One byte inside each kind of record: the data section CRC covers
        // those without a CRC of their own (message indexes, metadata,
        // schemas), the summary CRC the summary and the footer.
        let mut kinds = std::collections::BTreeSet::new();
        for &(opcode, start, end) in &recs {
            if !kinds.insert(opcode) {
                continue;
            }
            for at in [start, start + 9 + (end - start - 9) / 2, end - 1] {
                let mut bad = good.clone();
                bad[at] ^= 0x10;
                assert!(
                    check(&bad).is_err(),
                    "a flip at byte {at} of the {opcode:#x} record at {start} passes"
                );
            }
        }
        assert!(
            [
                op::CHUNK,
                op::MESSAGE_INDEX,
                op::METADATA,
                op::ATTACHMENT,
                op::FOOTER
            ]
            .iter()
            .all(|o| kinds.contains(o)),
            "the fixture lacks a record kind the test means to damage: {kinds:?}"
        );
        for at in [0, 7, good.len() - 1] {
            let mut bad = good.clone();
            bad[at] ^= 0x10;
            assert!(check(&bad).is_err(), "a flip in the magic at {at} passes");
        }
    }

    #[test]
    fn a_cut_or_extended_file_fails() {
        let good = fixture();
        for cut in [good.len() - 1, good.len() - 8, good.len() / 2, 8] {
            assert!(check(&good[..cut]).is_err(), "cut at {cut} passes");
        }
        let mut longer = good.clone();
        longer.push(0);
        assert!(check(&longer).is_err());
    }

    #[test]
    fn a_file_without_crcs_cannot_be_shown_intact() {
        let mut b = fixture();
        let (_, start, _) = *records(&b).iter().find(|r| r.0 == op::DATA_END).unwrap();
        b[start + 9..start + 13].fill(0);
        let e = check(&b).unwrap_err();
        assert!(e.contains("no data section CRC"), "{e}");
    }
}
