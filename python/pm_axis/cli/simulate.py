"""``pm-axis simulate`` (one scenario's closed loop: its metrics, a Fig. 4-like plot, exit code 3 if it
diverged) and ``pm-axis demo`` (the scenario's plant driven open loop, no controller)."""

from __future__ import annotations

import argparse
import sys
import threading
from pathlib import Path
from typing import Any

import numpy as np

from .. import __version__
from ..scenario import Scenario
from ..simulation import DIVERGED_MM, METRICS, divergence
from .common import (
    SCENARIO_HELP,
    CliError,
    add_command,
    bounded_float,
    dump,
    load_scenario,
    metric_label,
    metric_value,
    plot_file,
    progress,
    save,
    text_table,
    timing_line,
    writable_file,
)

__all__ = ["DEMO_DT", "DEMO_DURATION", "add_parser", "cmd_demo", "cmd_simulate"]

#: `demo --duration` bounds, s: at least one 1 ms sample, at most what the demo records in memory.
DEMO_DURATION = (1e-3, 600.0)
DEMO_DT = 1e-3
#: How often a long `simulate` on a terminal shows its progress, s.
LIVE_EVERY = 0.5


def add_parser(subparsers: argparse._SubParsersAction[Any]) -> None:
    """Register ``simulate`` and ``demo``."""
    s = add_command(
        subparsers,
        "simulate",
        help="one scenario (built-in name or TOML file)",
        description="Runs one scenario's closed loop. Exit code 3 (with a warning) if the run diverged or "
        "hit an end stop.",
    )
    s.add_argument("scenario", help=SCENARIO_HELP)
    s.add_argument("--json", action="store_true", help="machine-readable output")
    s.add_argument(
        "--plot", metavar="FILE", help="write a Fig. 4-like figure; the format from the extension (png, pdf, svg, ...)"
    )
    s.add_argument("--quiet", action="store_true", help="no progress messages")
    s.add_argument(
        "--record",
        metavar="FILE",
        help="write every sample of record_interval to an MCAP recording as the run goes (docs/recording.md)",
    )
    s.add_argument("--force", action="store_true", help="with --record: replace an existing file")
    s.add_argument(
        "--save-model",
        metavar="FILE",
        help="with [controller.learning] on: write the learned [controller.model] as a scenario file that "
        "runs the same scenario from it (pm-axis simulate FILE; docs/learning.md)",
    )
    s.set_defaults(func=cmd_simulate)

    lo, hi = DEMO_DURATION
    d = add_command(
        subparsers,
        "demo",
        help="open-loop plant demo (valves driven, no controller)",
        description="Drives both valves open loop (+-OPENING, reversing every 1 s) and prints the plant state "
        "every 0.25 s.",
    )
    d.add_argument("scenario", nargs="?", default="nominal", help=f"{SCENARIO_HELP} (default: nominal)")
    d.add_argument(
        "--duration",
        type=bounded_float(lo, hi, "s"),
        default=4.0,
        metavar="S",
        help=f"simulated time in s, {lo:g} to {hi:g} (default: 4)",
    )
    d.add_argument(
        "--opening",
        type=bounded_float(0.0, 1.0),
        default=0.05,
        help="spool opening, a fraction of full opening in [0, 1] (default: 0.05)",
    )
    d.add_argument("--json", action="store_true", help="machine-readable output")
    d.set_defaults(func=cmd_demo)


def _t_p_ms(sc: Scenario) -> float:
    c = sc.to_dict()["controller"]
    return float(c["horizon"] * c["sample_time"] * 1e3)


def cmd_simulate(args: argparse.Namespace) -> int:
    """One scenario: metrics table or JSON, optional Fig. 4-like plot; exit 3 if the run diverged."""
    from ..simulation import simulate

    sc = load_scenario(args.scenario)
    plot = plot_file(args.plot) if args.plot else None
    model_file = writable_file(args.save_model, "--save-model") if args.save_model else None
    if model_file is not None and not sc.resolved()["controller"]["learning"]["enabled"]:
        raise CliError(f"--save-model: {sc.name} does not learn: set [controller.learning] enabled = true")
    if not args.quiet:
        progress(f"simulating {sc.name} ({sc.duration:g} s, T_P = {_t_p_ms(sc):g} ms) ...")
    live = sys.stderr.isatty() and not args.quiet and not args.json  # the rule of `run`'s live status
    # With a recording and no figure, the samples are only written (memory bounded whatever the duration).
    rec = {"record": args.record, "force": args.force, "arrays": plot is not None} if args.record else {}
    r = _simulate_live(sc, rec) if live else simulate(sc, **rec)
    d = divergence(r.metrics)
    if args.json:
        out = {"scenario": sc.name, "metrics": r.metrics, "diverged": d is not None, "timing": r.timing}
        if r.learned is not None:
            out["learned"] = r.learned
        dump(out)
    else:
        rows = [(metric_label(m), metric_value(r.metrics, m.name, m.fmt)) for m in METRICS]
        print(text_table(rows, (sc.name, "value")))
        print(timing_line(sc.name, r))
        if r.learned is not None:
            print(learned_table(r.learned))
    if model_file is not None:
        written = save("--save-model", model_file, lambda: save_model(r, args.scenario, model_file))
        progress(f"learned model: {written}")
    if args.record:
        progress(f"recording: {args.record}")
    if plot is not None:
        from .. import plots

        progress(f"figure: {save('--plot', plot, lambda: plots.fig4(r, plot))}")
    if d:
        why = (
            "the carriage hit an end stop"
            if r.metrics["end_stop_hit"]
            else f"its position error is non-finite or above {DIVERGED_MM:g} mm"
        )
        progress(f"pm-axis: warning: {sc.name}: the run diverged: {why} (exit code 3)")
        return 3
    return 0


