//! The online estimator: the signals of [`super::basis`] low-pass filtered every inner sample, an RLS
//! update every `update_interval` while the motion excites the parameters, and the [`super::guard`]
//! deciding which model is in use.

use super::basis::{Basis, Model, Signals, Slot, N_SLOTS};
use super::config::LearningConfig;
use super::guard::{Guard, GuardStatus, LearningSample};
use super::rls::{Gates, Rls, Update, N_MAX};
use crate::error::Result;
use crate::limits::Section;
use crate::nmpc::check_friction;

/// The residual's noise scale, N: the RLS works on forces divided by it.
const FORCE_SCALE: f64 = 10.0;
/// Outliers within [`BURST_WINDOW`] inner samples that make a burst (a change, not noise).
const BURST: u32 = 3;
/// See [`BURST`]: 0.5 s at 1 kHz.
const BURST_WINDOW: u64 = 500;
/// How long only the offset learns after a burst, s.
const OFFSET_FOCUS: f64 = 3.0;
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
    /// Samples refused by the residual gate.
    pub outliers: u64,
    /// Samples skipped because they carried too little information.
    pub uninformative: u64,
}

/// The online estimator of the carriage equation (5), with the guard of the model in use.
#[derive(Debug, Clone, Copy)]
pub struct OnlineEstimator {
    cfg: LearningConfig,
    basis: Basis,
    /// Compact index -> slot.
    slots: [usize; N_MAX],
    n: usize,
    scale: [f64; N_SLOTS],
    lo: [f64; N_SLOTS],
    hi: [f64; N_SLOTS],
    /// The estimate.
    values: [f64; N_SLOTS],
    rls: Rls,
    guard: Guard,
    alpha: f64,
    tau: f64,
    sig_f: Signals,
    v_f: f64,
    started: bool,
    k: u64,
    every: u64,
    settle: u64,
    hold_until: u64,
    sample_time: f64,
    counts: LearningCounts,
    last_outlier: u64,
    pending: Option<[f64; N_SLOTS]>,
    burst: u32,
    focus_until: u64,
    focus: u64,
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
        let (mut theta0, mut lo, mut hi) = ([0.0; N_MAX], [0.0; N_MAX], [0.0; N_MAX]);
        for (c, &i) in slots[..n].iter().enumerate() {
            theta0[c] = start[i] / scale[i];
            lo[c] = bounds[i][0] / scale[i];
            hi[c] = bounds[i][1] / scale[i];
        }
        let tau = cfg.filter_time_constant;
        let interval = cfg.update_every(dt) as f64 * dt;
        let mut lambda = [cfg.forgetting_factor; N_MAX];
        for (l, &i) in lambda.iter_mut().zip(&slots[..n]) {
            if i == Slot::Offset as usize {
                // A drifting offset: a memory of offset_memory s of excited motion (or the common one
                // if shorter).
                *l = l.min((1.0 - interval / cfg.offset_memory).max(0.5));
            }
        }
        Ok(OnlineEstimator {
            rls: Rls::new(n, &theta0, &lo, &hi, &lambda),
            guard: Guard::new(
                start,
                &scale,
                cfg.model_rate,
                cfg.residual_margin,
                cfg.max_tracking_error,
                cfg.update_every(dt) as f64 * dt,
                dt,
            ),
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
            sig_f: Signals::default(),
            v_f: 0.0,
            started: false,
            k: 0,
            every: cfg.update_every(dt),
            settle: (SETTLE * tau / dt).ceil() as u64,
            hold_until: 0,
            sample_time: ts,
            counts: LearningCounts::default(),
            last_outlier: 0,
            pending: None,
            burst: 0,
            focus_until: 0,
            focus: (OFFSET_FOCUS / dt).ceil() as u64,
        })
    }

    /// The values of every slot in use (learned or held at the model's), in [`Slot::ALL`] order.
    pub fn values(&self) -> &[f64; N_SLOTS] {
        self.guard.in_use()
    }

    /// The current estimate of every slot, in [`Slot::ALL`] order.
    pub fn estimate(&self) -> &[f64; N_SLOTS] {
        &self.values
    }

    /// The values of the prior (the configured model) and of the last good learned model.
    pub fn prior_and_last_good(&self) -> (&[f64; N_SLOTS], &[f64; N_SLOTS]) {
        (self.guard.prior(), self.guard.last_good())
    }

    /// Which model is in use and why.
    pub fn status(&self) -> GuardStatus {
        self.guard.status()
    }

    /// What the recording keeps of the status.
    pub fn sample(&self) -> LearningSample {
        let st = self.guard.status();
        LearningSample {
            in_use: Some(st.in_use),
            state: Some(st.state),
            reason: st.reason,
            reverts: st.reverts,
            pressure_offset: self.guard.in_use()[Slot::Offset as usize],
        }
    }

    /// The pressure sensors' offsets in use `[b/2, -b/2]` (`b` the learned difference), Pa: the
    /// controller uses `p_S - b_i`.
    pub fn offsets(&self) -> [f64; 2] {
        offsets_of(self.guard.in_use())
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

    /// The model in use.
    pub fn model(&self) -> Model {
        self.model_of(self.guard.in_use())
    }

    fn model_of(&self, v: &[f64; N_SLOTS]) -> Model {
        self.basis
            .model_of(v, self.cfg.friction, self.cfg.hysteresis)
    }

    /// A new run: the filters start again (what was learned is kept).
    pub fn restart_filters(&mut self) {
        self.started = false;
        self.k = 0;
        self.hold_until = 0;
        self.guard.restart();
    }

    /// `reset_fault`: the prior in use (reached at the revert's rate), the estimate restarted from it.
    pub fn revert_to_prior(&mut self) {
        let v = self.guard.reset_to_prior();
        self.restart_at(&v);
    }

    fn restart_at(&mut self, v: &[f64; N_SLOTS]) {
        let mut theta = [0.0; N_MAX];
        for (t, &i) in theta.iter_mut().zip(&self.slots[..self.n]) {
            *t = v[i] / self.scale[i];
        }
        self.rls.restart(&theta);
        self.values = *v;
        self.hold_until = self.k + self.settle;
    }

    /// One inner sample with the measurement `(x_S, v_S, p_l, p_r)` as the sensors read it (after the
    /// start-up calibration), the force of
    /// the model in use at the corrected measurement `force = F_l - F_r - (F_H,l - F_H,r) - F_R(v)` (the
    /// model of [`OnlineEstimator::model`] with the pressures less [`OnlineEstimator::offsets`], as the
    /// observer takes it), `h_unit = (F_H,l - F_H,r)/F_s` of the controller's hysteresis model (0
    /// without), the tracking error `e_x` (m) and `hold` (the supervisor's level 2 or above). True if the
    /// guard proposes a new model in use: the caller checks [`OnlineEstimator::proposed_model`] and then
    /// [`OnlineEstimator::accept`]s or [`OnlineEstimator::discard`]s it. A non-finite input is ignored (and
    /// holds the updates for the filters' settling time); a non-finite or unusable update is rejected and
    /// the estimate kept.
    pub fn propose(
        &mut self,
        meas: [f64; 4],
        force: f64,
        h_unit: f64,
        e_x: f64,
        hold: bool,
    ) -> bool {
        let v = meas[1];
        let mut sig = Signals::default();
        self.basis.signals(meas, h_unit, &mut sig);
        // The model's force that no slot carries (see `Signals`).
        sig.rest = force - sig.force(self.guard.in_use(), false);
        let finite = meas.iter().all(|e| e.is_finite())
            && sig.rest.is_finite()
            && sig.g.iter().all(|e| e.is_finite());
        self.k += 1;
        self.guard.track(e_x);
        if !finite {
            self.hold_until = self.k + self.settle;
            return false;
        }
        if self.started {
            self.sig_f.filter(&sig, self.alpha);
            self.v_f += self.alpha * (v - self.v_f);
        } else {
            self.sig_f = sig;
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
        // The filtered acceleration: d/dt of the filtered velocity, (v - v_f) / tau.
        let acc = (v - self.v_f) / self.tau;
        let settling = self.k < self.hold_until;
        let res = self.guard.models().map(|w| self.residual(w, acc));
        if let Some(v) = self
            .guard
            .judge(if settling { [f64::NAN; 3] } else { res }, hold)
        {
            self.restart_at(&v);
        }
        if self.guard.learning() {
            if settling {
                self.counts.held += 1;
            } else if self.v_f.abs() < self.cfg.excitation {
                self.counts.unexcited += 1;
            } else {
                self.update(acc);
            }
        }
        self.pending = self.guard.propose(&self.values);
        self.pending.is_some()
    }

    /// [`OnlineEstimator::propose`], the model proposed put in use at once; true if the model in use
    /// changed.
    pub fn observe(
        &mut self,
        meas: [f64; 4],
        force: f64,
        h_unit: f64,
        e_x: f64,
        hold: bool,
    ) -> bool {
        let changed = self.propose(meas, force, h_unit, e_x, hold);
        self.accept();
        changed
    }

    /// The model [`OnlineEstimator::propose`] proposed (the model in use if none).
    pub fn proposed_model(&self) -> Model {
        self.model_of(self.pending.as_ref().unwrap_or(self.guard.in_use()))
    }

    /// Puts the proposed model in use (nothing if none was proposed).
    pub fn accept(&mut self) {
        if let Some(v) = self.pending.take() {
            self.guard.accept(v);
        }
    }

    /// Drops the proposed model: the model in use stays.
    pub fn discard(&mut self) {
        self.pending = None;
    }

    /// The residual `m a - F(w)` of (5) between the filtered signals, N.
    fn residual(&self, w: &[f64; N_SLOTS], acc: f64) -> f64 {
        w[Slot::Mass as usize] * acc - self.sig_f.force(w, true)
    }

    /// The RLS update on the filtered sample with the filtered acceleration `acc`, linearised at the
    /// estimate; true if taken and usable.
    fn update(&mut self, acc: f64) -> bool {
        let w = self.values;
        let jac = self.sig_f.jacobian(&w);
        let mass = Slot::Mass as usize;
        let mut phi = [0.0; N_MAX];
        // res(v) = m_v a - F(v) ~ m_v a - F(w) - J (v - w) = 0, for the learned members of v.
        let mut y = -self.sig_f.force(&w, true);
        if !self.learns(Slot::Mass) {
            y += w[mass] * acc;
        }
        for (p, &i) in phi.iter_mut().zip(&self.slots[..self.n]) {
            let g = if i == mass { -acc } else { jac[i] };
            if i != mass {
                y += jac[i] * w[i];
            }
            *p = g * self.scale[i] / FORCE_SCALE;
        }
        let gates = Gates {
            min_information: self.cfg.min_information,
            residual_gate: self.cfg.residual_gate,
        };
        let mut y = y / FORCE_SCALE;
        if self.k < self.focus_until {
            // A change of the residual that only the offset may take: the other members are held at
            // their estimates (their part of the sample moved to its left side).
            let theta = self.rls.theta();
            for (c, &i) in self.slots[..self.n].iter().enumerate() {
                if i != Slot::Offset as usize {
                    y -= phi[c] * theta[c];
                    phi[c] = 0.0;
                }
            }
        }
        let before = self.rls;
        match self.rls.update(&phi, y, gates) {
            Update::Taken => {}
            Update::Rejected => {
                self.counts.rejected += 1;
                return false;
            }
            Update::Outlier => {
                self.counts.outliers += 1;
                // A burst of outliers is a change, not noise: with the offset learned, a sensor that
                // starts to read off. For a while only the offset learns, so that the slow members
                // (the force map, 50 s of memory) do not take a sudden change.
                if self.k < self.last_outlier + BURST_WINDOW {
                    self.burst += 1;
                } else {
                    self.burst = 1;
                }
                self.last_outlier = self.k;
                if self.burst >= BURST && self.learns(Slot::Offset) {
                    self.focus_until = self.k + self.focus;
                    self.burst = 0;
                }
                return false;
            }
            Update::Uninformative => {
                self.counts.uninformative += 1;
                return false;
            }
        }
        let mut values = self.values;
        for (th, &i) in self.rls.theta().iter().zip(&self.slots[..self.n]) {
            values[i] = (th * self.scale[i]).clamp(self.lo[i], self.hi[i]);
        }
        let m = self.model_of(&values);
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

/// The pressure sensors' offsets `[b/2, -b/2]` of the values `v` (`b` their learned difference), Pa.
fn offsets_of(v: &[f64; N_SLOTS]) -> [f64; 2] {
    let b = v[Slot::Offset as usize];
    [0.5 * b, -0.5 * b]
}
