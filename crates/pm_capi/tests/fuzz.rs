//! Random call sequences through the extern functions (proptest): steps at good and bad times, NaN,
//! inf and huge measurements, resets, short and NULL buffers, statuses, plant and rig calls. Every call
//! returns a defined status, a failed call leaves the `*_last_error` text non-empty, commands stay
//! finite in [-1, 1], nothing panics across the ABI. `cargo test` runs 64 cases; `PMX_FUZZ_CASES=10000`
//! (crates/pm_capi/fuzz.sh) runs 10^4.
#![allow(unsafe_code, clippy::unwrap_used, clippy::expect_used, clippy::panic)] // calls through the C ABI

mod common;
use common::*;
use pm_axis::pmx_status::*;
use pm_axis::*;
use proptest::prelude::*;
use std::ptr::{null, null_mut};

#[derive(Debug, Clone)]
enum Call {
    Step(i8, [u8; 4]),
    SupStep(i8, [u8; 4]),
    Reset([u8; 4]),
    SupReset([u8; 4]),
    StartState(u8),
    Status(u8),
    PlantStep(u8, u8),
    PlantState(u8),
    RigMeasure,
    RigAdvance(u8, u8),
    Null(u8),
}

/// A measurement entry: the good value, or a bad one.
fn entry(good: f64, code: u8) -> f64 {
    match code % 8 {
        0 => f64::NAN,
        1 => f64::INFINITY,
        2 => f64::NEG_INFINITY,
        3 => 1e12,
        4 => -good,
        _ => good,
    }
}

fn command(code: u8) -> f64 {
    match code % 6 {
        0 => f64::NAN,
        1 => 1.5,
        _ => f64::from(code) / 255.0 * 2.0 - 1.0,
    }
}

fn call() -> impl Strategy<Value = Call> {
    prop_oneof![
        4 => (any::<i8>(), any::<[u8; 4]>()).prop_map(|(d, m)| Call::Step(d, m)),
        4 => (any::<i8>(), any::<[u8; 4]>()).prop_map(|(d, m)| Call::SupStep(d, m)),
        1 => any::<[u8; 4]>().prop_map(Call::Reset),
        1 => any::<[u8; 4]>().prop_map(Call::SupReset),
        1 => any::<u8>().prop_map(Call::StartState),
        1 => any::<u8>().prop_map(Call::Status),
        1 => (any::<u8>(), any::<u8>()).prop_map(|(a, b)| Call::PlantStep(a, b)),
        1 => any::<u8>().prop_map(Call::PlantState),
        1 => Just(Call::RigMeasure),
        1 => (any::<u8>(), any::<u8>()).prop_map(|(a, b)| Call::RigAdvance(a, b)),
        1 => any::<u8>().prop_map(Call::Null),
    ]
}