def learned_table(learned: dict[str, Any]) -> str:
    """Every learned value (in the core's order, docs/learning.md) and what the estimator did, as a table."""
    c = learned["counts"]
    rows = [(name, f"{v:.6g}") for name, v in learned["values"].items()]
    counts = f"{c['updates']} / {c['unexcited']} / {c['held']} / {c['rejected']}"
    rows.append(("updates / unexcited / held / rejected", counts))
    return text_table(rows, ("learned", "value"))


def save_model(r: Any, scenario_arg: str, path: Path) -> Path:
    """Writes the learned ``[controller.model]`` into the run's whole scenario (every key, no ``base``): one
    self-contained file that runs the next run wherever it is copied; returns ``path``."""
    from .. import _core

    r.learned_model()  # InvalidInput when the run did not learn
    tree = _core.with_learned_model(r.scenario.to_dict(), r.learned["model"])
    head = (
        f"# The model pm-axis {__version__} learned in a run of {scenario_arg!r} (max |e_x| "
        f"{r.metrics['max_abs_ex_mm']:.4g} mm): `pm-axis simulate {path.name}` runs it again from here.\n"
        "# The whole scenario, self-contained (no base file).\n"
    )
    path.write_text(head + _core.scenario_toml(tree), encoding="utf-8")
    return path


def _simulate_live(sc: Scenario, rec: dict[str, Any]) -> Any:
    """`simulate` in a worker thread while this one shows its progress on stderr every `LIVE_EVERY` s (and
    at the end); Ctrl-C cancels the run and is raised."""
    from ..simulation import CancelToken, simulate

    token = CancelToken()
    box: dict[str, Any] = {}

    def job() -> None:
        try:
            box["result"] = simulate(sc, token, **rec)
        except BaseException as e:  # raised again in this thread
            box["error"] = e

    def show() -> None:
        p = token.progress
        if p is not None:
            print(f"\r{sc.name}: {p * 100:5.1f} % of {sc.duration:g} s simulated", end="", file=sys.stderr, flush=True)

    worker = threading.Thread(target=job, name="pm-axis simulate", daemon=True)
    worker.start()
    try:
        while worker.is_alive():
            worker.join(LIVE_EVERY)
            show()
    except KeyboardInterrupt:
        token.cancel()
        worker.join()
        raise
    finally:
        print(file=sys.stderr, flush=True)
    if "error" in box:
        raise box["error"]
    return box["result"]


def cmd_demo(args: argparse.Namespace) -> int:
    """Open-loop plant demo: fill the left muscle, vent the right one, then reverse."""
    from ..plant import Plant

    plant = Plant(load_scenario(args.scenario))
    n = max(1, int(round(args.duration / DEMO_DT)))
    t = np.arange(n) * DEMO_DT
    s = np.where((t % 2.0) < 1.0, args.opening, -args.opening)
    states = plant.simulate(np.column_stack([s, -s]), DEMO_DT)
    tt = np.arange(n + 1) * DEMO_DT
    every = max(1, int(round(0.25 / DEMO_DT)))
    idx = list(range(0, n + 1, every))
    if idx[-1] != n:
        idx.append(n)
    if args.json:
        dump(
            {
                "t": tt[idx].tolist(),
                "x": states[idx, 0].tolist(),
                "p_l": states[idx, 2].tolist(),
                "p_r": states[idx, 3].tolist(),
                "end_stop_hit": plant.end_stop_hit,
            },
        )
    else:
        rows = [
            (
                f"{tt[i]:.3f}",
                f"{states[i, 0] * 1e3:.1f}",
                f"{states[i, 1]:.3f}",
                f"{states[i, 2] / 1e5:.3f}",
                f"{states[i, 3] / 1e5:.3f}",
            )
            for i in idx
        ]
        print(f"open-loop demo on '{plant.scenario.name}': spools +-{args.opening:g}, reversing every 1 s")
        print(text_table(rows, ("t [s]", "x_S [mm]", "v_S [m/s]", "p_l [bar]", "p_r [bar]")))
        print(f"end stop hit: {'yes' if plant.end_stop_hit else 'no'}")
    return 0
