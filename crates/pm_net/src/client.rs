//! The runner's driver of a rig server ([`UdpIo`]): a hello, then per cycle a read (the server's
//! measurement) and a write (a command datagram).
//!
//! - In lockstep the read waits for the measurement that answers the last command (up to
//!   [`LOCKSTEP_TIMEOUT`]); a server that does not answer ends the run (the safe stop). The loop is then
//!   not paced: the server's answer is its clock.
//! - In real time the read takes the newest measurement that came since the last one, waiting up to one
//!   period. A reading that does not come within the sample is a missed reading: NaN, which the
//!   supervisor treats as a sensor dropout. [`GONE_AFTER`] s of missed readings in a row end the run.
//!
//! Datagrams that fail the checks, come from another peer or are older than the last one taken are
//! counted ([`UdpCounts`]) and ignored. The socket is made at connect; a cycle allocates nothing.

use crate::wire::{decode, encode, Message, MAX_LEN};
use pm_core::error::{Error, Result};
use pm_core::runner::Io;
use std::net::{SocketAddr, ToSocketAddrs, UdpSocket};
use std::os::fd::AsRawFd;
use std::time::{Duration, Instant};

/// How long a lockstep read waits for the server's answer, s.
pub const LOCKSTEP_TIMEOUT: f64 = 1.0;
/// How long a real-time run goes on without a reading before it ends, s.
pub const GONE_AFTER: f64 = 0.5;

/// What a non-blocking receive found.
enum Got {
    Message(Message),
    Ignored,
    Nothing,
}

/// What the driver saw and ignored.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct UdpCounts {
    /// Measurements taken.
    pub readings: u64,
    /// Readings that did not come within their sample (real time).
    pub missed: u64,
    /// Datagrams refused by the checks.
    pub refused: u64,
    /// Valid datagrams from another peer than the server.
    pub foreign: u64,
    /// Measurements older than the newest taken, or answering another command.
    pub stale: u64,
}

/// The runner's driver of a rig server.
#[derive(Debug)]
pub struct UdpIo {
    socket: UdpSocket,
    server: SocketAddr,
    seq: u64,
    lockstep: bool,
    period: f64,
    /// The sequence number the next lockstep measurement must answer.
    expect: u64,
    /// The newest sample taken.
    last_k: Option<u64>,
    last_t: f64,
    missed_in_a_row: u64,
    counts: UdpCounts,
}

fn failed(what: &'static str) -> Error {
    Error::Solver { reason: what }
}