fn cases() -> u32 {
    std::env::var("PMX_FUZZ_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(64)
}

const DEFINED: [pmx_status; 5] = [
    PMX_OK,
    PMX_INVALID_INPUT,
    PMX_NULL_ARGUMENT,
    PMX_SOLVER_FAILED,
    PMX_BUFFER_TOO_SMALL,
];

fn check(s: pmx_status, last: impl Fn() -> String) {
    assert!(DEFINED.contains(&s), "status {s:?}: {}", last());
    if s != PMX_OK {
        assert!(!last().is_empty(), "{s:?} without a message");
    }
}

/// A read-only call: a defined status, and the last error exactly as before it (it writes nothing).
fn check_query(s: pmx_status, before: &str, last: impl Fn() -> String) {
    assert!(DEFINED.contains(&s), "status {s:?}");
    assert_eq!(last(), before, "a read-only call changed the last error");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(), failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn random_call_sequences_never_crash(calls in proptest::collection::vec(call(), 1..40)) {
        let c = builtin("nominal");
        let (h, p, m0) = started(c);
        let (sv, rg) = (supervisor(c), rig(c));
        let (mut kc, mut ks) = (0i64, 0i64);
        // SAFETY: live handles; arrays at least as long as the lengths passed; NULL on purpose.
        unsafe {
            assert_eq!(pmx_supervisor_reset(sv, m0.as_ptr()), PMX_OK);
            let lc = || last(|b, n| pmx_controller_last_error(h, b, n));
            let ls = || last(|b, n| pmx_supervisor_last_error(sv, b, n));
            let lp = || last(|b, n| pmx_plant_last_error(p, b, n));
            let lr = || last(|b, n| pmx_rig_last_error(rg, b, n));
            for call in calls {
                match call {
                    Call::Step(d, m) => {
                        let k = kc + i64::from(d.signum()) * i64::from(d % 3 == 0);
                        let y: [f64; 4] = std::array::from_fn(|i| entry(m0[i], m[i]));
                        let mut cmd = [0.0; 2];
                        let s = pmx_controller_step(h, k as f64 * 1e-3, y.as_ptr(), cmd.as_mut_ptr());
                        check(s, lc);
                        if s == PMX_OK {
                            kc = k + 1;
                            prop_assert!(cmd.iter().all(|c| c.is_finite() && c.abs() <= 1.0));
                        }
                    }
                    Call::SupStep(d, m) => {
                        let k = (ks + i64::from(d % 3)).max(0);
                        let y: [f64; 4] = std::array::from_fn(|i| entry(m0[i], m[i]));
                        let mut cmd = [0.0; 2];
                        let s = pmx_supervisor_step(sv, k as f64 * 1e-3, y.as_ptr(), cmd.as_mut_ptr());
                        check(s, ls);
                        if s == PMX_OK {
                            ks = k + 1;
                            prop_assert!(cmd.iter().all(|c| c.is_finite() && c.abs() <= 1.0));
                        }
                    }
                    Call::Reset(m) => {
                        let y: [f64; 4] = std::array::from_fn(|i| entry(m0[i], m[i]));
                        let s = pmx_controller_reset(h, y.as_ptr());
                        check(s, lc);
                        if s == PMX_OK { kc = 0; }
                    }
                    Call::SupReset(m) => {
                        let y: [f64; 4] = std::array::from_fn(|i| entry(m0[i], m[i]));
                        let s = pmx_supervisor_reset(sv, y.as_ptr());
                        check(s, ls);
                        if s == PMX_OK { ks = 0; }
                    }
                    Call::StartState(n) => {
                        let mut b = [0.0; 8];
                        let before = lc();
                        check_query(pmx_controller_start_state(h, b.as_mut_ptr(), usize::from(n % 9)), &before, lc);
                    }
                    Call::Status(n) => {
                        let mut r: pmx_supervisor_report = std::mem::zeroed();
                        r.size = usize::from(n);
                        let before = ls();
                        let s = pmx_supervisor_status(sv, &mut r);
                        check_query(s, &before, ls);
                        prop_assert_eq!(s == PMX_OK, n >= 8);
                    }
                    Call::PlantStep(a, b) => check(pmx_plant_step(p, command(a), command(b), 1e-3), lp),
                    Call::PlantState(n) => {
                        let mut b = [0.0; 8];
                        check(pmx_plant_set_state(p, b.as_ptr(), usize::from(n % 9)), lp);
                        let before = lp();
                        check_query(pmx_plant_state(p, b.as_mut_ptr(), usize::from(n % 9)), &before, lp);
                    }
                    Call::RigMeasure => {
                        let mut y = [0.0; 4];
                        check(pmx_rig_measure(rg, y.as_mut_ptr()), lr);
                    }
                    Call::RigAdvance(a, b) => {
                        check(pmx_rig_advance(rg, [command(a), command(b)].as_ptr()), lr);
                    }
                    Call::Null(w) => {
                        let s = match w % 6 {
                            0 => pmx_controller_step(h, 0.0, null(), null_mut()),
                            1 => pmx_supervisor_step(sv, 0.0, null(), null_mut()),
                            2 => pmx_controller_reset(null_mut(), null()),
                            3 => pmx_plant_state(p, null_mut(), 6),
                            4 => pmx_rig_advance(rg, null()),
                            _ => pmx_supervisor_status(sv, null_mut()),
                        };
                        prop_assert_eq!(s, PMX_NULL_ARGUMENT);
                    }
                }
            }
            pmx_controller_free(h);
            pmx_supervisor_free(sv);
            pmx_plant_free(p);
            pmx_rig_free(rg);
            pmx_config_free(c);
        }
    }
}
