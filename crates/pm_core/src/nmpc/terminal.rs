//! The iteration (29)-(30) specialised to the paper's own problem: the Euler model (45) and the terminal
//! error rows (20) only (no intermediate points (40), no penalty rows (38)-(39), no mean-pressure row).
//!
//! Then `J` (37) has two rows and, with the Euler `A_i = [[1, t_s], [*, 1]]`, `B_i = [[0, 0], [*, *]]`
//! (35)-(36), column block `i` of `J` is the second column of `P_i = A_{M-1} ... A_{i+1}` times the second
//! row of `B_i`. Three passes over the stages replace the general path's rollout, Jacobian, `S = J J^T`,
//! `du = -J^T lambda` and trial rollout:
//!
//! 1. forward: the rollout (19) with `A_i[1][0]` and `B_i[1]` of every stage;
//! 2. backward: the chain rule (34), writing the four entries of `J`'s column block in place and
//!    accumulating `S` (2x2) as it goes;
//! 3. forward: `du = -J^T lambda` (29) and, with Armijo on, the full-step trial rollout `v + du` in one
//!    loop; with Armijo off (no trial: the step is taken whole) the clamp to the pressure limits and the
//!    shift (31) of the clamped vector in the same loop.
//!
//! The regularised 2x2 system `(S + mu I) lambda = e` (28) is solved in closed form. The results are the
//! general path's to rounding (the sums run in another order).
//!
//! With friction in the controller's model, `A_i[1][1] = 1 + t_s a_v` is no longer 1: pass 1 stores it
//! and pass 2 multiplies by it. The passes are generic over whether the model has friction, so that the
//! frictionless model runs exactly the operations it ran before friction was added.

use super::info::NON_FINITE_PREDICTION;
use super::rollout::Dynamics;
use crate::model::CONTROLLER_FRICTION_SMOOTHING as V_EPS;
use crate::params::FrictionParams;

/// One stage: after pass 1 `[a, b_l, b_r, a_11]` (`A_i[1][0]`, `B_i[1][0]`, `B_i[1][1]`, and `A_i[1][1]`
/// with friction, else 0), after pass 2 the column block `[J_0,2i, J_0,2i+1, J_1,2i, J_1,2i+1]`.
pub(super) type Slot = [f64; 4];

/// Without friction: the placeholder of [`Scaled`]'s friction.
const NO_FRICTION: FrictionParams = FrictionParams {
    coulomb: 0.0,
    static_force: 0.0,
    stribeck_velocity: 1.0,
    viscous: 0.0,
};

/// The Euler model (45) in the scaled state `(x, w = t_s v)`: `x+ = x + w`, `w+ = w + t_s^2 a(x, u)`, which
/// takes the multiplications by `t_s` off the state's dependency chain. The cubic coefficients of
/// `t_s^2 a` are `lh p_l - rh p_r + gh` (the disturbance in `gh[0]`).
#[derive(Debug, Clone, Copy)]
pub(super) struct Scaled {
    lh: [f64; 4],
    rh: [f64; 4],
    gh: [f64; 4],
    /// `t_s L` and `t_s R` (the entries of B).
    lt: [f64; 4],
    rt: [f64; 4],
    /// `[1, 2, 3] / t_s`: `t_s da/dx` from the coefficients of `t_s^2 a`.
    dk: [f64; 3],
    ts: f64,
    inv_ts: f64,
    /// `G(0)` without the disturbance (`gh[0] = t_s^2 (g0 - F_U/m)`).
    g0: f64,
    /// The model has friction.
    has_friction: bool,
    /// Its `t_s^2 F_R / m` (the forces scaled by `t_s^2 / m`; [`NO_FRICTION`] without).
    friction: FrictionParams,
}

