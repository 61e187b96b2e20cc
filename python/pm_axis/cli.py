"""The ``pm-axis`` command line."""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .analysis import PAPER
from .errors import PmAxisError
from .plant import Plant
from .scenario import BUILTIN_NAMES, Scenario, as_scenario


def _scenario(arg: str) -> Scenario:
    return as_scenario(arg)


def _dump(obj: Any) -> None:
    """JSON to stdout; non-finite numbers (a diverged run) become null, so the output stays valid JSON."""

    def clean(o: Any) -> Any:
        if isinstance(o, float) and not math.isfinite(o):
            return None
        if isinstance(o, dict):
            return {k: clean(v) for k, v in o.items()}
        if isinstance(o, list | tuple):
            return [clean(v) for v in o]
        return o

    json.dump(clean(obj), sys.stdout, indent=2, allow_nan=False)
    print()


def _table(rows: Sequence[Sequence[str]], header: Sequence[str]) -> str:
    w = [max(len(r[i]) for r in [header, *rows]) for i in range(len(header))]
    line = "  ".join("-" * n for n in w)

    def fmt(r: Sequence[str]) -> str:
        return "  ".join(c.rjust(n) if i else c.ljust(n) for i, (c, n) in enumerate(zip(r, w, strict=True)))

    return "\n".join([fmt(header), line, *map(fmt, rows)])


def cmd_demo(args: argparse.Namespace) -> int:
    """Open-loop plant demo: fill the left muscle, vent the right one, then reverse."""
    plant = Plant(_scenario(args.scenario))
    dt = 1e-3
    n = int(round(args.duration / dt))
    t = np.arange(n) * dt
    s = np.where((t % 2.0) < 1.0, args.opening, -args.opening)
    states = plant.simulate(np.column_stack([s, -s]), dt)
    tt = np.arange(n + 1) * dt
    every = max(1, int(round(0.25 / dt)))
    rows = [
        (
            f"{tt[i]:.2f}",
            f"{states[i, 0] * 1e3:.1f}",
            f"{states[i, 1]:.3f}",
            f"{states[i, 2] / 1e5:.3f}",
            f"{states[i, 3] / 1e5:.3f}",
        )
        for i in range(0, n + 1, every)
    ]
    if args.json:
        _dump(
            {
                "t": tt[::every].tolist(),
                "x": states[::every, 0].tolist(),
                "p_l": states[::every, 2].tolist(),
                "p_r": states[::every, 3].tolist(),
                "end_stop_hit": plant.end_stop_hit,
            },
        )
    else:
        print(f"open-loop demo on '{plant.scenario.name}': spools +-{args.opening}, reversing every 1 s")
        print(_table(rows, ("t [s]", "x_S [mm]", "v_S [m/s]", "p_l [bar]", "p_r [bar]")))
        print(f"end stop hit: {plant.end_stop_hit}")
    return 0


METRIC_ROWS = (
    ("max_abs_ex_mm", "max |e_x| [mm]", "{:.3f}"),
    ("rms_ex_mm", "rms e_x [mm]", "{:.3f}"),
    ("max_abs_ep_bar", "max |e_p| [bar]", "{:.4f}"),
    ("ss_abs_ex_mm", "steady |e_x| [mm]", "{:.4f}"),
    ("ss_abs_ep_bar", "steady |e_p| [bar]", "{:.5f}"),
    ("end_stop_hit", "end stop hit", "{}"),
)


PAPER_COLUMN = {
    "max_abs_ex_mm": f"~{PAPER['max_abs_ex_mm']:g} / ~{PAPER['max_abs_ex_mm_no_observer']:g}",
    "max_abs_ep_bar": f"~{PAPER['max_abs_ep_bar']:g}",
    "ss_abs_ex_mm": "negligible",
    "ss_abs_ep_bar": f"< {PAPER['ss_abs_ep_bar']:g}",
}


def _metrics_table(results: dict[str, Any]) -> str:
    names = list(results)
    rows = [
        (label, *(fmt.format(results[n].metrics[key]) for n in names), PAPER_COLUMN.get(key, ""))
        for key, label, fmt in METRIC_ROWS
    ]
    return _table(rows, ("metric", *names, "paper: rig / no observer"))


def _timing_line(name: str, r: Any) -> str:
    t = r.timing
    return (
        f"{name}: {r.scenario.duration:g} s simulated in {t['wall_s'] * 1e3:.0f} ms "
        f"({t['real_time_factor']:.0f}x real time); controller step median {t['step_p50_us']:.2f} us, "
        f"p99 {t['step_p99_us']:.2f} us, NMPC samples median {t['nmpc_step_p50_us']:.2f} us"
    )


