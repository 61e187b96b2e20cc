//! Both inner pressure loops of the axis together, as the cascade calls them every inner sample.

use super::controller::{PressureController, PressureOutput};
use super::coupled::CoupledLaw;
use super::options::{PressureLaw, PressureOptions};
use crate::error::Result;
use crate::model::Side;
use crate::params::AxisModel;

/// The left and right pressure controllers. A step checks and computes both before it commits
/// either, so an error leaves both as they were.
#[derive(Debug, Clone)]
pub struct PressureLoops {
    loops: [PressureController; 2],
    coupled: Option<CoupledLaw>,
}

impl PressureLoops {
    /// Both loops on `model` with the same options.
    pub fn new(model: AxisModel, options: PressureOptions) -> Result<Self> {
        let loops = [
            PressureController::new(model, Side::Left, options)?,
            PressureController::new(model, Side::Right, options)?,
        ];
        let coupled = match options.law {
            PressureLaw::Scalar => None,
            PressureLaw::Coupled {
                mean_bandwidth,
                difference_bandwidth,
            } => Some(CoupledLaw::new(
                &model,
                mean_bandwidth,
                difference_bandwidth,
                options.lukes_degree,
            )?),
        };
        Ok(PressureLoops { loops, coupled })
    }

    /// The coupled law, when the options ask for it.
    pub fn coupled(&self) -> Option<&CoupledLaw> {
        self.coupled.as_ref()
    }

    /// The controller of muscle `side`.
    pub fn get(&self, side: Side) -> &PressureController {
        match side {
            Side::Left => &self.loops[0],
            Side::Right => &self.loops[1],
        }
    }

    /// One inner sample: measurement `(x_S, v_S, p_l, p_r)`, desired pressures `p_d = (p_ld, p_rd)` and
    /// rates `dp_d`. Returns the outputs (spool commands `s_l`, `s_r` in `[0].spool`, `[1].spool`).
    /// Allocation-free; on error neither loop changes.
    pub fn step(
        &mut self,
        measurement: [f64; 4],
        p_d: [f64; 2],
        dp_d: [f64; 2],
    ) -> Result<[PressureOutput; 2]> {
        self.prepare(measurement)?;
        self.step_prepared(measurement, p_d, dp_d)
    }

    /// Schedules both laws at the measured `x_S`, `v_S` (the first, fallible half of a step); the
    /// committed laws and outputs are untouched.
    pub fn prepare(&mut self, measurement: [f64; 4]) -> Result<()> {
        let [x, v, _, _] = measurement;
        self.loops[0].prepare(x, v)?;
        self.loops[1].prepare(x, v)
    }

    /// The second half of a step with the laws of [`PressureLoops::prepare`]: both outputs are computed
    /// (and their inputs checked) before either loop commits, so an error changes neither.
    pub fn step_prepared(
        &mut self,
        measurement: [f64; 4],
        p_d: [f64; 2],
        dp_d: [f64; 2],
    ) -> Result<[PressureOutput; 2]> {
        let [x, v, p_l, p_r] = measurement;
        let [a, b] = &self.loops;
        let (left, right) = match &self.coupled {
            None => (
                a.output(a.pending_law(), x, v, p_l, p_d[0], dp_d[0])?,
                b.output(b.pending_law(), x, v, p_r, p_d[1], dp_d[1])?,
            ),
            Some(c) => {
                // The feedback is pure; each output checks its loop's inputs before anything commits.
                let fb = c.feedback(
                    [&a.pending_law().schedule, &b.pending_law().schedule],
                    [p_l, p_r],
                    p_d,
                );
                (
                    a.output_coupled(a.pending_law(), x, v, p_l, p_d[0], dp_d[0], fb[0])?,
                    b.output_coupled(b.pending_law(), x, v, p_r, p_d[1], dp_d[1], fb[1])?,
                )
            }
        };
        self.loops[0].commit(left);
        self.loops[1].commit(right);
        Ok([left, right])
    }
}