impl Scaled {
    /// Built once per controller (no disturbance); [`Scaled::set_disturbance`] per sample.
    pub fn new(dynamics: &Dynamics) -> Self {
        let ts = dynamics.sample_time();
        let (l, r, g) = dynamics.cubics();
        let t2 = ts * ts;
        let inv_ts = 1.0 / ts;
        let mut sc = Scaled {
            lh: l.map(|c| c * t2),
            rh: r.map(|c| c * t2),
            gh: g.map(|c| c * t2),
            lt: l.map(|c| c * ts),
            rt: r.map(|c| c * ts),
            dk: [inv_ts, 2.0 * inv_ts, 3.0 * inv_ts],
            ts,
            inv_ts,
            g0: g[0],
            has_friction: false,
            friction: NO_FRICTION,
        };
        sc.set_friction(dynamics);
        sc
    }

    /// Takes the friction of `dynamics` (none: frictionless); no allocation.
    #[inline]
    pub fn set_friction(&mut self, dynamics: &Dynamics) {
        let acc = dynamics.friction_acc();
        self.has_friction = acc.is_some();
        self.friction = acc.map_or(NO_FRICTION, |f| f.scaled(self.ts * self.ts));
    }

    /// The disturbance acceleration `F_U/m` held over the horizon.
    #[inline(always)]
    pub fn set_disturbance(&mut self, fu: f64) {
        self.gh[0] = (self.g0 - fu) * (self.ts * self.ts);
    }

    /// Coefficients of `t_s^2 a(x)` for the input `(pl, pr)`.
    #[inline(always)]
    fn coeffs(&self, pl: f64, pr: f64) -> [f64; 4] {
        let (l, r, g) = (&self.lh, &self.rh, &self.gh);
        [
            l[0] * pl - r[0] * pr + g[0],
            l[1] * pl - r[1] * pr + g[1],
            l[2] * pl - r[2] * pr + g[2],
            l[3] * pl - r[3] * pr + g[3],
        ]
    }
}

#[inline(always)]
fn estrin(c: &[f64; 4], x: f64, x2: f64) -> f64 {
    (c[0] + c[1] * x) + x2 * (c[2] + c[3] * x)
}

/// Pass 1: the rollout from `x0` under the 2M inputs `v`, storing each stage's `[a, b_l, b_r, a_11]` in
/// `slots`; returns the terminal state `x_M`.
#[inline]
pub(super) fn linearise(sc: &Scaled, x0: [f64; 2], v: &[f64], slots: &mut [Slot]) -> [f64; 2] {
    if sc.has_friction {
        linearise_with::<true>(sc, x0, v, slots)
    } else {
        linearise_with::<false>(sc, x0, v, slots)
    }
}

#[inline(always)]
fn linearise_with<const FRICTION: bool>(
    sc: &Scaled,
    x0: [f64; 2],
    v: &[f64],
    slots: &mut [Slot],
) -> [f64; 2] {
    let (mut x, mut w) = (x0[0], sc.ts * x0[1]);
    for (p, o) in v.chunks_exact(2).zip(slots.iter_mut()) {
        let c = sc.coeffs(p[0], p[1]);
        let x2 = x * x;
        let mut acc = estrin(&c, x, x2);
        let ax = (sc.dk[0] * c[1]) + x * ((sc.dk[1] * c[2]) + (sc.dk[2] * c[3]) * x);
        let a11 = if FRICTION {
            // t_s^2 F_R/m and its slope in v; A_11 = 1 - t_s F_R'/m.
            let (f, slope) = sc.friction.smoothed_with_slope(w * sc.inv_ts, V_EPS);
            acc -= f;
            1.0 - slope * sc.inv_ts
        } else {
            0.0
        };
        *o = [ax, estrin(&sc.lt, x, x2), -estrin(&sc.rt, x, x2), a11];
        let xn = x + w;
        w += acc;
        x = xn;
    }
    [x, w * sc.inv_ts]
}

/// Pass 2: the backward chain rule; turns `slots` into `J`'s column blocks and returns
/// `S = J J^T` as `[S_00, S_01, S_11]`.
#[inline]
pub(super) fn jacobian_gram(sc: &Scaled, slots: &mut [Slot]) -> [f64; 3] {
    if sc.has_friction {
        jacobian_gram_with::<true>(sc, slots)
    } else {
        jacobian_gram_with::<false>(sc, slots)
    }
}

