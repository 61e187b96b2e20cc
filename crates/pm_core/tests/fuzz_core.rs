//! Property tests with arbitrary f64 input (NaN, infinities, subnormals, huge values) on the real-time
//! parts: `Nmpc::step`, the pressure loops (scalar and coupled laws) and the cascade `AxisController`
//! never panic and never return a non-finite output; an error is a value and leaves the state as it
//! was (the next valid step gives the same command as on a twin that never saw the bad input).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

mod fuzz_common;
use fuzz_common::{around, config, measurement, plausible, wild};
use pm_core::cascade::{AxisController, CascadeConfig};
use pm_core::nmpc::{Initialisation, Nmpc, NmpcConfig};
use pm_core::params::AxisModel;
use pm_core::pressure::{PressureLaw, PressureLoops, PressureOptions};
use pm_core::trajectory::Reference;
use pm_core::trajectory::{Move, Moves};
use proptest::prelude::*;
use proptest::test_runner::TestRunner;

fn reference() -> Reference {
    let moves = Moves::new(0.155, 4e5, vec![Move::position(0.01, 0.3, 0.10)]).unwrap();
    Reference::from_moves(moves, 1e-3).unwrap()
}

fn finite2(u: [f64; 2]) -> bool {
    u.iter().all(|x| x.is_finite())
}

#[test]
fn nmpc_step_never_panics_and_returns_finite_inputs() {
    let strategy = (
        (around(-0.2, 0.5), around(-3.0, 3.0)),
        proptest::collection::vec((around(-0.1, 0.4), around(-2.0, 2.0)), 1..=1),
        (around(1e5, 7e5), around(1e5, 7e5)),
        around(-300.0, 300.0),
        proptest::option::of(proptest::collection::vec(around(1e5, 7e5), 30)),
        any::<bool>(),
        any::<bool>(),
    );
    TestRunner::new(config())
        .run(
            &strategy,
            |(x0, targets, ua, f_hat, u_init, inverse, armijo)| {
                let mut cfg = NmpcConfig {
                    armijo,
                    ..NmpcConfig::default()
                };
                if inverse {
                    cfg.initialisation = Initialisation::InverseModel;
                }
                let [lo, hi] = cfg.pressure_limits;
                let mut nmpc = Nmpc::with_model(cfg, AxisModel::NOMINAL).unwrap();
                let t: Vec<[f64; 2]> = targets.iter().map(|&(a, b)| [a, b]).collect();
                if let Ok(info) =
                    nmpc.step([x0.0, x0.1], &t, [ua.0, ua.1], f_hat, u_init.as_deref())
                {
                    prop_assert!(finite2(info.u_apply), "{info:?}");
                    prop_assert!(finite2(info.u_next), "{info:?}");
                    // Armijo off does not roll the step out: its error after is NaN, unless an
                    // iteration found the error exactly zero and took no step (then 0, and the
                    // vector is kept unclamped).
                    let no_step = info.error_norm_after == 0.0;
                    prop_assert!(
                        info.error_norm_after.is_finite() == armijo || no_step,
                        "{info:?}"
                    );
                    let within = |u: &f64| (lo..=hi).contains(u);
                    prop_assert!(nmpc.improved().iter().all(within) || no_step, "{info:?}");
                }
                Ok(())
            },
        )
        .unwrap();
}

#[test]
fn pressure_loops_never_panic_and_return_spools_in_range() {
    let strategy = (
        measurement(),
        (around(1e5, 7e5), around(1e5, 7e5)),
        (around(-1e6, 1e6), around(-1e6, 1e6)),
        any::<bool>(),
    );
    let scalar = PressureLoops::new(AxisModel::NOMINAL, PressureOptions::default()).unwrap();
    let coupled = PressureLoops::new(
        AxisModel::NOMINAL,
        PressureOptions {
            law: PressureLaw::Coupled {
                mean_bandwidth: 40.0,
                difference_bandwidth: 40.0,
            },
            ..PressureOptions::default()
        },
    )
    .unwrap();
    TestRunner::new(config())
        .run(&strategy, |(m, p_d, dp_d, use_coupled)| {
            let mut loops = if use_coupled {
                coupled.clone()
            } else {
                scalar.clone()
            };
            if let Ok(out) = loops.step(m, [p_d.0, p_d.1], [dp_d.0, dp_d.1]) {
                for o in out {
                    prop_assert!(
                        o.spool.is_finite() && o.spool.abs() <= 1.0,
                        "{o:?} for {m:?}"
                    );
                    prop_assert!(
                        o.u.is_finite() && o.mass_flow.is_finite(),
                        "{o:?} for {m:?}"
                    );
                }
            }
            Ok(())
        })
        .unwrap();
}

