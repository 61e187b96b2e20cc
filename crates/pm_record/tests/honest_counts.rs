//! After the recording's writer fails, every cycle the loop hands over and that is not in the file is
//! counted as dropped: the ring's `dropped` is the cycles less the samples in the file. The file here is
//! a socket whose peer is gone (every write fails with EPIPE once the header is in its buffer): the
//! writer fails mid-run when its first chunk closes (a second of log time), or at the end of a shorter
//! run, when the last chunk closes; either way no sample reaches the file.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

use pm_core::runner::{LoopSample, SampleRing};
use pm_record::{Recorder, RingWriter, RunInfo};
use std::fs::File;
use std::os::fd::OwnedFd;
use std::sync::Arc;

fn broken_recorder() -> Recorder {
    let (writer, reader) = std::os::unix::net::UnixStream::pair().unwrap();
    let info = RunInfo {
        scenario: String::new(),
        version: "test".into(),
        start_ns: 0,
        inner_sample_time: 1e-3,
        nmpc_ratio: 5,
        source: "runner".into(),
        user: Vec::new(),
    };
    let rec = Recorder::new(File::from(OwnedFd::from(writer)), &info).unwrap();
    drop(reader);
    rec
}

fn run(cycles: u64) -> (u64, u64) {
    let ring = Arc::new(SampleRing::new(256));
    let w = RingWriter::spawn(ring.clone(), Some(broken_recorder()), None, 0).unwrap();
    for k in 0..cycles {
        let s = LoopSample {
            k,
            t: k as f64 * 1e-3,
            ..LoopSample::default()
        };
        ring.push(&s);
        if k % 64 == 0 {
            std::thread::sleep(std::time::Duration::from_millis(1));
        }
    }
    let r = w.finish(&ring, &[("pm_axis.runner", "{}")]);
    assert!(r.is_err(), "the pipe has no reader: the writer must fail");
    (cycles, ring.dropped())
}

#[test]
fn a_writer_that_fails_at_the_end_counts_every_sample_it_lost() {
    let (cycles, dropped) = run(500);
    assert_eq!(dropped, cycles);
}

#[test]
fn a_writer_that_fails_mid_run_counts_what_it_lost_and_every_later_cycle() {
    let (cycles, dropped) = run(5000);
    assert_eq!(dropped, cycles);
}