#[inline(always)]
fn jacobian_gram_with<const FRICTION: bool>(sc: &Scaled, slots: &mut [Slot]) -> [f64; 3] {
    let ts = sc.ts;
    // Rows of P: (p0, p1) = P[0], (p2, p3) = P[1]; start at the identity.
    let (mut p0, mut p1, mut p2, mut p3) = (1.0, 0.0, 0.0, 1.0);
    // Separate sums for the p_l and p_r columns (two shorter dependency chains).
    let mut acc = [0.0; 6];
    for o in slots.iter_mut().rev() {
        let [a, bl, br, a11] = *o;
        let j = [p1 * bl, p1 * br, p3 * bl, p3 * br];
        acc[0] += j[0] * j[0];
        acc[1] += j[1] * j[1];
        acc[2] += j[0] * j[2];
        acc[3] += j[1] * j[3];
        acc[4] += j[2] * j[2];
        acc[5] += j[3] * j[3];
        *o = j;
        (p0, p1, p2, p3) = if FRICTION {
            (
                p0 + p1 * a,
                p0 * ts + p1 * a11,
                p2 + p3 * a,
                p2 * ts + p3 * a11,
            )
        } else {
            (p0 + p1 * a, p0 * ts + p1, p2 + p3 * a, p2 * ts + p3)
        };
    }
    [acc[0] + acc[1], acc[2] + acc[3], acc[4] + acc[5]]
}

/// What passes 1 and 2 and the solve give pass 3.
#[derive(Debug, Clone, Copy)]
pub(super) struct Newton {
    /// `1/2 |e|^2` at the point.
    pub phi0: f64,
    /// `lambda` (28).
    pub lam: [f64; 2],
    /// The regularisation mu (28).
    pub mu: f64,
    /// The directional derivative `e^T J du = -e^T S lambda` of `1/2 |e|^2`.
    pub d: f64,
}

/// Passes 1 and 2 at `point` (2M inputs) toward the terminal target `t`, and the regularised solve (28)
/// with [`super::solver::regularised`]; `slots` then hold `J`'s column blocks. `None` if the error is
/// exactly zero (no step); an error if it is not finite.
#[inline(always)]
pub(super) fn newton(
    sc: &Scaled,
    x0: [f64; 2],
    t: [f64; 2],
    point: &[f64],
    slots: &mut [Slot],
    mu_relative: f64,
    mu_min: f64,
) -> crate::error::Result<Option<Newton>> {
    let xm = linearise(sc, x0, point, slots);
    let e = [xm[0] - t[0], xm[1] - t[1]];
    let phi0 = 0.5 * (e[0] * e[0] + e[1] * e[1]);
    if !phi0.is_finite() {
        return Err(NON_FINITE_PREDICTION);
    }
    if phi0 == 0.0 {
        return Ok(None);
    }
    let s = jacobian_gram(sc, slots);
    let mut lam = [f64::NAN; 2];
    let mu = super::solver::regularised(s[0] + s[2], mu_relative, mu_min, |mu| {
        solve(s, mu, e).map(|l| lam = l).is_some()
    });
    let d = -(e[0] * (s[0] * lam[0] + s[1] * lam[1]) + e[1] * (s[1] * lam[0] + s[2] * lam[1]));
    Ok(Some(Newton { phi0, lam, mu, d }))
}

/// `lambda = (S + mu I)^{-1} e` for the 2x2 `S = [S_00, S_01, S_11]`; `None` unless `S + mu I` is
/// positive definite in floating point and the result finite.
#[inline]
pub(super) fn solve(s: [f64; 3], mu: f64, e: [f64; 2]) -> Option<[f64; 2]> {
    let (a, b, c) = (s[0] + mu, s[1], s[2] + mu);
    let det = a * c - b * b;
    if !(a > 0.0 && det > 0.0) {
        return None;
    }
    let inv = 1.0 / det;
    let lam = [(c * e[0] - b * e[1]) * inv, (a * e[1] - b * e[0]) * inv];
    (lam[0].is_finite() && lam[1].is_finite()).then_some(lam)
}

