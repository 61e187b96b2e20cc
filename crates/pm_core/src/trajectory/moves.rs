//! Reference moves: a channel (position or mean pressure) goes from its current value to a
//! target with the rest-to-rest polynomial `35 s^4 - 84 s^5 + 70 s^6 - 20 s^7` (s = normalised time),
//! so that velocity, acceleration and jerk are continuous. The one implementation of the formula:
//! Python's `pm_axis.Trajectory` (which defines, validates and names the moves) evaluates through it.

use crate::error::{finite, positive, Error, Result};
use crate::flat::desired_pressures;
use crate::params::AxisModel;

/// The polynomial and its first three derivatives in `s`, for `s` clamped to [0, 1].
#[inline]
pub fn rest_to_rest(s: f64) -> [f64; 4] {
    let s = s.clamp(0.0, 1.0);
    let (s2, s3) = (s * s, s * s * s);
    [
        s3 * s * (35.0 + s * (-84.0 + s * (70.0 - 20.0 * s))),
        s3 * (140.0 + s * (-420.0 + s * (420.0 - 140.0 * s))),
        s2 * (420.0 + s * (-1680.0 + s * (2100.0 - 840.0 * s))),
        s * (840.0 + s * (-5040.0 + s * (8400.0 - 4200.0 * s))),
    ]
}

/// The channel a move acts on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Channel {
    /// Carriage position x_Sd, m.
    Position,
    /// Mean muscle pressure p_Md, Pa.
    MeanPressure,
}

/// One move: the channel's value goes to `target` from `start` (s) over `duration` (s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Move {
    /// The channel.
    pub channel: Channel,
    /// Start, s.
    pub start: f64,
    /// Duration, s (> 0).
    pub duration: f64,
    /// Target value (m or Pa).
    pub target: f64,
}

impl Move {
    /// A position move.
    pub fn position(start: f64, duration: f64, target: f64) -> Self {
        Move {
            channel: Channel::Position,
            start,
            duration,
            target,
        }
    }

    /// A mean-pressure move.
    pub fn mean_pressure(start: f64, duration: f64, target: f64) -> Self {
        Move {
            channel: Channel::MeanPressure,
            start,
            duration,
            target,
        }
    }
}

/// A trajectory: start values and moves (sorted by start; moves of one channel may not overlap).
#[derive(Debug, Clone, PartialEq)]
pub struct Moves {
    x0: f64,
    p_mean0: f64,
    moves: Vec<Move>,
}

impl Moves {
    /// Checks finiteness, durations > 0 and that no two moves of one channel overlap.
    pub fn new(x0: f64, p_mean0: f64, mut moves: Vec<Move>) -> Result<Self> {
        finite("trajectory.x0", x0)?;
        finite("trajectory.p_mean0", p_mean0)?;
        for m in &moves {
            finite("trajectory.moves.start", m.start)?;
            positive("trajectory.moves.duration", m.duration)?;
            finite("trajectory.moves.target", m.target)?;
        }
        moves.sort_by(|a, b| a.start.total_cmp(&b.start));
        for ch in [Channel::Position, Channel::MeanPressure] {
            let mut end = f64::NEG_INFINITY;
            for m in moves.iter().filter(|m| m.channel == ch) {
                if m.start < end - 1e-12 {
                    return Err(Error::invalid(
                        "trajectory.moves",
                        "moves of one channel overlap",
                        m.start,
                    ));
                }
                end = m.start + m.duration;
            }
        }
        Ok(Moves { x0, p_mean0, moves })
    }

    /// End of the last move, s (0 without moves).
    pub fn end(&self) -> f64 {
        self.moves
            .iter()
            .map(|m| m.start + m.duration)
            .fold(0.0, f64::max)
    }

    /// The position at the start, m.
    pub fn x0(&self) -> f64 {
        self.x0
    }

    /// The mean pressure at the start, Pa.
    pub fn p_mean0(&self) -> f64 {
        self.p_mean0
    }

    /// The moves, sorted by start.
    pub fn moves(&self) -> &[Move] {
        &self.moves
    }

