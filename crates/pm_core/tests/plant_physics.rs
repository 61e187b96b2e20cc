//! The plant's physics pinned with figures a reader can check by hand (issue 2 acceptance).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

use pm_core::model::Side;
use pm_core::params::{AxisModel, PlantParams};
use pm_core::plant::{Motion, Path, Plant};
use pm_core::valve::Valve;
use pm_core::Error;

fn plant(params: PlantParams) -> Plant {
    Plant::new(params).unwrap()
}

#[test]
fn datasheet_net_force_at_four_bar() {
    let m = AxisModel::NOMINAL;
    let f = |x| m.net_force(x, 4e5, 4e5);
    assert!((f(0.02) - 618.8).abs() < 0.05, "{}", f(0.02));
    assert!(f(0.155).abs() < 1e-9, "{}", f(0.155));
    assert!((f(0.29) + 618.8).abs() < 0.05, "{}", f(0.29));
}

#[test]
fn valve_figures_and_both_flow_directions() {
    let v = Valve::NOMINAL;
    // s = +1 into a muscle at 1 bar: choked, C rho0 p_sup.
    assert!((v.mass_flow(1.0, 1e5) - 0.022811).abs() < 5e-7);
    // s = -1 from 2 bar: subsonic, psi(0.5) = sqrt(1 - (0.2/0.7)^2).
    assert!((v.mass_flow(-1.0, 2e5) + 0.0062458).abs() < 5e-8);
    // Reverse flow where the muscle is above its port's pressure.
    assert!(
        v.mass_flow(1.0, 7.5e5) < 0.0,
        "muscle above supply must flow back"
    );
    assert!(
        v.mass_flow(-1.0, 0.8e5) > 0.0,
        "muscle below atmosphere must draw air in"
    );
    // Flow is proportional to the opening.
    assert!((v.mass_flow(0.25, 3e5) - 0.25 * v.mass_flow(1.0, 3e5)).abs() < 1e-15);
    assert_eq!(v.mass_flow(0.0, 3e5), 0.0);
}

#[test]
fn inverse_valve_undoes_the_valve_where_not_saturated() {
    let v = Valve::NOMINAL;
    let mut worst: f64 = 0.0;
    for i in 0..=40 {
        let p = 1.1e5 + (6.9e5 - 1.1e5) * i as f64 / 40.0;
        for j in 0..=40 {
            let s = -0.99 + 1.98 * j as f64 / 40.0;
            let (s_back, capped) = v.inverse(v.mass_flow(s, p), p);
            assert!(!capped);
            worst = worst.max((s_back - s).abs());
        }
    }
    assert!(worst < 1e-12, "worst inverse error {worst}");
    // Beyond capacity the command saturates and says so.
    let (s, capped) = v.inverse(1.0, 3e5);
    assert_eq!((s, capped), (1.0, true));
    let (s, capped) = v.inverse(-1.0, 3e5);
    assert_eq!((s, capped), (-1.0, true));
    // No filling is possible at or above the supply pressure.
    assert_eq!(v.inverse(1e-3, 7e5), (0.0, true));
}

#[test]
fn held_carriage_vents_and_fills_monotonically_within_the_port_pressures() {
    let mut p = plant(PlantParams::RIG);
    p.set_motion(Motion::Held(0.155)).unwrap();
    p.set_state([0.155, 0.0, 4e5, 4e5, 0.0, 0.0]).unwrap();
    let (mut last_l, mut last_r) = (4e5, 4e5);
    for _ in 0..3000 {
        p.step(-1.0, 1.0, 1e-3).unwrap();
        let s = p.state();
        assert!(
            s[2] <= last_l + 1e-9,
            "venting must be monotone: {} after {}",
            s[2],
            last_l
        );
        assert!(
            s[3] >= last_r - 1e-9,
            "filling must be monotone: {} after {}",
            s[3],
            last_r
        );
        assert!(s[2] >= 1e5 - 1e-6, "never below atmosphere: {}", s[2]);
        assert!(s[3] <= 7e5 + 1e-6, "never above supply: {}", s[3]);
        (last_l, last_r) = (s[2], s[3]);
    }
    assert!(last_l - 1e5 < 50.0, "vented to {last_l}");
    assert!(7e5 - last_r < 50.0, "filled to {last_r}");
}

