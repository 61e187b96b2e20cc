//! Closed pressure loop on the real plant for the integration tests: two pressure controllers, inner
//! sample Dt = 1 ms, the plant stepped 1 ms per sample with the command held.
#![allow(dead_code, clippy::unwrap_used, clippy::expect_used, clippy::panic)]
#![allow(clippy::needless_range_loop)]

use pm_core::model::Side;
use pm_core::params::SensorParams;
use pm_core::params::{AxisModel, PlantParams};
use pm_core::plant::{Motion, Path, Plant};
use pm_core::pressure::{PressureController, PressureOptions};
use pm_core::sensors::Sensors;

/// Inner sample time, s.
pub const DT: f64 = 1e-3;

/// The truth plant of the pressure tests: nominal model, the rig's valve (3 ms spool lag).
pub fn plant_params() -> PlantParams {
    PlantParams {
        valve: PlantParams::RIG.valve,
        ..PlantParams::NOMINAL
    }
}

/// One recorded sample (at the sample instant, before the command is applied).
#[derive(Debug, Clone, Copy)]
pub struct Sample {
    pub t: f64,
    pub p: [f64; 2],
    pub p_d: [f64; 2],
    pub spool: [f64; 2],
    pub capped: [bool; 2],
}

/// Runs the loop for `duration` s. `reference(t)` gives `[(p_d, dp_d); 2]` (left, right).
pub fn run(
    options: PressureOptions,
    motion: Motion,
    duration: f64,
    reference: impl Fn(f64) -> [(f64, f64); 2],
) -> Vec<Sample> {
    run_measured(
        options,
        motion,
        duration,
        reference,
        SensorParams::default(),
    )
}

/// As [`run`], the controllers seeing the plant through noisy sensors. Samples record the true
/// pressures.
pub fn run_measured(
    options: PressureOptions,
    motion: Motion,
    duration: f64,
    reference: impl Fn(f64) -> [(f64, f64); 2],
    sensors: SensorParams,
) -> Vec<Sample> {
    let mut sensors = Sensors::new(sensors).unwrap();
    let mut plant = Plant::new(plant_params()).unwrap();
    plant.set_motion(motion).unwrap();
    let s0 = plant.state();
    let r0 = reference(0.0);
    plant
        .set_state([s0[0], s0[1], r0[0].0, r0[1].0, 0.0, 0.0])
        .unwrap();
    let mut ctl = [
        PressureController::new(AxisModel::NOMINAL, Side::Left, options).unwrap(),
        PressureController::new(AxisModel::NOMINAL, Side::Right, options).unwrap(),
    ];
    let n = (duration / DT).round() as usize;
    let mut out = Vec::with_capacity(n);
    for k in 0..n {
        let t = k as f64 * DT;
        let s = plant.state();
        let y = sensors.measure(&s);
        let r = reference(t);
        let mut spool = [0.0; 2];
        let mut capped = [false; 2];
        for i in 0..2 {
            let o = ctl[i].step(y[0], y[1], y[2 + i], r[i].0, r[i].1).unwrap();
            spool[i] = o.spool;
            capped[i] = o.capped;
        }
        out.push(Sample {
            t,
            p: [s[2], s[3]],
            p_d: [r[0].0, r[1].0],
            spool,
            capped,
        });
        plant.step(spool[0], spool[1], DT).unwrap();
    }
    out
}

/// Largest |p - p_d| (Pa) of muscle `i` over samples with `t >= t_from`.
pub fn max_error(samples: &[Sample], i: usize, t_from: f64) -> f64 {
    samples
        .iter()
        .filter(|s| s.t >= t_from)
        .map(|s| (s.p[i] - s.p_d[i]).abs())
        .fold(0.0, f64::max)
}

/// Carriage held at 0.155 m.
pub fn held() -> Motion {
    Motion::Held(0.155)
}

/// Angular frequency of the carriage path of issue 3, rad/s (peak velocity 0.3 m/s).
pub const W_PATH: f64 = 0.3 / 0.105;

/// The carriage path x_S(t) = 0.155 + 0.105 sin(w t), densely sampled (0.5 ms) up to `t_end`.
pub fn sine_path(t_end: f64) -> Motion {
    let n = (t_end / 5e-4).ceil() as usize + 1;
    let t: Vec<f64> = (0..n).map(|k| k as f64 * 5e-4).collect();
    let x = t
        .iter()
        .map(|&t| 0.155 + 0.105 * (W_PATH * t).sin())
        .collect();
    let v = t.iter().map(|&t| 0.3 * (W_PATH * t).cos()).collect();
    Motion::Path(Path::new(t, x, v).unwrap())
}

/// Rest-to-rest polynomial 35s^4 - 84s^5 + 70s^6 - 20s^7 and its derivative in s.
pub fn rest_to_rest(s: f64) -> (f64, f64) {
    let [y, dy, _, _] = pm_core::trajectory::rest_to_rest(s);
    (y, dy)
}

/// Least-squares fit of `y ~ c + a sin(w t) + b cos(w t)`; returns (amplitude, phase) of
/// `A sin(w t + phi)`.
pub fn fit_fundamental(t: &[f64], y: &[f64], w: f64) -> (f64, f64) {
    let mut m = [[0.0; 3]; 3];
    let mut rhs = [0.0; 3];
    for (&ti, &yi) in t.iter().zip(y) {
        let phi = [1.0, (w * ti).sin(), (w * ti).cos()];
        for r in 0..3 {
            rhs[r] += phi[r] * yi;
            for c in 0..3 {
                m[r][c] += phi[r] * phi[c];
            }
        }
    }
    // Gaussian elimination on the 3x3 normal equations.
    for col in 0..3 {
        for row in col + 1..3 {
            let f = m[row][col] / m[col][col];
            for c in col..3 {
                m[row][c] -= f * m[col][c];
            }
            rhs[row] -= f * rhs[col];
        }
    }
    let mut x = [0.0; 3];
    for row in (0..3).rev() {
        let mut s = rhs[row];
        for c in row + 1..3 {
            s -= m[row][c] * x[c];
        }
        x[row] = s / m[row][row];
    }
    let (a, b) = (x[1], x[2]);
    ((a * a + b * b).sqrt(), b.atan2(a))
}
