//! The pressure controller's parts against the model, and its input validation.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use pm_core::lukes::{horner, N_COEFF};
use pm_core::model::Side;
use pm_core::params::AxisModel;
use pm_core::pressure::{
    PressureController, PressureOptions, PressureTuning, Schedule, ScheduledLaw, PRESSURE_SCALE,
};
use pm_core::Error;

const M: AxisModel = AxisModel::NOMINAL;

fn field<T: std::fmt::Debug>(r: Result<T, Error>) -> &'static str {
    match r {
        Err(Error::InvalidInput { field, .. }) => field,
        other => panic!("expected InvalidInput, got {other:?}"),
    }
}

fn ctl(side: Side, opts: PressureOptions) -> PressureController {
    PressureController::new(M, side, opts).unwrap()
}

#[test]
fn schedule_reproduces_the_pressure_equation() {
    for side in Side::BOTH {
        for &(x, v, p, mdot) in &[
            (0.02, 0.3, 2e5, 1e-3),
            (0.155, -0.2, 4e5, -4e-3),
            (0.29, 0.1, 6.5e5, 2e-3),
            (0.1, 0.0, 1.2e5, 0.0),
        ] {
            let s = Schedule::at(&M, side, x, v).unwrap();
            let a = s.rate(M.rt0 * mdot, p);
            let b = M.pressure_rate(side, x, v, p, mdot);
            assert!(
                (a - b).abs() <= 1e-9 * b.abs().max(1.0),
                "{side:?} {a} vs {b}"
            );
        }
    }
}

#[test]
fn expansion_converges_to_the_right_hand_side() {
    let (f, g) = expand_at(Side::Right, 0.08, -0.25, 12);
    for &p in &[1e5, 4e5, 7e5] {
        let x = p / PRESSURE_SCALE;
        let u = 3e3; // W
        let series = horner(&f, x) + horner(&g, x) * u / PRESSURE_SCALE;
        let exact = Schedule::at(&M, Side::Right, 0.08, -0.25)
            .unwrap()
            .rate(u, p)
            / PRESSURE_SCALE;
        assert!(
            (series - exact).abs() < 1e-9 * exact.abs(),
            "{series} vs {exact}"
        );
    }
}

fn expand_at(side: Side, x: f64, v: f64, degree: usize) -> ([f64; N_COEFF], [f64; N_COEFF]) {
    let s = Schedule::at(&M, side, x, v).unwrap();
    let mut f = [0.0; N_COEFF];
    let mut g = [0.0; N_COEFF];
    s.expand(degree, &mut f, &mut g);
    assert_eq!(f[0], 0.0);
    (f, g)
}

#[test]
fn bandwidth_sets_the_linearised_closed_loop_pole() {
    for (x, v) in [(0.155, 0.0), (0.05, 0.3), (0.27, -0.3)] {
        let law =
            ScheduledLaw::new(&M, Side::Left, x, v, PressureTuning::Bandwidth(80.0), 3).unwrap();
        let (f, g) = expand_at(Side::Left, x, v, 3);
        let u1 = law.scaled_law().feedback()[1];
        let pole = f[1] + g[0] * u1;
        assert!((pole + 80.0).abs() < 1e-9, "pole {pole}");
        assert_eq!(law.r, 1.0);
    }
}

#[test]
fn at_rest_the_optimal_law_is_linear() {
    // v_S = 0 gives f = 0, and u* = -sqrt(q/r) x exactly: every term above degree 1 vanishes.
    let law = ScheduledLaw::new(
        &M,
        Side::Left,
        0.155,
        0.0,
        PressureTuning::Bandwidth(80.0),
        5,
    )
    .unwrap();
    let c = law.scaled_law().feedback();
    for &ck in &c[2..] {
        assert!(ck.abs() < 1e-12 * c[1].abs());
    }
    // Moving: nonlinear terms are present but small on the operating range (the paper's Fig. 2).
    let law = ScheduledLaw::new(
        &M,
        Side::Left,
        0.155,
        0.1,
        PressureTuning::Bandwidth(80.0),
        3,
    )
    .unwrap();
    let p = 7e5;
    let nl = law.feedback_nonlinear(p);
    let lin = law.feedback_linear(p);
    assert!(
        nl != 0.0 && nl.abs() < 1e-2 * lin.abs(),
        "nl {nl} lin {lin}"
    );
    assert!((law.feedback(p) - lin - nl).abs() < 1e-9 * lin.abs());
}

