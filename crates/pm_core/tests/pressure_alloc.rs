//! Real-time rule: the Lukes recursion and a pressure-controller step never allocate.
//! A counting global allocator (`alloc_counter`, this test binary only) checks it.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod alloc_counter;

use pm_core::lukes::{scalar_law, ScalarLaw, MAX_DEGREE};
use pm_core::model::Side;
use pm_core::params::AxisModel;
use pm_core::pressure::{PressureController, PressureLoops, PressureOptions};
#[test]
fn controller_step_and_recursion_do_not_allocate() {
    let mut ctl = [
        PressureController::new(AxisModel::NOMINAL, Side::Left, PressureOptions::default())
            .unwrap(),
        PressureController::new(
            AxisModel::NOMINAL,
            Side::Right,
            PressureOptions {
                lukes_degree: MAX_DEGREE,
                ..PressureOptions::default()
            },
        )
        .unwrap(),
    ];
    let f = [0.0, -0.3, 0.1, 0.02];
    let g = [1.26, -0.5, 0.2];
    let mut pair = PressureLoops::new(AxisModel::NOMINAL, PressureOptions::default()).unwrap();
    let mut out = [0.0; MAX_DEGREE + 1];
    let mut acc = 0.0;
    let ((), counts) = alloc_counter::measure(|| {
        for k in 0..2000 {
            let t = k as f64 * 1e-3;
            let x = 0.155 + 0.1 * t.sin();
            for c in ctl.iter_mut() {
                let o = c
                    .step(x, 0.1 * t.cos(), 4e5 + 1e4 * t.sin(), 4e5, 1e4)
                    .unwrap();
                acc += o.spool;
                // Errors are values too: no allocation on the error path.
                assert!(c.step(f64::NAN, 0.0, 4e5, 4e5, 0.0).is_err());
            }
            let o = pair
                .step([x, 0.1, 4.1e5, 3.9e5], [4e5, 4e5], [0.0, 1e3])
                .unwrap();
            acc += o[0].spool + o[1].spool;
            assert!(pair
                .step([x, 0.1, 4.1e5, -1.0], [4e5, 4e5], [0.0, 1e3])
                .is_err());
            scalar_law(&f, &g, 2.0, 0.5, 1 + k % MAX_DEGREE, &mut out).unwrap();
            acc += ScalarLaw::solve(&f, &g, 2.0, 0.5, 3).unwrap().eval(0.2) + out[1];
        }
    });
    assert!(acc.is_finite());
    assert_eq!(
        counts.tuple(),
        (0, 0, 0),
        "allocations, reallocations, frees during controller steps"
    );
    // The counter does count.
    let (v, counted) = alloc_counter::measure(|| std::hint::black_box(vec![1u8; 16]));
    assert!(counted.allocs + counted.reallocs > 0 && v.len() == 16);
}
