//! Which model the controller uses while it learns: the prior (the configured `[controller.model]`), the
//! last good learned model or the current estimate, and why. A learned model is used only while it is
//! better:
//!
//! - **prediction residual.** At each update instant the residual of (5), `m a - F(w)` between filtered
//!   signals, is formed for the model in use, the prior and the last good model; each is high-passed
//!   (time constant 0.25 s: what the disturbance observer takes up is not held against a model) and its
//!   mean square `J` taken over 2 s. The model in use is worse when `J_use > (1 + residual_margin) J_prior
//!   + (5 N)^2`.
//! - **tracking error.** The filtered |e_x| (time constant 0.5 s) above `max_tracking_error` while a
//!   learned model is in use.
//! - **the supervisor.** Its levels 2 and 3 hold learning ([`Guard::judge`] with `hold`): the last good
//!   model goes in use, the estimate restarts from it and is frozen until the hold ends.
//! - **`reset_fault`** ([`Guard::reset_to_prior`]): the prior, and learning starts again from it.
//!
//! A revert steps down from the estimate to the last good model (if its residual is not worse than the
//! prior's), or to the prior; the estimate restarts from the model reverted to, and learning resumes 2 s
//! later. After three reverts in a run the prior stays in use. A model in use that has been better for
//! 1 s (residual within the margin, filtered |e_x| below half the bound) becomes the last good one.
//!
//! The model in use moves toward its target by at most one prior standard deviation of each value in
//! `model_rate` (a revert ten times as fast): the change is bumpless (the observer also takes up the
//! change of the model's force at the measurement, see `AxisController`).

use super::basis::N_SLOTS;

/// The model in use.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InUse {
    /// The configured model.
    Prior,
    /// The last good learned model.
    LastGood,
    /// The current estimate.
    Estimate,
}

impl InUse {
    /// Every value, in code order.
    pub const ALL: [InUse; 3] = [InUse::Prior, InUse::LastGood, InUse::Estimate];

    /// Its name in results.
    pub fn name(self) -> &'static str {
        match self {
            InUse::Prior => "prior",
            InUse::LastGood => "last_good",
            InUse::Estimate => "estimate",
        }
    }

    /// Its code in recordings (0 prior, 1 last good, 2 estimate).
    pub fn code(self) -> u8 {
        self as u8
    }
}

/// What learning does now.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum State {
    /// The estimate learns and is in use.
    Learning,
    /// Held by the supervisor (its level 2 or above): the last good model in use, the estimate frozen.
    Held,
    /// Reverted (see [`Reason`]); learning resumes after a while, or never after three reverts.
    Reverted,
}

impl State {
    /// Every value, in code order.
    pub const ALL: [State; 3] = [State::Learning, State::Held, State::Reverted];

    /// Its name in results.
    pub fn name(self) -> &'static str {
        match self {
            State::Learning => "learning",
            State::Held => "held",
            State::Reverted => "reverted",
        }
    }

    /// Its code in recordings (0 learning, 1 held, 2 reverted).
    pub fn code(self) -> u8 {
        self as u8
    }
}

/// Why the model in use was last reverted.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reason {
    /// Its prediction residual exceeded the prior's by more than the margin.
    Residual,
    /// The filtered |e_x| exceeded `max_tracking_error`.
    TrackingError,
    /// The supervisor reached level 2 or above.
    Supervisor,
    /// `reset_fault` (or a reset of learning) put the prior in use.
    ResetFault,
}

impl Reason {
    /// Every value, in the order of their codes.
    pub const ALL: [Reason; 4] = [
        Reason::Residual,
        Reason::TrackingError,
        Reason::Supervisor,
        Reason::ResetFault,
    ];

    /// Its name in results.
    pub fn name(self) -> &'static str {
        match self {
            Reason::Residual => "residual",
            Reason::TrackingError => "tracking_error",
            Reason::Supervisor => "supervisor",
            Reason::ResetFault => "reset_fault",
        }
    }

    /// Its code in recordings (1 residual, 2 tracking error, 3 supervisor, 4 reset_fault; 0 none).
    pub fn code(self) -> u8 {
        self as u8 + 1
    }
}

/// The guard's state as reported.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GuardStatus {
    /// The model in use (or being moved to).
    pub in_use: InUse,
    /// What learning does.
    pub state: State,
    /// Why it was last reverted (None: never).
    pub reason: Option<Reason>,
    /// Reverts so far.
    pub reverts: u32,
    /// Mean square of the high-passed prediction residual, N^2: of the model in use, the prior, the last
    /// good one.
    pub residual: [f64; 3],
    /// The filtered |e_x|, m.
    pub tracking_error: f64,
}

