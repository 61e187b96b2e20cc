//! A counting global allocator: `Supervisor::step` allocates, reallocates and frees nothing, on the
//! fault-free path and on the fault path (dropouts, spikes, a stuck channel, the safe state).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

mod alloc_counter;
mod cascade_common;
use cascade_common::{five_seconds, start_plant, DT};
use pm_core::cascade::CascadeConfig;
use pm_core::params::PlantParams;
use pm_core::supervisor::{Supervisor, SupervisorConfig};

fn run(faulty: bool) -> ((usize, usize, usize), u8) {
    let r = five_seconds();
    let mut plant = start_plant(PlantParams::RIG, &r);
    let mut sup =
        Supervisor::new(SupervisorConfig::default(), CascadeConfig::default(), r).unwrap();
    let s = plant.state();
    sup.reset([s[0], s[1], s[2], s[3]]).unwrap();
    let (level_max, counts) = alloc_counter::measure(|| {
        let mut level_max = 0;
        for k in 0..5000 {
            let s = plant.state();
            let mut y = [s[0], s[1], s[2], s[3]];
            if faulty {
                if (2000..2030).contains(&k) {
                    y[0] = f64::NAN;
                }
                if k == 2500 {
                    y[2] += 2e5;
                }
                if k >= 3000 {
                    y[1] = 0.123;
                }
            }
            let c = sup.step(k as f64 * DT, y).unwrap();
            level_max = level_max.max(sup.level());
            let _ = sup.status();
            plant.step(c[0], c[1], DT).unwrap();
        }
        level_max
    });
    (counts.tuple(), level_max)
}

#[test]
fn supervisor_steps_allocate_nothing() {
    let ((), counted) = alloc_counter::measure(alloc_counter::alloc_realloc_free);
    assert_eq!(
        counted.tuple(),
        (1, 1, 1),
        "the counting allocator does not count"
    );
    assert_eq!(run(false), ((0, 0, 0), 0));
    let (counts, level_max) = run(true);
    assert_eq!(counts, (0, 0, 0));
    assert_eq!(level_max, 3, "the faulty run reaches the safe state");
}
