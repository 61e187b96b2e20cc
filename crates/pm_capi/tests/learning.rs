//! Online learning through the C ABI: `pmx_controller_learning` and `pmx_supervisor_learning` report
//! which model is in use and why, and the learned offset of a pressure sensor that reads off, on the
//! simulated rig (`pmx_rig`) closing the loop around a bare `pmx_controller`.
#![allow(
    unsafe_code,
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    missing_docs
)]

mod common;
use pm_axis::*;

const LEARNING: &str = r#"
base = "rig"
duration = 8.0

[controller.learning]
enabled = true

[[faults]]
kind = "sensor_bias"
channel = "p_l"
start = 0.0
end = 1e6
value = 30000.0
"#;

fn report() -> pmx_learning_report {
    pmx_learning_report {
        size: std::mem::size_of::<pmx_learning_report>(),
        enabled: false,
        in_use: 9,
        state: 9,
        reason: 9,
        reverts: 9,
        pressure_offset: f64::NAN,
        updates: 0,
        rejected: 0,
        outliers: 0,
    }
}

/// The bare controller on `rig` with the left pressure sensor reading 0.3 bar high learns the offset
/// (b_l - b_r within 20 % of 0.3 bar) with the estimate in use, and keeps |e_x| within the rig bound.
#[test]
fn the_controller_learns_a_pressure_offset_and_reports_it() {
    let (s, c, err) = common::from_toml(LEARNING);
    assert_eq!(s, pmx_status::PMX_OK, "{err}");
    let (h, r) = (common::controller(c), common::rig(c));
    let mut m = [0.0; 4];
    let mut cmd = [0.0; 2];
    // SAFETY: live handles, buffers of the sizes the functions take.
    unsafe {
        assert_eq!(pmx_rig_measure(r, m.as_mut_ptr()), pmx_status::PMX_OK);
        assert_eq!(pmx_controller_reset(h, m.as_ptr()), pmx_status::PMX_OK);
        let dt = 1e-3;
        for k in 0..8000 {
            if k > 0 {
                assert_eq!(pmx_rig_measure(r, m.as_mut_ptr()), pmx_status::PMX_OK);
            }
            let st = pmx_controller_step(h, k as f64 * dt, m.as_ptr(), cmd.as_mut_ptr());
            assert_eq!(st, pmx_status::PMX_OK, "step {k}");
            assert_eq!(pmx_rig_advance(r, cmd.as_ptr()), pmx_status::PMX_OK);
        }
        let mut rep = report();
        assert_eq!(pmx_controller_learning(h, &mut rep), pmx_status::PMX_OK);
        assert!(rep.enabled);
        assert_eq!(rep.in_use, 2, "{rep:?}");
        assert_eq!(rep.state, 0, "{rep:?}");
        assert!(rep.updates > 100, "{rep:?}");
        assert!(
            (rep.pressure_offset - 3e4).abs() < 0.2 * 3e4,
            "learned offset difference {} Pa",
            rep.pressure_offset
        );
        let mut met = pmx_metrics {
            size: std::mem::size_of::<pmx_metrics>(),
            max_abs_ex_mm: f64::NAN,
            rms_ex_mm: f64::NAN,
            max_abs_ep_bar: f64::NAN,
            ss_abs_ex_mm: f64::NAN,
            ss_abs_ep_bar: f64::NAN,
            end_stop_hit: true,
            samples: 0,
        };
        assert_eq!(pmx_rig_metrics(r, &mut met), pmx_status::PMX_OK);
        assert!(met.max_abs_ex_mm < 1.5, "{met:?}");
        pmx_controller_free(h);
        pmx_rig_free(r);
        pmx_config_free(c);
    }
}

/// The calibration through the ABI: the offsets taken off; a reading more than 1 bar off refused.
#[test]
fn the_pressure_calibration_through_the_abi() {
    let (s, c, err) = common::from_toml(LEARNING);
    assert_eq!(s, pmx_status::PMX_OK, "{err}");
    let h = common::controller(c);
    // SAFETY: live handle, 2-double readings.
    unsafe {
        let ok = [1.3e5, 0.9e5];
        assert_eq!(
            pmx_controller_calibrate_pressures(h, ok.as_ptr(), 1e5),
            pmx_status::PMX_OK
        );
        let bad = [2.5e5, 1e5];
        assert_eq!(
            pmx_controller_calibrate_pressures(h, bad.as_ptr(), 1e5),
            pmx_status::PMX_INVALID_INPUT
        );
        let msg = common::last(|b, n| pmx_controller_last_error(h, b, n));
        assert!(msg.contains("calibration.p_l"), "{msg}");
        assert_eq!(
            pmx_controller_calibrate_pressures(h, std::ptr::null(), 1e5),
            pmx_status::PMX_NULL_ARGUMENT
        );
        pmx_controller_free(h);
        pmx_config_free(c);
    }
}

/// Without learning the report says so; the supervisor reports its cascade's learning; NULL is refused.
#[test]
fn the_report_without_learning_and_of_the_supervisor() {
    let c = common::builtin("rig");
    let h = common::controller(c);
    let mut rep = report();
    // SAFETY: live handles, a report of its own size.
    unsafe {
        assert_eq!(pmx_controller_learning(h, &mut rep), pmx_status::PMX_OK);
        assert!(!rep.enabled);
        assert_eq!((rep.in_use, rep.state, rep.reason), (-1, -1, -1));
        assert_eq!(
            pmx_controller_learning(h, std::ptr::null_mut()),
            pmx_status::PMX_NULL_ARGUMENT
        );
        assert_eq!(
            pmx_controller_learning(std::ptr::null(), &mut rep),
            pmx_status::PMX_NULL_ARGUMENT
        );
        pmx_controller_free(h);
        pmx_config_free(c);
        let (s, c, err) = common::from_toml(LEARNING);
        assert_eq!(s, pmx_status::PMX_OK, "{err}");
        let sv = common::supervisor(c);
        let mut rep = report();
        assert_eq!(pmx_supervisor_learning(sv, &mut rep), pmx_status::PMX_OK);
        assert!(rep.enabled);
        assert_eq!((rep.in_use, rep.state, rep.reason), (2, 0, -1));
        pmx_supervisor_free(sv);
        pmx_config_free(c);
    }
}
