//! The probe/reply datagram: a magic, a version, then a postcard-encoded [`Message`].
//!
//! Datagrams come from the network, so decoding never panics: anything malformed is an error the
//! caller counts and drops.

use serde::{Deserialize, Serialize};

/// First bytes of every datagram, so stray traffic on the port is recognised and dropped.
const MAGIC: [u8; 4] = *b"FLCK";
const VERSION: u8 = 1;

/// Room for the largest message with its header (postcard varints of four u64 are at most 40 bytes).
pub const MAX_DATAGRAM: usize = 64;

/// A client's time probe. The client keeps its own send time; the server only echoes `seq`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Probe {
    /// The probe's sequence number, echoed in the reply.
    pub seq: u64,
}

/// The server's answer: when it received the probe and when it sent this reply, in fleet time.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Reply {
    /// The sequence number of the probe answered.
    pub seq: u64,
    /// When the server received the probe (fleet time, ns).
    pub receive_ns: i64,
    /// When the server sent this reply (fleet time, ns).
    pub transmit_ns: i64,
    /// Identifies the server's boot: fleet time is the server's monotonic clock, so a new epoch
    /// means a new time line and the client starts over.
    pub epoch: u64,
}

/// A clock datagram's body.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Message {
    /// A client's probe.
    Probe(Probe),
    /// The server's reply.
    Reply(Reply),
}

/// Why a datagram is not a clock message.
#[derive(Debug, thiserror::Error)]
pub enum WireError {
    /// The datagram of this length is shorter than the header.
    #[error("datagram of {0} bytes is too short for the clock header")]
    TooShort(usize),
    /// The datagram does not start with the clock magic.
    #[error("datagram does not start with the fleet clock magic")]
    BadMagic,
    /// The datagram is of this protocol version, which this build does not speak.
    #[error("fleet clock protocol version {0} is not supported (this build speaks {VERSION})")]
    UnsupportedVersion(u8),
    /// The body does not decode.
    #[error("malformed fleet clock message: {0}")]
    Malformed(#[from] postcard::Error),
    /// This many bytes follow the message.
    #[error("{0} trailing bytes after the fleet clock message")]
    TrailingBytes(usize),
}

impl Message {
    /// Encodes into `buf` and returns the datagram's bytes.
    pub fn encode<'a>(&self, buf: &'a mut [u8; MAX_DATAGRAM]) -> Result<&'a [u8], WireError> {
        buf[..MAGIC.len()].copy_from_slice(&MAGIC);
        buf[MAGIC.len()] = VERSION;
        let header = MAGIC.len() + 1;
        let body = postcard::to_slice(self, &mut buf[header..])?.len();
        Ok(&buf[..header + body])
    }

    /// The message in `datagram`; fails on anything that is not exactly one clock message.
    pub fn decode(datagram: &[u8]) -> Result<Self, WireError> {
        let header = MAGIC.len() + 1;
        if datagram.len() < header {
            return Err(WireError::TooShort(datagram.len()));
        }
        if datagram[..MAGIC.len()] != MAGIC {
            return Err(WireError::BadMagic);
        }
        if datagram[MAGIC.len()] != VERSION {
            return Err(WireError::UnsupportedVersion(datagram[MAGIC.len()]));
        }
        let (message, rest) = postcard::take_from_bytes(&datagram[header..])?;
        if !rest.is_empty() {
            return Err(WireError::TrailingBytes(rest.len()));
        }
        Ok(message)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::SplitMix64;

    #[test]
    fn probe_and_reply_survive_a_round_trip() {
        let messages = [
            Message::Probe(Probe { seq: u64::MAX }),
            Message::Reply(Reply {
                seq: 7,
                receive_ns: i64::MIN,
                transmit_ns: i64::MAX,
                epoch: u64::MAX,
            }),
        ];
        for message in messages {
            let mut buf = [0; MAX_DATAGRAM];
            let bytes = message.encode(&mut buf).expect("fits").to_vec();
            assert_eq!(Message::decode(&bytes).expect("decodes"), message);
        }
    }

    #[test]
    fn foreign_old_and_truncated_datagrams_are_errors() {
        let mut buf = [0; MAX_DATAGRAM];
        let good = Message::Reply(Reply {
            seq: 1,
            receive_ns: 2,
            transmit_ns: 3,
            epoch: 4,
        })
        .encode(&mut buf)
        .expect("fits")
        .to_vec();
        assert!(matches!(
            Message::decode(&good[..3]),
            Err(WireError::TooShort(3))
        ));
        assert!(matches!(
            Message::decode(b"NTP?\x01\x00\x00"),
            Err(WireError::BadMagic)
        ));
        let mut old = good.clone();
        old[4] = 0;
        assert!(matches!(
            Message::decode(&old),
            Err(WireError::UnsupportedVersion(0))
        ));
        assert!(matches!(
            Message::decode(&good[..good.len() - 1]),
            Err(WireError::Malformed(_))
        ));
        let mut long = good.clone();
        long.push(0);
        assert!(matches!(
            Message::decode(&long),
            Err(WireError::TrailingBytes(1))
        ));
    }

    #[test]
    fn random_bytes_never_panic_the_decoder() {
        let mut rng = SplitMix64::new(6);
        for _ in 0..20_000 {
            let len = (rng.next_u64() % 48) as usize;
            let mut datagram: Vec<u8> = (0..len).map(|_| rng.next_u64() as u8).collect();
            if len >= 5 && rng.next_f64() < 0.5 {
                datagram[..5].copy_from_slice(b"FLCK\x01");
            }
            let _ = Message::decode(&datagram);
        }
    }
}
