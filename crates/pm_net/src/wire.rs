//! The datagram layout (docs/udp.md). Every datagram is little-endian:
//!
//! | offset | size | field |
//! | ---: | ---: | --- |
//! | 0 | 4 | magic, the bytes `P M X U` |
//! | 4 | 2 | version, 1 |
//! | 6 | 2 | kind: 1 hello, 2 welcome, 3 command, 4 measurement |
//! | 8 | 8 | sequence number of the sender (from 1, increasing) |
//! | 16 | n | the kind's payload, f64 and u64 fields |
//! | 16 + n | 4 | CRC-32 (IEEE 802.3, zlib's) of the bytes before it |
//!
//! Payloads: hello (client to server) none; welcome (server to client, the answer to a hello) the period
//! in s (f64) and flags (u64, bit 0: lockstep); command (client to server) t, s_l, s_r (f64); measurement
//! (server to client) the sequence number of the command or hello it follows in lockstep, else of the
//! newest command applied (u64), the sample index (u64), t, x_S, v_S, p_l, p_r (f64).

/// The first four bytes of every datagram.
pub const MAGIC: [u8; 4] = *b"PMXU";
/// The layout's version.
pub const VERSION: u16 = 1;
/// The longest datagram, bytes.
pub const MAX_LEN: usize = HEADER + 56 + 4;
const HEADER: usize = 16;

/// What a datagram carries.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Message {
    /// A client starts (or restarts) a run.
    Hello,
    /// The server's answer to a hello: its period, s, and whether it runs in lockstep.
    Welcome {
        /// The rig's sample time, s.
        period: f64,
        /// True if the server advances one sample per command.
        lockstep: bool,
    },
    /// The spool commands computed at controller time `t`.
    Command {
        /// Controller time, s.
        t: f64,
        /// The spool commands.
        s: [f64; 2],
    },
    /// The rig's measurement of sample `k` at time `t`.
    Measurement {
        /// The sequence number of the datagram it answers (lockstep) or of the newest command applied.
        ack: u64,
        /// The sample index.
        k: u64,
        /// Rig time, s.
        t: f64,
        /// `(x_S, v_S, p_l, p_r)`.
        y: [f64; 4],
    },
}

impl Message {
    fn kind(&self) -> u16 {
        match self {
            Message::Hello => 1,
            Message::Welcome { .. } => 2,
            Message::Command { .. } => 3,
            Message::Measurement { .. } => 4,
        }
    }
}

/// Why a datagram was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Refused {
    /// Not the magic, or too short.
    NotOurs,
    /// Another version of the layout.
    Version,
    /// The CRC-32 does not match.
    Checksum,
    /// An unknown kind, or a length that is not the kind's.
    Malformed,
}

/// Writes `m` with sequence number `seq` into `buf`; returns the datagram's length.
pub fn encode(m: &Message, seq: u64, buf: &mut [u8; MAX_LEN]) -> usize {
    buf[0..4].copy_from_slice(&MAGIC);
    buf[4..6].copy_from_slice(&VERSION.to_le_bytes());
    buf[6..8].copy_from_slice(&m.kind().to_le_bytes());
    buf[8..16].copy_from_slice(&seq.to_le_bytes());
    let mut at = HEADER;
    let mut put = |b: [u8; 8]| {
        buf[at..at + 8].copy_from_slice(&b);
        at += 8;
    };
    match *m {
        Message::Hello => {}
        Message::Welcome { period, lockstep } => {
            put(period.to_le_bytes());
            put(u64::from(lockstep).to_le_bytes());
        }
        Message::Command { t, s } => {
            put(t.to_le_bytes());
            put(s[0].to_le_bytes());
            put(s[1].to_le_bytes());
        }
        Message::Measurement { ack, k, t, y } => {
            put(ack.to_le_bytes());
            put(k.to_le_bytes());
            put(t.to_le_bytes());
            for v in y {
                put(v.to_le_bytes());
            }
        }
    }
    let crc = crc32fast::hash(&buf[..at]);
    buf[at..at + 4].copy_from_slice(&crc.to_le_bytes());
    at + 4
}

