//! Prediction model of the NMPC: the carriage (44) with the held disturbance estimate, discretised by
//! Euler (45) or Heun, the rollout (19) and the analytic stage Jacobians A_i, B_i (35)-(36).
//!
//! State `[x_S, v_S]`, input `[p_l, p_r]`; acceleration
//! `a = (Fbar(x) p_l - f(x) - Fbar(dl_max - x) p_r + f(dl_max - x) - F_R(v) - F_U_hat) / m` on the unclipped
//! datasheet polynomials. The coefficients are divided by m once, at construction.
//!
//! `F_R(v)` is the friction of the controller's model (`[controller.model] friction`, none by default),
//! smoothed at zero velocity as [`crate::model::CONTROLLER_FRICTION_SMOOTHING`] says; with it the stage
//! Jacobian gains `da/dv = -F_R'(v)/m` (Euler: `A = [[1, t_s], [t_s a_x, 1 + t_s a_v]]`). Without it every
//! function here is the frictionless model's, operation for operation.

use super::config::Discretisation;
use crate::model::CONTROLLER_FRICTION_SMOOTHING as V_EPS;
use crate::params::{AxisModel, FrictionParams};

/// A 2x2 matrix, row-major `[m00, m01, m10, m11]`.
pub type M2 = [f64; 4];

/// `a * b` for 2x2 matrices.
#[inline(always)]
pub fn mul2(a: &M2, b: &M2) -> M2 {
    [
        a[0] * b[0] + a[1] * b[2],
        a[0] * b[1] + a[1] * b[3],
        a[2] * b[0] + a[3] * b[2],
        a[2] * b[1] + a[3] * b[3],
    ]
}

/// A_i and B_i of one stage (35)-(36).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Stage {
    /// `d x_{i+1} / d x_i`.
    pub a: M2,
    /// `d x_{i+1} / d u_{i+1}`.
    pub b: M2,
}

/// Coefficients of `p(d - x)` as a cubic in `x`.
fn reflect(c: [f64; 4], d: f64) -> [f64; 4] {
    // p(d - x) = sum_k c_k (d - x)^k, expanded binomially.
    [
        c[0] + c[1] * d + c[2] * d * d + c[3] * d * d * d,
        -(c[1] + 2.0 * c[2] * d + 3.0 * c[3] * d * d),
        c[2] + 3.0 * c[3] * d,
        -c[3],
    ]
}

/// Cubic by Estrin's scheme (shorter dependency chain than Horner).
#[inline(always)]
fn estrin(c: &[f64; 4], x: f64) -> f64 {
    let x2 = x * x;
    (c[0] + c[1] * x) + x2 * (c[2] + c[3] * x)
}

/// Acceleration and its partials `(a, da/dx, da/dp_l, da/dp_r)`.
#[derive(Debug, Clone, Copy)]
struct AccD {
    a: f64,
    ax: f64,
    al: f64,
    ar: f64,
}

/// The discretised prediction model (44)-(45).
///
/// For a fixed input the acceleration is one cubic in `x`,
/// `a(x) = L(x) p_l - R(x) p_r + G(x) - F_U/m` with `L = Fbar(x)/m`, `R = Fbar(dl_max - x)/m` and
/// `G = (f(dl_max - x) - f(x))/m` expanded in powers of `x` once; its coefficients depend on the input only,
/// which keeps them off the state's dependency chain.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dynamics {
    l: [f64; 4],
    r: [f64; 4],
    g: [f64; 4],
    inv_mass: f64,
    ts: f64,
    heun: bool,
    /// The model's friction with its forces divided by m (None: frictionless).
    friction: Option<FrictionParams>,
}

impl Dynamics {
    /// The model of `model` (force map, stroke, mass) sampled with `ts` by `disc`.
    pub fn new(model: &AxisModel, ts: f64, disc: Discretisation) -> Self {
        let inv_mass = 1.0 / model.mass;
        let s = |c: [f64; 4]| c.map(|v| v * inv_mass);
        let d = model.dl_max;
        let fb = model.force_map.fbar.0;
        let f = model.force_map.f.0;
        let fr = reflect(f, d);
        Dynamics {
            l: s(fb),
            r: s(reflect(fb, d)),
            g: s([fr[0] - f[0], fr[1] - f[1], fr[2] - f[2], fr[3] - f[3]]),
            inv_mass,
            ts,
            heun: disc == Discretisation::Heun,
            friction: None,
        }
    }

    /// Sets the friction of the model (None: frictionless, the default); no allocation.
    #[inline]
    pub fn set_friction(&mut self, friction: Option<&FrictionParams>) {
        self.friction = friction.map(|f| f.scaled(self.inv_mass));
    }

