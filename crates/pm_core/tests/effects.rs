//! Each plant and sensor effect against its own physics: the hysteresis loop (positive area, the
//! energy of the Maxwell-slip model, the same loop at two rates), a delay shifts its signal by exactly
//! the delay, quantisation gives the stated levels, and the reservoir recovers with the line's time
//! constant.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use pm_core::effects::{quantise, DelayLine, MaxwellSlip, MeasurementChain};
use pm_core::params::PlantParams;
use pm_core::params::SensorParams;
use pm_core::params::{
    HysteresisParams, LoopEffects, PlantEffects, ReservoirParams, VelocitySource,
};
use pm_core::plant::{Motion, Path, Plant};
use pm_core::sensors::Sensors;

const H: HysteresisParams = HysteresisParams::DEFAULT;

/// The loop area `oint F dl` of a closed path (trapezoidal).
fn loop_area(dl: &[f64], f: &[f64]) -> f64 {
    dl.windows(2)
        .zip(f.windows(2))
        .map(|(x, y)| 0.5 * (y[0] + y[1]) * (x[1] - x[0]))
        .sum()
}

#[test]
fn maxwell_slip_loop_has_the_models_dissipated_energy() {
    // One settling cycle, then one measured cycle of amplitude A > delta, triangle wave.
    let (mid, amp, n) = (0.12, 0.01, 4000);
    let mut m = MaxwellSlip::new(H, mid);
    let tri = |i: usize| {
        let ph = (i % n) as f64 / n as f64;
        mid + amp
            * if ph < 0.25 {
                4.0 * ph
            } else if ph < 0.75 {
                2.0 - 4.0 * ph
            } else {
                4.0 * ph - 4.0
            }
    };
    for i in 0..n {
        m.update(tri(i));
    }
    let (mut x, mut f) = (Vec::new(), Vec::new());
    for i in n..=2 * n {
        let dl = tri(i);
        m.update(dl);
        x.push(dl);
        f.push(m.element_force(dl));
    }
    let area = loop_area(&x, &f);
    let nel = H.elements as f64;
    let exact = 4.0 * H.force * (amp - H.deflection * (nel + 1.0) / (2.0 * nel));
    assert!(area > 0.0);
    assert!(
        (area - exact).abs() < 1e-9 * exact,
        "area {area} vs {exact}"
    );
}

/// The left muscle's hysteresis force over its contraction, carriage moved along a sine of `period`
/// (valves closed), sampled at the same 200 phases of the second cycle.
fn plant_loop(period: f64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let mut p = PlantParams::RIG;
    p.effects = PlantEffects {
        hysteresis: Some(H),
        reservoir: None,
    };
    let mut plant = Plant::new(p).unwrap();
    let k = 400;
    let (mid, amp) = (0.155, 0.03);
    let w = std::f64::consts::TAU / period;
    let t: Vec<f64> = (0..=2 * k).map(|i| i as f64 * period / k as f64).collect();
    let x: Vec<f64> = t.iter().map(|&t| mid + amp * (w * t).sin()).collect();
    let v: Vec<f64> = t.iter().map(|&t| amp * w * (w * t).cos()).collect();
    plant
        .set_motion(Motion::Path(Path::new(t, x, v).unwrap()))
        .unwrap();
    let steps = 200;
    let dt = period / steps as f64;
    for _ in 0..steps {
        plant.step(0.0, 0.0, dt).unwrap();
    }
    let (mut dl, mut fh, mut f) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..=steps {
        dl.push(plant.state()[0]);
        fh.push(plant.hysteresis_forces()[0]);
        f.push(plant.muscle_forces()[0]);
        plant.step(0.0, 0.0, dt).unwrap();
    }
    (dl, fh, f)
}

#[test]
fn hysteresis_loop_has_positive_area_and_is_rate_independent() {
    let (dl, fh, f) = plant_loop(2.0);
    let (dl2, fh2, f2) = plant_loop(0.5);
    // The hysteresis force dissipates energy; the muscle's tension is lower while it contracts.
    assert!(loop_area(&dl, &fh) > 10.0 * 0.03, "{}", loop_area(&dl, &fh));
    assert!(loop_area(&dl, &f) < 0.0);
    for i in 0..dl.len() {
        assert!((dl[i] - dl2[i]).abs() < 1e-12);
        assert!(
            (fh[i] - fh2[i]).abs() < 1e-6,
            "F_H at {i}: {} vs {}",
            fh[i],
            fh2[i]
        );
        assert!(
            (f[i] - f2[i]).abs() < 1e-4,
            "F at {i}: {} vs {}",
            f[i],
            f2[i]
        );
    }
}

