"""``pm-axis reproduce``: the paper's experiment, every built-in scenario, as a table, the README's markdown
or JSON, with figures like the paper's Figs. 2, 4 and 5."""

from __future__ import annotations

import argparse
from typing import Any

from ..analysis import PAPER, failed_bounds, fmt_ex
from ..simulation import METRICS, divergence
from .common import (
    add_command,
    bounds_text,
    dump,
    markdown_table,
    metric_label,
    metric_value,
    out_dir,
    progress,
    save,
    text_table,
    timing_line,
)

__all__ = ["add_parser", "cmd_reproduce", "reproduce_markdown"]

PAPER_COLUMN = {
    "max_abs_ex_mm": f"~{PAPER['max_abs_ex_mm']:g} / ~{PAPER['max_abs_ex_mm_no_observer']:g}",
    "max_abs_ep_bar": f"~{PAPER['max_abs_ep_bar']:g}",
    "ss_abs_ex_mm": "negligible",
    "ss_abs_ep_bar": f"< {PAPER['ss_abs_ep_bar']:g}",
}


def add_parser(subparsers: argparse._SubParsersAction[Any]) -> None:
    """Register ``reproduce``."""
    r = add_command(
        subparsers,
        "reproduce",
        help="the paper's experiment: the built-in scenarios",
        description="Runs the built-in scenarios on the paper's trajectory and prints their metrics.",
    )
    g = r.add_mutually_exclusive_group()
    g.add_argument(
        "--json", action="store_true", help='machine-readable: {"scenarios": {name: metrics}, "timing": ...}'
    )
    g.add_argument("--markdown", action="store_true", help="the README's table (markdown, no timing)")
    r.add_argument(
        "--out", metavar="DIR", help="write figures like the paper's Figs. 2, 4 and 5 (PNG) to DIR (created)"
    )
    r.add_argument("--quiet", action="store_true", help="no progress messages")
    r.set_defaults(func=cmd_reproduce)


#: The metrics of the supervisor: 0 and no in every run without it, so left out of a table of such runs.
SUPERVISOR_METRICS = ("supervisor_level_max", "safe_state_entered")


def _supervised(r: Any) -> bool:
    return bool(r.scenario.to_dict()["supervisor"]["enabled"])


def _metric_rows(results: dict[str, Any]) -> list[tuple[str, ...]]:
    """The table's rows: every metric, the supervisor's only if a run has it (the built-ins run without)."""
    supervised = any(_supervised(r) for r in results.values())
    return [
        (
            metric_label(m),
            *(metric_value(r.metrics, m.name, m.fmt) for r in results.values()),
            PAPER_COLUMN.get(m.name, ""),
        )
        for m in METRICS
        if supervised or m.name not in SUPERVISOR_METRICS
    ]


def reproduce_markdown(results: dict[str, Any]) -> str:
    """The README's table of `pm-axis reproduce` (deterministic: no timing)."""
    header = ("metric (after 0.5 s)", *results, "paper (rig / no observer)")
    lines = [markdown_table(_metric_rows(results), header), ""]
    for name in ("rig", "rig_no_observer"):
        if name in results:
            fails = failed_bounds(results[name].metrics)
            verdict = "meets every rig bound" if not fails else "fails " + ", ".join(fails)
            lines.append(f"- `{name}` {verdict}.")
    on, off = results.get("rig"), results.get("rig_no_observer")
    if on and off and not (divergence(on.metrics) or divergence(off.metrics)):
        a, b = on.metrics["max_abs_ex_mm"], off.metrics["max_abs_ex_mm"]
        lines.append(
            f"- Without the observer the maximum position error is {b / a:.1f}x larger ({b:.2f} vs {a:.2f} mm)."
        )
    hard, hard_off = results.get("rig_hard"), results.get("rig_hard_no_observer")
    if hard and hard_off:
        lines.append(
            f"- On `rig_hard` (every plant and sensor effect on, docs/effects.md) the paper's controller gets "
            f"{fmt_ex(hard.metrics)} against the paper's ~{PAPER['max_abs_ex_mm']:g} mm on its rig, and "
            f"{fmt_ex(hard_off.metrics)} without the observer against the paper's "
            f"~{PAPER['max_abs_ex_mm_no_observer']:g} mm."
        )
    lines.append(f"- The rig bounds: {bounds_text()}.")
    if not any(_supervised(r) for r in results.values()):
        lines.append("- The runs are without the supervisor (`[supervisor]`; its fault matrix: `pm-axis faults`).")
    return "\n".join(lines)


def cmd_reproduce(args: argparse.Namespace) -> int:
    """Every built-in scenario: table, markdown or JSON, optional figures like the paper's."""
    from ..analysis import reproduce

    out = out_dir(args.out) if args.out else None
    results = reproduce(progress=None if args.quiet else progress)
    if args.json:
        dump(
            {
                "scenarios": {n: r.metrics for n, r in results.items()},
                "timing": {n: r.timing for n, r in results.items()},
            },
        )
    elif args.markdown:
        print(reproduce_markdown(results))
    else:
        print("pm-axis reproduce: the paper's experiment (Fig. 4 trajectory) in simulation\n")
        print(text_table(_metric_rows(results), ("metric", *results, "paper: rig / no observer")))
        print()
        for n, r in results.items():
            print(timing_line(n, r))
    if out is not None:
        from .. import plots
        from ..figures_lukes import plot_feedback_law

        files = [
            save("--out", out / f"fig4_{n}.png", lambda r=r, n=n: plots.fig4(r, out / f"fig4_{n}.png"))
            for n, r in results.items()
        ]
        f5 = out / "fig5_observer.png"
        files.append(save("--out", f5, lambda: plots.fig5(results["rig"], results["rig_no_observer"], f5)))
        f2 = out / "fig2_lukes_law.png"
        save("--out", f2, lambda: (plot_feedback_law(path=f2), f2)[1])
        files.append(f2)
        progress("figures: " + ", ".join(str(f) for f in files))
    return 0