    /// The friction's acceleration `F_R/m` (the friction with its forces divided by m), if any.
    #[inline(always)]
    pub fn friction_acc(&self) -> Option<&FrictionParams> {
        self.friction.as_ref()
    }

    /// `F_U_hat / m`, the form the stage functions take the disturbance in.
    #[inline(always)]
    pub fn disturbance_acc(&self, f_hat: f64) -> f64 {
        f_hat * self.inv_mass
    }

    /// The sample time t_s.
    #[inline(always)]
    pub fn sample_time(&self) -> f64 {
        self.ts
    }

    /// The acceleration's coefficient cubics `(L, R, G)` in powers of `x` (divided by the mass):
    /// `a(x) = L(x) p_l - R(x) p_r + G(x) - F_U/m`.
    #[inline(always)]
    pub fn cubics(&self) -> ([f64; 4], [f64; 4], [f64; 4]) {
        (self.l, self.r, self.g)
    }

    /// True for Heun.
    #[inline(always)]
    pub fn is_heun(&self) -> bool {
        self.heun
    }

    /// Coefficients of the acceleration cubic `a(x)` for the input `(pl, pr)`.
    #[inline(always)]
    fn coeffs(&self, pl: f64, pr: f64, fu: f64) -> [f64; 4] {
        let (l, r, g) = (&self.l, &self.r, &self.g);
        [
            l[0] * pl - r[0] * pr + (g[0] - fu),
            l[1] * pl - r[1] * pr + g[1],
            l[2] * pl - r[2] * pr + g[2],
            l[3] * pl - r[3] * pr + g[3],
        ]
    }

    #[inline(always)]
    fn acc(&self, x: f64, pl: f64, pr: f64, fu: f64) -> f64 {
        estrin(&self.coeffs(pl, pr, fu), x)
    }

    #[inline(always)]
    fn acc_d(&self, x: f64, pl: f64, pr: f64, fu: f64) -> AccD {
        let c = self.coeffs(pl, pr, fu);
        AccD {
            a: estrin(&c, x),
            ax: c[1] + x * (2.0 * c[2] + 3.0 * c[3] * x),
            al: estrin(&self.l, x),
            ar: -estrin(&self.r, x),
        }
    }

    /// One Euler step (45), state only.
    #[inline]
    pub fn step_euler(&self, s: [f64; 2], u: [f64; 2], fu: f64) -> [f64; 2] {
        match &self.friction {
            None => self.euler(s, u, fu),
            Some(f) => self.euler_fr(s, u, fu, f),
        }
    }

    /// One Heun step, state only (see [`Dynamics::step_heun_d`]).
    #[inline]
    pub fn step_heun(&self, s: [f64; 2], u: [f64; 2], fu: f64) -> [f64; 2] {
        match &self.friction {
            None => self.heun(s, u, fu),
            Some(f) => self.heun_fr(s, u, fu, f),
        }
    }

    /// One Euler step with its `A`, `B` (35)-(36).
    #[inline]
    pub fn step_euler_d(&self, s: [f64; 2], u: [f64; 2], fu: f64) -> ([f64; 2], Stage) {
        match &self.friction {
            None => self.euler_d(s, u, fu),
            Some(f) => self.euler_fr_d(s, u, fu, f),
        }
    }

    /// One Heun step with its `A`, `B` by the chain rule through the predictor.
    #[inline]
    pub fn step_heun_d(&self, s: [f64; 2], u: [f64; 2], fu: f64) -> ([f64; 2], Stage) {
        match &self.friction {
            None => self.heun_d(s, u, fu),
            Some(f) => self.heun_fr_d(s, u, fu, f),
        }
    }

    /// One Euler step (45) of the frictionless model, state only.
    #[inline(always)]
    fn euler(&self, s: [f64; 2], u: [f64; 2], fu: f64) -> [f64; 2] {
        let a = self.acc(s[0], u[0], u[1], fu);
        [s[0] + self.ts * s[1], s[1] + self.ts * a]
    }

    /// One Heun step of the frictionless model, state only: `k1 = f(x, u)`, `k2 = f(x + t_s k1, u)`,
    /// `x+ = x + t_s/2 (k1 + k2)`.
    #[inline(always)]
    fn heun(&self, s: [f64; 2], u: [f64; 2], fu: f64) -> [f64; 2] {
        let ts = self.ts;
        let a1 = self.acc(s[0], u[0], u[1], fu);
        let (xp, vp) = (s[0] + ts * s[1], s[1] + ts * a1);
        let a2 = self.acc(xp, u[0], u[1], fu);
        [s[0] + 0.5 * ts * (s[1] + vp), s[1] + 0.5 * ts * (a1 + a2)]
    }

