//! The scalar feedback law of one muscle at one operating point: the schedule (13), the expansion (14),
//! the weights (15) and Lukes' power-series coefficients (7)-(12).

use super::options::PressureTuning;
use super::schedule::{Schedule, PRESSURE_SCALE};
use crate::error::{Error, Result};
use crate::lukes::{horner, Names, ScalarLaw, MAX_DEGREE, N_COEFF};
use crate::model::Side;
use crate::params::AxisModel;

const WEIGHT_NAMES: Names = [
    "pressure_loop.expansion.f",
    "pressure_loop.expansion.g",
    "controller.pressure_weights.q",
    "controller.pressure_weights.r",
    "controller.lukes_degree",
];
const BANDWIDTH_NAMES: Names = [
    "pressure_loop.expansion.f",
    "pressure_loop.expansion.g",
    "controller.pressure_bandwidth",
    "controller.pressure_bandwidth",
    "controller.lukes_degree",
];

/// The feedback law at one operating point: the schedule, the weights and the Lukes coefficients.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScheduledLaw {
    /// Coefficients k1..k4 of (13).
    pub schedule: Schedule,
    /// State weight q_p used (pressure in bar, u in bar m^3/s).
    pub q: f64,
    /// Input weight r_p used.
    pub r: f64,
    law: ScalarLaw,
}

impl ScheduledLaw {
    /// Schedules and solves the law for muscle `side` at `x_s`, `v_s`: (13), (14), weights, Lukes.
    pub fn new(
        model: &AxisModel,
        side: Side,
        x_s: f64,
        v_s: f64,
        tuning: PressureTuning,
        degree: usize,
    ) -> Result<Self> {
        let mut law = Self::ZERO;
        law.solve_into(model, side, x_s, v_s, tuning, degree)?;
        Ok(law)
    }

    /// A slot for [`ScheduledLaw::solve_into`].
    pub(super) const ZERO: ScheduledLaw = ScheduledLaw {
        schedule: Schedule {
            k1: 0.0,
            k2: 0.0,
            k3: 0.0,
            k4: 0.0,
            n: 0.0,
        },
        q: 0.0,
        r: 0.0,
        law: ScalarLaw::ZERO,
    };

    /// [`ScheduledLaw::new`] written into `self` (the per-sample path: no copy of the law). On error
    /// `self` may be partly written.
    pub fn solve_into(
        &mut self,
        model: &AxisModel,
        side: Side,
        x_s: f64,
        v_s: f64,
        tuning: PressureTuning,
        degree: usize,
    ) -> Result<()> {
        let schedule = Schedule::at(model, side, x_s, v_s)?;
        let mut f = [0.0; N_COEFF];
        let mut g = [0.0; N_COEFF];
        schedule.expand(degree, &mut f, &mut g);
        let (q, r, names) = match tuning {
            PressureTuning::Bandwidth(sigma) => {
                let (f1, g0) = (f[1], g[0]);
                if sigma.is_nan() || sigma <= f1.abs() {
                    return Err(Error::invalid(
                        "controller.pressure_bandwidth",
                        "must exceed |f_1| of the scheduled expansion",
                        sigma,
                    ));
                }
                ((sigma * sigma - f1 * f1) / (g0 * g0), 1.0, &BANDWIDTH_NAMES)
            }
            PressureTuning::Weights { q, r } => (q, r, &WEIGHT_NAMES),
        };
        let d = degree.min(MAX_DEGREE);
        self.law
            .solve_into(&f[..=d], &g[..d.max(1)], q, r, degree, names)?;
        self.schedule = schedule;
        self.q = q;
        self.r = r;
        Ok(())
    }

    /// The Lukes law in the internal units (x in bar, u in bar m^3/s).
    pub fn scaled_law(&self) -> &ScalarLaw {
        &self.law
    }

    /// `u_FB(p)` in W (`R T0 mdot`), `p` absolute in Pa.
    #[inline]
    pub fn feedback(&self, p: f64) -> f64 {
        PRESSURE_SCALE * self.law.eval(p / PRESSURE_SCALE)
    }

    /// The linear part `u_1 p` of `u_FB(p)`, W.
    #[inline]
    pub fn feedback_linear(&self, p: f64) -> f64 {
        self.law.feedback()[1] * p
    }

    /// The nonlinear part (degree 2 and above) of `u_FB(p)`, W.
    #[inline]
    pub fn feedback_nonlinear(&self, p: f64) -> f64 {
        let c = self.law.feedback();
        let x = p / PRESSURE_SCALE;
        PRESSURE_SCALE * x * x * horner(&c[2..], x)
    }
}
