//! The top-level records of an MCAP file as byte ranges, walked by the
//! framing alone (8 bytes of magic, then an opcode u8 and a length u64 LE
//! before each record body). Tests that cut or flip bytes at a record need
//! its offsets, which the mcap crate's readers do not give; everything
//! else reads recordings through the library or the mcap crate.

/// One top-level record: its opcode and where it lies in the file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Record {
    /// The offset of its opcode byte.
    pub start: usize,
    pub opcode: u8,
    /// One past its last byte.
    pub end: usize,
}

impl Record {
    /// The middle of its body.
    pub fn middle(&self) -> usize {
        self.start + 9 + (self.end - self.start - 9) / 2
    }
}

/// Every whole top-level record of `data`, in file order; the walk stops
/// at a record that runs past the end (a file cut short).
pub fn records(data: &[u8]) -> Vec<Record> {
    let mut out = Vec::new();
    let mut start = 8;
    while start + 9 <= data.len() {
        let len = u64::from_le_bytes(data[start + 1..start + 9].try_into().unwrap()) as usize;
        let Some(end) = (start + 9).checked_add(len).filter(|&e| e <= data.len()) else {
            break;
        };
        out.push(Record {
            start,
            opcode: data[start],
            end,
        });
        start = end;
    }
    out
}

/// The records of `data` with opcode `opcode`.
pub fn records_of(data: &[u8], opcode: u8) -> Vec<Record> {
    records(data)
        .into_iter()
        .filter(|r| r.opcode == opcode)
        .collect()
}
