//! The rig server (`pm-axis rig-server`): a scenario's simulated rig (`simulation::ScenarioRig`: truth
//! plant, sensors, faults) behind a UDP socket.
//!
//! - **Lockstep** (`--lockstep`): a hello starts the run afresh and is answered by a welcome and the
//!   measurement of sample 0; each command then advances the rig by one sample and is answered by the
//!   next sample's measurement. A run over UDP thus reproduces the in-process run (`SimIO`) exactly.
//! - **Real time**: the rig runs on the server's own clock, one sample per period on absolute deadlines,
//!   from the first hello on. Each sample it sends the measurement to the client and applies the newest
//!   command received (held until the next one).
//!
//! Only the client of the last hello is served; datagrams that fail the checks, come from another peer
//! or repeat an older sequence number are counted and ignored.

use crate::wire::{decode, encode, Message, MAX_LEN};
use pm_core::cancel::Cancel;
use pm_core::error::{Error, Result};
use pm_core::scenario::SimConfig;
use pm_core::simulation::ScenarioRig;
use pm_core::trajectory::Reference;
use std::net::{SocketAddr, UdpSocket};
use std::time::{Duration, Instant};

/// What the server saw.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ServerCounts {
    /// Hellos (runs started).
    pub hellos: u64,
    /// Commands applied.
    pub commands: u64,
    /// Measurements sent.
    pub measurements: u64,
    /// Datagrams refused by the checks (magic, version, checksum, layout).
    pub refused: u64,
    /// Valid datagrams from a peer that is not the client.
    pub foreign: u64,
    /// Commands with a sequence number not newer than the last one applied.
    pub stale: u64,
}

/// A scenario's rig served over UDP.
pub struct RigServer {
    socket: UdpSocket,
    cfg: SimConfig,
    reference: Reference,
    lockstep: bool,
    counts: ServerCounts,
}

/// The core's error for a socket call that failed (the core's errors carry a static reason).
fn io(what: &'static str) -> impl FnOnce(std::io::Error) -> Error {
    move |_| Error::Solver { reason: what }
}