#[test]
fn a_delay_line_shifts_its_signal_by_exactly_the_delay() {
    // A ramp sampled on a grid of 1e-4 s, read 0.37 ms in the past: exactly the ramp 0.37 ms ago
    // (linear interpolation of a linear signal), also between grid points.
    let mut l = DelayLine::<1>::new(100, 0.0, [0.0]);
    let d = 3.7e-4;
    for i in 1..=50 {
        let t = i as f64 * 1e-4;
        l.push(t, [2.0 * t + 1.0]);
        if t > 0.002 {
            let y = l.read(t - d).unwrap()[0];
            assert!((y - (2.0 * (t - d) + 1.0)).abs() < 1e-12);
        }
    }
}

#[test]
fn the_measurement_chain_delays_the_plants_signals() {
    // Plant filling its left muscle; position and pressure readings with delays 0.3 ms and 1.25 ms
    // equal the recorded true signals that long ago.
    let mut plant = Plant::new(PlantParams::RIG).unwrap();
    let fx = LoopEffects {
        position_delay: 3e-4,
        pressure_delay: 1.25e-3,
        ..LoopEffects::NONE
    };
    let dt = 1e-3;
    let mut chain = MeasurementChain::new(fx, dt, 1e-4, &plant.state(), 1e5).unwrap();
    let mut sensors = Sensors::new(SensorParams::NONE).unwrap();
    let mut truth = vec![(0.0, plant.state())];
    for k in 0..40 {
        plant
            .step_with(0.6, -0.2, dt, |t, y| {
                chain.record(t, y);
                truth.push((t, *y));
            })
            .unwrap();
        let t = (k + 1) as f64 * dt;
        let m = chain.measure(t, &plant.state(), &mut sensors).unwrap();
        let at = |tq: f64, i: usize| {
            if tq <= 0.0 {
                return truth[0].1[i];
            }
            let j = truth.iter().position(|(ti, _)| *ti >= tq - 1e-12).unwrap();
            let (t1, y1) = truth[j];
            if (t1 - tq).abs() < 1e-12 {
                return y1[i];
            }
            let (t0, y0) = truth[j - 1];
            y0[i] + (tq - t0) / (t1 - t0) * (y1[i] - y0[i])
        };
        assert_eq!(m[0], at(t - 3e-4, 0));
        assert_eq!(m[2], at(t - 1.25e-3, 2));
        assert_eq!(m[3], at(t - 1.25e-3, 3));
    }
}

#[test]
fn quantisation_gives_the_stated_levels() {
    let q = 5e-6;
    for i in 0..1000 {
        let x = 0.1 + i as f64 * 1.3e-7;
        let y = quantise::quantise(x, q);
        let level = y / q;
        assert!(
            (level - level.round()).abs() < 1e-6,
            "{y} not a multiple of {q}"
        );
        assert!((y - x).abs() <= 0.5 * q + 1e-15);
    }
    let qp = 1e6 / 4096.0;
    let p = quantise::quantise_gauge(3.456789e5, qp, 1e5);
    let level = (p - 1e5) / qp;
    assert!((level - level.round()).abs() < 1e-9);
    assert_eq!(level.round(), 1006.0); // 2.456789e5 Pa gauge / 244.14 Pa = 1006.3
    assert_eq!(quantise::quantise(0.123, 0.0), 0.123);
}

