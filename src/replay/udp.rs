//! The UDP sink: one datagram per message, sent from a non-blocking socket.
//! A datagram the kernel will not take at once is dropped and counted, so a
//! slow network never holds the replay up or makes it buffer.
//!
//! Datagram layout (all integers little-endian; README.md has a Python
//! receiver):
//!
//! | offset | size | field |
//! |---|---|---|
//! | 0 | 4 | magic `CRKR` |
//! | 4 | 2 | layout version, 1 |
//! | 6 | 2 | topic length T in bytes |
//! | 8 | 2 | schema name length S in bytes |
//! | 10 | 2 | channel id in the recording |
//! | 12 | 4 | datagram sequence number: 0, 1, 2, ... over the whole replay (loops included), so a receiver sees loss and reordering |
//! | 16 | 8 | log time, ns since t = 0 of the run |
//! | 24 | T | topic, UTF-8 |
//! | 24 + T | S | schema name, UTF-8 (e.g. `crackrig.v1.ProbeBlock`) |
//! | 24 + T + S | rest | the message exactly as stored (protobuf) |

use std::io;
use std::net::{SocketAddr, UdpSocket};

use super::{Channel, Delivery, Sink};
use crate::error::{Error, Result};
use crate::record::RecordMessage;

/// First bytes of every datagram.
pub const MAGIC: &[u8; 4] = b"CRKR";
/// Layout version in bytes 4..6.
pub const VERSION: u16 = 1;
/// Bytes before the topic.
pub const HEADER_LEN: usize = 24;

/// Largest UDP payload over IPv4 (65535 - 8 UDP - 20 IP header bytes).
pub const MAX_DATAGRAM_V4: usize = 65_507;
/// Largest UDP payload over IPv6 without jumbograms.
pub const MAX_DATAGRAM_V6: usize = 65_527;

/// Appends one datagram in the layout of the module documentation to `buf`.
pub fn encode(
    buf: &mut Vec<u8>,
    channel: &Channel,
    sequence: u32,
    log_time_ns: u64,
    payload: &[u8],
) {
    let topic = channel.topic.as_bytes();
    let schema = channel.schema_name.as_bytes();
    buf.extend_from_slice(MAGIC);
    buf.extend_from_slice(&VERSION.to_le_bytes());
    // Lengths were checked against u16 by `UdpSink::new`.
    buf.extend_from_slice(&(topic.len() as u16).to_le_bytes());
    buf.extend_from_slice(&(schema.len() as u16).to_le_bytes());
    buf.extend_from_slice(&channel.id.to_le_bytes());
    buf.extend_from_slice(&sequence.to_le_bytes());
    buf.extend_from_slice(&log_time_ns.to_le_bytes());
    buf.extend_from_slice(topic);
    buf.extend_from_slice(schema);
    buf.extend_from_slice(payload);
}

/// Refuses a message of `len` bytes of `channel` whose datagram would be
/// larger than `limit`.
fn check_size(limit: usize, c: &Channel, len: usize) -> Result<()> {
    let size = HEADER_LEN + c.topic.len() + c.schema_name.len() + len;
    if size > limit {
        return Err(Error::range(
            "to udp datagram size",
            format!("{size} bytes ({} message of {len} bytes)", c.topic),
            format!(
                "must be at most {limit} bytes, what one UDP datagram holds: record with a smaller daq.block_size, leave the topic out, or use --to ws"
            ),
        ));
    }
    Ok(())
}

/// Sends each message as one datagram to one address.
pub struct UdpSink {
    socket: UdpSocket,
    dest: SocketAddr,
    /// Largest datagram payload to `dest`.
    limit: usize,
    sequence: u32,
    sent: u64,
    bytes: u64,
    /// The socket buffer was full (the kernel said "would block").
    would_block: u64,
    /// Any other send error, with the first one for the tally.
    failed: u64,
    first_error: Option<String>,
}

