"""Our NMPC iteration beside the same step generated as C by CasADi (issue 12), in one run.

The step, identical on both sides: the Euler rollout (19), (45) of the model (44) on the datasheet map, the
Jacobian J of the terminal error e = phi_M(x0, u) - x_d (37) (ours by the chain rule (34)-(36), CasADi's by
algorithmic differentiation), S = J J^T + mu I with mu = max(1e-9 trace(S), 1e-30) (28), the 2x2 Cholesky
solve and u + du with du = -J^T S^-1 e (29). CasADi builds it as an SX function, ``Function.generate``
writes C, the system C compiler builds it with a driver that calls it in a loop; ours is
``Nmpc.benchmark_step``, a Rust loop over ``Nmpc::step`` (which also clamps, shifts and reports).

Protocol, the same on both sides: every call starts from the same initial vector u_prev (ours gets it as
``u_init``; the generated function reads its constant input), ``--calls`` calls split into 11 batches,
the figure of a round is the median of the 11 batch means; rounds alternate C and ours, and the table
gives the median over ``--rounds`` rounds of each side and their ratio, and the median of the rounds' own
ratios ("paired": adjacent timings share the machine's state, which on a shared VM drifts over seconds).
The check: both give the same step du to 1e-9 relative, on a
mid-move problem where no input reaches the pressure limits (ours clamps, the generated step does not).
Both sides run pinned to one CPU.

Pairs: ``portable`` (C with -O3; ours as the wheel is built) and ``native`` (C with -O3 -march=native;
ours built with RUSTFLAGS="-C target-cpu=native", passed as ``--native-path``, a directory holding that
build of pm_axis, e.g. ``pip install --no-deps --target DIR wheel``). ``--solvers`` adds, per M, one
CasADi ``sqpmethod`` iteration and IPOPT to convergence called from Python (what a Python user would
otherwise call; see compare_casadi.py).

Usage: ``pip install .[compare]``, then ``python benches/compare_codegen.py [--pair portable] [--solvers]``.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import compare_casadi as cc  # noqa: E402  (the shared problem and model constants)

ca = cc.ca
TS = 5e-3
MU_RELATIVE = 1e-9
MU_MIN = 1e-30
BATCHES = 11

DRIVER = r"""
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "step.h"

static const casadi_real X0[2] = {%(x0)s};
static const casadi_real U[%(n2)d] = {%(u)s};
static const casadi_real XD[2] = {%(xd)s};

static double now(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return t.tv_sec + 1e-9 * t.tv_nsec;
}

static int cmp(const void* a, const void* b) {
    double x = *(const double*)a, y = *(const double*)b;
    return (x > y) - (x < y);
}

