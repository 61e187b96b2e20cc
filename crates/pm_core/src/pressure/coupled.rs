//! A coupled H2-optimal law for both pressure loops, from the multivariable Lukes method (paper eqs.
//! (6)-(12), [`crate::albrekht`]) in error coordinates about the operating point — an option of pm-axis
//! beside the paper's two scalar laws (13)-(15).
//!
//! Per muscle, (13) is `dp/dt = n (u - k1 p - k2 p^2) / (k3 + k4 p)`. The input is
//! `u = (c / n) dp_d/dt + k1 p + k2 p^2 + v`, with `c = k3 + k4 p_d`: the flatness feedforward (16)
//! with the motion term `k1 p + k2 p^2` taken at the measured pressure, so that the velocity drift
//! cancels exactly. With `e = p - p_d` (bar) and the rate input `w = n v / c` (bar/s) the error dynamics
//! at constant `p_d` are, for both muscles,
//!
//! `de_i/dt = w_i / (1 + rho_i e_i)`, `rho_i = s k4 / (k3 + k4 p_di)` (1/bar, `s` = 1e5 Pa/bar),
//!
//! which depend on the operating point only through `rho_l`, `rho_r` (`k3`, `k4` share the factor
//! `A(dl)`, so `rho` is a function of `p_d` alone). The cost
//! `1/2 int (q_M e_M^2 + q_D e_D^2 + |w|^2) dt` weights the mean-pressure error `e_M = (e_l + e_r)/2`
//! and the pressure-difference error `e_D = e_l - e_r` (the force) differently; with
//! `q_M = 2 sigma_M^2` and `q_D = sigma_D^2 / 2` the linearised loop moves the mean error with the
//! bandwidth `sigma_M` and the difference with `sigma_D`. For `sigma_M != sigma_D` the cost couples the
//! loops. The law `w(e; rho_l, rho_r)` of degree K is solved once, when the loops are built, on a grid of
//! `rho` values spanning `[0, rho(p = 0)]`, and interpolated bilinearly (the evaluations at the four
//! neighbouring nodes, weighted) in the step: no allocation, bounded work.

use super::schedule::{Schedule, PRESSURE_SCALE};
use crate::albrekht::{self, eval_polynomial, Exponents, Problem, StateCost, MAX_STATES};
use crate::error::{Error, Result};
use crate::params::AxisModel;

/// Number of grid nodes per muscle.
pub const GRID_NODES: usize = 9;

/// Largest degree of the coupled law.
pub const MAX_COUPLED_DEGREE: usize = albrekht::MAX_DEGREE;

/// The coupled law on the grid of operating points.
#[derive(Debug, Clone, PartialEq)]
pub struct CoupledLaw {
    degree: usize,
    mean_bandwidth: f64,
    difference_bandwidth: f64,
    rho_max: f64,
    exps: Vec<Exponents>,
    /// Per node pair `(i, j)` (left node i, right node j): the feedback coefficients, row-major
    /// (monomial, input).
    coeffs: Vec<Vec<f64>>,
}

fn exps2(a: u8, b: u8) -> Exponents {
    let mut e = [0u8; MAX_STATES];
    e[0] = a;
    e[1] = b;
    e
}

/// The Lukes problem in error coordinates at `rho = (rho_l, rho_r)` (see the module docs).
pub fn error_problem(
    rho: [f64; 2],
    mean_bandwidth: f64,
    difference_bandwidth: f64,
    degree: usize,
) -> Problem {
    let (sm2, sd2) = (mean_bandwidth.powi(2), difference_bandwidth.powi(2));
    // e^T Q e = q_M e_M^2 + q_D e_D^2 with q_M = 2 sm2, q_D = sd2 / 2.
    let (d, o) = (0.5 * (sm2 + sd2), 0.5 * (sm2 - sd2));
    let series = |i: usize| -> Vec<(Exponents, f64)> {
        // 1 / (1 + rho e_i) = sum_k (-rho e_i)^k.
        let mut c = 1.0;
        (0..=degree)
            .map(|k| {
                let e = if i == 0 {
                    exps2(k as u8, 0)
                } else {
                    exps2(0, k as u8)
                };
                let t = (e, c);
                c *= -rho[i];
                t
            })
            .collect()
    };
    Problem {
        n: 2,
        m: 2,
        f: vec![Vec::new(), Vec::new()],
        g: vec![series(0), Vec::new(), Vec::new(), series(1)],
        q: StateCost::Matrix(vec![d, o, o, d]),
        r: vec![1.0, 0.0, 0.0, 1.0],
    }
}

