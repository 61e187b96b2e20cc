//! The runner from C (`pmx_runner_*`, `pmx_io`), through the extern functions: the supervisor on the
//! built-in simulated rig unpaced records the commands of `simulate` sample for sample; a driver that
//! fails ends the run with a last write of closed valves and the driver's error; the driver is closed
//! once, by `pmx_runner_free`, and stays the caller's when the runner is refused; the learned model comes
//! out as a scenario that loads on its own; the reference is the trajectory's.
#![allow(
    unsafe_code,
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    missing_docs
)]

mod common;
use common::{from_toml, text};
use pm_axis::*;
use pm_core::scenario_file::ScenarioFile;
use pm_core::simulation::simulate;
use pm_core::trajectory::Reference;
use pm_record::reader::{read, Column};
use pm_record::topics::TOPICS;
use std::ffi::{c_char, c_void, CString};
use std::ptr::{null, null_mut};

const TOML: &str = "base = \"rig\"\nduration = 2.0\n[supervisor]\nenabled = true\n";
const LEARN: &str = "base = \"rig\"\nduration = 2.0\n[supervisor]\nenabled = true\n[controller.learning]\nenabled = true\ncalibrate = false\n";

fn sim_io(c: *const pmx_config) -> pmx_io {
    let mut io = std::mem::MaybeUninit::<pmx_io>::uninit();
    let mut err = [0 as c_char; 256];
    // SAFETY: live config, writable out and buffer.
    let s = unsafe { pmx_io_sim_rig(c, false, io.as_mut_ptr(), err.as_mut_ptr(), err.len()) };
    assert_eq!(s, pmx_status::PMX_OK, "{}", text(&err));
    // SAFETY: filled on PMX_OK.
    unsafe { io.assume_init() }
}

fn options(period: f64) -> pmx_runner_options {
    let mut o = std::mem::MaybeUninit::<pmx_runner_options>::uninit();
    // SAFETY: writable.
    assert_eq!(
        unsafe { pmx_runner_options_init(o.as_mut_ptr(), period) },
        pmx_status::PMX_OK
    );
    // SAFETY: filled on PMX_OK.
    let mut o = unsafe { o.assume_init() };
    o.priority = 0;
    o.wait = PMX_WAIT_SLEEP;
    o
}

fn runner(
    sup: *const pmx_supervisor,
    io: &pmx_io,
    o: &pmx_runner_options,
) -> (pmx_status, *mut pmx_runner, String) {
    let mut r = null_mut();
    let mut err = [0 as c_char; 512];
    // SAFETY: live handles and readable structs; writable out and buffer.
    let s = unsafe { pmx_runner_new(null(), sup, io, o, &mut r, err.as_mut_ptr(), err.len()) };
    (s, r, text(&err))
}

fn supervisor(c: *const pmx_config) -> *mut pmx_supervisor {
    let mut h = null_mut();
    let mut err = [0 as c_char; 256];
    // SAFETY: live config, writable out and buffer.
    let s = unsafe { pmx_supervisor_new(c, &mut h, err.as_mut_ptr(), err.len()) };
    assert_eq!(s, pmx_status::PMX_OK, "{}", text(&err));
    h
}

/// The runner's timing through `pmx_runner_stats` (its `size` set first).
fn timing(r: *const pmx_runner) -> pmx_runner_timing {
    let mut st = std::mem::MaybeUninit::<pmx_runner_timing>::zeroed();
    // SAFETY: the zeroed struct is valid; `size` set before the call.
    unsafe { (*st.as_mut_ptr()).size = std::mem::size_of::<pmx_runner_timing>() };
    // SAFETY: a live runner, a writable struct of `size` bytes.
    assert_eq!(
        unsafe { pmx_runner_stats(r, st.as_mut_ptr()) },
        pmx_status::PMX_OK
    );
    // SAFETY: filled.
    unsafe { st.assume_init() }
}

fn column(c: &[Column], i: usize) -> Vec<f64> {
    match &c[i] {
        Column::Number(v) => v.clone(),
        other => panic!("not numbers: {other:?}"),
    }
}