def cmd_reproduce(args: argparse.Namespace) -> int:
    """The three built-in scenarios: table or JSON, optional figures like the paper's Figs. 4 and 5."""
    from .analysis import reproduce

    results = reproduce(progress=None if args.quiet else _progress)
    if args.json:
        _dump(
            {
                "scenarios": {n: r.metrics for n, r in results.items()},
                "timing": {n: r.timing for n, r in results.items()},
            },
        )
    else:
        print("pm-axis reproduce: the paper's experiment (Fig. 4 trajectory, 29.4 s) in simulation\n")
        print(_metrics_table(results))
        print()
        for n, r in results.items():
            print(_timing_line(n, r))
    if args.out:
        from . import plots

        out = Path(args.out)
        files = [plots.fig4(r, out / f"fig4_{n}.png") for n, r in results.items()]
        files.append(plots.fig5(results["rig"], results["rig_no_observer"], out / "fig5_observer.png"))
        from .figures_lukes import plot_feedback_law

        out.mkdir(parents=True, exist_ok=True)
        plot_feedback_law(path=out / "fig2_lukes_law.png")
        files.append(out / "fig2_lukes_law.png")
        _progress("figures: " + ", ".join(str(f) for f in files))
    return 0


def cmd_findings(args: argparse.Namespace) -> int:
    """The paper's findings measured on the rig scenario."""
    from .analysis import findings

    fs = findings(progress=None if args.quiet else _progress)
    if args.json:
        _dump(
            {"findings": [{"title": f.title, "paper": f.paper, "verdict": f.verdict, "runs": f.rows()} for f in fs]},
        )
    else:
        for f in fs:
            print(f"== {f.title}\n   paper:    {f.paper}\n   measured: {f.verdict}")
            rows = [
                (
                    r["case"],
                    f"{r['max_abs_ex_mm']:.3f}",
                    f"{r['max_abs_ep_bar']:.4f}",
                    f"{r['ss_abs_ex_mm']:.4f}",
                    "yes" if r["diverged"] else "no",
                    "yes" if r["end_stop_hit"] else "no",
                    "yes" if r["meets_rig_bounds"] else "no",
                )
                for r in f.rows()
            ]
            header = ("case", "max|e_x| mm", "max|e_p| bar", "ss|e_x| mm", "diverged", "end stop", "meets bounds")
            print(_table(rows, header))
            print()
    if args.out:
        from . import plots

        out = Path(args.out)
        files = [plots.finding_figure(f, out / f"finding_{f.slug}.png") for f in fs]
        _progress("figures: " + ", ".join(str(f) for f in files))
    return 0


def cmd_simulate(args: argparse.Namespace) -> int:
    """One scenario: metrics table or JSON, optional Fig. 4-like plot."""
    from .simulation import simulate

    sc = _scenario(args.scenario)
    if not args.quiet:
        _progress(f"simulating {sc.name} ({sc.duration:g} s) ...")
    r = simulate(sc)
    if args.json:
        _dump({"scenario": sc.name, "metrics": r.metrics, "timing": r.timing})
    else:
        rows = [(label, fmt.format(r.metrics[k])) for k, label, fmt in METRIC_ROWS]
        print(_table(rows, (sc.name, "value")))
        print(_timing_line(sc.name, r))
    if args.plot:
        from . import plots

        _progress(f"figure: {plots.fig4(r, args.plot)}")
    return 0


def _progress(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="pm-axis",
        description="NMPC of a pneumatic-muscle linear axis (Aschemann & Schindele), Rust core.",
    )
    sub = p.add_subparsers(dest="command", required=True)
    d = sub.add_parser("demo", help="open-loop plant demo (valves driven, no controller)")
    d.add_argument("scenario", nargs="?", default="nominal", help="built-in name or TOML path")
    d.add_argument("--duration", type=float, default=4.0)
    d.add_argument("--opening", type=float, default=0.05, help="spool opening in [0, 1]")
    d.add_argument("--json", action="store_true", help="machine-readable output")
    d.set_defaults(func=cmd_demo)

    r = sub.add_parser("reproduce", help="the paper's experiment: the three built-in scenarios")
    r.add_argument("--json", action="store_true", help='machine-readable: {"scenarios": {name: metrics}}')
    r.add_argument("--out", metavar="DIR", help="write figures like the paper's Figs. 2, 4 and 5 (PNG) to DIR")
    r.add_argument("--quiet", action="store_true", help="no progress messages")
    r.set_defaults(func=cmd_reproduce)

    f = sub.add_parser("findings", help="the paper's findings measured: observer, horizon, Lukes degree, Heun")
    f.add_argument("--json", action="store_true", help="machine-readable output")
    f.add_argument("--out", metavar="DIR", help="write one figure per finding (PNG) to DIR")
    f.add_argument("--quiet", action="store_true", help="no progress messages")
    f.set_defaults(func=cmd_findings)

    s = sub.add_parser("simulate", help="one scenario (built-in name or TOML file)")
    s.add_argument("scenario", help=f"one of {', '.join(BUILTIN_NAMES)} or a TOML path")
    s.add_argument("--json", action="store_true", help="machine-readable output")
    s.add_argument("--plot", metavar="FILE", help="write a Fig. 4-like PNG")
    s.add_argument("--quiet", action="store_true", help="no progress messages")
    s.set_defaults(func=cmd_simulate)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except PmAxisError as e:
        print(f"pm-axis: error: {e}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # output piped into `head` and the like
        sys.stderr.close()
        return 0


if __name__ == "__main__":
    raise SystemExit(main())
