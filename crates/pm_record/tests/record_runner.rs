//! A runner's loop recorded through the ring and the writer thread: every cycle reaches the file, in
//! a complete file with the caller's metadata at the start and the loop's counters at the end.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use pm_core::cancel::Cancel;
use pm_core::cascade::AxisController;
use pm_core::runner::{run_loop, End, LoopConfig, SampleRing, Shared, SimIo, Wait};
use pm_core::scenario_file::ScenarioFile;
use pm_core::trajectory::Reference;
use pm_record::mcap::MAGIC;
use pm_record::{create, Recorder, RingWriter, RunInfo};
use std::sync::Arc;

#[test]
fn every_cycle_of_a_run_reaches_the_file_through_the_writer_thread() {
    let sc = ScenarioFile::from_toml("base = \"rig\"\nduration = 2.5\n").unwrap();
    let cfg = sc.sim.clone();
    let dt = cfg.controller.inner_sample_time;
    let r = Reference::from_moves(sc.moves.clone(), dt).unwrap();
    let mut io = SimIo::new(&cfg, &r, false).unwrap();
    let mut ctrl = AxisController::new(cfg.controller.clone(), r).unwrap();
    let dir = std::env::temp_dir().join(format!("pm_record_rt_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("run.mcap");
    let _ = std::fs::remove_file(&path);
    let info = RunInfo {
        scenario: "{}".into(),
        version: "test".into(),
        start_ns: 0,
        inner_sample_time: dt,
        nmpc_ratio: 5,
        source: "runner".into(),
        user: vec![("program".into(), "p1".into())],
    };
    let rec = Recorder::new(create(&path, false).unwrap(), &info).unwrap();
    // Room for every cycle: the unpaced loop may outrun the writer (a full ring is tested in pm_core).
    let ring = Arc::new(SampleRing::new(4096));
    let writer = RingWriter::spawn(ring.clone(), Some(rec), None, 0).unwrap();
    let shared = Shared::with_recording(ring.clone());
    let lc = LoopConfig {
        period: dt,
        cycles: Some(2500),
        wait: Wait::Sleep,
        settle_limit: 1.0,
    };
    let end = run_loop(&mut ctrl, &mut io, &lc, &shared, &Cancel::new()).unwrap();
    assert_eq!(end, End::Completed);
    let written = writer
        .finish(&ring, &[("pm_axis.runner", "{\"cycles\":2500}")])
        .unwrap();
    assert_eq!((written, ring.dropped()), (2500, 0));
    let bytes = std::fs::read(&path).unwrap();
    assert_eq!(&bytes[..8], MAGIC);
    assert_eq!(&bytes[bytes.len() - 8..], MAGIC);
    // The user's metadata at the start, the loop's counters at the end (the messages per topic are
    // counted by tests/test_runner_recording.py with the upstream reader).
    let text = String::from_utf8_lossy(&bytes);
    assert!(text.contains("pm_axis.runner") && text.contains("pm_axis.user"));
}
