//! The online estimator: the regressors of [`super::basis`] low-pass filtered every inner sample, an RLS
//! update every `update_interval` while the motion excites the parameters.

use super::basis::{Basis, Model, Slot, N_SLOTS};
use super::config::LearningConfig;
use super::rls::{Rls, Update, N_MAX};
use crate::error::Result;
use crate::limits::Section;
use crate::nmpc::check_friction;

/// The residual's noise scale, N: the RLS works on forces divided by it.
const FORCE_SCALE: f64 = 10.0;
/// Filter time constants after a start, a hold or a rejected sample before samples count again.
const SETTLE: f64 = 5.0;

/// Counts of what the estimator did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct LearningCounts {
    /// Updates taken.
    pub updates: u64,
    /// Updates refused: a non-finite result, or a model the controller cannot use.
    pub rejected: u64,
    /// Update instants skipped because the motion was too slow (no excitation).
    pub unexcited: u64,
    /// Update instants skipped on hold (supervisor level 2 and above, a faulty sample, filters settling).
    pub held: u64,
}

/// The online estimator of the carriage equation (5).
#[derive(Debug, Clone)]
pub struct OnlineEstimator {
    cfg: LearningConfig,
    basis: Basis,
    /// Compact index -> slot.
    slots: [usize; N_MAX],
    n: usize,
    scale: [f64; N_SLOTS],
    lo: [f64; N_SLOTS],
    hi: [f64; N_SLOTS],
    values: [f64; N_SLOTS],
    rls: Rls,
    alpha: f64,
    tau: f64,
    g_f: [f64; N_SLOTS],
    r_f: f64,
    v_f: f64,
    started: bool,
    k: u64,
    every: u64,
    settle: u64,
    hold_until: u64,
    sample_time: f64,
    counts: LearningCounts,
}

impl OnlineEstimator {
    /// An estimator starting at the controller's model `model`, inner sample time `dt` and NMPC sample
    /// time `ts`; validates `cfg` (the bounds against the model).
    pub fn new(cfg: LearningConfig, model: &Model, dt: f64, ts: f64) -> Result<Self> {
        cfg.validate(dt)?;
        let basis = Basis::new(model);
        let start = basis.start_values();
        let scale = basis.scales(&start);
        let bounds = cfg.bounds_for(
            &model.axis,
            model.friction.as_ref(),
            basis.hysteresis().force,
            ts,
            &start,
        )?;
        let active = cfg.active();
        let mut slots = [0; N_MAX];
        let mut n = 0;
        for (i, &a) in active.iter().enumerate() {
            if a && n < N_MAX {
                slots[n] = i;
                n += 1;
            }
        }
        let mut theta0 = [0.0; N_MAX];
        for (t, &i) in theta0.iter_mut().zip(&slots[..n]) {
            *t = start[i] / scale[i];
        }
        let tau = cfg.filter_time_constant;
        Ok(OnlineEstimator {
            rls: Rls::new(n, &theta0),
            cfg,
            basis,
            slots,
            n,
            scale,
            lo: bounds.map(|b| b[0]),
            hi: bounds.map(|b| b[1]),
            values: start,
            alpha: dt / (tau + dt),
            tau,
            g_f: [0.0; N_SLOTS],
            r_f: 0.0,
            v_f: 0.0,
            started: false,
            k: 0,
            every: cfg.update_every(dt),
            settle: (SETTLE * tau / dt).ceil() as u64,
            hold_until: 0,
            sample_time: ts,
            counts: LearningCounts::default(),
        })
    }

    /// The current values of every slot (learned or held at the model's), in [`Slot::ALL`] order.
    pub fn values(&self) -> &[f64; N_SLOTS] {
        &self.values
    }

    /// The bounds `[lo, hi]` of slot `s`.
    pub fn bounds(&self, s: Slot) -> [f64; 2] {
        [self.lo[s as usize], self.hi[s as usize]]
    }

    /// Whether slot `s` learns.
    pub fn learns(&self, s: Slot) -> bool {
        self.slots[..self.n].contains(&(s as usize))
    }

    /// What the estimator did so far.
    pub fn counts(&self) -> LearningCounts {
        self.counts
    }