#[test]
fn the_supervisor_on_the_simulated_rig_records_the_commands_of_simulate() {
    let (s, c, e) = from_toml(TOML);
    assert_eq!(s, pmx_status::PMX_OK, "{e}");
    let sup = supervisor(c);
    let io = sim_io(c);
    // SAFETY: live config.
    let dt = unsafe { pmx_config_inner_sample_time(c) };
    let dir = std::env::temp_dir().join(format!("pmx-runner-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("run.mcap");
    let _ = std::fs::remove_file(&path);
    let p = CString::new(path.to_str().unwrap()).unwrap();
    let meta = CString::new("operator = c test\nrig=sim").unwrap();
    let mut o = options(dt);
    o.record_path = p.as_ptr();
    o.record_meta = meta.as_ptr();
    let (s, r, e) = runner(sup, &io, &o);
    assert_eq!(s, pmx_status::PMX_OK, "{e}");
    // SAFETY: live runner.
    assert_eq!(unsafe { pmx_runner_run(r, 2.0) }, pmx_status::PMX_OK);
    let st = timing(r);
    assert_eq!(st.cycles, 2000);
    assert!(!st.paced && st.recording_dropped == 0);
    assert_eq!(
        (st.period_us, st.wait, st.spin_us),
        (1000.0, PMX_WAIT_SLEEP, 0.0)
    );
    // SAFETY: live runner (frees the driver), then the handles.
    unsafe {
        pmx_runner_free(r);
        pmx_supervisor_free(sup);
        pmx_config_free(c);
    }
    // The recording holds simulate's commands, sample for sample.
    let contents = read(&std::fs::read(&path).unwrap()).unwrap();
    assert!(contents.complete);
    let user = &contents.metadata["pm_axis.user"];
    assert!(
        user.contains(&("operator".into(), "c test".into())),
        "{user:?}"
    );
    let cmd = TOPICS
        .iter()
        .position(|t| t.name == "/pm_axis/command")
        .unwrap();
    let (s_l, s_r) = (
        column(&contents.columns[cmd], 1),
        column(&contents.columns[cmd], 2),
    );
    let prior = ScenarioFile::from_toml(TOML).unwrap();
    let mut sim = prior.sim.clone();
    sim.record_interval = dt;
    let out = simulate(
        &sim,
        Reference::from_moves(prior.moves.clone(), dt).unwrap(),
    )
    .unwrap();
    assert_eq!(s_l.len(), out.valve_l.len());
    for k in 0..s_l.len() {
        assert_eq!(
            [s_l[k], s_r[k]],
            [out.valve_l[k], out.valve_r[k]],
            "sample {k}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A driver that fails its read from the `fail_at`-th call on, and keeps every command written.
struct Flaky {
    reads: usize,
    fail_at: usize,
    writes: Vec<[f64; 2]>,
    closed: usize,
}

unsafe extern "C" fn flaky_read(user: *mut c_void, m: *mut f64) -> i32 {
    // SAFETY: `user` is the test's Flaky, used by the loop thread only; `m` has 4 doubles.
    let f = unsafe { &mut *user.cast::<Flaky>() };
    f.reads += 1;
    if f.reads >= f.fail_at {
        return pmx_status::PMX_SOLVER_FAILED as i32;
    }
    let y = [0.155, 0.0, 4e5, 4e5];
    // SAFETY: as above.
    unsafe { std::ptr::copy_nonoverlapping(y.as_ptr(), m, 4) };
    pmx_status::PMX_OK as i32
}

unsafe extern "C" fn flaky_write(user: *mut c_void, c: *const f64) -> i32 {
    // SAFETY: as in `flaky_read`; `c` has 2 doubles.
    let f = unsafe { &mut *user.cast::<Flaky>() };
    // SAFETY: as above.
    f.writes.push(unsafe { [*c, *c.add(1)] });
    pmx_status::PMX_OK as i32
}

unsafe extern "C" fn flaky_close(user: *mut c_void) {
    // SAFETY: as in `flaky_read`.
    unsafe { (*user.cast::<Flaky>()).closed += 1 };
}

fn flaky_io(f: &mut Flaky) -> pmx_io {
    pmx_io {
        version: PMX_IO_VERSION,
        paced: false,
        period: 0.0,
        user: (f as *mut Flaky).cast(),
        read: Some(flaky_read),
        write: Some(flaky_write),
        close: Some(flaky_close),
        now: None,
    }
}

#[test]
fn the_learned_model_comes_out_as_a_scenario_of_its_own() {
    let (s, c, e) = from_toml(LEARN);
    assert_eq!(s, pmx_status::PMX_OK, "{e}");
    let sup = supervisor(c);
    let io = sim_io(c);
    // SAFETY: live config.
    let (s, r, e) = runner(
        sup,
        &io,
        &options(unsafe { pmx_config_inner_sample_time(c) }),
    );
    assert_eq!(s, pmx_status::PMX_OK, "{e}");
    // SAFETY: live runner.
    assert_eq!(unsafe { pmx_runner_run(r, 2.0) }, pmx_status::PMX_OK);
    // The learned model: a scenario of its own (no base) that loads and differs in its force map.
    let mut needed = 0usize;
    let mut small = [0 as c_char; 8];
    // SAFETY: live handles, writable buffer and count.
    let s = unsafe { pmx_runner_learned_toml(r, c, small.as_mut_ptr(), small.len(), &mut needed) };
    assert_eq!(s, pmx_status::PMX_BUFFER_TOO_SMALL);
    let mut buf = vec![0 as c_char; needed + 1];
    // SAFETY: as above, `needed + 1` bytes.
    let s = unsafe { pmx_runner_learned_toml(r, c, buf.as_mut_ptr(), buf.len(), &mut needed) };
    assert_eq!(s, pmx_status::PMX_OK);
    let learned = text(&buf);
    let mut rep = std::mem::MaybeUninit::<pmx_learning_report>::zeroed();
    // SAFETY: the zeroed struct is valid; `size` set before the call.
    unsafe { (*rep.as_mut_ptr()).size = std::mem::size_of::<pmx_learning_report>() };
    // SAFETY: live runner, writable struct of `size` bytes.
    assert_eq!(
        unsafe { pmx_runner_learning(r, rep.as_mut_ptr()) },
        pmx_status::PMX_OK
    );
    // SAFETY: filled.
    let rep = unsafe { rep.assume_init() };
    assert!(rep.enabled && rep.updates > 0, "{rep:?}");
    assert!(!learned.contains("base ="), "{learned}");
    let file = ScenarioFile::from_toml(&learned).unwrap_or_else(|e| panic!("{e}\n{learned}"));
    let prior = ScenarioFile::from_toml(LEARN).unwrap();
    assert_ne!(
        file.sim.controller.model.axis.force_map, prior.sim.controller.model.axis.force_map,
        "the learned force map is the prior's"
    );
    // SAFETY: live handles.
    unsafe {
        pmx_runner_free(r);
        pmx_supervisor_free(sup);
        pmx_config_free(c);
    }
}

#[test]
fn a_failing_driver_ends_the_run_with_closed_valves_and_its_error() {
    let (_, c, _) = from_toml(TOML);
    let sup = supervisor(c);
    let mut f = Flaky {
        reads: 0,
        fail_at: 50,
        writes: Vec::new(),
        closed: 0,
    };
    let io = flaky_io(&mut f);
    // SAFETY: live config.
    let o = options(unsafe { pmx_config_inner_sample_time(c) });
    let (s, r, e) = runner(sup, &io, &o);
    assert_eq!(s, pmx_status::PMX_OK, "{e}");
    // SAFETY: live runner.
    assert_eq!(
        unsafe { pmx_runner_run(r, 1.0) },
        pmx_status::PMX_SOLVER_FAILED
    );
    let mut buf = [0 as c_char; 256];
    // SAFETY: live runner, writable buffer.
    unsafe { pmx_runner_last_error(r, buf.as_mut_ptr(), buf.len()) };
    assert!(
        text(&buf).contains("driver's read failed"),
        "{}",
        text(&buf)
    );
    // SAFETY: live runner; not running.
    unsafe { pmx_runner_free(r) };
    assert_eq!(f.reads, 50);
    assert_eq!(f.writes.len(), 50, "49 steps and the last write");
    assert_eq!(*f.writes.last().unwrap(), [0.0, 0.0]);
    assert_eq!(f.closed, 1);
    // SAFETY: live handles.
    unsafe {
        pmx_supervisor_free(sup);
        pmx_config_free(c);
    }
}

#[test]
fn a_refused_runner_leaves_the_driver_to_the_caller() {
    let (_, c, _) = from_toml(TOML);
    let sup = supervisor(c);
    let mut f = Flaky {
        reads: 0,
        fail_at: usize::MAX,
        writes: Vec::new(),
        closed: 0,
    };
    let good = flaky_io(&mut f);
    // SAFETY: live config.
    let dt = unsafe { pmx_config_inner_sample_time(c) };
    let cases: [(pmx_io, pmx_runner_options, &str); 4] = [
        (pmx_io { version: 7, ..good }, options(dt), "io.version"),
        (pmx_io { read: None, ..good }, options(dt), "io.read"),
        (good, options(2.0 * dt), "period"),
        (
            good,
            pmx_runner_options {
                priority: 120,
                ..options(dt)
            },
            "priority",
        ),
    ];
    for (io, o, what) in cases {
        let (s, r, e) = runner(sup, &io, &o);
        assert_ne!(s, pmx_status::PMX_OK, "{what}");
        assert!(r.is_null() && e.contains(what), "{what}: {e}");
    }
    assert_eq!(f.closed, 0);
    // Stop before start, twice, and a wait with no run: nothing happens.
    let (s, r, _) = runner(sup, &good, &options(dt));
    assert_eq!(s, pmx_status::PMX_OK);
    // SAFETY: live runner.
    unsafe {
        pmx_runner_stop(r);
        pmx_runner_stop(r);
        assert_eq!(pmx_runner_wait(r), pmx_status::PMX_OK);
        assert!(!pmx_runner_running(r));
        // Until stopped, from another thread: the run ends with the safe stop.
        assert_eq!(pmx_runner_start(r, f64::INFINITY), pmx_status::PMX_OK);
        assert_eq!(pmx_runner_start(r, 1.0), pmx_status::PMX_INVALID_INPUT);
    }
    let addr = r as usize;
    std::thread::spawn(move || {
        std::thread::sleep(std::time::Duration::from_millis(20));
        // SAFETY: the runner is live until freed below, after the join.
        unsafe { pmx_runner_stop(addr as *const pmx_runner) };
    })
    .join()
    .unwrap();
    // SAFETY: live runner.
    unsafe {
        assert_eq!(pmx_runner_wait(r), pmx_status::PMX_OK);
        pmx_runner_free(r);
        pmx_runner_free(null_mut());
        pmx_supervisor_free(sup);
    }
    assert_eq!(f.closed, 1);
    assert_eq!(*f.writes.last().unwrap(), [0.0, 0.0]);
    // SAFETY: live config.
    unsafe { pmx_config_free(c) };
}

#[test]
fn the_reference_is_the_trajectorys() {
    let (_, c, _) = from_toml(TOML);
    let mut h = null_mut();
    let mut err = [0 as c_char; 256];
    let mut out = [0.0; 4];
    // SAFETY: live config, writable out pointers and buffers.
    unsafe {
        assert_eq!(
            pmx_controller_new(c, &mut h, err.as_mut_ptr(), err.len()),
            pmx_status::PMX_OK
        );
        assert_eq!(
            pmx_controller_reference(h, 0.0, out.as_mut_ptr()),
            pmx_status::PMX_OK
        );
        assert_eq!(
            pmx_controller_reference(h, -1.0, out.as_mut_ptr()),
            pmx_status::PMX_INVALID_INPUT
        );
        assert_eq!(
            pmx_controller_reference(h, 0.0, null_mut()),
            pmx_status::PMX_NULL_ARGUMENT
        );
    }
    let prior = ScenarioFile::from_toml(TOML).unwrap();
    let r = Reference::from_moves(prior.moves.clone(), 1e-3)
        .unwrap()
        .at(0);
    assert_eq!(out, [r.x, r.v, r.a, r.p_mean]);
    // SAFETY: live handles.
    unsafe {
        pmx_controller_free(h);
        pmx_config_free(c);
    }
}

/// A driver that owns the clock: a virtual clock one period on per write.
struct Virtual {
    now: f64,
}

unsafe extern "C" fn virtual_read(_user: *mut c_void, m: *mut f64) -> i32 {
    let y = [0.155, 0.0, 4e5, 4e5];
    // SAFETY: `m` has 4 doubles (the runner's).
    unsafe { std::ptr::copy_nonoverlapping(y.as_ptr(), m, 4) };
    0
}

unsafe extern "C" fn virtual_write(user: *mut c_void, _c: *const f64) -> i32 {
    // SAFETY: `user` is the test's Virtual, used by the loop thread only.
    unsafe { (*user.cast::<Virtual>()).now += 1e-3 };
    0
}

unsafe extern "C" fn virtual_now(user: *mut c_void) -> f64 {
    // SAFETY: as in `virtual_write`.
    unsafe { (*user.cast::<Virtual>()).now }
}

#[test]
fn a_driver_that_owns_the_clock_paces_the_loop() {
    let (_, c, _) = from_toml(TOML);
    let sup = supervisor(c);
    let mut v = Virtual { now: 0.0 };
    let io = pmx_io {
        version: PMX_IO_VERSION,
        paced: true,
        period: 1e-3,
        user: (&mut v as *mut Virtual).cast(),
        read: Some(virtual_read),
        write: Some(virtual_write),
        close: None,
        now: Some(virtual_now),
    };
    let (s, r, e) = runner(sup, &io, &options(1e-3));
    assert_eq!(s, pmx_status::PMX_OK, "{e}");
    // SAFETY: live runner. 60 s of the virtual clock: no sleeping on the wall clock.
    assert_eq!(unsafe { pmx_runner_run(r, 60.0) }, pmx_status::PMX_OK);
    let st = timing(r);
    assert!(st.paced);
    assert_eq!(
        (st.cycles, st.missed_deadlines, st.overruns),
        (60_000, 0, 0)
    );
    assert_eq!(
        st.lateness_us[2], 0.0,
        "every sample on time on the driver's clock"
    );
    // SAFETY: live handles.
    unsafe {
        pmx_runner_free(r);
        pmx_supervisor_free(sup);
        pmx_config_free(c);
    }
}

#[test]
fn a_c_runner_serves_its_run_live() {
    use pm_record::live::ws::{self, client_frame, client_handshake, read_message};
    use std::io::Write;
    let (s, c, e) = from_toml(TOML);
    assert_eq!(s, pmx_status::PMX_OK, "{e}");
    let sup = supervisor(c);
    let io = sim_io(c);
    // SAFETY: live config.
    let dt = unsafe { pmx_config_inner_sample_time(c) };
    let live = CString::new("127.0.0.1:0").unwrap();
    let mut o = options(dt);
    o.live = live.as_ptr();
    let (s, r, e) = runner(sup, &io, &o);
    assert_eq!(s, pmx_status::PMX_OK, "{e}");
    let mut buf = [0 as c_char; 64];
    let mut need = 0usize;
    // SAFETY: live runner, writable buffer and length.
    let st = unsafe { pmx_runner_live_address(r, buf.as_mut_ptr(), buf.len(), &mut need) };
    assert_eq!(st, pmx_status::PMX_OK);
    let addr = text(&buf);
    assert_eq!(addr.len(), need);
    assert!(
        addr.starts_with("127.0.0.1:") && !addr.ends_with(":0"),
        "{addr}"
    );
    // SAFETY: as above, one byte too short.
    let short = unsafe { pmx_runner_live_address(r, buf.as_mut_ptr(), need, &mut need) };
    assert_eq!(short, pmx_status::PMX_BUFFER_TOO_SMALL);

    let mut ws = std::net::TcpStream::connect(&addr).unwrap();
    ws.set_read_timeout(Some(std::time::Duration::from_secs(10)))
        .unwrap();
    let head = client_handshake(&mut ws, &addr).unwrap();
    assert!(head.starts_with("HTTP/1.1 101"), "{head}");
    assert!(head.contains("Sec-WebSocket-Accept: s3pPLMBiTxaQ9kYGzzhZRbK+xOo="));
    assert!(head.contains("Sec-WebSocket-Protocol: foxglove.websocket.v1"));
    let (op, info) = read_message(&mut ws).unwrap();
    assert_eq!(op, ws::TEXT);
    assert!(String::from_utf8(info)
        .unwrap()
        .contains("\"op\":\"serverInfo\""));
    let (_, adv) = read_message(&mut ws).unwrap();
    let adv = String::from_utf8(adv).unwrap();
    assert!(
        adv.contains("\"id\":1,\"topic\":\"/pm_axis/measurement\""),
        "{adv}"
    );
    // Subscribe, and wait for the subscription to be served: the server answers a ping only after it
    // has handled the text before it.
    let mut f = Vec::new();
    let sub = r#"{"op":"subscribe","subscriptions":[{"id":7,"channelId":1}]}"#;
    client_frame(&mut f, ws::TEXT, sub.as_bytes());
    client_frame(&mut f, ws::PING, b"");
    ws.write_all(&f).unwrap();
    assert_eq!(read_message(&mut ws).unwrap().0, ws::PONG);
    // SAFETY: live runner.
    assert_eq!(unsafe { pmx_runner_run(r, 0.5) }, pmx_status::PMX_OK);
    let (op, m) = read_message(&mut ws).unwrap();
    assert_eq!((op, m[0]), (ws::BINARY, 1));
    assert_eq!(u32::from_le_bytes(m[1..5].try_into().unwrap()), 7);
    let json = String::from_utf8(m[13..].to_vec()).unwrap();
    assert!(json.starts_with("{\"t\":0.0,\"k\":0,\"x_s\":"), "{json}");
    // SAFETY: live handles, freed once.
    unsafe {
        pmx_runner_free(r);
        pmx_supervisor_free(sup);
        pmx_config_free(c);
    }
}
