"""Side-by-side comparison of one NMPC iteration with CasADi on the same problem (issue 4).

The paper's iteration (29)-(30) is the minimum-norm Gauss-Newton step of the terminal condition. As a
nonlinear programme:

    minimise 1/2 |u - u_prev|^2   subject to   phi_M(x0, u) = x_d,

with phi_M the Euler rollout (19), (45) of the model (44) on the datasheet map. One iteration of CasADi's
``sqpmethod`` from ``u_prev`` (exact Hessian, multipliers 0, so the QP Hessian is I; no line search) is the
minimum-norm step ``-J^T (J J^T)^{-1} e`` exactly: the script checks that it agrees with ours (mu and Armijo
off) to 1e-6 of the step's norm. IPOPT gives the converged solution of the NLP. Per-iteration times of all
three, and ratios to ours, are measured in the same run.

Usage: ``pip install .[compare]`` (CasADi >= 3.6), then ``python benches/compare_casadi.py [--horizon 15]``.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

import numpy as np

try:
    import casadi as ca
except ImportError:  # pragma: no cover - optional extra
    sys.exit("compare_casadi.py needs the optional extra: pip install .[compare]  (casadi)")

from pm_axis import _core

Nmpc = _core.Nmpc
desired_pressures = _core.desired_pressures

# The controller's model (datasheet map, 30 kg, stroke 0.31 m).
FBAR = (2.5386e-3, -3.2732e-3, -1.9008e-2, 3.8435e-2)
FOFF = (267.9, 3646.5, -23010.0, 38763.0)
MASS = 30.0
DEBUG = False
DL_MAX = 0.31


def cubic(c, x):
    return ((c[3] * x + c[2]) * x + c[1]) * x + c[0]


def reference(t: float) -> tuple[float, float, float]:
    """Rest-to-rest move 0.155 -> 0.02 m in 1 s (the rest-to-rest polynomial): (x, v, a)."""
    s = min(max(t, 0.0), 1.0)
    h = 0.02 - 0.155
    p = 35 * s**4 - 84 * s**5 + 70 * s**6 - 20 * s**7
    dp = 140 * s**3 - 420 * s**4 + 420 * s**5 - 140 * s**6
    ddp = 420 * s**2 - 1680 * s**3 + 2100 * s**4 - 840 * s**5
    return 0.155 + h * p, h * dp, h * ddp


def problem(m: int, ts: float = 5e-3, t_k: float = 0.3):
    """A mid-move sample: the state slightly off the reference, u_prev from (47) over the horizon.

    Returns ``(x0, x_d, u_append, u_prev)``.
    """
    times = t_k + ts * np.arange(m)
    ref = np.array([reference(t) for t in times])
    u_prev = desired_pressures(ref[:, 0], ref[:, 2], 4e5).reshape(-1)
    xr, vr, _ = reference(t_k)
    x0 = np.array([xr + 2e-4, vr - 1e-3])
    xm, vm, am = reference(t_k + m * ts)
    x_d = np.array([xm, vm])
    u_append = desired_pressures(xm, am, 4e5)[0]
    return x0, x_d, u_append, u_prev


def rollout_casadi(m: int, ts: float):
    """phi_M(x0, u) as a CasADi expression graph (SX)."""
    u = ca.SX.sym("u", 2 * m)
    x0 = ca.SX.sym("x0", 2)
    x, v = x0[0], x0[1]
    for i in range(m):
        pl, pr = u[2 * i], u[2 * i + 1]
        dr = DL_MAX - x
        force = cubic(FBAR, x) * pl - cubic(FOFF, x) - (cubic(FBAR, dr) * pr - cubic(FOFF, dr))
        x, v = x + ts * v, v + ts * force / MASS
    return u, x0, ca.vertcat(x, v)


def build_solvers(m: int, ts: float):
    """CasADi's sqpmethod (one iteration, exact Hessian, qrqp, no line search) and IPOPT on the NLP above.

    Inputs in bar and the terminal rows in mm and cm/s: the scaling leaves the NLP's solution and the
    minimum-norm step unchanged (a constant factor on the objective, a row scaling of the constraints), but
    qrqp declares the KKT system of the unscaled problem (J ~ 1e-8 m/Pa) singular. Parameters
    ``p = [x0, x_d, u_prev / 1e5]``, start ``u_prev / 1e5``.
    """
    u, xs0, phi = rollout_casadi(m, ts)
    w = ca.SX.sym("w", 2 * m)  # inputs in bar
    p = ca.SX.sym("p", 2 + 2 + 2 * m)  # x0, x_d, w_prev
    p_x0, p_xd, p_wp = p[0:2], p[2:4], p[4:]
    row_scale = ca.DM([1e3, 1e2])
    phi_w = ca.substitute(phi, ca.vertcat(u, xs0), ca.vertcat(1e5 * w, p_x0))
    nlp = {"x": w, "p": p, "f": 0.5 * ca.sumsqr(w - p_wp), "g": row_scale * (phi_w - p_xd)}
    quiet_qp = {"print_iter": DEBUG, "print_header": DEBUG, "print_info": DEBUG, "error_on_fail": False}
    sqp = ca.nlpsol(
        "sqp",
        "sqpmethod",
        nlp,
        {
            "max_iter": 1,
            "max_iter_ls": 0,
            "hessian_approximation": "exact",
            "qpsol": "qrqp",
            "qpsol_options": quiet_qp,
            "print_header": False,
            "print_iteration": DEBUG,
            "print_status": False,
            "print_time": False,
            "error_on_fail": False,
        },
    )
    ipopt = ca.nlpsol(
        "ipopt",
        "ipopt",
        nlp,
        {"print_time": False, "ipopt": {"print_level": 0, "tol": 1e-12, "sb": "yes"}},
    )
    return sqp, ipopt


def timed(fn, repeats: int) -> float:
    """Median wall time of `fn()` in seconds over `repeats` calls (after one warm-up call)."""
    fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--horizon", type=int, default=15)
    ap.add_argument("--repeats", type=int, default=300, help="timed calls per CasADi solver")
    args = ap.parse_args()
    m, ts, t_k = args.horizon, 5e-3, 0.3

    x0, x_d, u_append, u_prev = problem(m, ts, t_k)

    # Ours: one iteration, mu off (only the 1e-30 floor), Armijo off; u_init = u_prev.
    ours = Nmpc(horizon=m, mu_relative=0.0, armijo=False)
    _, info = ours.step(x0, x_d, u_append, u_init=u_prev)
    du_ours = info.u_improved - u_prev
    # Ours as configured by default (mu_relative = 1e-9, Armijo on), for timing.
    default = Nmpc(horizon=m)

    sqp, ipopt = build_solvers(m, ts)
    w_prev = u_prev / 1e5
    pv = np.concatenate([x0, x_d, w_prev])
    r_sqp = sqp(x0=w_prev, p=pv, lbg=0, ubg=0)
    du_sqp = 1e5 * np.array(r_sqp["x"]).reshape(-1) - u_prev
    r_ip = ipopt(x0=w_prev, p=pv, lbg=0, ubg=0)
    u_ip = 1e5 * np.array(r_ip["x"]).reshape(-1)
    ip_iters = ipopt.stats()["iter_count"]

    agree = np.linalg.norm(du_ours - du_sqp) / np.linalg.norm(du_sqp)
    print(f"problem: M = {m}, t_s = {ts}, mid-move sample t_k = {t_k} s, 2M = {2 * m} inputs, 2 constraints")
    print(f"terminal error at u_prev: |e| = {info.error_norm_before:.3e}")
    n_ours, n_sqp = np.linalg.norm(du_ours), np.linalg.norm(du_sqp)
    print(f"step norm: ours {n_ours:.6e} Pa, CasADi sqpmethod (1 iteration) {n_sqp:.6e} Pa")
    print(f"  relative difference |du_ours - du_sqp| / |du_sqp| = {agree:.3e}  (required <= 1e-6)")
    e_ip = ours.predict(x0, u_ip) - x_d
    print(
        f"IPOPT converged in {ip_iters} iterations: |e| = {np.linalg.norm(e_ip):.3e}, "
        f"|u* - u_prev| = {np.linalg.norm(u_ip - u_prev):.6e}; ours after 1 iteration: |e| = "
        f"{info.error_norm_after:.3e}, distance to u* {np.linalg.norm(info.u_improved - u_ip):.3e} Pa"
    )

    # Timing, all in this run.
    rust_core = default.benchmark_step(x0, x_d, u_append, u_init=u_prev, repeats=110_000)
    rust_core_nomu = ours.benchmark_step(x0, x_d, u_append, u_init=u_prev, repeats=110_000)
    py_call = timed(lambda: default.step(x0, x_d, u_append, u_init=u_prev), 20_000)
    t_sqp = timed(lambda: sqp(x0=w_prev, p=pv, lbg=0, ubg=0), args.repeats)
    t_ip = timed(lambda: ipopt(x0=w_prev, p=pv, lbg=0, ubg=0), max(args.repeats // 10, 10))
    rows = [
        ("ours, Rust core (default: mu, Armijo on)", rust_core),
        ("ours, Rust core (mu, Armijo off)", rust_core_nomu),
        ("ours, one Python call of Nmpc.step", py_call),
        ("CasADi sqpmethod, 1 iteration (qrqp)", t_sqp),
        (f"CasADi IPOPT, converged ({ip_iters} it.)", t_ip),
        ("CasADi IPOPT, per iteration", t_ip / max(ip_iters, 1)),
    ]
    print()
    print(f"{'per-iteration time (median)':46} {'us':>10} {'/ ours core':>12} {'/ ours Python':>14}")
    for name, t in rows:
        print(f"{name:46} {t * 1e6:10.3f} {t / rust_core:12.1f} {t / py_call:14.2f}")
    ok = agree <= 1e-6
    print()
    print("agreement with sqpmethod:", "OK" if ok else "FAILED")
    print(f"CasADi one-iteration SQP / ours (Rust core) = {t_sqp / rust_core:.0f}x (required >= 100x)")
    return 0 if ok and t_sqp / rust_core >= 100 else 1


if __name__ == "__main__":
    raise SystemExit(main())
