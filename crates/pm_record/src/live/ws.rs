//! The WebSocket of the live view (RFC 6455), as much as a server of the Foxglove protocol needs: the
//! opening handshake (SHA-1 and base64 of the key, the `foxglove.websocket.v1` subprotocol), unmasked
//! frames to the viewer, masked frames from it (text, binary, ping, close; continuation frames joined).

use std::io::{self, Read, Write};

/// The subprotocol of the Foxglove WebSocket protocol.
pub const SUBPROTOCOL: &str = "foxglove.websocket.v1";
/// The longest opening request a viewer may send, bytes.
const MAX_REQUEST: usize = 16 << 10;
/// The longest message a viewer may send (its subscribe requests are a few hundred bytes).
pub const MAX_INCOMING: usize = 1 << 20;

/// A frame's opcode.
pub const TEXT: u8 = 0x1;
/// A binary frame.
pub const BINARY: u8 = 0x2;
/// A close frame.
pub const CLOSE: u8 = 0x8;
/// A ping.
pub const PING: u8 = 0x9;
/// A pong.
pub const PONG: u8 = 0xA;

/// SHA-1 (FIPS 180-4) of `data`: only for the handshake's accept key.
fn sha1(data: &[u8]) -> [u8; 20] {
    let mut h: [u32; 5] = [
        0x6745_2301,
        0xEFCD_AB89,
        0x98BA_DCFE,
        0x1032_5476,
        0xC3D2_E1F0,
    ];
    let mut msg = data.to_vec();
    msg.push(0x80);
    while msg.len() % 64 != 56 {
        msg.push(0);
    }
    msg.extend_from_slice(&((data.len() as u64) * 8).to_be_bytes());
    for block in msg.chunks_exact(64) {
        let mut w = [0u32; 80];
        for (i, c) in block.chunks_exact(4).enumerate() {
            w[i] = u32::from_be_bytes([c[0], c[1], c[2], c[3]]);
        }
        for i in 16..80 {
            w[i] = (w[i - 3] ^ w[i - 8] ^ w[i - 14] ^ w[i - 16]).rotate_left(1);
        }
        let [mut a, mut b, mut c, mut d, mut e] = h;
        for (i, wi) in w.iter().enumerate() {
            let (f, k) = match i {
                0..=19 => ((b & c) | (!b & d), 0x5A82_7999),
                20..=39 => (b ^ c ^ d, 0x6ED9_EBA1),
                40..=59 => ((b & c) | (b & d) | (c & d), 0x8F1B_BCDC),
                _ => (b ^ c ^ d, 0xCA62_C1D6),
            };
            let t = a
                .rotate_left(5)
                .wrapping_add(f)
                .wrapping_add(e)
                .wrapping_add(k)
                .wrapping_add(*wi);
            (e, d, c, b, a) = (d, c, b.rotate_left(30), a, t);
        }
        for (x, y) in h.iter_mut().zip([a, b, c, d, e]) {
            *x = x.wrapping_add(y);
        }
    }
    let mut out = [0u8; 20];
    for (o, x) in out.chunks_exact_mut(4).zip(h) {
        o.copy_from_slice(&x.to_be_bytes());
    }
    out
}

/// Standard base64 with padding.
fn base64(data: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::new();
    for c in data.chunks(3) {
        let n = (u32::from(c[0]) << 16)
            | (u32::from(*c.get(1).unwrap_or(&0)) << 8)
            | u32::from(*c.get(2).unwrap_or(&0));
        for i in 0..4 {
            if i <= c.len() {
                s.push(char::from(A[(n >> (18 - 6 * i)) as usize & 63]));
            } else {
                s.push('=');
            }
        }
    }
    s
}

/// The `Sec-WebSocket-Accept` value of a key.
pub fn accept_key(key: &str) -> String {
    base64(&sha1(
        format!("{key}258EAFA5-E914-47DA-95CA-C5AB0DC85B11").as_bytes(),
    ))
}

fn header<'a>(request: &'a str, name: &str) -> Option<&'a str> {
    request.lines().skip(1).find_map(|l| {
        let (k, v) = l.split_once(':')?;
        k.trim().eq_ignore_ascii_case(name).then(|| v.trim())
    })
}

/// Reads the viewer's opening request and answers it: 101 with the accept key (and the Foxglove
/// subprotocol when the viewer offers it), or 400 / 503 (`refuse`: the reason) and an error.
pub fn handshake<S: Read + Write>(s: &mut S, refuse: Option<&str>) -> io::Result<()> {
    let mut req = Vec::new();
    let mut byte = [0u8; 1];
    while !req.ends_with(b"\r\n\r\n") {
        if req.len() >= MAX_REQUEST || s.read(&mut byte)? == 0 {
            return Err(io::Error::other(
                "the viewer's opening request is cut short",
            ));
        }
        req.push(byte[0]);
    }
    let req = String::from_utf8_lossy(&req);
    let key = header(&req, "sec-websocket-key");
    let upgrade = header(&req, "upgrade").is_some_and(|u| u.eq_ignore_ascii_case("websocket"));
    let (status, why) = match (refuse, key, upgrade) {
        (Some(why), _, _) => ("503 Service Unavailable", why),
        (None, Some(_), true) => ("", ""),
        _ => ("400 Bad Request", "not a WebSocket request"),
    };
    if !status.is_empty() {
        let body = format!("pm-axis live view: {why}\n");
        write!(
            s,
            "HTTP/1.1 {status}\r\nContent-Type: text/plain\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{body}",
            body.len()
        )?;
        return Err(io::Error::other(why.to_string()));
    }
    let key = key.unwrap_or_default();
    let offered = header(&req, "sec-websocket-protocol")
        .is_some_and(|p| p.split(',').any(|x| x.trim() == SUBPROTOCOL));
    let protocol = if offered {
        format!("Sec-WebSocket-Protocol: {SUBPROTOCOL}\r\n")
    } else {
        String::new()
    };
    write!(
        s,
        "HTTP/1.1 101 Switching Protocols\r\nUpgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Accept: {}\r\n{protocol}\r\n",
        accept_key(key)
    )?;
    s.flush()
}