/// Which learned model was in use at a sample, and why, as recorded (`[controller.learning]` on).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LearningSample {
    /// The model in use (or being moved to).
    pub in_use: Option<InUse>,
    /// What learning does.
    pub state: Option<State>,
    /// Why it was last reverted.
    pub reason: Option<Reason>,
    /// Reverts so far (at most 255 recorded).
    pub reverts: u32,
    /// The pressure sensors' offset difference in use, b_l - b_r, Pa.
    pub pressure_offset: f64,
}

/// Reverts after which the prior stays in use.
const MAX_REVERTS: u32 = 3;
/// Residual floor, N^2.
const FLOOR: f64 = 25.0;
/// High-pass time constant of the residuals, s.
const HIGH_PASS: f64 = 0.25;
/// Averaging time of the residuals' mean square, s.
const AVERAGE: f64 = 2.0;
/// Time constant of the filtered |e_x|, s.
const TRACKING: f64 = 0.5;
/// Time a model must be better before it is the last good one, s.
const GOOD: f64 = 1.0;
/// Time after a revert before learning resumes, s.
const RESUME: f64 = 2.0;
/// How much faster a revert moves the model in use.
const REVERT_SPEED: f64 = 10.0;

/// A revert the estimator must follow: restart from these values.
pub type Restart = Option<[f64; N_SLOTS]>;

/// The guard (see the module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Guard {
    prior: [f64; N_SLOTS],
    good: [f64; N_SLOTS],
    in_use: [f64; N_SLOTS],
    step: [f64; N_SLOTS],
    target: InUse,
    state: State,
    reason: Option<Reason>,
    reverts: u32,
    margin: f64,
    max_track: f64,
    hp: [f64; 3],
    j: [f64; 3],
    a_hp: f64,
    a_j: f64,
    a_track: f64,
    track: f64,
    warm: u64,
    warm_needed: u64,
    good_timer: u64,
    good_needed: u64,
    resume_in: u64,
    resume_needed: u64,
    held: bool,
}