    /// The model of the current values.
    pub fn model(&self) -> Model {
        self.basis
            .model_of(&self.values, self.cfg.friction, self.cfg.hysteresis)
    }

    /// A new run: the filters start again (what was learned is kept).
    pub fn restart_filters(&mut self) {
        self.started = false;
        self.k = 0;
        self.hold_until = 0;
    }

    /// One inner sample with the measurement `(x_S, v_S, p_l, p_r)`, the force of the model in use at it
    /// `force = F_l - F_r - (F_H,l - F_H,r) - F_R(v)` (the model of [`OnlineEstimator::model`], as the
    /// observer takes it) and `h_unit = (F_H,l - F_H,r)/F_s` of the controller's hysteresis model (0
    /// without); `hold` marks a sample that must not count (a supervisor level of 2 or above). True if the
    /// values changed: the caller then takes [`OnlineEstimator::model`]. A non-finite input is ignored
    /// (and holds the updates for the filters' settling time); a non-finite or unusable update is
    /// rejected and the estimate kept.
    pub fn observe(&mut self, meas: [f64; 4], force: f64, h_unit: f64, hold: bool) -> bool {
        let v = meas[1];
        let mut g = [0.0; N_SLOTS];
        self.basis.regressors(meas, h_unit, &mut g);
        // The residual's part that the learned values do not carry (see the module doc of `basis`).
        let mut r = force;
        for &i in &self.slots[..self.n] {
            r -= self.values[i] * g[i];
        }
        let finite =
            meas.iter().all(|e| e.is_finite()) && r.is_finite() && g.iter().all(|e| e.is_finite());
        self.k += 1;
        if !finite {
            self.hold_until = self.k + self.settle;
            return false;
        }
        if self.started {
            let a = self.alpha;
            for (f, raw) in self.g_f.iter_mut().zip(&g) {
                *f += a * (raw - *f);
            }
            self.r_f += a * (r - self.r_f);
            self.v_f += a * (v - self.v_f);
        } else {
            self.g_f = g;
            self.r_f = r;
            self.v_f = v;
            self.started = true;
            self.hold_until = self.k + self.settle;
        }
        if hold {
            self.hold_until = self.k + self.settle;
        }
        if self.n == 0 || self.k % self.every != 0 {
            return false;
        }
        if self.k < self.hold_until {
            self.counts.held += 1;
            return false;
        }
        if self.v_f.abs() < self.cfg.excitation {
            self.counts.unexcited += 1;
            return false;
        }
        // The filtered acceleration: d/dt of the filtered velocity, (v - v_f) / tau.
        let acc = (v - self.v_f) / self.tau;
        self.update(acc)
    }

    /// The RLS update on the filtered sample with the filtered acceleration `acc`; true if taken and
    /// usable.
    fn update(&mut self, acc: f64) -> bool {
        let mut phi = [0.0; N_MAX];
        let mut y = -self.r_f;
        for (p, &i) in phi.iter_mut().zip(&self.slots[..self.n]) {
            let g = if i == Slot::Mass as usize {
                -acc
            } else {
                self.g_f[i]
            };
            *p = g * self.scale[i] / FORCE_SCALE;
        }
        if !self.cfg.mass {
            y += self.values[Slot::Mass as usize] * acc;
        }
        let before = self.rls;
        if self
            .rls
            .update(&phi, y / FORCE_SCALE, self.cfg.forgetting_factor)
            == Update::Rejected
        {
            self.counts.rejected += 1;
            return false;
        }
        let mut values = self.values;
        for (c, th) in self.rls.theta().iter().enumerate() {
            let i = self.slots[c];
            values[i] = (th * self.scale[i]).clamp(self.lo[i], self.hi[i]);
        }
        let m = self
            .basis
            .model_of(&values, self.cfg.friction, self.cfg.hysteresis);
        let usable = m.axis.validate(Section::ControllerModel).is_ok()
            && m.friction
                .is_none_or(|f| check_friction(&f, self.sample_time, m.axis.mass).is_ok());
        if !usable {
            self.rls = before;
            self.counts.rejected += 1;
            return false;
        }
        self.values = values;
        self.counts.updates += 1;
        true
    }
}
