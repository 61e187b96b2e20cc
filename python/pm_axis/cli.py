"""The ``pm-axis`` command line."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence

import numpy as np

from .errors import PmAxisError
from .plant import Plant
from .scenario import BUILTIN_NAMES, Scenario


def _scenario(arg: str) -> Scenario:
    return Scenario.builtin(arg) if arg in BUILTIN_NAMES else Scenario.from_toml(arg)


def _table(rows: list[tuple[str, ...]], header: tuple[str, ...]) -> str:
    w = [max(len(r[i]) for r in [header, *rows]) for i in range(len(header))]
    line = "  ".join("-" * n for n in w)

    def fmt(r: tuple[str, ...]) -> str:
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
        json.dump(
            {
                "t": tt[::every].tolist(),
                "x": states[::every, 0].tolist(),
                "p_l": states[::every, 2].tolist(),
                "p_r": states[::every, 3].tolist(),
                "end_stop_hit": plant.end_stop_hit,
            },
            sys.stdout,
        )
        print()
    else:
        print(f"open-loop demo on '{plant.scenario.name}': spools +-{args.opening}, reversing every 1 s")
        print(_table(rows, ("t [s]", "x_S [mm]", "v_S [m/s]", "p_l [bar]", "p_r [bar]")))
        print(f"end stop hit: {plant.end_stop_hit}")
    return 0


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
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except PmAxisError as e:
        print(f"pm-axis: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