/// Pass 3: `du = -J^T lambda` into `du`, the full step `v + du` into `v_try` and its rollout; returns
/// `(x_M, |du|^2)`.
#[inline]
pub(super) fn step_and_trial(
    sc: &Scaled,
    x0: [f64; 2],
    v: &[f64],
    slots: &[Slot],
    lam: [f64; 2],
    du: &mut [f64],
    v_try: &mut [f64],
) -> ([f64; 2], f64) {
    if sc.has_friction {
        step_and_trial_with::<true>(sc, x0, v, slots, lam, du, v_try)
    } else {
        step_and_trial_with::<false>(sc, x0, v, slots, lam, du, v_try)
    }
}

#[inline(always)]
fn step_and_trial_with<const FRICTION: bool>(
    sc: &Scaled,
    x0: [f64; 2],
    v: &[f64],
    slots: &[Slot],
    lam: [f64; 2],
    du: &mut [f64],
    v_try: &mut [f64],
) -> ([f64; 2], f64) {
    let (mut x, mut w) = (x0[0], sc.ts * x0[1]);
    let (mut q0, mut q1) = (0.0, 0.0);
    for (((p, j), d), t) in v
        .chunks_exact(2)
        .zip(slots)
        .zip(du.chunks_exact_mut(2))
        .zip(v_try.chunks_exact_mut(2))
    {
        let [d0, d1] = stage_du(lam, j, &mut q0, &mut q1);
        d[0] = d0;
        d[1] = d1;
        let (t0, t1) = (p[0] + d0, p[1] + d1);
        t[0] = t0;
        t[1] = t1;
        let c = sc.coeffs(t0, t1);
        let mut acc = estrin(&c, x, x * x);
        if FRICTION {
            acc -= sc.friction.smoothed(w * sc.inv_ts, V_EPS);
        }
        let xn = x + w;
        w += acc;
        x = xn;
    }
    ([x, w * sc.inv_ts], q0 + q1)
}

/// Pass 3 with Armijo off, fused with the clamp and the shift (31): `v = clamp(point + du)` to
/// `[lo, hi]`, and `v`'s stages 1.. also into `next`'s stages 0.. (its last stage is left for `u_d`);
/// returns `|du|^2`.
#[inline]
pub(super) fn step_clamp_shift(
    slots: &[Slot],
    lam: [f64; 2],
    point: &[f64],
    [lo, hi]: [f64; 2],
    v: &mut [f64],
    next: &mut [f64],
) -> f64 {
    let (mut q0, mut q1) = (0.0, 0.0);
    let mut stage = |j: &Slot, p: &[f64], o: &mut [f64]| {
        let [d0, d1] = stage_du(lam, j, &mut q0, &mut q1);
        let c = [(p[0] + d0).clamp(lo, hi), (p[1] + d1).clamp(lo, hi)];
        o[0] = c[0];
        o[1] = c[1];
        c
    };
    let mut stages = slots
        .iter()
        .zip(point.chunks_exact(2))
        .zip(v.chunks_exact_mut(2));
    if let Some(((j, p), o)) = stages.next() {
        stage(j, p, o);
    }
    for (((j, p), o), n) in stages.zip(next.chunks_exact_mut(2)) {
        let c = stage(j, p, o);
        n[0] = c[0];
        n[1] = c[1];
    }
    q0 + q1
}

/// One stage of `du = -J^T lambda` (29), its squares added to `q0`, `q1`.
#[inline(always)]
fn stage_du(lam: [f64; 2], j: &Slot, q0: &mut f64, q1: &mut f64) -> [f64; 2] {
    let d0 = -(lam[0] * j[0] + lam[1] * j[2]);
    let d1 = -(lam[0] * j[1] + lam[1] * j[3]);
    *q0 += d0 * d0;
    *q1 += d1 * d1;
    [d0, d1]
}