impl RigServer {
    /// Binds `addr` (port 0: any free port) for the rig of `cfg` started for `reference`.
    pub fn bind(
        cfg: &SimConfig,
        reference: &Reference,
        addr: &str,
        lockstep: bool,
    ) -> std::io::Result<Self> {
        // Checks the scenario's rig now, not at the first hello.
        ScenarioRig::new(cfg, reference)
            .map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidInput, e.to_string()))?;
        let socket = UdpSocket::bind(addr)?;
        Ok(RigServer {
            socket,
            cfg: cfg.clone(),
            reference: reference.clone(),
            lockstep,
            counts: ServerCounts::default(),
        })
    }

    /// The address the server listens on.
    pub fn local_addr(&self) -> std::io::Result<SocketAddr> {
        self.socket.local_addr()
    }

    /// What the server saw so far.
    pub fn counts(&self) -> ServerCounts {
        self.counts
    }

    /// Serves until `cancel` is set (looked at every 50 ms at the most).
    pub fn serve(&mut self, cancel: &Cancel) -> Result<ServerCounts> {
        if self.lockstep {
            self.serve_lockstep(cancel)
        } else {
            self.serve_realtime(cancel)
        }
    }

    fn send(&mut self, to: SocketAddr, m: &Message, seq: &mut u64) {
        let mut buf = [0u8; MAX_LEN];
        *seq += 1;
        let n = encode(m, *seq, &mut buf);
        if self.socket.send_to(&buf[..n], to).is_ok() && matches!(m, Message::Measurement { .. }) {
            self.counts.measurements += 1;
        }
    }

    fn welcome(&mut self, to: SocketAddr, seq: &mut u64) {
        let period = self.cfg.controller.inner_sample_time;
        let lockstep = self.lockstep;
        self.send(to, &Message::Welcome { period, lockstep }, seq);
    }

    fn measurement(rig: &mut ScenarioRig, ack: u64) -> Result<Message> {
        let y = rig.measure()?;
        Ok(Message::Measurement {
            ack,
            k: rig.sample() as u64,
            t: rig.time(),
            y,
        })
    }

    /// The next valid datagram and its sender, or None on a timeout; refused ones are counted.
    fn receive(&mut self, buf: &mut [u8; MAX_LEN]) -> Result<Option<(Message, u64, SocketAddr)>> {
        match self.socket.recv_from(buf) {
            Ok((n, from)) => match decode(&buf[..n]) {
                Ok((m, seq)) => Ok(Some((m, seq, from))),
                Err(_) => {
                    self.counts.refused += 1;
                    Ok(None)
                }
            },
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) =>
            {
                Ok(None)
            }
            // A reply that could not be delivered (ICMP port unreachable) shows up here on Linux.
            Err(e) if e.kind() == std::io::ErrorKind::ConnectionRefused => Ok(None),
            Err(e) => Err(io("rig server: the socket failed")(e)),
        }
    }

    fn serve_lockstep(&mut self, cancel: &Cancel) -> Result<ServerCounts> {
        self.socket
            .set_read_timeout(Some(Duration::from_millis(50)))
            .map_err(io("rig server: could not set the socket's timeout"))?;
        let mut buf = [0u8; MAX_LEN];
        let mut run: Option<(ScenarioRig, SocketAddr, u64)> = None;
        let mut seq = 0u64;
        while !cancel.is_cancelled() {
            let Some((m, their_seq, from)) = self.receive(&mut buf)? else {
                continue;
            };
            match m {
                Message::Hello => {
                    self.counts.hellos += 1;
                    let mut rig = ScenarioRig::new(&self.cfg, &self.reference)?;
                    self.welcome(from, &mut seq);
                    let first = Self::measurement(&mut rig, their_seq)?;
                    self.send(from, &first, &mut seq);
                    run = Some((rig, from, their_seq));
                }
                Message::Command { s, .. } => {
                    let Some((rig, client, last)) = run.as_mut() else {
                        self.counts.foreign += 1;
                        continue;
                    };
                    if from != *client {
                        self.counts.foreign += 1;
                        continue;
                    }
                    if their_seq <= *last {
                        self.counts.stale += 1;
                        continue;
                    }
                    *last = their_seq;
                    let (client, reply) = match rig.advance(s) {
                        Ok(()) => (*client, Self::measurement(rig, their_seq)?),
                        // A command the rig refuses (outside [-1, 1]) is not applied; the client sees
                        // the same sample again.
                        Err(Error::InvalidInput { .. }) => {
                            (*client, Self::measurement(rig, their_seq)?)
                        }
                        Err(e) => return Err(e),
                    };
                    self.counts.commands += 1;
                    self.send(client, &reply, &mut seq);
                }
                Message::Welcome { .. } | Message::Measurement { .. } => self.counts.foreign += 1,
            }
        }
        Ok(self.counts)
    }

    fn serve_realtime(&mut self, cancel: &Cancel) -> Result<ServerCounts> {
        self.socket
            .set_nonblocking(true)
            .map_err(io("rig server: could not make the socket non-blocking"))?;
        let period = Duration::from_secs_f64(self.cfg.controller.inner_sample_time);
        let mut buf = [0u8; MAX_LEN];
        let mut seq = 0u64;
        let mut rig = ScenarioRig::new(&self.cfg, &self.reference)?;
        let mut client: Option<SocketAddr> = None;
        let (mut last, mut command) = (0u64, [0.0; 2]);
        let mut start: Option<Instant> = None;
        // The measurement of the current sample went out; the next sample is due a period after it.
        let mut sent = false;
        while !cancel.is_cancelled() {
            // Everything that arrived: the newest command wins.
            while let Some((m, their_seq, from)) = self.receive(&mut buf)? {
                match m {
                    Message::Hello => {
                        self.counts.hellos += 1;
                        client = Some(from);
                        last = their_seq;
                        self.welcome(from, &mut seq);
                        start.get_or_insert_with(Instant::now);
                    }
                    Message::Command { s, .. } if Some(from) == client => {
                        if their_seq <= last {
                            self.counts.stale += 1;
                        } else {
                            last = their_seq;
                            command = s;
                            self.counts.commands += 1;
                        }
                    }
                    _ => self.counts.foreign += 1,
                }
            }
            let (Some(to), Some(t0)) = (client, start) else {
                std::thread::sleep(Duration::from_millis(1));
                continue;
            };
            if !sent {
                let m = Self::measurement(&mut rig, last)?;
                self.send(to, &m, &mut seq);
                sent = true;
                continue;
            }
            let due = t0 + period * (rig.sample() as u32 + 1);
            let now = Instant::now();
            if now < due {
                std::thread::sleep((due - now).min(Duration::from_micros(200)));
                continue;
            }
            // The newest command holds over the sample (a refused one: the valves closed).
            if rig.advance(command).is_err() {
                rig.advance([0.0, 0.0])?;
            }
            sent = false;
        }
        Ok(self.counts)
    }
}
