//! The live view's server on its own (`pm_record::live`): the handshake and the advertised channels, a
//! subscription and an unsubscription, a message to a subscribed viewer only, a request that is not
//! WebSocket refused with 400, and one viewer more than [`MAX_VIEWERS`] refused with 503 while the others
//! are served.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

use pm_record::live::ws::{self, client_frame, client_handshake, read_message};
use pm_record::live::{LiveServer, LIVE_RATE_HZ, MAX_VIEWERS};
use pm_record::topics::TOPICS;
use std::io::{Read, Write};
use std::net::TcpStream;
use std::time::Duration;

fn viewer(addr: &str) -> (TcpStream, String) {
    let mut s = TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    let head = client_handshake(&mut s, addr).unwrap();
    (s, head)
}

/// Sends `text` and a ping; the next frame must be the pong (the server has then handled the text, and
/// sent nothing before it).
fn request(s: &mut TcpStream, text: &str) {
    let mut f = Vec::new();
    client_frame(&mut f, ws::TEXT, text.as_bytes());
    client_frame(&mut f, ws::PING, b"p");
    s.write_all(&f).unwrap();
    assert_eq!(read_message(s).unwrap(), (ws::PONG, b"p".to_vec()));
}

#[test]
fn a_viewer_gets_what_it_subscribes_to_and_nothing_else() {
    let server = LiveServer::start("127.0.0.1:0", "pm-axis test", 1e-3).unwrap();
    // A 1 kHz loop goes live every 5th cycle: 200 Hz, LIVE_RATE_HZ.
    assert_eq!(server.every(), 5);
    assert_eq!(LIVE_RATE_HZ, 200.0);
    let addr = server.addr().to_string();
    let (mut s, head) = viewer(&addr);
    assert!(
        head.starts_with("HTTP/1.1 101") && head.contains(ws::SUBPROTOCOL),
        "{head}"
    );
    let (op, info) = read_message(&mut s).unwrap();
    assert_eq!(op, ws::TEXT);
    assert!(String::from_utf8(info)
        .unwrap()
        .contains("\"name\":\"pm-axis test\""));
    let (_, adv) = read_message(&mut s).unwrap();
    let adv = String::from_utf8(adv).unwrap();
    for (i, t) in TOPICS.iter().enumerate() {
        let channel = format!("\"id\":{},\"topic\":\"{}\"", i + 1, t.name);
        assert_eq!(
            adv.contains(&channel),
            t.name != "/pm_axis/truth",
            "{channel}"
        );
    }
    let (measurement, command) = (0, 1);
    request(
        &mut s,
        r#"{"op":"subscribe","subscriptions":[{"id":3,"channelId":1}]}"#,
    );
    server.publish(command, 5, r#"{"t":0.0,"s_l":0.1,"s_r":0.2}"#);
    server.publish(measurement, 7, r#"{"t":0.0}"#);
    let (op, m) = read_message(&mut s).unwrap();
    assert_eq!((op, m[0]), (ws::BINARY, 1));
    assert_eq!(u32::from_le_bytes(m[1..5].try_into().unwrap()), 3);
    assert_eq!(u64::from_le_bytes(m[5..13].try_into().unwrap()), 7);
    assert_eq!(&m[13..], br#"{"t":0.0}"#);
    request(&mut s, r#"{"op":"unsubscribe","subscriptionIds":[3]}"#);
    server.publish(measurement, 8, r#"{"t":0.001}"#);
    // Nothing more comes: a ping's pong is the next frame.
    request(&mut s, "not json");
    let v = server.viewers();
    assert_eq!((v.len(), v[0].sent, v[0].dropped), (1, 1, 0));
}

#[test]
fn a_request_that_is_not_websocket_and_one_viewer_too_many_are_refused() {
    let mut server = LiveServer::start("127.0.0.1:0", "pm-axis test", 1e-3).unwrap();
    let addr = server.addr().to_string();
    let mut plain = TcpStream::connect(&addr).unwrap();
    plain
        .write_all(b"GET / HTTP/1.1\r\nHost: x\r\n\r\n")
        .unwrap();
    let mut answer = String::new();
    plain.read_to_string(&mut answer).unwrap();
    assert!(answer.starts_with("HTTP/1.1 400"), "{answer}");

    let mut held: Vec<TcpStream> = Vec::new();
    for _ in 0..MAX_VIEWERS {
        let (mut s, head) = viewer(&addr);
        assert!(head.starts_with("HTTP/1.1 101"));
        read_message(&mut s).unwrap();
        read_message(&mut s).unwrap(); // registered once it has advertised
        held.push(s);
    }
    // The last one was registered after its advertise was sent: wait until all are.
    for _ in 0..500 {
        if server.viewers().len() == MAX_VIEWERS {
            break;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    assert_eq!(server.viewers().len(), MAX_VIEWERS);
    let (_, head) = viewer(&addr);
    assert!(head.starts_with("HTTP/1.1 503"), "{head}");
    server.stop();
    // Stopped: every viewer's connection is closed.
    for s in &mut held {
        let mut rest = Vec::new();
        if let Err(e) = s.read_to_end(&mut rest) {
            assert!(
                !matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ),
                "{e}"
            );
        }
    }
}
