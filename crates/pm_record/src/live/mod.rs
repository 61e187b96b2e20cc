//! The live view of a run (docs/runner.md, "Watching a run live"): a Foxglove WebSocket server
//! (`foxglove.websocket.v1`, what Foxglove and Lichtblick connect to) that advertises the
//! recording's topics with their JSON schemas and streams their messages while the loop runs.
//!
//! The loop is untouched: it copies each cycle into its ring as before. The ring's writer thread encodes
//! a cycle's messages (the very bytes of the recording) and hands those of every [`LiveServer::every`]-th
//! cycle (at most [`LIVE_RATE_HZ`] per topic), [`BATCH_CYCLES`] of them together as one [`Batch`], to
//! each viewer's bounded queue without waiting; a viewer whose queue is full (it reads too slowly, or not
//! at all) loses that batch's messages, counted for it. Each
//! viewer has two threads of its own (its requests, its socket's writes): a stalled viewer stalls only
//! them. At most [`MAX_VIEWERS`] at once.

mod request;
pub mod ws;

use crate::topics::{json_schema, TOPICS, TRUTH};
use request::Request;
use std::io::{self, Write};
use std::net::{Shutdown, SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, SyncSender, TrySendError};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::Duration;

/// The address `--live` listens on without one: this machine only.
pub const DEFAULT_ADDR: &str = "127.0.0.1:8765";
/// The most messages per second the live view sends per topic (the cycles are decimated to it; the
/// recording keeps every cycle): the NMPC's rate, plenty for a plot.
pub const LIVE_RATE_HZ: f64 = 200.0;
/// Viewers served at once (one more is answered 503).
pub const MAX_VIEWERS: usize = 32;
/// The live cycles the ring's writer hands over at a time, as one [`Batch`] (20 ms at 200 Hz): one queue
/// entry, one wake-up of a viewer's thread and one socket write per viewer and batch.
pub const BATCH_CYCLES: u32 = 4;
/// The batches a viewer's queue holds (1.7 s: some 2000 messages of the runner's six topics, 350 kB).
pub const QUEUE: usize = 85;
/// The kernel's send buffer of a viewer's socket, bytes: with the queue, what a stalled viewer may hold
/// back before its messages are dropped (set, it also stops the kernel from growing it to megabytes).
pub const SOCKET_BUFFER: i32 = 64 << 10;

/// Sets a viewer socket's send buffer to [`SOCKET_BUFFER`] (best effort: the kernel's default otherwise).
#[allow(unsafe_code)]
fn limit_send_buffer(s: &TcpStream) {
    use std::os::fd::AsRawFd;
    let v: libc::c_int = SOCKET_BUFFER;
    // SAFETY: `s` is an open socket; the option value is a c_int of the size passed.
    unsafe {
        libc::setsockopt(
            s.as_raw_fd(),
            libc::SOL_SOCKET,
            libc::SO_SNDBUF,
            (&v as *const libc::c_int).cast(),
            std::mem::size_of::<libc::c_int>() as libc::socklen_t,
        );
    }
}

/// One message of the live view: its topic index in [`TOPICS`], log time (ns), JSON.
struct Message {
    topic: usize,
    log: u64,
    json: Box<[u8]>,
}

/// Messages handed to the viewers together ([`BATCH_CYCLES`] cycles' worth from the ring's writer): one
/// queue entry, one wake-up and one socket write per viewer and batch, not per message.
#[derive(Default)]
pub struct Batch {
    messages: Vec<Message>,
}

impl Batch {
    /// Adds a message on the topic of index `topic` of [`TOPICS`] at log time `log` (ns).
    pub fn push(&mut self, topic: usize, log: u64, json: &str) {
        self.messages.push(Message {
            topic,
            log,
            json: json.as_bytes().into(),
        });
    }

    /// True when it holds no message.
    pub fn is_empty(&self) -> bool {
        self.messages.is_empty()
    }
}

/// What a viewer got: its address, the messages sent to it and those dropped for it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ViewerStats {
    /// The viewer's address.
    pub peer: String,
    /// Messages written to its socket.
    pub sent: u64,
    /// Messages on its subscribed topics that its full queue could not take.
    pub dropped: u64,
}