/// A client's side of the opening handshake (for tests and tools: what a viewer sends): the request
/// for `host` with the Foxglove subprotocol, then the server's answer up to its blank line, returned.
pub fn client_handshake<S: Read + Write>(s: &mut S, host: &str) -> io::Result<String> {
    write!(
        s,
        "GET / HTTP/1.1\r\nHost: {host}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n\
         Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\
         Sec-WebSocket-Protocol: {SUBPROTOCOL}\r\n\r\n"
    )?;
    let mut head = Vec::new();
    let mut b = [0u8; 1];
    while !head.ends_with(b"\r\n\r\n") {
        if head.len() >= MAX_REQUEST || s.read(&mut b)? == 0 {
            return Err(io::Error::other("the server's answer is cut short"));
        }
        head.push(b[0]);
    }
    Ok(String::from_utf8_lossy(&head).into_owned())
}

/// Appends a client frame (FIN, masked with the key 0, which leaves the payload as is) of `opcode`.
pub fn client_frame(out: &mut Vec<u8>, opcode: u8, payload: &[u8]) {
    let at = out.len();
    frame(out, opcode, payload);
    // The mask bit and a zero key after the length.
    out[at + 1] |= 0x80;
    let key_at = at
        + 2
        + match payload.len() {
            n if n < 126 => 0,
            n if n <= 0xFFFF => 2,
            _ => 8,
        };
    out.splice(key_at..key_at, [0u8; 4]);
}

/// Appends a server frame (FIN, unmasked) of `opcode` with `payload` to `out`.
pub fn frame(out: &mut Vec<u8>, opcode: u8, payload: &[u8]) {
    out.push(0x80 | opcode);
    let n = payload.len();
    if n < 126 {
        out.push(n as u8);
    } else if n <= 0xFFFF {
        out.push(126);
        out.extend_from_slice(&(n as u16).to_be_bytes());
    } else {
        out.push(127);
        out.extend_from_slice(&(n as u64).to_be_bytes());
    }
    out.extend_from_slice(payload);
}

/// Reads the viewer's next message (continuation frames joined): its opcode and payload, unmasked.
/// Control frames (ping, close) come back as they arrive.
pub fn read_message<R: Read>(r: &mut R) -> io::Result<(u8, Vec<u8>)> {
    let mut data = Vec::new();
    let mut first = None;
    loop {
        let mut h = [0u8; 2];
        r.read_exact(&mut h)?;
        let (fin, op) = (h[0] & 0x80 != 0, h[0] & 0x0F);
        let mut n = u64::from(h[1] & 0x7F);
        if n == 126 {
            let mut b = [0u8; 2];
            r.read_exact(&mut b)?;
            n = u64::from(u16::from_be_bytes(b));
        } else if n == 127 {
            let mut b = [0u8; 8];
            r.read_exact(&mut b)?;
            n = u64::from_be_bytes(b);
        }
        let mut mask = [0u8; 4];
        if h[1] & 0x80 != 0 {
            r.read_exact(&mut mask)?;
        }
        if n > (MAX_INCOMING - data.len()) as u64 {
            return Err(io::Error::other("a viewer's message is too long"));
        }
        let at = data.len();
        data.resize(at + n as usize, 0);
        r.read_exact(&mut data[at..])?;
        for (i, b) in data[at..].iter_mut().enumerate() {
            *b ^= mask[i % 4];
        }
        if op >= CLOSE {
            return Ok((op, data.split_off(at)));
        }
        let op = *first.get_or_insert(op);
        if fin {
            return Ok((op, data));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_accept_key_of_the_rfc_example() {
        // RFC 6455, section 1.3.
        assert_eq!(
            accept_key("dGhlIHNhbXBsZSBub25jZQ=="),
            "s3pPLMBiTxaQ9kYGzzhZRbK+xOo="
        );
        assert_eq!(base64(b"ab"), "YWI=");
    }

    #[test]
    fn a_masked_fragmented_message_is_joined() {
        let mask = [1u8, 2, 3, 4];
        let mut wire = Vec::new();
        for (fin_op, part) in [(TEXT, &b"hel"[..]), (0x80, &b"lo"[..])] {
            wire.push(fin_op);
            wire.push(0x80 | part.len() as u8);
            wire.extend_from_slice(&mask);
            wire.extend(part.iter().enumerate().map(|(i, b)| b ^ mask[i % 4]));
        }
        let (op, data) = read_message(&mut &wire[..]).unwrap_or_default();
        assert_eq!((op, &data[..]), (TEXT, &b"hello"[..]));
        let mut out = Vec::new();
        frame(&mut out, BINARY, &[7u8; 300]);
        assert_eq!(&out[..4], &[0x82, 126, 1, 44]);
    }
}
