//! A counting global allocator: 100,000 NMPC samples in every option configuration allocate, reallocate
//! and free nothing.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

mod alloc_counter;
mod nmpc_common;
use nmpc_common::{move_horizon, move_ref};
use pm_core::flat::desired_pressures;
use pm_core::nmpc::{Discretisation, Initialisation, Nmpc, NmpcConfig};
use pm_core::params::AxisModel;
const SAMPLES: usize = 100_000;

/// Runs `SAMPLES` steps along a back-and-forth reference; returns (allocs, reallocs, frees) counted
/// during the loop only.
fn run(cfg: NmpcConfig) -> (usize, usize, usize) {
    let model = AxisModel::NOMINAL;
    let (m, ts) = (cfg.horizon, cfg.sample_time);
    let inverse = cfg.initialisation == Initialisation::InverseModel;
    let points: Vec<usize> = cfg.intermediate_points.iter().copied().chain([m]).collect();
    let mut c = Nmpc::new(cfg).unwrap();
    c.reset(&move_horizon(0.0, ts, m, 0.0)).unwrap();
    // Preallocated caller-side buffers (the inverse-model vector, targets).
    let mut u_init = vec![0.0; 2 * m];
    let mut targets = vec![[0.0; 2]; points.len()];
    let mut s = [0.155, 0.0];
    let period = 2.0;
    let reference = |t: f64| {
        let tt = t % period;
        if tt < 1.0 {
            move_ref(0.155, 0.02, 1.0, tt)
        } else {
            move_ref(0.02, 0.155, 1.0, tt - 1.0)
        }
    };
    let (worst, counts) = alloc_counter::measure(|| {
        let mut worst: f64 = 0.0;
        for k in 0..SAMPLES {
            let t = k as f64 * ts;
            for (tg, &i) in targets.iter_mut().zip(&points) {
                let (x, v, _) = reference(t + i as f64 * ts);
                *tg = [x, v];
            }
            let (_, _, am) = reference(t + m as f64 * ts);
            let ua = desired_pressures(&model, targets[points.len() - 1][0], am, 4e5, 0.0);
            if inverse {
                for (i, p) in u_init.chunks_exact_mut(2).enumerate() {
                    let (x, _, a) = reference(t + i as f64 * ts);
                    p.copy_from_slice(&desired_pressures(&model, x, a, 4e5, 0.0));
                }
            }
            let info = c
                .step(
                    s,
                    &targets,
                    ua,
                    0.0,
                    if inverse { Some(&u_init) } else { None },
                )
                .unwrap();
            let u = info.u_apply;
            let a = model.net_force(s[0], u[0], u[1]) / model.mass;
            s = [s[0] + ts * s[1], s[1] + ts * a];
            worst = worst.max((s[0] - reference(t + ts).0).abs());
        }
        worst
    });
    assert!(worst < 5e-3, "closed loop diverged: {worst}");
    counts.tuple()
}

#[test]
fn no_allocation_in_any_configuration() {
    // Control: the counter does see an allocation, a reallocation and a free.
    let ((), counted) = alloc_counter::measure(alloc_counter::alloc_realloc_free);
    assert_eq!(
        counted.tuple(),
        (1, 1, 1),
        "the counting allocator does not count"
    );
    let d = NmpcConfig::default;
    let configs: Vec<(&str, NmpcConfig)> = vec![
        ("default", d()),
        (
            "penalty",
            NmpcConfig {
                constraint_penalty: Some(1e-12),
                ..d()
            },
        ),
        (
            "intermediate points",
            NmpcConfig {
                intermediate_points: vec![4, 8, 12],
                ..d()
            },
        ),
        (
            "heun",
            NmpcConfig {
                discretisation: Discretisation::Heun,
                ..d()
            },
        ),
        (
            "inverse-model init",
            NmpcConfig {
                initialisation: Initialisation::InverseModel,
                ..d()
            },
        ),
        (
            "mean-pressure row",
            NmpcConfig {
                mean_pressure_weight: 1e-7,
                ..d()
            },
        ),
        (
            "iterations = 3",
            NmpcConfig {
                iterations: 3,
                ..d()
            },
        ),
        (
            "armijo off",
            NmpcConfig {
                armijo: false,
                ..d()
            },
        ),
    ];
    for (name, cfg) in configs {
        let (a, r, f) = run(cfg);
        println!("{name:20}: {SAMPLES} samples, allocations {a}, reallocations {r}, frees {f}");
        assert_eq!((a, r, f), (0, 0, 0), "{name}");
    }
}

/// The counters are per thread: allocations that other threads make meanwhile (the test harness, other
/// tests, a loaded machine) are never blamed on the code under test.
#[test]
fn other_threads_allocations_are_not_counted() {
    use std::sync::atomic::{AtomicUsize, Ordering};
    let done = AtomicUsize::new(0);
    std::thread::scope(|s| {
        s.spawn(|| {
            for _ in 0..1000 {
                alloc_counter::alloc_realloc_free();
                done.fetch_add(1, Ordering::SeqCst);
            }
        });
        // This thread allocates nothing while it waits for the other one's 1000 allocation cycles.
        let ((), counted) = alloc_counter::measure(|| {
            while done.load(Ordering::SeqCst) < 1000 {
                std::hint::spin_loop();
            }
        });
        assert_eq!(
            counted.tuple(),
            (0, 0, 0),
            "another thread's allocations were counted"
        );
    });
}