impl UdpIo {
    /// Connects to the rig server at `addr` ("host:port"): sends hellos until a welcome comes (up to
    /// `timeout`).
    pub fn connect(addr: &str, timeout: Duration) -> std::io::Result<Self> {
        let server = addr.to_socket_addrs()?.next().ok_or_else(|| {
            std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                format!("{addr}: no address"),
            )
        })?;
        let local = if server.is_ipv4() {
            "0.0.0.0:0"
        } else {
            "[::]:0"
        };
        let socket = UdpSocket::bind(local)?;
        let mut io = UdpIo {
            socket,
            server,
            seq: 0,
            lockstep: false,
            period: 0.0,
            expect: 0,
            last_k: None,
            last_t: 0.0,
            missed_in_a_row: 0,
            counts: UdpCounts::default(),
        };
        let until = Instant::now() + timeout;
        io.socket.set_nonblocking(true)?;
        let mut buf = [0u8; MAX_LEN];
        while Instant::now() < until {
            io.send(&Message::Hello)?;
            let hello = io.seq;
            let try_until = Instant::now() + Duration::from_millis(200);
            while Instant::now() < try_until {
                match io.receive(&mut buf) {
                    Got::Message(Message::Welcome { period, lockstep }) => {
                        io.period = period;
                        io.lockstep = lockstep;
                        io.expect = hello;
                        return Ok(io);
                    }
                    Got::Nothing => {
                        io.wait(try_until.saturating_duration_since(Instant::now()));
                    }
                    _ => {}
                }
            }
        }
        Err(std::io::Error::new(
            std::io::ErrorKind::TimedOut,
            format!(
                "udp://{addr}: no rig server answered within {:.1} s",
                timeout.as_secs_f64()
            ),
        ))
    }

    /// True if the server advances one sample per command.
    pub fn lockstep(&self) -> bool {
        self.lockstep
    }

    /// What the driver saw and ignored.
    pub fn counts(&self) -> UdpCounts {
        self.counts
    }

    fn send(&mut self, m: &Message) -> std::io::Result<()> {
        let mut buf = [0u8; MAX_LEN];
        self.seq += 1;
        let n = encode(m, self.seq, &mut buf);
        self.socket.send_to(&buf[..n], self.server).map(|_| ())
    }

    /// The next datagram already there (the socket does not block): a valid one from the server, one
    /// ignored (refused or foreign, counted), or none.
    fn receive(&mut self, buf: &mut [u8; MAX_LEN]) -> Got {
        let Ok((n, from)) = self.socket.recv_from(buf) else {
            return Got::Nothing;
        };
        if from != self.server {
            self.counts.foreign += 1;
            return Got::Ignored;
        }
        match decode(&buf[..n]) {
            Ok((m, _)) => Got::Message(m),
            Err(_) => {
                self.counts.refused += 1;
                Got::Ignored
            }
        }
    }

    /// Waits up to `d` for a datagram (`ppoll`: the kernel's high-resolution timer, not the socket
    /// timeout's scheduler ticks); true if one is there.
    fn wait(&self, d: Duration) -> bool {
        let mut fd = libc::pollfd {
            fd: self.socket.as_raw_fd(),
            events: libc::POLLIN,
            revents: 0,
        };
        let ts = libc::timespec {
            tv_sec: d.as_secs() as libc::time_t,
            tv_nsec: libc::c_long::from(d.subsec_nanos() as i32),
        };
        // SAFETY: one valid pollfd and a valid timespec; no signal mask.
        #[allow(unsafe_code)]
        let r = unsafe { libc::ppoll(&mut fd, 1, &ts, std::ptr::null()) };
        r > 0
    }

    fn read_lockstep(&mut self) -> Result<[f64; 4]> {
        let until = Instant::now() + Duration::from_secs_f64(LOCKSTEP_TIMEOUT);
        let mut buf = [0u8; MAX_LEN];
        loop {
            match self.receive(&mut buf) {
                Got::Message(Message::Measurement { ack, k, t, y }) if ack == self.expect => {
                    self.take(k, t);
                    return Ok(y);
                }
                Got::Message(_) => self.counts.stale += 1,
                Got::Ignored => {}
                Got::Nothing => {
                    let left = until.saturating_duration_since(Instant::now());
                    if left.is_zero() || !self.wait(left) {
                        return Err(failed(
                            "udp: the rig server did not answer within 1 s (is it gone?)",
                        ));
                    }
                }
            }
        }
    }

    fn read_realtime(&mut self) -> Result<[f64; 4]> {
        let until = Instant::now() + Duration::from_secs_f64(self.period);
        let mut buf = [0u8; MAX_LEN];
        let mut newest: Option<(u64, f64, [f64; 4])> = None;
        loop {
            match self.receive(&mut buf) {
                Got::Message(Message::Measurement { k, t, y, .. }) => {
                    let old = self.last_k.is_some_and(|l| k <= l)
                        || newest.is_some_and(|(n, _, _)| k <= n);
                    if old {
                        self.counts.stale += 1;
                    } else {
                        newest = Some((k, t, y));
                    }
                }
                Got::Message(_) => self.counts.stale += 1,
                Got::Ignored => {}
                // Everything there is taken: the newest, or wait for the rest of the sample.
                Got::Nothing if newest.is_some() => break,
                Got::Nothing => {
                    let left = until.saturating_duration_since(Instant::now());
                    if left.is_zero() || !self.wait(left) {
                        break;
                    }
                }
            }
        }
        match newest {
            Some((k, t, y)) => {
                self.take(k, t);
                Ok(y)
            }
            None => {
                self.counts.missed += 1;
                self.missed_in_a_row += 1;
                if self.missed_in_a_row as f64 * self.period >= GONE_AFTER {
                    return Err(failed(
                        "udp: no reading from the rig server for 0.5 s (is it gone?)",
                    ));
                }
                Ok([f64::NAN; 4])
            }
        }
    }

    fn take(&mut self, k: u64, t: f64) {
        self.last_k = Some(k);
        self.last_t = t;
        self.missed_in_a_row = 0;
        self.counts.readings += 1;
    }
}

impl Io for UdpIo {
    fn read(&mut self) -> Result<[f64; 4]> {
        if self.lockstep {
            self.read_lockstep()
        } else {
            self.read_realtime()
        }
    }

    fn write(&mut self, command: [f64; 2]) -> Result<()> {
        let t = self.last_t;
        self.send(&Message::Command { t, s: command })
            .map_err(|_| failed("udp: could not send the command"))?;
        self.expect = self.seq;
        Ok(())
    }

    fn paced(&self) -> bool {
        !self.lockstep
    }

    fn period(&self) -> Option<f64> {
        Some(self.period)
    }
}