impl CoupledLaw {
    /// Solves the law of degree `degree` for the bandwidths `sigma_M`, `sigma_D` (1/s) on the grid of
    /// `model`'s operating points.
    pub fn new(
        model: &AxisModel,
        mean_bandwidth: f64,
        difference_bandwidth: f64,
        degree: usize,
    ) -> Result<Self> {
        check_options(mean_bandwidth, difference_bandwidth, degree)?;
        let vm = &model.volume;
        let rho_max = PRESSURE_SCALE * (1.0 + model.n) * vm.b1 / vm.b0;
        if !rho_max.is_finite() || rho_max < 0.0 {
            return Err(Error::invalid(
                "volume.b0",
                "gives no finite, non-negative pressure nonlinearity k4 / k3",
                vm.b0,
            ));
        }
        let node = |i: usize| rho_max * i as f64 / (GRID_NODES - 1) as f64;
        let mut coeffs = Vec::with_capacity(GRID_NODES * GRID_NODES);
        let mut exps = Vec::new();
        for i in 0..GRID_NODES {
            for j in 0..GRID_NODES {
                let p = error_problem(
                    [node(i), node(j)],
                    mean_bandwidth,
                    difference_bandwidth,
                    degree,
                );
                let law = albrekht::solve(&p, degree)?;
                if exps.is_empty() {
                    exps = law.feedback_exponents().to_vec();
                }
                coeffs.push(law.feedback_coefficients().to_vec());
            }
        }
        Ok(CoupledLaw {
            degree,
            mean_bandwidth,
            difference_bandwidth,
            rho_max,
            exps,
            coeffs,
        })
    }

    /// The degree K.
    pub fn degree(&self) -> usize {
        self.degree
    }

    /// `(sigma_M, sigma_D)`, 1/s.
    pub fn bandwidths(&self) -> (f64, f64) {
        (self.mean_bandwidth, self.difference_bandwidth)
    }

    /// Position of `rho` on the grid: (node below, weight of the node above).
    #[inline]
    fn locate(&self, rho: f64) -> (usize, f64) {
        if self.rho_max <= 0.0 {
            return (0, 0.0);
        }
        let t = (rho / self.rho_max).clamp(0.0, 1.0) * (GRID_NODES - 1) as f64;
        let i = (t.floor() as usize).min(GRID_NODES - 2);
        (i, t - i as f64)
    }

    /// The rate inputs `w` (bar/s) at the pressure errors `e` (bar) for the nonlinearities `rho` (1/bar).
    #[inline]
    pub fn rate_inputs(&self, rho: [f64; 2], e: [f64; 2]) -> [f64; 2] {
        let (il, tl) = self.locate(rho[0]);
        let (ir, tr) = self.locate(rho[1]);
        let mut w = [0.0; 2];
        for (di, wl) in [(0, 1.0 - tl), (1, tl)] {
            for (dj, wr) in [(0, 1.0 - tr), (1, tr)] {
                let weight = wl * wr;
                if weight == 0.0 {
                    continue;
                }
                let c = &self.coeffs[(il + di) * GRID_NODES + ir + dj];
                let mut out = [0.0; 2];
                eval_polynomial(&e, self.degree, &self.exps, c, &mut out);
                w[0] += weight * out[0];
                w[1] += weight * out[1];
            }
        }
        w
    }

    /// The coupled feedback `v` (W, `R T0 mdot`) of both muscles at the scheduled coefficients, the
    /// measured pressures `p` and the desired ones `p_d` (Pa). The input of muscle i is
    /// `(c_i / n) dp_di/dt + k1 p_i + k2 p_i^2 + v_i`. Allocation-free.
    #[inline]
    pub fn feedback(&self, schedule: [&Schedule; 2], p: [f64; 2], p_d: [f64; 2]) -> [f64; 2] {
        let mut rho = [0.0; 2];
        let mut c = [0.0; 2];
        let mut e = [0.0; 2];
        for i in 0..2 {
            let s = schedule[i];
            c[i] = s.k3 + s.k4 * p_d[i];
            rho[i] = PRESSURE_SCALE * s.k4 / c[i];
            e[i] = (p[i] - p_d[i]) / PRESSURE_SCALE;
        }
        let w = self.rate_inputs(rho, e);
        [
            PRESSURE_SCALE * c[0] / schedule[0].n * w[0],
            PRESSURE_SCALE * c[1] / schedule[1].n * w[1],
        ]
    }
}

/// The coupled law's options: both bandwidths, and the degree within `1..=MAX_COUPLED_DEGREE`.
pub(super) fn check_options(
    mean_bandwidth: f64,
    difference_bandwidth: f64,
    degree: usize,
) -> Result<()> {
    check_bandwidths(mean_bandwidth, difference_bandwidth)?;
    if !(1..=MAX_COUPLED_DEGREE).contains(&degree) {
        return Err(Error::invalid(
            "controller.lukes_degree",
            "must be within 1..=7 for the coupled pressure law",
            degree as f64,
        ));
    }
    Ok(())
}

/// Checks the two bandwidths of `PressureLaw::Coupled`.
pub fn check_bandwidths(mean_bandwidth: f64, difference_bandwidth: f64) -> Result<()> {
    for (name, s) in [
        ("controller.pressure_law.mean_bandwidth", mean_bandwidth),
        (
            "controller.pressure_law.difference_bandwidth",
            difference_bandwidth,
        ),
    ] {
        crate::error::positive(name, s)?;
    }
    Ok(())
}