impl Guard {
    /// A guard starting on `prior`, with the slots' prior standard deviations `scale`, judged every
    /// `interval` s (the update interval) on inner samples of `dt` s.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        prior: [f64; N_SLOTS],
        scale: &[f64; N_SLOTS],
        model_rate: f64,
        margin: f64,
        max_tracking_error: f64,
        interval: f64,
        dt: f64,
    ) -> Self {
        let per = |s: f64| ((s / interval).ceil() as u64).max(1);
        Guard {
            prior,
            good: prior,
            in_use: prior,
            step: scale.map(|s| s * interval / model_rate),
            target: InUse::Estimate,
            state: State::Learning,
            reason: None,
            reverts: 0,
            margin,
            max_track: max_tracking_error,
            hp: [0.0; 3],
            j: [0.0; 3],
            a_hp: interval / (HIGH_PASS + interval),
            a_j: interval / (AVERAGE + interval),
            a_track: dt / (TRACKING + dt),
            track: 0.0,
            warm: 0,
            warm_needed: per(AVERAGE),
            good_timer: 0,
            good_needed: per(GOOD),
            resume_in: 0,
            resume_needed: per(RESUME),
            held: false,
        }
    }

    /// The values in use.
    pub fn in_use(&self) -> &[f64; N_SLOTS] {
        &self.in_use
    }

    /// The prior's values.
    pub fn prior(&self) -> &[f64; N_SLOTS] {
        &self.prior
    }

    /// The last good values.
    pub fn last_good(&self) -> &[f64; N_SLOTS] {
        &self.good
    }

    /// Whether the estimate is the target of the model in use (learning and not held).
    pub fn learning(&self) -> bool {
        self.state == State::Learning
    }

    /// The state as reported.
    pub fn status(&self) -> GuardStatus {
        GuardStatus {
            in_use: self.target,
            state: self.state,
            reason: self.reason,
            reverts: self.reverts,
            residual: self.j,
            tracking_error: self.track,
        }
    }

    /// One inner sample's tracking error `e_x` (m; a non-finite one is ignored).
    #[inline]
    pub fn track(&mut self, e_x: f64) {
        if e_x.is_finite() {
            self.track += self.a_track * (e_x.abs() - self.track);
        }
    }

    /// The values `w` of the three models the residuals are formed of: in use, prior, last good.
    pub fn models(&self) -> [&[f64; N_SLOTS]; 3] {
        [&self.in_use, &self.prior, &self.good]
    }

    /// One update instant with the residuals of (5) (N) of [`Guard::models`], and `hold` (the
    /// supervisor's level 2 or above). Returns the values the estimate must restart from on a revert.
    pub fn judge(&mut self, res: [f64; 3], hold: bool) -> Restart {
        if hold {
            let first = !self.held;
            self.held = true;
            self.resume_in = self.resume_needed;
            if first && self.target != InUse::Prior {
                self.reason = Some(Reason::Supervisor);
                self.state = State::Held;
                self.target = InUse::LastGood;
                return Some(self.good);
            }
            self.state = State::Held;
            return None;
        }
        if self.held {
            // The hold is over: learning resumes once the estimator's filters settled.
            self.held = false;
            self.state = State::Reverted;
            self.resume_in = 1;
        }
        if res.iter().all(|r| r.is_finite()) {
            for ((hp, j), r) in self.hp.iter_mut().zip(&mut self.j).zip(res) {
                *hp += self.a_hp * (r - *hp);
                let d = r - *hp;
                *j += self.a_j * (d * d - *j);
            }
            self.warm += 1;
        }
        let bound = (1.0 + self.margin) * self.j[1] + FLOOR;
        let judged = self.warm >= self.warm_needed;
        let worse_res = judged && self.j[0] > bound;
        let worse_track = self.track > self.max_track;
        if self.target != InUse::Prior && (worse_res || worse_track) {
            let reason = if worse_res {
                Reason::Residual
            } else {
                Reason::TrackingError
            };
            let good_ok = self.j[2] <= bound && self.reverts == 0;
            let to = if self.target == InUse::Estimate && good_ok && self.good != self.prior {
                InUse::LastGood
            } else {
                InUse::Prior
            };
            return Some(self.revert(to, reason));
        }
        match self.state {
            State::Learning => {
                self.good_timer += 1;
                if self.good_timer >= self.good_needed {
                    self.good_timer = 0;
                    if judged && self.j[0] <= bound && self.track <= 0.5 * self.max_track {
                        self.good = self.in_use;
                    }
                }
            }
            State::Reverted | State::Held => {
                self.resume_in = self.resume_in.saturating_sub(1);
                if self.resume_in == 0 && self.reverts < MAX_REVERTS {
                    self.state = State::Learning;
                    self.target = InUse::Estimate;
                    self.good_timer = 0;
                }
            }
        }
        None
    }

    fn revert(&mut self, to: InUse, reason: Reason) -> [f64; N_SLOTS] {
        self.reverts += 1;
        self.reason = Some(reason);
        self.state = State::Reverted;
        self.target = to;
        self.resume_in = self.resume_needed;
        self.warm = 0;
        self.good_timer = 0;
        if to == InUse::Prior {
            self.good = self.prior;
        }
        self.target_values(&self.prior)
    }

    /// Puts the prior in use (`reset_fault`) and clears the reverts; the estimate must restart from the
    /// returned values.
    pub fn reset_to_prior(&mut self) -> [f64; N_SLOTS] {
        let v = self.revert(InUse::Prior, Reason::ResetFault);
        self.reverts = 0;
        v
    }

    fn target_values(&self, estimate: &[f64; N_SLOTS]) -> [f64; N_SLOTS] {
        match self.target {
            InUse::Prior => self.prior,
            InUse::LastGood => self.good,
            InUse::Estimate => *estimate,
        }
    }

    /// The model in use moved toward its target (`estimate` if that is the target) within the rate
    /// limit, if that changes it (put it in use with [`Guard::accept`]).
    pub fn propose(&self, estimate: &[f64; N_SLOTS]) -> Option<[f64; N_SLOTS]> {
        let target = self.target_values(estimate);
        let speed = if self.state == State::Learning {
            1.0
        } else {
            REVERT_SPEED
        };
        let mut next = self.in_use;
        let mut changed = false;
        for ((u, t), s) in next.iter_mut().zip(target).zip(self.step) {
            let d = (t - *u).clamp(-s * speed, s * speed);
            if d != 0.0 && d.is_finite() {
                *u += d;
                changed = true;
            }
        }
        changed.then_some(next)
    }

    /// Puts `values` (a [`Guard::propose`]d model) in use.
    pub fn accept(&mut self, values: [f64; N_SLOTS]) {
        self.in_use = values;
    }

    /// A new run: the filters of the judgement start again (the models are kept).
    pub fn restart(&mut self) {
        self.hp = [0.0; 3];
        self.j = [0.0; 3];
        self.warm = 0;
        self.track = 0.0;
        self.good_timer = 0;
        self.held = false;
    }
}