#[test]
fn cascade_never_panics_gives_finite_commands_and_errors_change_nothing() {
    // A run of steps, each with a plausible or an arbitrary measurement (and sometimes a wrong time).
    let step = (
        prop_oneof![2 => plausible(), 1 => measurement()],
        prop_oneof![9 => Just(None), 1 => wild().prop_map(Some)],
    );
    let strategy = (plausible(), proptest::collection::vec(step, 1..40));
    let base = AxisController::new(CascadeConfig::default(), reference()).unwrap();
    TestRunner::new(config())
        .run(&strategy, |(m0, steps)| {
            let mut c = base.clone();
            if c.reset(m0).is_err() {
                return Ok(());
            }
            for (m, bad_t) in steps {
                let t = bad_t.unwrap_or(c.next_index() as f64 * 1e-3);
                let before = c.clone();
                match c.step(t, m) {
                    Ok(s) => {
                        prop_assert!(
                            s.iter().all(|x| x.is_finite() && x.abs() <= 1.0),
                            "{s:?} for {m:?}"
                        );
                    }
                    Err(_) => {
                        // Unchanged: the next valid step equals the twin's.
                        prop_assert_eq!(c.next_index(), before.next_index());
                        let mut twin = before;
                        let k = c.next_index() as f64 * 1e-3;
                        let probe = [0.155, 0.0, 4e5, 4e5];
                        let a = c.step(k, probe);
                        let b = twin.step(k, probe);
                        prop_assert_eq!(a, b);
                        if a.is_err() {
                            return Ok(());
                        }
                    }
                }
            }
            Ok(())
        })
        .unwrap();
}

/// The supervisor never panics and never gives a non-finite command, whatever the four readings (NaN,
/// inf, subnormal, huge): every step returns a command within [-1, 1]; only a bad time is an error.
#[test]
fn supervisor_never_panics_and_always_commands_within_range() {
    use pm_core::supervisor::{Supervisor, SupervisorConfig};
    let step = (
        prop_oneof![2 => plausible(), 1 => measurement()],
        prop_oneof![9 => Just(None), 1 => wild().prop_map(Some)],
    );
    let strategy = (measurement(), proptest::collection::vec(step, 1..40));
    let base = Supervisor::new(
        SupervisorConfig {
            enabled: true,
            ..SupervisorConfig::default()
        },
        CascadeConfig::default(),
        reference(),
    )
    .unwrap();
    TestRunner::new(config())
        .run(&strategy, |(m0, steps)| {
            let mut s = base.clone();
            let _ = s.reset(m0);
            // The last accepted time: a later one (an overrun) is valid, an earlier or non-finite one not.
            // (0 after reset).
            let (mut last, mut first) = (0.0, true);
            for (m, wild_t) in steps {
                let t = wild_t.unwrap_or(if first { 0.0 } else { last + 1e-3 });
                match s.step(t, m) {
                    Ok(c) => {
                        prop_assert!(
                            c.iter().all(|x| x.is_finite() && x.abs() <= 1.0),
                            "{c:?} for {m:?}"
                        );
                        (last, first) = (t, false);
                    }
                    Err(pm_core::Error::InvalidInput { field, .. }) => {
                        prop_assert_eq!(field, "t", "only a bad time is an error");
                        // refused: non-finite, earlier than the last step, or beyond the sample grid
                        prop_assert!(
                            !t.is_finite() || t < last || t > 1e12,
                            "t {t} refused after {last}"
                        );
                    }
                    Err(e) => prop_assert!(false, "unexpected error {e:?}"),
                }
            }
            Ok(())
        })
        .unwrap();
}