struct Viewer {
    peer: String,
    tx: SyncSender<Arc<Batch>>,
    /// Per topic: the viewer's subscription id (None: not subscribed).
    subs: Arc<Mutex<Vec<Option<u32>>>>,
    sent: Arc<AtomicU64>,
    dropped: AtomicU64,
    stream: TcpStream,
}

impl Viewer {
    fn stats(&self) -> ViewerStats {
        ViewerStats {
            peer: self.peer.clone(),
            sent: self.sent.load(Ordering::Relaxed),
            dropped: self.dropped.load(Ordering::Relaxed),
        }
    }
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

struct Shared {
    viewers: Mutex<Vec<Viewer>>,
    /// Viewers that have gone, their counts kept for the run's summary.
    gone: Mutex<Vec<ViewerStats>>,
    stop: AtomicBool,
    name: String,
}

/// The live view's server (see the module doc).
pub struct LiveServer {
    addr: SocketAddr,
    shared: Arc<Shared>,
    accept: Option<JoinHandle<()>>,
    every: u64,
}

/// A JSON string literal of `s`.
fn quoted(s: &str) -> String {
    let mut out = String::with_capacity(s.len() + 2);
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c if u32::from(c) < 0x20 => out.push_str(&format!("\\u{:04x}", u32::from(c))),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

/// The topics the live view advertises: the runner's (every topic but the simulation's truth).
fn live_topics() -> impl Iterator<Item = usize> {
    (0..TOPICS.len()).filter(|&i| i != TRUTH)
}

/// The `advertise` message: channel id = topic index + 1.
fn advertise() -> String {
    let channels: Vec<String> = live_topics()
        .map(|i| {
            let t = &TOPICS[i];
            format!(
                "{{\"id\":{},\"topic\":{},\"encoding\":\"json\",\"schemaName\":{},\"schema\":{},\"schemaEncoding\":\"jsonschema\"}}",
                i + 1,
                quoted(t.name),
                quoted(t.schema),
                quoted(&json_schema(t))
            )
        })
        .collect();
    format!(
        "{{\"op\":\"advertise\",\"channels\":[{}]}}",
        channels.join(",")
    )
}

fn send_text(w: &Mutex<TcpStream>, op: u8, text: &[u8]) -> io::Result<()> {
    let mut f = Vec::with_capacity(text.len() + 10);
    ws::frame(&mut f, op, text);
    lock(w).write_all(&f)
}

/// A viewer's connection: the handshake, the server's info and channels, then its requests until it
/// closes; its writes in a thread of their own.
fn serve(mut stream: TcpStream, shared: Arc<Shared>) -> io::Result<()> {
    let peer = stream
        .peer_addr()
        .map_or_else(|_| "?".into(), |a| a.to_string());
    stream.set_read_timeout(Some(Duration::from_secs(5)))?;
    let full = lock(&shared.viewers).len() >= MAX_VIEWERS;
    ws::handshake(&mut stream, full.then_some("too many viewers"))?;
    stream.set_read_timeout(None)?;
    stream.set_nodelay(true)?;
    limit_send_buffer(&stream);
    let writer = Arc::new(Mutex::new(stream.try_clone()?));
    let info = format!(
        "{{\"op\":\"serverInfo\",\"name\":{},\"capabilities\":[],\"supportedEncodings\":[\"json\"],\"metadata\":{{}},\"sessionId\":{}}}",
        quoted(&shared.name),
        quoted(&peer)
    );
    send_text(&writer, ws::TEXT, info.as_bytes())?;
    send_text(&writer, ws::TEXT, advertise().as_bytes())?;
    let (tx, rx) = mpsc::sync_channel(QUEUE);
    let subs = Arc::new(Mutex::new(vec![None; TOPICS.len()]));
    let sent = Arc::new(AtomicU64::new(0));
    {
        let (w, s, n, sh) = (writer.clone(), subs.clone(), sent.clone(), shared.clone());
        std::thread::Builder::new()
            .name("pm-axis-live-tx".into())
            .spawn(move || send_loop(&rx, &w, &s, &n, &sh))?;
    }
    lock(&shared.viewers).push(Viewer {
        peer: peer.clone(),
        tx,
        subs: subs.clone(),
        sent,
        dropped: AtomicU64::new(0),
        stream: stream.try_clone()?,
    });
    let ended = requests(&mut stream, &writer, &subs);
    let mut v = lock(&shared.viewers);
    if let Some(i) = v.iter().position(|x| x.peer == peer) {
        let gone = v.swap_remove(i);
        lock(&shared.gone).push(gone.stats());
    }
    ended
}

/// A viewer's requests until it closes or the server stops.
fn requests(
    stream: &mut TcpStream,
    writer: &Mutex<TcpStream>,
    subs: &Mutex<Vec<Option<u32>>>,
) -> io::Result<()> {
    loop {
        let (op, data) = ws::read_message(stream)?;
        match op {
            ws::TEXT => match request::request(&String::from_utf8_lossy(&data)) {
                Request::Subscribe(pairs) => {
                    let mut s = lock(subs);
                    for (id, channel) in pairs {
                        let topic = (channel as usize).wrapping_sub(1);
                        if live_topics().any(|t| t == topic) {
                            s[topic] = Some(id);
                        }
                    }
                }
                Request::Unsubscribe(ids) => {
                    for s in lock(subs).iter_mut() {
                        if s.is_some_and(|x| ids.contains(&x)) {
                            *s = None;
                        }
                    }
                }
                Request::Other => {}
            },
            ws::PING => send_text(writer, ws::PONG, &data)?,
            ws::CLOSE => {
                let _ = send_text(writer, ws::CLOSE, &data);
                return Ok(());
            }
            _ => {}
        }
    }
}

/// The most bytes a viewer's thread gathers from its queue into one socket write.
const WRITE_BYTES: usize = 64 << 10;

/// Appends to `f` the Message Data frames (opcode 1, subscription id, log time, the JSON) of the
/// messages of `b` on the topics of `subs`; returns how many.
fn frames(f: &mut Vec<u8>, payload: &mut Vec<u8>, b: &Batch, subs: &[Option<u32>]) -> u64 {
    let mut n = 0;
    for m in &b.messages {
        let Some(id) = subs[m.topic] else {
            continue;
        };
        payload.clear();
        payload.push(0x01);
        payload.extend_from_slice(&id.to_le_bytes());
        payload.extend_from_slice(&m.log.to_le_bytes());
        payload.extend_from_slice(&m.json);
        ws::frame(f, ws::BINARY, payload);
        n += 1;
    }
    n
}

/// A viewer's writes: the messages of its queue's cycles on the topics it subscribes to, what has
/// queued up gathered into one write (up to [`WRITE_BYTES`]).
fn send_loop(
    rx: &Receiver<Arc<Batch>>,
    writer: &Mutex<TcpStream>,
    subs: &Mutex<Vec<Option<u32>>>,
    sent: &AtomicU64,
    shared: &Shared,
) {
    let mut payload = Vec::with_capacity(1024);
    let mut f = Vec::with_capacity(WRITE_BYTES + 4096);
    loop {
        let b = match rx.recv_timeout(Duration::from_millis(200)) {
            Ok(b) => b,
            Err(RecvTimeoutError::Timeout) if !shared.stop.load(Ordering::Acquire) => continue,
            Err(_) => return,
        };
        f.clear();
        let subs_now = lock(subs).clone();
        let mut n = frames(&mut f, &mut payload, &b, &subs_now);
        while f.len() < WRITE_BYTES {
            match rx.try_recv() {
                Ok(b) => n += frames(&mut f, &mut payload, &b, &subs_now),
                Err(_) => break,
            }
        }
        if n == 0 {
            continue;
        }
        if lock(writer).write_all(&f).is_err() {
            return;
        }
        sent.fetch_add(n, Ordering::Relaxed);
    }
}

impl LiveServer {
    /// Listens on `addr` (`HOST:PORT`; port 0 picks a free one) and serves viewers in the background,
    /// for a loop of `period` s: every cycle whose index is a multiple of [`LiveServer::every`] goes live,
    /// at most [`LIVE_RATE_HZ`].
    pub fn start(addr: &str, name: &str, period: f64) -> Result<Self, String> {
        let listener =
            TcpListener::bind(addr).map_err(|e| format!("live: cannot listen on {addr}: {e}"))?;
        let local = listener
            .local_addr()
            .map_err(|e| format!("live: cannot listen on {addr}: {e}"))?;
        listener
            .set_nonblocking(true)
            .map_err(|e| format!("live: cannot listen on {addr}: {e}"))?;
        let shared = Arc::new(Shared {
            viewers: Mutex::new(Vec::new()),
            gone: Mutex::new(Vec::new()),
            stop: AtomicBool::new(false),
            name: name.to_string(),
        });
        let sh = shared.clone();
        let accept = std::thread::Builder::new()
            .name("pm-axis-live".into())
            .spawn(move || accept_loop(&listener, &sh))
            .map_err(|e| format!("live: cannot start its thread: {e}"))?;
        Ok(LiveServer {
            addr: local,
            shared,
            accept: Some(accept),
            every: (1.0 / (period * LIVE_RATE_HZ)).round().max(1.0) as u64,
        })
    }

    /// The address it listens on.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// The decimation: a cycle `k` goes live when `k % every == 0`.
    pub fn every(&self) -> u64 {
        self.every
    }

    /// Hands one message to every viewer subscribed to its topic (a batch of one, see
    /// [`LiveServer::publish_batch`]).
    pub fn publish(&self, topic: usize, log: u64, json: &str) {
        let mut b = Batch::default();
        b.push(topic, log, json);
        self.publish_batch(b);
    }

    /// Hands a batch of messages to every viewer subscribed to any of their topics, without
    /// waiting: a full queue drops them (the messages on the viewer's topics counted for it).
    pub fn publish_batch(&self, b: Batch) {
        let viewers = lock(&self.shared.viewers);
        let mut batch: Option<Arc<Batch>> = None;
        let mut b = Some(b);
        for v in viewers.iter() {
            let wanted = {
                let subs = lock(&v.subs);
                let msgs = batch
                    .as_deref()
                    .or(b.as_ref())
                    .map_or(&[][..], |x| &x.messages[..]);
                msgs.iter().filter(|m| subs[m.topic].is_some()).count() as u64
            };
            if wanted == 0 {
                continue;
            }
            let shared = batch.get_or_insert_with(|| Arc::new(b.take().unwrap_or_default()));
            if let Err(TrySendError::Full(_)) = v.tx.try_send(shared.clone()) {
                v.dropped.fetch_add(wanted, Ordering::Relaxed);
            }
        }
    }

    /// Every viewer of this server so far: those connected, then those gone.
    pub fn viewers(&self) -> Vec<ViewerStats> {
        let mut out: Vec<ViewerStats> = lock(&self.shared.viewers)
            .iter()
            .map(Viewer::stats)
            .collect();
        out.extend(lock(&self.shared.gone).iter().cloned());
        out
    }

    /// Stops serving: closes every viewer's connection and the listener.
    pub fn stop(&mut self) {
        self.shared.stop.store(true, Ordering::Release);
        for v in lock(&self.shared.viewers).iter() {
            let _ = v.stream.shutdown(Shutdown::Both);
        }
        if let Some(t) = self.accept.take() {
            let _ = t.join();
        }
    }
}

impl Drop for LiveServer {
    fn drop(&mut self) {
        self.stop();
    }
}

fn accept_loop(listener: &TcpListener, shared: &Arc<Shared>) {
    while !shared.stop.load(Ordering::Acquire) {
        match listener.accept() {
            Ok((stream, _)) => {
                let sh = shared.clone();
                let _ = stream.set_nonblocking(false);
                let _ = std::thread::Builder::new()
                    .name("pm-axis-live-rx".into())
                    .spawn(move || serve(stream, sh));
            }
            Err(_) => std::thread::sleep(Duration::from_millis(20)),
        }
    }
}