#[test]
fn feedforward_inverts_the_model_and_feedback_vanishes_on_the_reference() {
    for side in Side::BOTH {
        let mut c = ctl(side, PressureOptions::default());
        let (x, v, p_d, dp_d) = (0.12, 0.2, 4.5e5, 3e5);
        let u_flat = c.flat_input(x, v, p_d, dp_d);
        let rate = M.pressure_rate(side, x, v, p_d, u_flat / M.rt0);
        assert!((rate - dp_d).abs() < 1e-6 * dp_d, "{rate}");
        // Measured pressure on the reference: u = u_flat, the valve delivers mdot exactly.
        let o = c.step(x, v, p_d, p_d, dp_d).unwrap();
        assert!((o.u - u_flat).abs() < 1e-9 * u_flat.abs());
        assert!((o.u_fb + (o.u_ff - u_flat)).abs() < 1e-9 * u_flat.abs());
        let delivered = c.valve().mass_flow(o.spool, p_d);
        assert!((delivered - o.mass_flow).abs() < 1e-12);
        assert!(!o.capped);
        // Above the reference the feedback pulls the pressure down.
        let hi = c.step(x, v, p_d + 1e4, p_d, dp_d).unwrap();
        assert!(hi.u < o.u);
    }
}

#[test]
fn motion_switch_drops_the_velocity() {
    let mut on = ctl(Side::Left, PressureOptions::default());
    let mut off = ctl(
        Side::Left,
        PressureOptions {
            motion_terms: false,
            ..PressureOptions::default()
        },
    );
    let a = on.step(0.155, 0.3, 4e5, 4e5, 0.0).unwrap();
    let b = off.step(0.155, 0.3, 4e5, 4e5, 0.0).unwrap();
    let c = off.step(0.155, 0.0, 4e5, 4e5, 0.0).unwrap();
    // Moving right the left muscle contracts and its volume grows: it needs inflow,
    // u = A'(dl) v (b0 p + b1 p^2) = 212 W here.
    assert!((a.u - 212.33).abs() < 0.1, "{}", a.u);
    assert_eq!(b, c);
    assert!(b.u.abs() < 1e-9);
}

#[test]
fn capping_near_supply_and_atmosphere() {
    let mut c = ctl(Side::Left, PressureOptions::default());
    // Demand a fast rise at 6.9 bar: the valve cannot deliver it.
    let o = c.step(0.155, 0.0, 6.9e5, 6.95e5, 1e7).unwrap();
    assert!(o.capped && o.spool == 1.0);
    // Demand a fast fall at 1.02 bar.
    let o = c.step(0.155, 0.0, 1.02e5, 1.0e5 + 1.0, -1e7).unwrap();
    assert!(o.capped && o.spool == -1.0);
    // Modest demand in the middle: not capped, spool strictly inside.
    let o = c.step(0.155, 0.0, 4e5, 4e5, 1e5).unwrap();
    assert!(!o.capped && o.spool > 0.0 && o.spool < 1.0);
}

#[test]
fn supply_pressure_override_is_used_by_the_inverse_valve() {
    let mut a = ctl(Side::Left, PressureOptions::default());
    let mut b = ctl(
        Side::Left,
        PressureOptions {
            supply_pressure: 6e5,
            ..PressureOptions::default()
        },
    );
    assert_eq!(b.valve().p_sup, 6e5);
    let oa = a.step(0.155, 0.0, 4e5, 4e5, 2e5).unwrap();
    let ob = b.step(0.155, 0.0, 4e5, 4e5, 2e5).unwrap();
    assert!(ob.spool > oa.spool);
    assert_eq!(oa.mass_flow, ob.mass_flow);
}

