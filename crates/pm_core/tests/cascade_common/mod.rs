//! Shared helpers of the cascade integration tests (included with `mod`): a test oracle that samples
//! rest-to-rest moves (DESIGN §5) on the inner grid, and a plant started the way `simulate` starts it.
#![allow(dead_code, clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use pm_core::cascade::Reference;
use pm_core::flat::desired_pressures;
use pm_core::params::{AxisModel, PlantParams};
use pm_core::plant::Plant;

/// Inner sample time of the default controller, s.
pub const DT: f64 = 1e-3;

/// The channel a move acts on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Channel {
    /// Carriage position, m.
    Position,
    /// Mean pressure, Pa.
    MeanPressure,
}

/// One rest-to-rest move: from the channel's current value to `target`, starting at `start` (s) and
/// lasting `duration` (s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Move {
    pub channel: Channel,
    pub start: f64,
    pub duration: f64,
    pub target: f64,
}

/// A position move.
pub fn mv_x(start: f64, duration: f64, target: f64) -> Move {
    Move {
        channel: Channel::Position,
        start,
        duration,
        target,
    }
}

/// A mean-pressure move.
pub fn mv_p(start: f64, duration: f64, target: f64) -> Move {
    Move {
        channel: Channel::MeanPressure,
        start,
        duration,
        target,
    }
}

/// The polynomial 35s^4 - 84s^5 + 70s^6 - 20s^7 and its first two derivatives in s, for s clamped to
/// [0, 1].
pub fn rest_to_rest(s: f64) -> (f64, f64, f64) {
    let s = s.clamp(0.0, 1.0);
    let (s2, s3) = (s * s, s * s * s);
    let s4 = s2 * s2;
    let p = s4 * (35.0 - 84.0 * s + 70.0 * s2 - 20.0 * s3);
    let dp = s3 * (140.0 - 420.0 * s + 420.0 * s2 - 140.0 * s3);
    let ddp = s2 * (420.0 - 1680.0 * s + 2100.0 * s2 - 840.0 * s3);
    (p, dp, ddp)
}

/// Value, rate and second rate of one channel at time `t`: starts at `v0`, the moves (of that channel,
/// not overlapping) applied in order of their start.
fn channel_at(v0: f64, moves: &[Move], channel: Channel, t: f64) -> (f64, f64, f64) {
    let mut ms: Vec<&Move> = moves.iter().filter(|m| m.channel == channel).collect();
    ms.sort_by(|a, b| a.start.total_cmp(&b.start));
    let mut from = v0;
    for m in ms {
        if t < m.start {
            break;
        }
        let h = m.target - from;
        if t < m.start + m.duration {
            let (p, dp, ddp) = rest_to_rest((t - m.start) / m.duration);
            let d = m.duration;
            return (from + h * p, h * dp / d, h * ddp / (d * d));
        }
        from = m.target;
    }
    (from, 0.0, 0.0)
}

/// The reference arrays on the grid `t = k DT`, `k = 0..=round(duration/DT)`, starting at rest at `x0`
/// with mean pressure `p_mean0`.
pub fn reference(x0: f64, p_mean0: f64, moves: &[Move], duration: f64) -> Reference {
    let n = (duration / DT).round() as usize + 1;
    let (mut x, mut v, mut a, mut pm) = (
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
    );
    for k in 0..n {
        let t = k as f64 * DT;
        let (xx, vv, aa) = channel_at(x0, moves, Channel::Position, t);
        let (pp, _, _) = channel_at(p_mean0, moves, Channel::MeanPressure, t);
        x.push(xx);
        v.push(vv);
        a.push(aa);
        pm.push(pp);
    }
    Reference::new(x, v, a, pm).unwrap()
}

/// The short test move: 0.155 m -> 0.10 m in 1 s starting at 1 s, mean pressure 4 bar, `duration` s.
pub fn one_move(duration: f64) -> Reference {
    reference(0.155, 4e5, &[mv_x(1.0, 1.0, 0.10)], duration)
}

/// A 5 s workout over most of the stroke with one mean-pressure move.
pub fn five_seconds() -> Reference {
    reference(
        0.155,
        4e5,
        &[
            mv_x(0.6, 1.0, 0.05),
            mv_x(2.0, 1.0, 0.25),
            mv_p(2.0, 1.0, 4.5e5),
            mv_x(3.3, 0.7, 0.155),
        ],
        5.0,
    )
}

/// A plant started as `simulate` starts it: at rest at the reference's first position, the pressures at
/// the flat equilibrium (47) of the nominal model with F_U = 0, the spools closed.
pub fn start_plant(params: PlantParams, r: &Reference) -> Plant {
    let mut plant = Plant::new(params).unwrap();
    let r0 = r.at(0);
    let p0 = desired_pressures(&AxisModel::NOMINAL, r0.x, 0.0, r0.p_mean, 0.0);
    plant
        .set_state([r0.x, 0.0, p0[0], p0[1], 0.0, 0.0])
        .unwrap();
    plant
}

/// The noise-free measurement `(x_S, v_S, p_l, p_r)` of a plant.
pub fn measure(plant: &Plant) -> [f64; 4] {
    let s = plant.state();
    [s[0], s[1], s[2], s[3]]
}