    /// The first time on the grid `t = k dt` up to the end of the last move plus `dt` where a pressure
    /// (47) that the trajectory needs on `model` (with F_U = 0) leaves `[lo, hi]`: `(t, side, value)`
    /// with side 0 for p_l and 1 for p_r. Evaluated sample by sample (no storage).
    pub fn pressure_violation(
        &self,
        model: &AxisModel,
        [lo, hi]: [f64; 2],
        dt: f64,
    ) -> Result<Option<(f64, usize, f64)>> {
        positive("dt", dt)?;
        let n = ((self.end() + dt) / dt).round() as usize;
        for k in 0..=n {
            let t = k as f64 * dt;
            let [x, _, a, _] = self.at(Channel::Position, t);
            let p_mean = self.at(Channel::MeanPressure, t)[0];
            let p = desired_pressures(model, x, a, p_mean, 0.0);
            for (side, &pi) in p.iter().enumerate() {
                if !(lo..=hi).contains(&pi) {
                    return Ok(Some((t, side, pi)));
                }
            }
        }
        Ok(None)
    }

    /// Value and its first three time derivatives of `channel` at time `t`.
    pub fn at(&self, channel: Channel, t: f64) -> [f64; 4] {
        let mut from = match channel {
            Channel::Position => self.x0,
            Channel::MeanPressure => self.p_mean0,
        };
        for m in self.moves.iter().filter(|m| m.channel == channel) {
            if t <= m.start {
                break;
            }
            if t < m.start + m.duration {
                let [q, dq, ddq, dddq] = rest_to_rest((t - m.start) / m.duration);
                let (h, d) = (m.target - from, m.duration);
                return [
                    from + h * q,
                    h * dq / d,
                    h * ddq / (d * d),
                    h * dddq / (d * d * d),
                ];
            }
            from = m.target;
        }
        [from, 0.0, 0.0, 0.0]
    }
}

#[cfg(test)]
#[allow(clippy::panic, clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    #[test]
    fn polynomial_is_rest_to_rest_with_consistent_derivatives() {
        assert_eq!(rest_to_rest(0.0), [0.0; 4]);
        let [q1, d1, dd1, _] = rest_to_rest(1.0);
        assert!((q1 - 1.0).abs() < 1e-12 && d1.abs() < 1e-12 && dd1.abs() < 1e-12);
        assert!((rest_to_rest(0.5)[0] - 0.5).abs() < 1e-15);
        assert!((rest_to_rest(0.5)[1] - 35.0 / 16.0).abs() < 1e-12);
        let h = 1e-6;
        for s in [0.1, 0.37, 0.8] {
            let (a, b) = (rest_to_rest(s - h), rest_to_rest(s + h));
            for k in 0..3 {
                let fd = (b[k] - a[k]) / (2.0 * h);
                assert!(
                    (fd - rest_to_rest(s)[k + 1]).abs() < 1e-6,
                    "s {s} derivative {k}"
                );
            }
        }
    }

    #[test]
    fn moves_sequence_per_channel_and_reject_overlap() {
        let m = Moves::new(
            0.155,
            4e5,
            vec![
                Move::mean_pressure(1.5, 1.0, 5e5),
                Move::position(1.0, 1.0, 0.1),
                Move::position(3.0, 1.0, 0.2),
            ],
        )
        .unwrap();
        assert_eq!(m.at(Channel::Position, 0.5), [0.155, 0.0, 0.0, 0.0]);
        assert!((m.at(Channel::Position, 1.5)[0] - 0.1275).abs() < 1e-12);
        assert_eq!(m.at(Channel::Position, 2.5)[0], 0.1);
        assert_eq!(m.at(Channel::Position, 9.0)[0], 0.2);
        assert_eq!(m.at(Channel::MeanPressure, 9.0)[0], 5e5);
        let r = m.reference(1e-3, 5001).unwrap();
        assert_eq!(r.samples(), Some(5001));
        assert!(Moves::new(
            0.1,
            4e5,
            vec![Move::position(1.0, 1.0, 0.2), Move::position(1.5, 1.0, 0.1)]
        )
        .is_err());
        assert!(Moves::new(0.1, 4e5, vec![Move::position(1.0, 0.0, 0.2)]).is_err());
    }
}
