//! A simulation recorded through the sink: one sample per record_interval reaches the file, the arrays
//! stay empty when not kept, the file is a complete MCAP file (magic at both ends, footer) whose chunks
//! hold 1000 samples each (1 s at 1 kHz), and the output path is checked.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use pm_core::cancel::Cancel;
use pm_core::scenario_file::ScenarioFile;
use pm_core::simulation::simulate_with;
use pm_core::trajectory::Reference;
use pm_record::mcap::MAGIC;
use pm_record::{create, Recorder, RunInfo};

fn tmp(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("pm_record_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    let _ = std::fs::remove_file(&p);
    p
}

#[test]
fn a_recorded_run_writes_every_sample_and_a_complete_file() {
    let sc = ScenarioFile::from_toml("base = \"rig\"\nduration = 2.5\nrecord_interval = 0.001\n")
        .unwrap();
    let cfg = sc.sim.clone();
    let r = Reference::from_moves(sc.moves.clone(), cfg.controller.inner_sample_time).unwrap();
    let path = tmp("run.mcap");
    let info = RunInfo {
        scenario: "{}".into(),
        version: "test".into(),
        start_ns: 0,
        inner_sample_time: cfg.controller.inner_sample_time,
        nmpc_ratio: cfg.controller.ratio().unwrap() as u64,
        source: "simulate".into(),
        user: Vec::new(),
    };
    let mut rec = Recorder::new(create(&path, false).unwrap(), &info).unwrap();
    let out = simulate_with(&cfg, r, &Cancel::new(), &mut rec, false).unwrap();
    assert!(out.t.is_empty() && out.x.is_empty(), "arrays not kept");
    assert_eq!(rec.samples(), 2500);
    rec.finish("{}").unwrap();
    let bytes = std::fs::read(&path).unwrap();
    assert_eq!(&bytes[..8], MAGIC);
    assert_eq!(&bytes[bytes.len() - 8..], MAGIC);
    // Footer: opcode 0x02 with 20 bytes of content just before the closing magic.
    let footer = bytes.len() - 8 - 29;
    assert_eq!(bytes[footer], 0x02);
    // Chunks (opcode 0x06 records) of 1000 samples: 2500 samples give three.
    let mut at = 8;
    let mut chunks = 0;
    while at < footer {
        let op = bytes[at];
        let len = u64::from_le_bytes(bytes[at + 1..at + 9].try_into().unwrap()) as usize;
        chunks += usize::from(op == 0x06);
        at += 9 + len;
    }
    assert_eq!(at, footer, "records tile the file");
    assert_eq!(chunks, 3);
    // An existing file is not replaced without force.
    let err = create(&path, false).unwrap_err();
    assert!(err.0.contains("exists"), "{err}");
    assert_eq!(std::fs::read(&path).unwrap(), bytes);
    assert!(create(&path.with_file_name("no/such/f.mcap"), true)
        .unwrap_err()
        .0
        .contains("does not exist"));
}
