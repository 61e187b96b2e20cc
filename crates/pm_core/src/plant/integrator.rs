//! The plant's integration: RK4 in steps no longer than `integration_step`, the spool lag integrated
//! exactly with the command held, and each step cut where a spool passes through 0 (the valve switches
//! there between supply and exhaust), so that RK4 keeps its fourth order with or without lag.

use super::motion::Motion;
use super::{check_command, Plant, MAX_SUBSTEPS, NX};
use crate::error::{positive, Error, Result};

impl Plant {
    /// Advances by `dt` with the spool commands `(s_l, s_r)` held, in RK4 steps no longer than the
    /// integration step. Checks its input first; on error the state is unchanged. Allocation-free.
    pub fn step(&mut self, s_l: f64, s_r: f64, dt: f64) -> Result<()> {
        self.step_with(s_l, s_r, dt, |_, _| {})
    }

    /// [`Plant::step`], calling `on_step(t, state)` after every integration step (the hook the sensor
    /// delays record the plant's history with).
    pub fn step_with(
        &mut self,
        s_l: f64,
        s_r: f64,
        dt: f64,
        mut on_step: impl FnMut(f64, &[f64; NX]),
    ) -> Result<()> {
        check_command("s_l", s_l)?;
        check_command("s_r", s_r)?;
        let dt = positive("dt", dt)?;
        let n = (dt / self.params.integration_step - 1e-9).ceil().max(1.0);
        if n > MAX_SUBSTEPS as f64 {
            return Err(Error::invalid(
                "dt",
                "needs more than 1e7 integration steps",
                dt,
            ));
        }
        let cmd = [s_l, s_r];
        let tau = self.params.valve.time_constant;
        let (t0, before, hit_before, supply_before) =
            (self.time, self.state, self.end_stop_hit, self.extra.supply);
        // The hysteresis state (two element arrays) is copied only when there is one.
        let extra_before = self.extra.hysteresis.is_some().then_some(self.extra);
        if tau <= 0.0 {
            self.state[4] = s_l;
            self.state[5] = s_r;
        }
        let cuts = self.switch_cuts(&cmd, tau, dt);
        let h_max = self.params.integration_step;
        let mut t_seg = 0.0;
        for t_cut in [cuts[0], cuts[1], dt] {
            let len = t_cut - t_seg;
            // A piece too short to move the clock (absolute times, as the hook sees them) is merged
            // into the next one.
            if len <= 1e-12 * dt || t0 + t_cut <= t0 + t_seg {
                continue;
            }
            let n = (len / h_max - 1e-9).ceil().max(1.0) as usize;
            let h = len / n as f64;
            let decay = self.spool_decay(h, tau);
            for i in 0..n {
                self.rk4(t0 + t_seg + i as f64 * h, h, &cmd, &decay);
                // The last step of a piece ends exactly at its cut.
                let t = if i + 1 == n {
                    t0 + t_cut
                } else {
                    t0 + t_seg + (i + 1) as f64 * h
                };
                if self.extra.hysteresis.is_some() {
                    let x = match &self.motion {
                        Motion::Free => self.state[0],
                        Motion::Held(x) => *x,
                        Motion::Path(p) => p.eval(t).0,
                    };
                    self.update_hysteresis_at(x, false);
                }
                on_step(t, &self.state);
            }
            t_seg = t_cut;
        }
        if self.diverged() {
            self.state = before;
            self.end_stop_hit = hit_before;
            match extra_before {
                Some(e) => self.extra = e,
                None => self.extra.supply = supply_before,
            }
            return Err(Error::Solver {
                reason: "plant integration diverged (non-finite or non-positive pressure); \
                         try a smaller plant.integration_step",
            });
        }
        self.time = t0 + dt;
        self.apply_motion(self.time);
        Ok(())
    }

    /// The instants within a step of length `dt` where a spool lagging with time constant `tau` behind
    /// the held command passes through 0, in order (`dt` where none does). A lagged spool moves
    /// monotonically toward its held command and passes through 0 (where the valve switches between
    /// supply and exhaust, a kink of the flow) at most once: the interval is cut there, so that no RK4
    /// step integrates across the switch.
    fn switch_cuts(&self, cmd: &[f64; 2], tau: f64, dt: f64) -> [f64; 2] {
        let mut cuts = [dt; 2];
        if tau > 0.0 {
            for (c, (&s0, &u)) in cuts.iter_mut().zip(self.state[4..6].iter().zip(cmd)) {
                if let Some(t) = zero_crossing(s0, u, tau) {
                    *c = t.min(dt);
                }
            }
            if cuts[1] < cuts[0] {
                cuts.swap(0, 1);
            }
        }
        cuts
    }

