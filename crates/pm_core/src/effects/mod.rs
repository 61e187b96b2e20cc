//! Effects of a real rig that the paper's model (1)-(5) leaves out, each off by default: force
//! hysteresis of the muscles ([`hysteresis`]), supply reservoirs that dip under flow ([`reservoir`]),
//! sensor delays ([`delay`]), quantised readings ([`quantise`]) and the computation delay between a
//! measurement and the valve command computed from it. The plant's effects ([`PlantEffects`]) live in
//! the plant parameters, the measuring and computing chain's ([`LoopEffects`]) in the simulation's
//! configuration; [`MeasurementChain`] forms the controller's measurement from the plant's history.

pub mod delay;
pub mod hysteresis;
pub mod quantise;
pub mod reservoir;

pub use delay::{CommandQueue, DelayLine, LineMark, QueueMark};
pub use hysteresis::MaxwellSlip;

use crate::error::Result;
use crate::params::{LoopEffects, VelocitySource};
use crate::sensors::Sensors;

/// The measurement the controller gets: the true signals delayed (interpolated on the integration
/// grid), plus the sensors' noise, then quantised; the velocity measured or derived from the encoder.
#[derive(Debug, Clone)]
pub struct MeasurementChain {
    fx: LoopEffects,
    history: Option<DelayLine<4>>,
    dt: f64,
    p_atm: f64,
    last_x: Option<f64>,
    v_filtered: f64,
}

impl MeasurementChain {
    /// A chain for readings every `dt` s of a plant integrated in steps of at most `h` s, with the
    /// plant's `state` at t = 0 and atmospheric pressure `p_atm`. The history holds the longest delay.
    pub fn new(fx: LoopEffects, dt: f64, h: f64, state: &[f64; 6], p_atm: f64) -> Result<Self> {
        let fx = fx.validated()?;
        let history = if fx.delays() {
            let d = fx.position_delay.max(fx.pressure_delay);
            // Points per inner sample: its integration steps, plus one more where a delayed command
            // splits the sample, plus one for each spool passing through 0 under each of the (at most
            // two) commands of the sample.
            let per_sample = (dt / h).ceil() as usize + 6;
            let cap = ((d / dt).ceil() as usize + 2) * per_sample + 4;
            Some(DelayLine::with_room(
                cap,
                per_sample,
                0.0,
                [state[0], state[1], state[2], state[3]],
            ))
        } else {
            None
        };
        Ok(MeasurementChain {
            fx,
            history,
            dt,
            p_atm,
            last_x: None,
            v_filtered: 0.0,
        })
    }

    /// Records the plant's state at time `t` (call after every integration step; a no-op without
    /// delays).
    #[inline]
    pub fn record(&mut self, t: f64, s: &[f64; 6]) {
        if let Some(h) = &mut self.history {
            h.push(t, [s[0], s[1], s[2], s[3]]);
        }
    }

    /// The mark to take back the points recorded after it ([`MeasurementChain::rollback`]); `None`
    /// without delays.
    pub fn mark(&mut self) -> Option<LineMark<4>> {
        self.history.as_mut().map(DelayLine::mark)
    }

    /// Takes back every point recorded since `m` (from [`MeasurementChain::mark`]).
    pub fn rollback(&mut self, m: &Option<LineMark<4>>) {
        if let (Some(h), Some(m)) = (&mut self.history, m) {
            h.rollback(m);
        }
    }

    /// The reading at time `t` of the plant whose current state is `s`.
    pub fn measure(&mut self, t: f64, s: &[f64; 6], sensors: &mut Sensors) -> Result<[f64; 4]> {
        let fx = self.fx;
        let mut truth = *s;
        if let Some(h) = &self.history {
            if fx.position_delay > 0.0 {
                let y = h.read(t - fx.position_delay)?;
                truth[0] = y[0];
                truth[1] = y[1];
            }
            if fx.pressure_delay > 0.0 {
                let y = h.read(t - fx.pressure_delay)?;
                truth[2] = y[2];
                truth[3] = y[3];
            }
        }
        let mut y = sensors.measure(&truth);
        y[0] = quantise::quantise(y[0], fx.position_resolution);
        y[2] = quantise::quantise_gauge(y[2], fx.pressure_resolution, self.p_atm);
        y[3] = quantise::quantise_gauge(y[3], fx.pressure_resolution, self.p_atm);
        if fx.velocity == VelocitySource::Encoder {
            let raw = match self.last_x {
                Some(x0) => (y[0] - x0) / self.dt,
                None => 0.0,
            };
            self.last_x = Some(y[0]);
            self.v_filtered = if fx.velocity_filter > 0.0 {
                let a = 1.0 - (-self.dt / fx.velocity_filter).exp();
                self.v_filtered + a * (raw - self.v_filtered)
            } else {
                raw
            };
            y[1] = self.v_filtered;
        }
        Ok(y)
    }
}
