//! The bodies of single records: the mcap crate parses them, after a check
//! that every length prefix inside a body fits the body. The crate's parser
//! (binrw) reserves a string's or a byte field's declared length before it
//! reads it, so without this check one corrupt u32 makes it reserve up to
//! 4 GiB; with it, nothing is allocated beyond the bytes really present.

use mcap::records::{Record, op};

/// Parses a record body with the mcap crate, after checking that every
/// length prefix inside it fits the body (so a corrupt length cannot make
/// the parser reserve gigabytes or slice out of bounds).
pub(super) fn parse(opcode: u8, body: &[u8]) -> std::result::Result<Record<'_>, String> {
    check_layout(opcode, body)?;
    mcap::parse_record(opcode, body).map_err(|e| e.to_string())
}

/// Field layouts of the records whose bodies hold length-prefixed fields.
#[derive(Clone, Copy)]
enum Field {
    /// Fixed-size integers.
    Fixed(usize),
    /// u32 length + UTF-8 bytes.
    Str,
    /// u32 byte length + (string, string) pairs.
    StrMap,
    /// u32 byte length + bytes (schema data, integer maps).
    Bytes32,
    /// u64 byte length + bytes (attachment data).
    Bytes64,
}

fn layout(opcode: u8) -> &'static [Field] {
    use Field::*;
    match opcode {
        op::HEADER => &[Str, Str],
        op::SCHEMA => &[Fixed(2), Str, Str, Bytes32],
        op::CHANNEL => &[Fixed(4), Str, Str, StrMap],
        op::MESSAGE => &[Fixed(22)],
        op::METADATA => &[Str, StrMap],
        op::ATTACHMENT => &[Fixed(16), Str, Str, Bytes64, Fixed(4)],
        op::METADATA_INDEX => &[Fixed(16), Str],
        op::ATTACHMENT_INDEX => &[Fixed(40), Str, Str],
        op::CHUNK_INDEX => &[Fixed(32), Bytes32, Fixed(8), Str, Fixed(16)],
        op::STATISTICS => &[Fixed(42), Bytes32],
        op::MESSAGE_INDEX => &[Fixed(2), Bytes32],
        _ => &[],
    }
}

fn check_layout(opcode: u8, body: &[u8]) -> std::result::Result<(), String> {
    let mut pos = 0usize;
    for &field in layout(opcode) {
        pos = take_field(body, pos, field)?;
    }
    Ok(())
}

fn take_field(body: &[u8], pos: usize, field: Field) -> std::result::Result<usize, String> {
    let need = |pos: usize, n: u64, what: &str| -> std::result::Result<usize, String> {
        usize::try_from(n)
            .ok()
            .and_then(|n| pos.checked_add(n))
            .filter(|&e| e <= body.len())
            .ok_or_else(|| {
                format!(
                    "{what} of {n} bytes at offset {pos} runs past the end of the {}-byte record",
                    body.len()
                )
            })
    };
    let read_u32 = |pos: usize| -> std::result::Result<(u64, usize), String> {
        let end = need(pos, 4, "a length field")?;
        Ok((
            u32::from_le_bytes([body[pos], body[pos + 1], body[pos + 2], body[pos + 3]]) as u64,
            end,
        ))
    };
    match field {
        Field::Fixed(n) => need(pos, n as u64, "a fixed field"),
        Field::Str => {
            let (n, p) = read_u32(pos)?;
            need(p, n, "a string")
        }
        Field::Bytes32 => {
            let (n, p) = read_u32(pos)?;
            need(p, n, "a field")
        }
        Field::Bytes64 => {
            let p = need(pos, 8, "a length field")?;
            let n = u64::from_le_bytes(body[pos..p].try_into().unwrap_or([0; 8]));
            need(p, n, "the data")
        }
        Field::StrMap => {
            let (n, p) = read_u32(pos)?;
            let end = need(p, n, "a map")?;
            let mut q = p;
            while q < end {
                let (k, after_k) = read_u32(q)?;
                let k_end = need(after_k, k, "a map key")?;
                let (v, after_v) = read_u32(k_end)?;
                q = need(after_v, v, "a map value")?;
                if q > end {
                    return Err(format!(
                        "a map entry runs past the map's end at offset {end}"
                    ));
                }
            }
            Ok(end)
        }
    }
}

/// A record's name as the MCAP specification spells it (`MessageIndex`),
/// or its opcode in hex if it has none.
pub(crate) fn record_name(opcode: u8) -> String {
    let name = match opcode {
        op::HEADER => "Header",
        op::FOOTER => "Footer",
        op::SCHEMA => "Schema",
        op::CHANNEL => "Channel",
        op::MESSAGE => "Message",
        op::CHUNK => "Chunk",
        op::MESSAGE_INDEX => "MessageIndex",
        op::CHUNK_INDEX => "ChunkIndex",
        op::ATTACHMENT => "Attachment",
        op::ATTACHMENT_INDEX => "AttachmentIndex",
        op::STATISTICS => "Statistics",
        op::METADATA => "Metadata",
        op::METADATA_INDEX => "MetadataIndex",
        op::SUMMARY_OFFSET => "SummaryOffset",
        op::DATA_END => "DataEnd",
        _ => return format!("opcode 0x{opcode:02x}"),
    };
    name.to_string()
}

/// A record's name in lower-case words (`message index`), as the reader's
/// messages use it in a sentence.
pub(super) fn op_name(opcode: u8) -> String {
    let name = record_name(opcode);
    if name.starts_with("opcode ") {
        return name;
    }
    let mut words = String::new();
    for c in name.chars() {
        if c.is_ascii_uppercase() && !words.is_empty() {
            words.push(' ');
        }
        words.push(c.to_ascii_lowercase());
    }
    words
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn op_names_are_the_record_names_in_words() {
        assert_eq!(record_name(op::MESSAGE_INDEX), "MessageIndex");
        assert_eq!(op_name(op::MESSAGE_INDEX), "message index");
        assert_eq!(op_name(op::DATA_END), "data end");
        assert_eq!(op_name(op::STATISTICS), "statistics");
        assert_eq!(op_name(0x7f), "opcode 0x7f");
    }
}
