"""``pm-axis findings``: the paper's findings measured on the rig scenario (observer, horizon, Lukes degree,
Euler/Heun and beyond), as tables, the README's markdown or JSON, with one figure per finding."""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from typing import Any

from ..simulation import divergence
from .common import add_command, bounds_text, dump, markdown_table, need_scipy, out_dir, progress, save, text_table

__all__ = ["add_parser", "cmd_findings", "findings_markdown"]

_RUN_HEADER = ("case", "max |e_x| [mm]", "max |e_p| [bar]", "steady |e_x| [mm]", "rig bounds")


def add_parser(subparsers: argparse._SubParsersAction[Any]) -> None:
    """Register ``findings``."""
    f = add_command(
        subparsers,
        "findings",
        help="the paper's findings measured: observer, horizon, Lukes degree, Euler/Heun",
        description="Measures the paper's findings on the rig scenario. Runs that diverge are reported in "
        "the table, and the exit code stays 0.",
    )
    g = f.add_mutually_exclusive_group()
    g.add_argument("--json", action="store_true", help="machine-readable output")
    g.add_argument("--markdown", action="store_true", help="the findings tables of docs/findings.md (markdown)")
    f.add_argument("--out", metavar="DIR", help="write one figure per finding (PNG) to DIR (created)")
    f.add_argument("--quiet", action="store_true", help="no progress messages")
    f.set_defaults(func=cmd_findings)


def _run_row(r: dict[str, Any]) -> tuple[str, ...]:
    d = divergence(r)
    if d:
        return (r["case"], d, "-", "-", "-")
    fails = r["failed_bounds"]
    bounds = "all met" if not fails else "fails " + ", ".join(fails)
    return (
        r["case"],
        f"{r['max_abs_ex_mm']:.3f}",
        f"{r['max_abs_ep_bar']:.4f}",
        f"{r['ss_abs_ex_mm']:.4f}",
        bounds,
    )


def findings_markdown(fs: Sequence[Any]) -> str:
    """The README's findings: one summary table, then every run of every study."""
    summary = [(f.title, f.paper, f.verdict) for f in fs]
    lines = [markdown_table(summary, ("finding", "paper", "measured on `rig`"), align="---"), ""]
    lines.append(f"Every run (the rig bounds: {bounds_text()}):")
    lines.append("")
    rows = [(f.title, *_run_row(r)) for f in fs for r in f.rows()]
    lines.append(markdown_table(rows, ("finding", *_RUN_HEADER)))
    return "\n".join(lines)


def cmd_findings(args: argparse.Namespace) -> int:
    """The paper's findings measured on the rig scenario; diverged runs are reported, not an error."""
    from ..analysis import findings
    from ..learning_study import learning_finding

    # The learning study fits a hysteresis on virtual-rig data (pm_axis.identify): say so before any run.
    need_scipy("findings (its learning study fits a hysteresis)")
    out = out_dir(args.out) if args.out else None
    say = None if args.quiet else progress
    fs = [*findings(progress=say), learning_finding(progress=say)]
    if args.json:
        dump(
            {"findings": [{"title": f.title, "paper": f.paper, "verdict": f.verdict, "runs": f.rows()} for f in fs]},
        )
    elif args.markdown:
        print(findings_markdown(fs))
    else:
        for f in fs:
            print(f"== {f.title}\n   paper:    {f.paper}\n   measured: {f.verdict}")
            print(text_table([_run_row(r) for r in f.rows()], _RUN_HEADER))
            print()
    if out is not None:
        from .. import plots

        files = [
            save(
                "--out",
                out / f"finding_{f.slug}.png",
                lambda f=f: plots.finding_figure(f, out / f"finding_{f.slug}.png"),
            )
            for f in fs
        ]
        progress("figures: " + ", ".join(str(f) for f in files))
    return 0