fn word(b: &[u8], i: usize) -> [u8; 8] {
    let mut w = [0u8; 8];
    w.copy_from_slice(&b[HEADER + 8 * i..HEADER + 8 * i + 8]);
    w
}

/// The message and sequence number of the datagram `b`, or why it is refused.
pub fn decode(b: &[u8]) -> Result<(Message, u64), Refused> {
    if b.len() < HEADER + 4 || b[0..4] != MAGIC {
        return Err(Refused::NotOurs);
    }
    if u16::from_le_bytes([b[4], b[5]]) != VERSION {
        return Err(Refused::Version);
    }
    let n = b.len() - 4;
    let crc = u32::from_le_bytes([b[n], b[n + 1], b[n + 2], b[n + 3]]);
    if crc32fast::hash(&b[..n]) != crc {
        return Err(Refused::Checksum);
    }
    let kind = u16::from_le_bytes([b[6], b[7]]);
    let mut s8 = [0u8; 8];
    s8.copy_from_slice(&b[8..16]);
    let seq = u64::from_le_bytes(s8);
    let words = (n - HEADER) / 8;
    if (n - HEADER) % 8 != 0 {
        return Err(Refused::Malformed);
    }
    let f = |i: usize| f64::from_le_bytes(word(b, i));
    let u = |i: usize| u64::from_le_bytes(word(b, i));
    let m = match (kind, words) {
        (1, 0) => Message::Hello,
        (2, 2) => Message::Welcome {
            period: f(0),
            lockstep: u(1) & 1 == 1,
        },
        (3, 3) => Message::Command {
            t: f(0),
            s: [f(1), f(2)],
        },
        (4, 7) => Message::Measurement {
            ack: u(0),
            k: u(1),
            t: f(2),
            y: [f(3), f(4), f(5), f(6)],
        },
        _ => return Err(Refused::Malformed),
    };
    Ok((m, seq))
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn every_kind_round_trips_and_a_flipped_bit_is_refused() {
        let msgs = [
            Message::Hello,
            Message::Welcome {
                period: 1e-3,
                lockstep: true,
            },
            Message::Command {
                t: 0.25,
                s: [0.5, -0.125],
            },
            Message::Measurement {
                ack: 7,
                k: 250,
                t: 0.25,
                y: [0.155, -0.01, 4e5, 3.9e5],
            },
        ];
        let mut buf = [0u8; MAX_LEN];
        for (i, m) in msgs.iter().enumerate() {
            let n = encode(m, 40 + i as u64, &mut buf);
            assert_eq!(decode(&buf[..n]).unwrap(), (*m, 40 + i as u64));
            for bit in [0, 8 * 5, 8 * 9, 8 * (n - 5)] {
                let mut bad = buf;
                bad[bit / 8] ^= 1 << (bit % 8);
                assert!(decode(&bad[..n]).is_err(), "bit {bit} of {m:?}");
            }
            assert!(decode(&buf[..n - 1]).is_err());
        }
        assert_eq!(decode(b"hello world, not ours"), Err(Refused::NotOurs));
    }

    #[test]
    fn the_trailer_is_zlibs_crc32_of_the_bytes_before_it() {
        // docs/udp.md promises zlib's CRC-32, so that a driver in any language can check a datagram:
        // the standard check value, and a Hello's trailer over its 16 header bytes.
        assert_eq!(crc32fast::hash(b"123456789"), 0xCBF4_3926);
        let mut buf = [0u8; MAX_LEN];
        let n = encode(&Message::Hello, 1, &mut buf);
        let trailer = u32::from_le_bytes([buf[n - 4], buf[n - 3], buf[n - 2], buf[n - 1]]);
        assert_eq!(trailer, crc32fast::hash(&buf[..n - 4]));
    }
}