#[test]
fn closed_valves_keep_p_v_pow_n_along_a_prescribed_motion() {
    let params = PlantParams::RIG;
    let mut p = plant(params);
    let n = 2001;
    let w = std::f64::consts::TAU * 1.5;
    let t: Vec<f64> = (0..n).map(|i| i as f64 * 1e-3).collect();
    let x: Vec<f64> = t.iter().map(|&t| 0.155 + 0.1 * (w * t).sin()).collect();
    let v: Vec<f64> = t.iter().map(|&t| 0.1 * w * (w * t).cos()).collect();
    p.set_motion(Motion::Path(Path::new(t, x, v).unwrap()))
        .unwrap();
    p.set_state([0.155, 0.0, 3e5, 5e5, 0.0, 0.0]).unwrap();
    let a = params.axis;
    let invariant = |s: [f64; 6]| {
        [Side::Left, Side::Right].map(|side| {
            let pi = if side == Side::Left { s[2] } else { s[3] };
            pi * a.volume(a.contraction(side, s[0]), pi).powf(a.n)
        })
    };
    let c0 = invariant(p.state());
    let mut worst: f64 = 0.0;
    for _ in 0..1000 {
        p.step(0.0, 0.0, 1e-3).unwrap();
        let c = invariant(p.state());
        for k in 0..2 {
            worst = worst.max(((c[k] - c0[k]) / c0[k]).abs());
        }
    }
    // The motion is real: the pressures moved by far more than the drift.
    assert!(p.state()[2] != 3e5);
    assert!(worst < 1e-8, "relative drift of p V^n: {worst:e}");
}