#[test]
fn bad_options_name_their_key() {
    let bad = |o: PressureOptions| field(PressureController::new(M, Side::Left, o));
    let d = PressureOptions::default();
    assert_eq!(
        bad(PressureOptions {
            lukes_degree: 0,
            ..d
        }),
        "controller.lukes_degree"
    );
    assert_eq!(
        bad(PressureOptions {
            lukes_degree: 13,
            ..d
        }),
        "controller.lukes_degree"
    );
    for s in [0.0, -80.0, f64::NAN, f64::INFINITY] {
        let o = PressureOptions {
            tuning: PressureTuning::Bandwidth(s),
            ..d
        };
        assert_eq!(bad(o), "controller.pressure_bandwidth");
    }
    for q in [0.0, -1.0, f64::NAN] {
        let o = PressureOptions {
            tuning: PressureTuning::Weights { q, r: 1.0 },
            ..d
        };
        assert_eq!(bad(o), "controller.pressure_weights.q");
    }
    for r in [0.0, -1.0, f64::INFINITY] {
        let o = PressureOptions {
            tuning: PressureTuning::Weights { q: 1.0, r },
            ..d
        };
        assert_eq!(bad(o), "controller.pressure_weights.r");
    }
    for ps in [1e5, 0.5e5, f64::NAN] {
        assert_eq!(
            bad(PressureOptions {
                supply_pressure: ps,
                ..d
            }),
            "controller.model.supply_pressure"
        );
    }
    assert!(PressureController::new(
        M,
        Side::Left,
        PressureOptions {
            lukes_degree: 12,
            ..d
        }
    )
    .is_ok());
}

#[test]
fn bad_measurements_are_rejected_and_leave_the_state() {
    for side in Side::BOTH {
        let mut c = ctl(side, PressureOptions::default());
        c.step(0.155, 0.1, 4e5, 4e5, 0.0).unwrap();
        let before_out = *c.last_output();
        let before_law = *c.last_law().unwrap();
        let (p, pd, dpd) = match side {
            Side::Left => ("p_l", "p_ld", "dp_ld"),
            Side::Right => ("p_r", "p_rd", "dp_rd"),
        };
        assert_eq!(field(c.step(f64::NAN, 0.1, 4e5, 4e5, 0.0)), "x_S");
        assert_eq!(field(c.step(0.155, f64::INFINITY, 4e5, 4e5, 0.0)), "v_S");
        assert_eq!(field(c.step(0.155, 0.1, f64::NAN, 4e5, 0.0)), p);
        assert_eq!(field(c.step(0.155, 0.1, -1.0, 4e5, 0.0)), p);
        assert_eq!(field(c.step(0.155, 0.1, 4e5, f64::NEG_INFINITY, 0.0)), pd);
        assert_eq!(field(c.step(0.155, 0.1, 4e5, 0.0, 0.0)), pd);
        assert_eq!(field(c.step(0.155, 0.1, 4e5, 4e5, f64::NAN)), dpd);
        // Absurd velocity: sigma no longer exceeds |f_1|.
        assert_eq!(
            field(c.step(0.155, 1e6, 4e5, 4e5, 0.0)),
            "controller.pressure_bandwidth"
        );
        // Far outside the stroke the volume map is not positive.
        assert_eq!(
            field(c.step(
                if side == Side::Left { -5.0 } else { 5.0 },
                0.0,
                4e5,
                4e5,
                0.0
            )),
            "x_S"
        );
        assert_eq!(*c.last_output(), before_out);
        assert_eq!(*c.last_law().unwrap(), before_law);
    }
}

#[test]
fn spool_is_always_within_bounds() {
    let mut c = ctl(Side::Right, PressureOptions::default());
    for i in 0..200 {
        let p = 1.01e5 + i as f64 * 3e3;
        for &(pd, dpd) in &[(1.2e5, -5e6), (6.8e5, 5e6), (4e5, 0.0)] {
            let o = c.step(0.2, -0.3, p, pd, dpd).unwrap();
            assert!((-1.0..=1.0).contains(&o.spool));
        }
    }
}

#[test]
fn both_loops_step_together_and_fail_together() {
    use pm_core::pressure::PressureLoops;
    let mut pair = PressureLoops::new(M, PressureOptions::default()).unwrap();
    let out = pair
        .step([0.155, 0.1, 4e5, 4.1e5], [4e5, 4e5], [0.0, 0.0])
        .unwrap();
    assert!(out[0].u_fb.abs() > 1e3);
    assert_eq!(pair.get(Side::Left).last_output(), &out[0]);
    assert_eq!(pair.get(Side::Right).last_output(), &out[1]);
    // Right pressure above its reference, left on it: the right loop vents relative to the left.
    assert!(out[1].u < out[0].u);
    // A bad right pressure: neither loop changes (the left would have succeeded).
    assert_eq!(
        field(pair.step([0.2, 0.0, 3e5, f64::NAN], [3e5, 3e5], [0.0, 0.0])),
        "p_r"
    );
    assert_eq!(pair.get(Side::Left).last_output(), &out[0]);
    assert_eq!(pair.get(Side::Right).last_output(), &out[1]);
}
