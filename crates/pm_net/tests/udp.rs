//! The rig over UDP on loopback: a lockstep server in another thread and the runner's UDP driver give,
//! sample for sample, the reads and writes of the in-process simulated rig (`SimIo`), also while random
//! datagrams (garbage, and valid ones from another peer) are sent at the server; a real-time server that
//! goes away ends the run with the driver's error and a last write of closed valves; a refused connect
//! names the address.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

use pm_core::cancel::Cancel;
use pm_core::runner::{run_loop, Io, LoopConfig, Shared, SimIo, Wait};
use pm_core::scenario_file::ScenarioFile;
use pm_core::supervisor::Supervisor;
use pm_core::trajectory::Reference;
use pm_net::wire::{encode, Message, MAX_LEN};
use pm_net::{RigServer, UdpIo};
use std::net::UdpSocket;
use std::time::Duration;

const N: u64 = 1500;

/// Every read and write of an IO.
struct Logged<I: Io> {
    io: I,
    reads: Vec<[f64; 4]>,
    writes: Vec<[f64; 2]>,
}

impl<I: Io> Io for Logged<I> {
    fn read(&mut self) -> pm_core::Result<[f64; 4]> {
        let y = self.io.read()?;
        self.reads.push(y);
        Ok(y)
    }
    fn write(&mut self, c: [f64; 2]) -> pm_core::Result<()> {
        self.writes.push(c);
        self.io.write(c)
    }
    fn paced(&self) -> bool {
        self.io.paced()
    }
    fn period(&self) -> Option<f64> {
        self.io.period()
    }
}

fn scenario() -> (ScenarioFile, Reference) {
    let s = ScenarioFile::from_toml("base = \"rig\"\n[supervisor]\nenabled = true\n").unwrap();
    let r = Reference::from_moves(s.moves.clone(), s.sim.controller.inner_sample_time).unwrap();
    (s, r)
}

fn run<I: Io>(
    io: I,
    s: &ScenarioFile,
    r: &Reference,
    cycles: u64,
) -> (Logged<I>, pm_core::Result<pm_core::runner::End>) {
    let mut ctrl = Supervisor::new(s.sim.supervisor, s.sim.controller.clone(), r.clone()).unwrap();
    let mut io = Logged {
        io,
        reads: Vec::new(),
        writes: Vec::new(),
    };
    let cfg = LoopConfig {
        period: s.sim.controller.inner_sample_time,
        cycles: Some(cycles),
        wait: Wait::Sleep,
        settle_limit: 1.0,
    };
    let end = run_loop(&mut ctrl, &mut io, &cfg, &Shared::new(), &Cancel::new());
    (io, end)
}

#[test]
fn a_lockstep_run_over_udp_is_the_in_process_run_also_under_random_datagrams() {
    let (s, r) = scenario();
    let mut server = RigServer::bind(&s.sim, &r, "127.0.0.1:0", true).unwrap();
    let addr = server.local_addr().unwrap();
    let cancel = Cancel::new();
    let stop = cancel.clone();
    let serving = std::thread::spawn(move || server.serve(&stop).unwrap());
    // Another peer: garbage, truncated datagrams, and well-formed commands that are not the client's.
    let noise_stop = Cancel::new();
    let quiet = noise_stop.clone();
    // Rounds sent so far: the client starts once 150 are out, so that the counts below do not depend on
    // how fast the run is (the noise goes on during it).
    let rounds = std::sync::Arc::new(std::sync::atomic::AtomicU64::new(0));
    let sent = rounds.clone();
    let noise = std::thread::spawn(move || {
        let sock = UdpSocket::bind("127.0.0.1:0").unwrap();
        let mut buf = [0u8; MAX_LEN];
        let mut i = 0u64;
        while !quiet.is_cancelled() {
            i += 1;
            let n = encode(
                &Message::Command {
                    t: 0.0,
                    s: [1.0, -1.0],
                },
                i,
                &mut buf,
            );
            let _ = sock.send_to(&buf[..n], addr);
            let _ = sock.send_to(&buf[..n - 3], addr);
            let _ = sock.send_to(&i.to_le_bytes(), addr);
            sent.store(i, std::sync::atomic::Ordering::Release);
            std::thread::sleep(Duration::from_micros(300));
        }
    });
    while rounds.load(std::sync::atomic::Ordering::Acquire) < 150 {
        std::thread::sleep(Duration::from_millis(1));
    }
    let udp = UdpIo::connect(&addr.to_string(), Duration::from_secs(2)).unwrap();
    assert!(udp.lockstep() && !udp.paced());
    let (over_udp, end) = run(udp, &s, &r, N);
    end.unwrap();
    noise_stop.cancel();
    noise.join().unwrap();
    cancel.cancel();
    let counts = serving.join().unwrap();
    let sim = SimIo::new(&s.sim, &r, false).unwrap();
    let (local, end) = run(sim, &s, &r, N);
    end.unwrap();
    assert_eq!(over_udp.reads.len(), N as usize);
    assert_eq!(over_udp.reads, local.reads);
    assert_eq!(over_udp.writes, local.writes);
    assert!(counts.refused > 100 && counts.foreign > 100, "{counts:?}");
    assert_eq!(
        counts.commands,
        N + 1,
        "every cycle's command and the closing write"
    );
    let c = over_udp.io.counts();
    assert_eq!((c.readings, c.missed), (N, 0), "{c:?}");
}

#[test]
fn a_real_time_server_that_goes_away_ends_the_run_in_the_safe_stop() {
    let (s, r) = scenario();
    let mut server = RigServer::bind(&s.sim, &r, "127.0.0.1:0", false).unwrap();
    let addr = server.local_addr().unwrap();
    let cancel = Cancel::new();
    let stop = cancel.clone();
    let serving = std::thread::spawn(move || server.serve(&stop).unwrap());
    let udp = UdpIo::connect(&addr.to_string(), Duration::from_secs(2)).unwrap();
    assert!(!udp.lockstep() && udp.paced());
    let killer = std::thread::spawn(move || {
        std::thread::sleep(Duration::from_millis(300));
        cancel.cancel();
    });
    let (io, end) = run(udp, &s, &r, 5000);
    killer.join().unwrap();
    let served = serving.join().unwrap();
    println!("{served:?} {:?}", io.io.counts());
    let e = end.unwrap_err().to_string();
    assert!(e.contains("is it gone"), "{e}");
    assert_eq!(*io.writes.last().unwrap(), [0.0, 0.0]);
    let c = io.io.counts();
    assert!(c.readings > 10 && c.missed >= 400, "{c:?}");
}

#[test]
fn no_server_is_a_clear_error() {
    let sock = UdpSocket::bind("127.0.0.1:0").unwrap();
    let addr = sock.local_addr().unwrap().to_string();
    drop(sock);
    let e = UdpIo::connect(&addr, Duration::from_millis(300))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains(&addr) && e.contains("no rig server answered"),
        "{e}"
    );
}