/// Static equilibrium with closed valves: the position where the adiabatic pressures balance the forces.
fn closed_valve_equilibrium(a: &AxisModel, x0: f64, p0: [f64; 2]) -> f64 {
    let pressure = |side: Side, x: f64, p_init: f64| {
        let c = p_init * a.volume(a.contraction(side, x0), p_init).powf(a.n);
        let mut p = p_init;
        for _ in 0..100 {
            p = c / a.volume(a.contraction(side, x), p).powf(a.n);
        }
        p
    };
    let net = |x: f64| {
        a.muscle_force(Side::Left, x, pressure(Side::Left, x, p0[0]))
            - a.muscle_force(Side::Right, x, pressure(Side::Right, x, p0[1]))
    };
    let (mut lo, mut hi) = (0.02, 0.29);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if net(mid) > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

fn release_and_record(params: PlantParams, seconds: f64) -> (Vec<f64>, f64) {
    let mut p = plant(params);
    p.set_state([0.08, 0.0, 4e5, 4e5, 0.0, 0.0]).unwrap();
    let x_eq = closed_valve_equilibrium(&params.axis, 0.08, [4e5, 4e5]);
    let n = (seconds / 1e-3) as usize;
    let mut xs = Vec::with_capacity(n);
    for _ in 0..n {
        p.step(0.0, 0.0, 1e-3).unwrap();
        xs.push(p.state()[0]);
    }
    assert!(!p.end_stop_hit());
    (xs, x_eq)
}

/// Successive peak excursions |x - x_eq| at the turning points.
fn peaks(xs: &[f64], x_eq: f64) -> Vec<f64> {
    (1..xs.len() - 1)
        .filter(|&i| (xs[i] - xs[i - 1]) * (xs[i + 1] - xs[i]) < 0.0)
        .map(|i| (xs[i] - x_eq).abs())
        .collect()
}

#[test]
fn released_carriage_oscillates_about_equilibrium_and_friction_damps_it() {
    // Frictionless: an undamped oscillation about the equilibrium, amplitude kept.
    let (xs, x_eq) = release_and_record(PlantParams::NOMINAL, 2.0);
    // Released at 0.08 m: the left muscle contracts, its pressure falls, so the balance lies short of
    // mid-stroke.
    assert!(x_eq > 0.08 && x_eq < 0.155, "equilibrium {x_eq}");
    let mean_late = xs[1000..].iter().sum::<f64>() / (xs.len() - 1000) as f64;
    assert!(
        (mean_late - x_eq).abs() < 0.01,
        "oscillates about x_eq: mean {mean_late} vs {x_eq}"
    );
    let pk = peaks(&xs, x_eq);
    assert!(pk.len() >= 6, "it oscillates: {} turning points", pk.len());
    assert!(
        (pk[pk.len() - 1] - pk[0]).abs() < 0.01 * pk[0],
        "no damping without friction: {pk:?}"
    );
    // With the rig's friction the excursions decay and the carriage settles near the equilibrium.
    let mut rig = PlantParams::RIG;
    rig.axis.force_map = AxisModel::NOMINAL.force_map;
    let (xs, x_eq) = release_and_record(rig, 6.0);
    let pk = peaks(&xs, x_eq);
    assert!(pk.len() >= 3, "it still oscillates: {pk:?}");
    for w in pk.windows(2).take(3) {
        assert!(w[1] < w[0], "friction must damp the oscillation: {pk:?}");
    }
    let x_end = *xs.last().unwrap();
    assert!(
        (x_end - x_eq).abs() < 5e-3,
        "settles within the friction band: {x_end} vs {x_eq}"
    );
    // The regularised friction (tanh) lets it creep, slowly: under 0.5 mm in the last 0.5 s.
    assert!(
        (x_end - xs[xs.len() - 500]).abs() < 5e-4,
        "and practically stops"
    );
}

#[test]
fn pushed_into_an_end_stop_it_stops_there_and_reports_it() {
    let mut p = plant(PlantParams::RIG);
    p.set_state([0.155, 0.0, 4e5, 4e5, 0.0, 0.0]).unwrap();
    for _ in 0..2000 {
        p.step(-1.0, 1.0, 1e-3).unwrap();
    }
    let s = p.state();
    assert!(p.end_stop_hit(), "the hit is reported");
    assert!(
        s[0] < 0.0 && s[0] > -2e-3,
        "resting in the stop, small penetration: {}",
        s[0]
    );
    assert!(s[1].abs() < 1e-6, "at rest: {}", s[1]);
    p.clear_end_stop();
    assert!(!p.end_stop_hit());
}

/// The state after 0.2 s from `start` with the commands `cmd` held, at integration step `h`.
fn held_run(params: PlantParams, h: f64, start: [f64; 6], cmd: [f64; 2]) -> [f64; 6] {
    let mut params = params;
    params.integration_step = h;
    let mut p = plant(params);
    p.set_state(start).unwrap();
    p.step(cmd[0], cmd[1], 0.2).unwrap();
    p.state()
}

/// Observed convergence orders between steps `h`, `h / 2` and `h / 4` against a 1e-5 run, position in
/// mm and pressures in bar (comparable magnitudes).
fn observed_orders(params: PlantParams, h: f64, start: [f64; 6], cmd: [f64; 2]) -> (f64, f64) {
    let reference = held_run(params, 1e-5, start, cmd);
    let err = |h: f64| {
        let s = held_run(params, h, start, cmd);
        ((s[0] - reference[0]) * 1e3)
            .abs()
            .max(((s[2] - reference[2]) / 1e5).abs())
            .max(((s[3] - reference[3]) / 1e5).abs())
    };
    let (e1, e2, e3) = (err(h), err(h / 2.0), err(h / 4.0));
    let (r1, r2) = ((e1 / e2).log2(), (e2 / e3).log2());
    println!("orders {r1:.2}, {r2:.2} (errors {e1:e} {e2:e} {e3:e})");
    (r1, r2)
}

#[test]
fn rk4_converges_at_fourth_order() {
    let (r1, r2) = observed_orders(
        PlantParams::NOMINAL,
        2e-3,
        [0.12, 0.0, 4e5, 4e5, 0.0, 0.0],
        [0.08, -0.05],
    );
    assert!(r1 > 3.6 && r2 > 3.6, "observed orders {r1:.2}, {r2:.2}");
}

/// Steps in the asymptotic range of the rig: its friction (tanh(v / 1 mm/s)) is stiff near rest, 670 1/s.
const H_RIG: f64 = 2.5e-4;

/// With the rig's 3 ms spool lag and both spools passing through 0 while their commands are held (the
/// valve switches between exhaust and supply there, a kink of the flow), the plant still converges at
/// fourth order: the lag is integrated exactly and the step is cut at the crossing.
#[test]
fn a_lagged_spool_through_zero_keeps_fourth_order() {
    let (r1, r2) = observed_orders(
        PlantParams::RIG,
        H_RIG,
        [0.12, 0.0, 4e5, 4e5, -0.3, 0.2],
        [0.08, -0.05],
    );
    assert!(r1 > 3.6 && r2 > 3.6, "observed orders {r1:.2}, {r2:.2}");
}

/// The spool lag is the exact first-order response to the held command, however short the lag is
/// against the integration step (an explicit RK4 on the lag would blow up at h / tau = 100).
#[test]
fn the_spool_lag_is_exact_at_any_step() {
    let mut params = PlantParams::RIG;
    params.valve.time_constant = 1e-5;
    params.integration_step = 1e-3;
    let mut p = plant(params);
    p.set_state([0.12, 0.0, 4e5, 4e5, -0.3, 0.4]).unwrap();
    p.step(0.5, -0.2, 2e-5).unwrap();
    let e = (-2.0f64).exp();
    let s = p.state();
    assert!((s[4] - (0.5 + (-0.3 - 0.5) * e)).abs() < 1e-15, "{}", s[4]);
    assert!((s[5] - (-0.2 + (0.4 + 0.2) * e)).abs() < 1e-15, "{}", s[5]);
    assert!(s[2].is_finite() && s[3].is_finite());
}

#[test]
fn non_finite_or_out_of_range_input_leaves_the_state_unchanged() {
    let mut p = plant(PlantParams::RIG);
    p.set_state([0.1, 0.01, 3e5, 5e5, 0.1, -0.1]).unwrap();
    p.step(0.2, -0.2, 1e-3).unwrap();
    let before = p.state();
    let field = |r: pm_core::Result<()>| match r {
        Err(Error::InvalidInput { field, .. }) => field,
        other => panic!("expected InvalidInput, got {other:?}"),
    };
    assert_eq!(field(p.step(f64::NAN, 0.0, 1e-3)), "s_l");
    assert_eq!(field(p.step(0.0, f64::INFINITY, 1e-3)), "s_r");
    assert_eq!(field(p.step(1.5, 0.0, 1e-3)), "s_l");
    assert_eq!(field(p.step(0.0, 0.0, -1e-3)), "dt");
    assert_eq!(field(p.step(0.0, 0.0, f64::NAN)), "dt");
    assert_eq!(
        field(p.set_state([0.1, f64::NAN, 3e5, 3e5, 0.0, 0.0])),
        "v_S"
    );
    assert_eq!(field(p.set_state([0.1, 0.0, -3e5, 3e5, 0.0, 0.0])), "p_l");
    assert_eq!(p.state(), before);
}

/// The integration hook sees strictly increasing times, the last one exactly at the end of the call,
/// also late in a run where a spool crossing within 1e-14 s of the start would not move the clock.
#[test]
fn the_hook_times_increase_and_end_at_the_sample_late_in_a_run() {
    for (t0, s0) in [
        (0.0, -5e-13),
        (1000.0, -5e-13),
        (1000.0, -0.3),
        (100.0, 0.2),
    ] {
        let mut p = plant(PlantParams::RIG);
        p.set_state([0.12, 0.0, 4e5, 4e5, s0, 0.1]).unwrap();
        p.set_time(t0).unwrap();
        let mut times = Vec::new();
        p.step_with(0.5, -0.4, 1e-3, |t, _| times.push(t)).unwrap();
        assert!(times.windows(2).all(|w| w[1] > w[0]), "{t0}: {times:?}");
        assert!(times[0] > t0, "{t0}: {times:?}");
        assert_eq!(*times.last().unwrap(), t0 + 1e-3, "{t0}: {times:?}");
        assert_eq!(p.time(), t0 + 1e-3);
    }
}

/// A step that diverges leaves the whole state as it was, the spools included (also without a lag,
/// where the spools are the commands). The divergence: viscous friction of 1e5 N s/m on 30 kg at a
/// 1e-2 s step, far outside explicit RK4's stability (h d_v / m = 33).
#[test]
fn a_diverging_step_leaves_the_spools_as_they_were() {
    let mut params = PlantParams::NOMINAL;
    params.integration_step = 1e-2;
    params.friction = Some(pm_core::params::FrictionParams {
        viscous: 1e5,
        ..pm_core::params::FrictionParams::RIG
    });
    let mut p = plant(params);
    p.set_state([0.155, 0.5, 4e5, 4e5, 0.0, 0.0]).unwrap();
    let before = p.state();
    let r = p.step(0.6, -0.3, 0.1);
    assert!(matches!(r, Err(Error::Solver { .. })), "{r:?}");
    assert_eq!(p.state(), before);
}