    /// The spool lag's decay over a step of length `h`, exact for a held command:
    /// s(t + h) = u + (s(t) - u) exp(-h / tau), as `[exp(-h / 2 tau), exp(-h / tau)]`; computed once per
    /// step length (every sample has the same steps but at a cut).
    fn spool_decay(&mut self, h: f64, tau: f64) -> [f64; 2] {
        if tau <= 0.0 {
            [1.0; 2]
        } else if self.lag_decay.0 == h {
            self.lag_decay.1
        } else {
            let half = (-0.5 * h / tau).exp();
            self.lag_decay = (h, [half, half * half]);
            self.lag_decay.1
        }
    }

    /// True if the state left what the model allows: a non-finite value, or a muscle or reservoir
    /// pressure not positive.
    fn diverged(&self) -> bool {
        !self.state.iter().all(|v| v.is_finite())
            || self.state[2] <= 0.0
            || self.state[3] <= 0.0
            || !self.extra.supply.iter().all(|p| p.is_finite() && *p > 0.0)
    }

    /// One RK4 step of length `h`; `decay` is `[exp(-h / 2 tau), exp(-h / tau)]` of the spool lag.
    pub(super) fn rk4(&mut self, t: f64, h: f64, cmd: &[f64; 2], decay: &[f64; 2]) {
        if self.params.effects.reservoir.is_none() {
            self.rk4_stages::<false>(t, h, cmd, decay);
        } else {
            self.rk4_stages::<true>(t, h, cmd, decay);
        }
        if let Motion::Free = self.motion {
            let x = self.state[0];
            if !(0.0..=self.params.axis.dl_max).contains(&x) {
                self.end_stop_hit = true;
            }
        }
    }

    /// The four RK4 stages. With `RESERVOIRS` the supply reservoirs' pressures ride along; without,
    /// the supply pressures are constant and are not integrated (the same arithmetic on the states).
    /// The spools are not integrated by RK4: each stage sees the exact lagged spool at its time (`decay`),
    /// and the step ends on it (with no lag the spools are the commands and `decay` is 1).
    #[inline]
    pub(super) fn rk4_stages<const RESERVOIRS: bool>(
        &mut self,
        t: f64,
        h: f64,
        cmd: &[f64; 2],
        decay: &[f64; 2],
    ) {
        let y = self.state;
        let spool = |e: f64| [cmd[0] + (y[4] - cmd[0]) * e, cmd[1] + (y[5] - cmd[1]) * e];
        let (mid, end) = (spool(decay[0]), spool(decay[1]));
        let r = self.extra.supply;
        let mut k1 = [0.0; NX];
        let mut k2 = [0.0; NX];
        let mut k3 = [0.0; NX];
        let mut k4 = [0.0; NX];
        let mut tmp = [0.0; NX];
        let (mut q1, mut q2, mut q3, mut q4, mut rt) = ([0.0; 2], [0.0; 2], [0.0; 2], [0.0; 2], r);
        self.derivatives_with_supply(t, &y, &r, cmd, &mut k1, &mut q1);
        axpy(&y, 0.5 * h, &k1, &mut tmp);
        [tmp[4], tmp[5]] = mid;
        if RESERVOIRS {
            axpy2(&r, 0.5 * h, &q1, &mut rt);
        }
        self.derivatives_with_supply(t + 0.5 * h, &tmp, &rt, cmd, &mut k2, &mut q2);
        axpy(&y, 0.5 * h, &k2, &mut tmp);
        [tmp[4], tmp[5]] = mid;
        if RESERVOIRS {
            axpy2(&r, 0.5 * h, &q2, &mut rt);
        }
        self.derivatives_with_supply(t + 0.5 * h, &tmp, &rt, cmd, &mut k3, &mut q3);
        axpy(&y, h, &k3, &mut tmp);
        [tmp[4], tmp[5]] = end;
        if RESERVOIRS {
            axpy2(&r, h, &q3, &mut rt);
        }
        self.derivatives_with_supply(t + h, &tmp, &rt, cmd, &mut k4, &mut q4);
        for i in 0..4 {
            self.state[i] = y[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        [self.state[4], self.state[5]] = end;
        if RESERVOIRS {
            for i in 0..2 {
                self.extra.supply[i] = r[i] + h / 6.0 * (q1[i] + 2.0 * q2[i] + 2.0 * q3[i] + q4[i]);
            }
        }
    }
}

#[inline(always)]
fn axpy2(y: &[f64; 2], a: f64, k: &[f64; 2], out: &mut [f64; 2]) {
    out[0] = y[0] + a * k[0];
    out[1] = y[1] + a * k[1];
}

#[inline(always)]
fn axpy(y: &[f64; NX], a: f64, k: &[f64; NX], out: &mut [f64; NX]) {
    for i in 0..NX {
        out[i] = y[i] + a * k[i];
    }
}

/// The time at which a spool at `s0`, lagging with time constant `tau` behind the held command `u`,
/// passes through 0: `tau ln(1 - s0 / u)`, when `s0` and `u` have opposite signs (None otherwise).
#[inline]
fn zero_crossing(s0: f64, u: f64, tau: f64) -> Option<f64> {
    (s0 * u < 0.0).then(|| tau * (-s0 / u).ln_1p())
}