int main(int argc, char** argv) {
    long calls = argc > 1 ? atol(argv[1]) : 0;
    casadi_int sz_arg, sz_res, sz_iw, sz_w;
    step_work(&sz_arg, &sz_res, &sz_iw, &sz_w);
    const casadi_real** arg = malloc((sz_arg + 1) * sizeof(*arg));
    casadi_real** res = malloc((sz_res + 1) * sizeof(*res));
    casadi_int* iw = malloc((sz_iw + 1) * sizeof(*iw));
    casadi_real* w = malloc((sz_w + 1) * sizeof(*w));
    casadi_real out[%(n2)d];
    arg[0] = X0; arg[1] = U; arg[2] = XD; res[0] = out;
    if (calls == 0) {
        step(arg, res, iw, w, 0);
        for (int i = 0; i < %(n2)d; i++) printf("%%.17g\n", out[i]);
        return 0;
    }
    long batch = calls / %(batches)d > 0 ? calls / %(batches)d : 1;
    double t[%(batches)d];
    step(arg, res, iw, w, 0);
    for (int b = 0; b < %(batches)d; b++) {
        double t0 = now();
        for (long i = 0; i < batch; i++) {
            step(arg, res, iw, w, 0);
            __asm__ volatile("" ::: "memory");
        }
        t[b] = (now() - t0) / batch;
    }
    qsort(t, %(batches)d, sizeof(double), cmp);
    printf("%%.6e\n", t[%(batches)d / 2]);
    return 0;
}
"""


def step_function(m: int) -> ca.Function:
    """The generated step: (x0, u, x_d) -> u + du."""
    u, x0, phi = cc.rollout_casadi(m, TS)
    xd = ca.SX.sym("xd", 2)
    e = phi - xd
    jac = ca.jacobian(e, u)
    s = ca.mtimes(jac, jac.T)
    mu = ca.fmax(MU_RELATIVE * (s[0, 0] + s[1, 1]), MU_MIN)
    a00, a10, a11 = s[0, 0] + mu, s[1, 0], s[1, 1] + mu
    # 2x2 Cholesky of S + mu I and the two triangular solves.
    l00 = ca.sqrt(a00)
    l10 = a10 / l00
    l11 = ca.sqrt(a11 - l10 * l10)
    y0 = e[0] / l00
    y1 = (e[1] - l10 * y0) / l11
    lam1 = y1 / l11
    lam0 = (y0 - l10 * lam1) / l00
    du = -ca.mtimes(jac.T, ca.vertcat(lam0, lam1))
    f = ca.Function("step", [x0, u, xd], [u + du], ["x0", "u", "x_d"], ["u_next"])
    return f


def build_c(m: int, workdir: Path, native: bool) -> tuple[Path, int]:
    """Generates and compiles the step and its driver; returns (binary, SX instruction count)."""
    x0, x_d, _, u_prev = cc.problem(m, TS)
    f = step_function(m)
    d = workdir / f"m{m}_{'native' if native else 'portable'}"
    d.mkdir(parents=True, exist_ok=True)
    cwd = os.getcwd()
    os.chdir(d)
    try:
        f.generate("step.c", {"with_header": True})
    finally:
        os.chdir(cwd)

    def lit(a):
        return ", ".join(f"{v:.17g}" for v in np.asarray(a).reshape(-1))

    (d / "driver.c").write_text(
        DRIVER % {"x0": lit(x0), "u": lit(u_prev), "xd": lit(x_d), "n2": 2 * m, "batches": BATCHES}
    )
    cc_ = os.environ.get("CC", "gcc")
    flags = ["-O3"] + (["-march=native"] if native else [])
    subprocess.run([cc_, *flags, "-c", "step.c", "-o", "step.o"], cwd=d, check=True)
    subprocess.run([cc_, *flags, "driver.c", "step.o", "-o", "bench", "-lm"], cwd=d, check=True)
    return d / "bench", f.n_instructions()


def c_output(binary: Path) -> np.ndarray:
    out = subprocess.run([str(binary), "0"], check=True, capture_output=True, text=True).stdout
    return np.array([float(v) for v in out.split()])


def c_time(binary: Path, calls: int) -> float:
    out = subprocess.run([str(binary), str(calls)], check=True, capture_output=True, text=True).stdout
    return float(out)


def measure(pair: str, horizons: list[int], rounds: int, calls: int, solvers: bool) -> dict:
    """The rows of one pair (runs in the process that imported that build of pm_axis)."""
    from pm_axis import _core
    from pm_axis.trajectory import PRESSURE_LIMITS

    # Both sides on one CPU (the C binaries inherit the affinity): on a VM the two vCPUs can differ.
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    rows = []
    work = Path(tempfile.mkdtemp(prefix="pm_codegen_"))
    try:
        for m in horizons:
            x0, x_d, u_append, u_prev = cc.problem(m, TS)
            binary, n_instr = build_c(m, work, pair == "native")
            ours = {a: _core.Nmpc(horizon=m, armijo=a) for a in (False, True)}
            _, info = ours[False].step(x0, x_d, u_append, u_init=u_prev)
            v_ours = info.u_improved
            v_c = c_output(binary)
            lo, hi = PRESSURE_LIMITS  # the controller's default limits, where ours clamps
            inside = bool(np.all((u_prev > lo) & (u_prev < hi) & (v_c > lo) & (v_c < hi)))
            du_c = v_c - u_prev
            agree = float(np.linalg.norm((v_ours - u_prev) - du_c) / np.linalg.norm(du_c))
            t_c, t_off, t_on = [], [], []
            for _ in range(rounds):
                t_c.append(c_time(binary, calls))
                t_off.append(ours[False].benchmark_step(x0, x_d, u_append, u_init=u_prev, repeats=calls))
                t_on.append(ours[True].benchmark_step(x0, x_d, u_append, u_init=u_prev, repeats=calls))
            row = {
                "M": m,
                "sx_instructions": n_instr,
                "agreement": agree,
                "inside_limits": inside,
                "codegen_c_ns": 1e9 * statistics.median(t_c),
                "ours_armijo_off_ns": 1e9 * statistics.median(t_off),
                "ours_armijo_on_ns": 1e9 * statistics.median(t_on),
                "rounds_codegen_c_ns": [1e9 * t for t in t_c],
                "rounds_ours_armijo_off_ns": [1e9 * t for t in t_off],
            }
            row["ratio_off"] = row["ours_armijo_off_ns"] / row["codegen_c_ns"]
            row["ratio_on"] = row["ours_armijo_on_ns"] / row["codegen_c_ns"]
            # Paired: each round's ratio of adjacent timings (the VM's slow spells last longer than a
            # round, so a pair mostly shares one), then the median over the rounds.
            paired = [o / c for o, c in zip(t_off, t_c, strict=True)]
            row["ratio_off_paired"] = statistics.median(paired)
            row["ratio_on_paired"] = statistics.median(o / c for o, c in zip(t_on, t_c, strict=True))
            row["rounds_off_at_most_c"] = sum(r <= 1.0 for r in paired)
            if solvers:
                sqp, ipopt = cc.build_solvers(m, TS)
                w_prev = u_prev / 1e5
                pv = np.concatenate([x0, x_d, w_prev])
                kw = {"x0": w_prev, "p": pv, "lbg": 0, "ubg": 0}
                row["sqpmethod_1_iteration_ns"] = 1e9 * cc.timed(lambda s=sqp, k=kw: s(**k), 300)
                row["ipopt_converged_ns"] = 1e9 * cc.timed(lambda s=ipopt, k=kw: s(**k), 30)
                row["ipopt_iterations"] = ipopt.stats()["iter_count"]
            rows.append(row)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return {"pair": pair, "module": _core.__file__, "calls": calls, "rounds": rounds, "rows": rows}


def report(res: dict) -> bool:
    pair = res["pair"]
    cflags = "-O3" + (" -march=native" if pair == "native" else "")
    print(f"pair {pair}: generated C with gcc {cflags}; ours from {res['module']}")
    print(f"{res['calls']} calls per round in {BATCHES} batches, median of {res['rounds']} alternating rounds")
    print("/C: ratio of the medians; paired: median of each round's ratio; <=C: rounds with ours <= C")
    head = (
        f"{'M':>3} {'SX instr':>8} {'C ns':>9} {'ours off':>9} {'/C':>6} {'paired':>6} {'<=C':>5}"
        f" {'ours on':>9} {'/C':>6} {'paired':>6} {'|ddu|/|du|':>11}"
    )
    if "sqpmethod_1_iteration_ns" in res["rows"][0]:
        head += f" {'sqp 1 it us':>12} {'IPOPT us':>10}"
    print(head)
    ok = True
    for r in res["rows"]:
        line = (
            f"{r['M']:3d} {r['sx_instructions']:8d} {r['codegen_c_ns']:9.1f} {r['ours_armijo_off_ns']:9.1f} "
            f"{r['ratio_off']:6.2f} {r['ratio_off_paired']:6.2f} {r['rounds_off_at_most_c']:5d}"
            f" {r['ours_armijo_on_ns']:9.1f} {r['ratio_on']:6.2f} {r['ratio_on_paired']:6.2f} {r['agreement']:11.2e}"
        )
        if "sqpmethod_1_iteration_ns" in r:
            line += f" {r['sqpmethod_1_iteration_ns'] / 1e3:12.1f} {r['ipopt_converged_ns'] / 1e3:10.1f}"
        print(line)
        ok &= r["agreement"] <= 1e-9 and r["inside_limits"]
    print("same step (<= 1e-9 relative, no input at a limit):", "OK" if ok else "FAILED")
    return ok


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pair", choices=["portable", "native", "both"], default="portable")
    ap.add_argument("--native-path", help="directory holding pm_axis built with -C target-cpu=native")
    ap.add_argument("--horizons", type=int, nargs="+", default=[5, 15, 30, 60])
    ap.add_argument("--rounds", type=int, default=9)
    ap.add_argument("--calls", type=int, default=220_000)
    ap.add_argument("--solvers", action="store_true", help="also time CasADi sqpmethod and IPOPT per M")
    ap.add_argument("--json", help="write the results to this file")
    ap.add_argument("--child", choices=["portable", "native"], help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.child:
        print(json.dumps(measure(a.child, a.horizons, a.rounds, a.calls, a.solvers)))
        return 0
    results = []
    for pair in ["portable", "native"] if a.pair == "both" else [a.pair]:
        env = dict(os.environ)
        if pair == "native":
            if not a.native_path:
                sys.exit("--pair native needs --native-path DIR (pm_axis built with -C target-cpu=native)")
            env["PYTHONPATH"] = os.pathsep.join([a.native_path, env.get("PYTHONPATH", "")])
        cmd = [sys.executable, __file__, "--child", pair, "--rounds", str(a.rounds), "--calls", str(a.calls)]
        cmd += ["--horizons", *map(str, a.horizons)] + (["--solvers"] if a.solvers else [])
        out = subprocess.run(cmd, env=env, check=True, capture_output=True, text=True).stdout
        results.append(json.loads(out.strip().splitlines()[-1]))
    ok = all([report(r) for r in results])
    if a.json:
        Path(a.json).write_text(json.dumps(results, indent=2))
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