impl UdpSink {
    /// A non-blocking socket bound to an ephemeral port of `dest`'s family.
    /// Fails if a channel's topic or schema name does not fit the header, or
    /// if the largest message (`max_message`, when the plan measured it)
    /// cannot fit one datagram; without it each message is checked as it is
    /// encoded, with the same error.
    pub fn new(
        dest: SocketAddr,
        channels: &[Channel],
        max_message: Option<usize>,
    ) -> Result<UdpSink> {
        let limit = if dest.is_ipv4() {
            MAX_DATAGRAM_V4
        } else {
            MAX_DATAGRAM_V6
        };
        for c in channels {
            if c.topic.len() > usize::from(u16::MAX) || c.schema_name.len() > usize::from(u16::MAX)
            {
                return Err(Error::range(
                    "to udp topic and schema name",
                    format!("{} bytes", c.topic.len().max(c.schema_name.len())),
                    "each must fit in 65535 bytes",
                ));
            }
            if let Some(max) = max_message {
                check_size(limit, c, max)?;
            }
        }
        let local: SocketAddr = if dest.is_ipv4() {
            ([0, 0, 0, 0], 0).into()
        } else {
            (std::net::Ipv6Addr::UNSPECIFIED, 0).into()
        };
        let socket = UdpSocket::bind(local).map_err(|e| Error::io(format!("udp {local}"), e))?;
        socket
            .set_nonblocking(true)
            .map_err(|e| Error::io(format!("udp {local}"), e))?;
        Ok(UdpSink {
            socket,
            dest,
            limit,
            sequence: 0,
            sent: 0,
            bytes: 0,
            would_block: 0,
            failed: 0,
            first_error: None,
        })
    }
}

impl Sink for UdpSink {
    fn encode(
        &mut self,
        _index: usize,
        channel: &Channel,
        m: &RecordMessage,
        out: &mut Vec<u8>,
    ) -> Result<()> {
        check_size(self.limit, channel, m.data.len())?;
        encode(out, channel, self.sequence, m.log_time_ns, &m.data);
        // A sequence number per datagram attempted: a gap at the receiver is
        // a datagram lost, here or on the way.
        self.sequence = self.sequence.wrapping_add(1);
        Ok(())
    }

    fn send(&mut self, _channel: &Channel, datagram: &[u8]) -> Result<Delivery> {
        match self.socket.send_to(datagram, self.dest) {
            Ok(_) => {
                self.sent += 1;
                self.bytes += datagram.len() as u64;
            }
            Err(e) if e.kind() == io::ErrorKind::WouldBlock => self.would_block += 1,
            Err(e) => {
                self.failed += 1;
                if self.first_error.is_none() {
                    self.first_error = Some(e.to_string());
                }
            }
        }
        Ok(Delivery::Sent)
    }

    fn finish(&mut self) -> Result<Delivery> {
        Ok(Delivery::Sent)
    }

