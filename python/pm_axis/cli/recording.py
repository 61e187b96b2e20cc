"""``pm-axis metrics`` (the metrics table of an MCAP recording, recomputed from its samples, beside the
run's own) and ``pm-axis plot`` (the Fig. 4-like figure of any recording, simulated or real)."""

from __future__ import annotations

import argparse
from typing import Any

from ..simulation import METRICS
from .common import add_command, dump, metric_label, metric_value, plot_file, progress, save, text_table

__all__ = ["add_parser", "cmd_metrics", "cmd_plot"]


def add_parser(subparsers: argparse._SubParsersAction[Any]) -> None:
    """Register ``metrics`` and ``plot``."""
    m = add_command(
        subparsers,
        "metrics",
        help="the metrics of a recording (MCAP)",
        description="Reads an MCAP recording of pm-axis (simulate --record, run --record) and prints its "
        "metrics recomputed from the recorded samples, and the run's own metrics where the file holds them "
        "(a cleanly ended run). A truncated file is read up to its last complete chunk, with a warning.",
    )
    m.add_argument("recording", help="an MCAP file written by pm-axis")
    m.add_argument("--json", action="store_true", help="machine-readable output")
    m.set_defaults(func=cmd_metrics)
    p = add_command(
        subparsers,
        "plot",
        help="the Fig. 4-like figure of a recording (MCAP)",
        description="Writes the Fig. 4-like figure (references, tracking errors) of an MCAP recording: the "
        "truth state of a simulation, the measurement of a real run.",
    )
    p.add_argument("recording", help="an MCAP file written by pm-axis")
    p.add_argument("--out", required=True, metavar="FILE", help="the figure; the format from the extension")
    p.set_defaults(func=cmd_plot)


def _read(path: str) -> Any:
    from ..recording import read

    rec = read(path)
    if rec.truncated:
        progress(f"pm-axis: warning: {path}: truncated (read up to its last complete chunk)")
    return rec


def cmd_metrics(args: argparse.Namespace) -> int:
    """The metrics of a recording: recomputed, and stored where the run ended cleanly."""
    rec = _read(args.recording)
    again, stored = rec.metrics(), rec.stored_metrics
    name = rec.scenario.name
    if args.json:
        dump(
            {
                "recording": args.recording,
                "scenario": name,
                "truncated": rec.truncated,
                "metrics": again,
                "run_metrics": stored,
                "runner": rec.runner,
            }
        )
        return 0
    rows = [
        (metric_label(m), metric_value(again, m.name, m.fmt), metric_value(stored, m.name, m.fmt) if stored else "-")
        for m in METRICS
    ]
    print(text_table(rows, (name, "from the samples", "the run's")))
    if rec.runner is not None:
        c = rec.runner
        print(
            f"runner: {c['cycles']} cycles, {c['overruns']} overruns, {c['missed_deadlines']} missed deadlines, "
            f"{c['recording_dropped']} samples dropped by the recording"
        )
    return 0


def cmd_plot(args: argparse.Namespace) -> int:
    """The Fig. 4-like figure of a recording."""
    from .. import plots

    out = plot_file(args.out, "--out")
    r = _read(args.recording).to_result()
    progress(f"figure: {save('--out', out, lambda: plots.fig4(r, out))}")
    return 0