#[test]
fn noisy_quantised_readings_take_only_the_levels_and_encoder_velocity_is_their_difference() {
    let plant = Plant::new(PlantParams::RIG).unwrap();
    let fx = LoopEffects {
        position_resolution: 5e-6,
        pressure_resolution: 250.0,
        velocity: VelocitySource::Encoder,
        ..LoopEffects::NONE
    };
    let dt = 1e-3;
    let mut chain = MeasurementChain::new(fx, dt, 1e-4, &plant.state(), 1e5).unwrap();
    let mut sensors = Sensors::new(SensorParams {
        position_noise: 2e-5,
        velocity_noise: 1e-3,
        pressure_noise: 500.0,
        seed: 3,
    })
    .unwrap();
    let mut last: Option<f64> = None;
    let mut levels = std::collections::BTreeSet::new();
    for k in 0..2000 {
        let m = chain
            .measure(k as f64 * dt, &plant.state(), &mut sensors)
            .unwrap();
        let lx = m[0] / 5e-6;
        assert!((lx - lx.round()).abs() < 1e-6);
        for p in [m[2], m[3]] {
            let lp = (p - 1e5) / 250.0;
            assert!((lp - lp.round()).abs() < 1e-9);
        }
        levels.insert(lx.round() as i64);
        if let Some(x0) = last {
            assert!((m[1] - (m[0] - x0) / dt).abs() < 1e-12);
        } else {
            assert_eq!(m[1], 0.0);
        }
        last = Some(m[0]);
    }
    // The noise (4 levels of standard deviation) dithers the reading over several levels.
    assert!(levels.len() >= 10, "{} levels", levels.len());
}

#[test]
fn the_reservoir_dips_under_flow_and_recovers_with_the_lines_time_constant() {
    let res = ReservoirParams {
        volume: 2e-3,
        line_conductance: 2e-7,
        polytropic_exponent: 1.26,
    };
    let mut p = PlantParams::NOMINAL;
    p.effects.reservoir = Some(res);
    let mut plant = Plant::new(p).unwrap();
    plant.set_motion(Motion::Held(0.155)).unwrap();
    let mut s = plant.state();
    s[2] = 1.5e5;
    plant.set_state(s).unwrap();
    // Fill the left muscle at full opening for 50 ms: its reservoir dips, the right one does not.
    plant.step(1.0, 0.0, 0.05).unwrap();
    let sup = plant.extra_state().supply;
    assert!(sup[0] < 6.7e5, "dip {}", sup[0]);
    assert_eq!(sup[1], 7e5);
    // Valve closed: p_R - p_sup decays as exp(-t / tau_R).
    let tau = res.time_constant(p.axis.rt0);
    assert!((tau - 0.0943).abs() < 1e-3, "tau {tau}");
    let d0 = 7e5 - sup[0];
    for k in 1..=10 {
        plant.step(0.0, 0.0, 0.02).unwrap();
        let d = 7e5 - plant.extra_state().supply[0];
        let expect = d0 * (-(k as f64) * 0.02 / tau).exp();
        assert!(
            (d - expect).abs() < 1e-6 * d0,
            "t {}: {d} vs {expect}",
            k as f64 * 0.02
        );
    }
}

#[test]
fn effects_off_leave_the_plant_as_it_was() {
    let mut params = PlantParams::RIG;
    params.integration_step = 1e-4;
    let mut a = Plant::new(params).unwrap();
    let mut b = Plant::new(params).unwrap();
    // The hook the sensor delays record with sees every integration step (10 per 1 ms at 1e-4 s, one
    // more for each spool passing through 0 in the sample) at increasing times, the last one at the end
    // of the sample and at the state the step ends in, and changes nothing.
    let mut cut_samples = 0;
    for k in 0..200 {
        let c = [0.3 * (k as f64 * 0.1).sin(), -0.2];
        a.step(c[0], c[1], 1e-3).unwrap();
        let t0 = b.time();
        let (mut calls, mut last, mut t_last) = (0, [0.0; 6], t0);
        b.step_with(c[0], c[1], 1e-3, |t, y| {
            assert!(t > t_last, "{t} after {t_last}");
            calls += 1;
            last = *y;
            t_last = t;
        })
        .unwrap();
        assert!((10..=12).contains(&calls), "{calls} steps");
        cut_samples += usize::from(calls > 10);
        assert!((t_last - (t0 + 1e-3)).abs() < 1e-15);
        assert_eq!(last, b.state());
    }
    assert!(
        cut_samples > 0,
        "the left spool passes through 0 in some samples"
    );
    assert_eq!(a.state(), b.state());
    assert_eq!(a.hysteresis_forces(), [0.0, 0.0]);
    assert_eq!(a.extra_state().supply, [7e5, 7e5]);
}