    fn account(&self) -> Vec<String> {
        let mut line = format!(
            "udp://{}: {} datagrams sent ({}), {} dropped (socket buffer full)",
            self.dest,
            self.sent,
            super::stats::human_bytes(self.bytes),
            self.would_block
        );
        if self.failed > 0 {
            line.push_str(&format!(
                ", {} failed (first: {})",
                self.failed,
                self.first_error.as_deref().unwrap_or("?")
            ));
        }
        vec![line]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn channel(topic: &str) -> Channel {
        Channel {
            id: 3,
            topic: topic.into(),
            schema_name: "crackrig.v1.Revolution".into(),
            schema_encoding: "protobuf".into(),
            schema_data: vec![],
            message_encoding: "protobuf".into(),
        }
    }

    #[test]
    fn layout_is_as_documented() {
        let mut buf = Vec::new();
        encode(
            &mut buf,
            &channel("/rig/revolution"),
            0x0102_0304,
            0x1122_3344_5566_7788,
            b"xyz",
        );
        assert_eq!(&buf[0..4], b"CRKR");
        assert_eq!(u16::from_le_bytes([buf[4], buf[5]]), 1);
        assert_eq!(u16::from_le_bytes([buf[6], buf[7]]), 15);
        assert_eq!(u16::from_le_bytes([buf[8], buf[9]]), 22);
        assert_eq!(u16::from_le_bytes([buf[10], buf[11]]), 3);
        assert_eq!(
            u32::from_le_bytes(buf[12..16].try_into().unwrap()),
            0x0102_0304
        );
        assert_eq!(
            u64::from_le_bytes(buf[16..24].try_into().unwrap()),
            0x1122_3344_5566_7788
        );
        assert_eq!(&buf[24..39], b"/rig/revolution");
        assert_eq!(&buf[39..61], b"crackrig.v1.Revolution");
        assert_eq!(&buf[61..], b"xyz");
    }

    #[test]
    fn sends_to_a_loopback_receiver_and_counts() {
        let rx = UdpSocket::bind("127.0.0.1:0").unwrap();
        rx.set_read_timeout(Some(std::time::Duration::from_secs(5)))
            .unwrap();
        let ch = channel("/rig/revolution");
        let mut sink = UdpSink::new(
            rx.local_addr().unwrap(),
            std::slice::from_ref(&ch),
            Some(100),
        )
        .unwrap();
        for k in 0..3u64 {
            let m = RecordMessage {
                topic: ch.topic.clone(),
                log_time_ns: k,
                publish_time_ns: k,
                sequence: k as u32,
                data: vec![k as u8; 10],
                schema_name: ch.schema_name.clone(),
            };
            let mut d = Vec::new();
            sink.encode(0, &ch, &m, &mut d).unwrap();
            sink.send(&ch, &d).unwrap();
        }
        let mut got = [0u8; 2000];
        for k in 0..3u32 {
            let n = rx.recv(&mut got).unwrap();
            assert_eq!(n, 24 + 15 + 22 + 10);
            assert_eq!(u32::from_le_bytes(got[12..16].try_into().unwrap()), k);
        }
        let account = sink.account().join("");
        assert!(account.contains("3 datagrams sent"), "{account}");
        assert!(account.contains("0 dropped"), "{account}");
    }

    #[test]
    fn a_message_too_big_for_a_datagram_is_refused_up_front() {
        let dest: SocketAddr = "127.0.0.1:9".parse().unwrap();
        let err = UdpSink::new(dest, &[channel("/rig/probes")], Some(70_000))
            .err()
            .unwrap()
            .to_string();
        assert!(err.contains("must be at most 65507 bytes"), "{err}");
        assert!(err.contains("/rig/probes"), "{err}");
    }

    #[test]
    fn without_a_measured_maximum_each_message_is_checked_as_it_is_encoded() {
        let dest: SocketAddr = "127.0.0.1:9".parse().unwrap();
        let ch = channel("/rig/probes");
        let mut sink = UdpSink::new(dest, std::slice::from_ref(&ch), None).unwrap();
        let m = |len: usize| RecordMessage {
            topic: ch.topic.clone(),
            log_time_ns: 0,
            publish_time_ns: 0,
            sequence: 0,
            data: vec![0; len],
            schema_name: ch.schema_name.clone(),
        };
        // The largest payload that fits, then one byte more.
        let fits = MAX_DATAGRAM_V4 - HEADER_LEN - ch.topic.len() - ch.schema_name.len();
        let mut d = Vec::new();
        sink.encode(0, &ch, &m(fits), &mut d).unwrap();
        assert_eq!(d.len(), MAX_DATAGRAM_V4);
        let err = sink
            .encode(0, &ch, &m(fits + 1), &mut Vec::new())
            .unwrap_err()
            .to_string();
        assert!(
            err.starts_with(&format!(
                "to udp datagram size = {} bytes (/rig/probes message of {} bytes)",
                MAX_DATAGRAM_V4 + 1,
                fits + 1
            )),
            "{err}"
        );
        assert!(err.contains("must be at most 65507 bytes"), "{err}");
    }
}