    /// One Euler step of the frictionless model with `A = [[1, t_s], [t_s a_x, 1]]`,
    /// `B = [[0, 0], [t_s a_l, t_s a_r]]`.
    #[inline(always)]
    fn euler_d(&self, s: [f64; 2], u: [f64; 2], fu: f64) -> ([f64; 2], Stage) {
        let ts = self.ts;
        let d = self.acc_d(s[0], u[0], u[1], fu);
        let next = [s[0] + ts * s[1], s[1] + ts * d.a];
        let st = Stage {
            a: [1.0, ts, ts * d.ax, 1.0],
            b: [0.0, 0.0, ts * d.al, ts * d.ar],
        };
        (next, st)
    }

    /// One Heun step of the frictionless model with its A, B by the chain rule through the predictor (the
    /// predicted position `x + t_s v` does not depend on the input, so
    /// `B = t_s/2 [[t_s a_l1, t_s a_r1], [a_l1 + a_l2, a_r1 + a_r2]]`).
    #[inline(always)]
    fn heun_d(&self, s: [f64; 2], u: [f64; 2], fu: f64) -> ([f64; 2], Stage) {
        let ts = self.ts;
        let h = 0.5 * ts;
        let d1 = self.acc_d(s[0], u[0], u[1], fu);
        let (xp, vp) = (s[0] + ts * s[1], s[1] + ts * d1.a);
        let d2 = self.acc_d(xp, u[0], u[1], fu);
        let next = [s[0] + h * (s[1] + vp), s[1] + h * (d1.a + d2.a)];
        let st = Stage {
            a: [
                1.0 + h * ts * d1.ax,
                ts,
                h * (d1.ax + d2.ax),
                1.0 + h * ts * d2.ax,
            ],
            b: [
                h * ts * d1.al,
                h * ts * d1.ar,
                h * (d1.al + d2.al),
                h * (d1.ar + d2.ar),
            ],
        };
        (next, st)
    }

    /// One Euler step (45) with the friction `f` (forces divided by m), state only.
    #[inline(always)]
    fn euler_fr(&self, s: [f64; 2], u: [f64; 2], fu: f64, f: &FrictionParams) -> [f64; 2] {
        let a = self.acc(s[0], u[0], u[1], fu) - f.smoothed(s[1], V_EPS);
        [s[0] + self.ts * s[1], s[1] + self.ts * a]
    }

    /// One Heun step with the friction `f`, state only.
    #[inline(always)]
    fn heun_fr(&self, s: [f64; 2], u: [f64; 2], fu: f64, f: &FrictionParams) -> [f64; 2] {
        let ts = self.ts;
        let a1 = self.acc(s[0], u[0], u[1], fu) - f.smoothed(s[1], V_EPS);
        let (xp, vp) = (s[0] + ts * s[1], s[1] + ts * a1);
        let a2 = self.acc(xp, u[0], u[1], fu) - f.smoothed(vp, V_EPS);
        [s[0] + 0.5 * ts * (s[1] + vp), s[1] + 0.5 * ts * (a1 + a2)]
    }

    /// One Euler step with the friction `f`: `A = [[1, t_s], [t_s a_x, 1 + t_s a_v]]`,
    /// `a_v = -F_R'(v)/m`, `B = [[0, 0], [t_s a_l, t_s a_r]]`.
    #[inline(always)]
    fn euler_fr_d(
        &self,
        s: [f64; 2],
        u: [f64; 2],
        fu: f64,
        f: &FrictionParams,
    ) -> ([f64; 2], Stage) {
        let ts = self.ts;
        let d = self.acc_d(s[0], u[0], u[1], fu);
        let (fr, slope) = f.smoothed_with_slope(s[1], V_EPS);
        let next = [s[0] + ts * s[1], s[1] + ts * (d.a - fr)];
        let st = Stage {
            a: [1.0, ts, ts * d.ax, 1.0 - ts * slope],
            b: [0.0, 0.0, ts * d.al, ts * d.ar],
        };
        (next, st)
    }

    /// One Heun step with the friction `f` and its A, B by the chain rule through the predictor
    /// `(x_p, v_p) = (x + t_s v, v + t_s a_1)`, with `a_v = -F_R'(v)/m` at `v` (1) and `v_p` (2):
    /// `A = [[1 + h t_s a_x1, t_s + h t_s a_v1], [h (a_x1 + a_x2 + t_s a_v2 a_x1),
    /// 1 + h (a_v1 + t_s a_x2 + a_v2 (1 + t_s a_v1))]]`, `B` row 0 `h t_s b_1`, row 1
    /// `h (b_1 + b_2 + t_s a_v2 b_1)`, `h = t_s/2`.
    #[inline(always)]
    fn heun_fr_d(
        &self,
        s: [f64; 2],
        u: [f64; 2],
        fu: f64,
        f: &FrictionParams,
    ) -> ([f64; 2], Stage) {
        let ts = self.ts;
        let h = 0.5 * ts;
        let d1 = self.acc_d(s[0], u[0], u[1], fu);
        let (f1, s1) = f.smoothed_with_slope(s[1], V_EPS);
        let (a1, av1) = (d1.a - f1, -s1);
        let (xp, vp) = (s[0] + ts * s[1], s[1] + ts * a1);
        let d2 = self.acc_d(xp, u[0], u[1], fu);
        let (f2, s2) = f.smoothed_with_slope(vp, V_EPS);
        let (a2, av2) = (d2.a - f2, -s2);
        let next = [s[0] + h * (s[1] + vp), s[1] + h * (a1 + a2)];
        let st = Stage {
            a: [
                1.0 + h * ts * d1.ax,
                ts + h * ts * av1,
                h * (d1.ax + d2.ax + ts * av2 * d1.ax),
                // (h t_s) a_x2 first, as the frictionless step has it: with a zero friction the same
                // value bit for bit.
                1.0 + (h * ts * d2.ax + h * (av1 + av2 * (1.0 + ts * av1))),
            ],
            b: [
                h * ts * d1.al,
                h * ts * d1.ar,
                h * (d1.al + d2.al + ts * av2 * d1.al),
                h * (d1.ar + d2.ar + ts * av2 * d1.ar),
            ],
        };
        (next, st)
    }

    /// Rollout (19): `xs[0] = x0`, `xs[i+1] = f(xs[i], u_{i+1})`; `u` holds `M` stacked pairs and
    /// `xs` has `M + 1` entries.
    #[inline]
    pub fn rollout(&self, x0: [f64; 2], u: &[f64], fu: f64, xs: &mut [[f64; 2]]) {
        match (self.heun, &self.friction) {
            (false, None) => self.rollout_with(x0, u, fu, xs, Self::euler),
            (true, None) => self.rollout_with(x0, u, fu, xs, Self::heun),
            (false, Some(f)) => {
                self.rollout_with(x0, u, fu, xs, |d, s, u, fu| d.euler_fr(s, u, fu, f))
            }
            (true, Some(f)) => {
                self.rollout_with(x0, u, fu, xs, |d, s, u, fu| d.heun_fr(s, u, fu, f))
            }
        }
    }

    #[inline(always)]
    fn rollout_with(
        &self,
        x0: [f64; 2],
        u: &[f64],
        fu: f64,
        xs: &mut [[f64; 2]],
        f: impl Fn(&Self, [f64; 2], [f64; 2], f64) -> [f64; 2],
    ) {
        let mut s = x0;
        if let Some(first) = xs.first_mut() {
            *first = s;
        }
        for (ui, xo) in u.chunks_exact(2).zip(xs.iter_mut().skip(1)) {
            s = f(self, s, [ui[0], ui[1]], fu);
            *xo = s;
        }
    }

    /// Rollout (19) storing A_i, B_i of every stage (`stages` has `M` entries).
    #[inline]
    pub fn rollout_d(
        &self,
        x0: [f64; 2],
        u: &[f64],
        fu: f64,
        xs: &mut [[f64; 2]],
        stages: &mut [Stage],
    ) {
        match (self.heun, &self.friction) {
            (false, None) => self.rollout_d_with(x0, u, fu, xs, stages, Self::euler_d),
            (true, None) => self.rollout_d_with(x0, u, fu, xs, stages, Self::heun_d),
            (false, Some(f)) => self.rollout_d_with(x0, u, fu, xs, stages, |d, s, u, fu| {
                d.euler_fr_d(s, u, fu, f)
            }),
            (true, Some(f)) => self.rollout_d_with(x0, u, fu, xs, stages, |d, s, u, fu| {
                d.heun_fr_d(s, u, fu, f)
            }),
        }
    }

    #[inline(always)]
    fn rollout_d_with(
        &self,
        x0: [f64; 2],
        u: &[f64],
        fu: f64,
        xs: &mut [[f64; 2]],
        stages: &mut [Stage],
        f: impl Fn(&Self, [f64; 2], [f64; 2], f64) -> ([f64; 2], Stage),
    ) {
        let mut s = x0;
        if let Some(first) = xs.first_mut() {
            *first = s;
        }
        for ((ui, xo), st) in u
            .chunks_exact(2)
            .zip(xs.iter_mut().skip(1))
            .zip(stages.iter_mut())
        {
            let (n, d) = f(self, s, [ui[0], ui[1]], fu);
            s = n;
            *xo = s;
            *st = d;
        }
    }
}
