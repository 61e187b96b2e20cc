"""``pm-axis faults``: the fault matrix, every fault kind on the rig scenario with and without the
supervisor; exit code 1 if a case breaks the matrix's rules."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from .common import add_command, dump, progress, text_table

__all__ = ["add_parser", "cmd_faults"]


def add_parser(subparsers: argparse._SubParsersAction[Any]) -> None:
    """Register ``faults``."""
    fm = add_command(
        subparsers,
        "faults",
        help="the fault matrix: every fault kind on rig, with and without the supervisor",
        description="Runs every fault kind on the rig scenario, starting in the middle of a move, with the "
        "supervisor on and off, and checks the outcome of each. Exit code 1 if a case breaks a rule.",
    )
    g = fm.add_mutually_exclusive_group()
    g.add_argument("--json", action="store_true", help="machine-readable output")
    g.add_argument("--markdown", action="store_true", help="the table of docs/faults.md (markdown)")
    fm.add_argument("--quiet", action="store_true", help="no progress messages")
    fm.set_defaults(func=cmd_faults)


def cmd_faults(args: argparse.Namespace) -> int:
    """The fault matrix; exit 1 if a case breaks the matrix's rules."""
    from ..faults import matrix_markdown, rest_cells, run_matrix

    rows = run_matrix(progress=None if args.quiet else progress)
    if args.json:
        dump(
            {
                "cases": [
                    {
                        "name": r.case.name,
                        "fault": r.case.fault,
                        "level": r.level,
                        "max_abs_ex_mm": r.max_ex_mm,
                        "outcome": r.outcome_text(),
                        "safe_reason": r.safe_reason,
                        "nmpc_failures": r.nmpc_failures,
                        "to_rest_s": None if r.rest is None else r.rest.after_s,
                        "peak_speed_after_fault": None if r.rest is None else r.rest.peak_speed,
                        "end_stop_distance_at_rest_mm": None if r.rest is None else r.rest.end_stop_mm,
                        "without_supervisor_max_abs_ex_mm": r.off_max_ex_mm,
                        "without_supervisor_end_stop_hit": r.off_end_stop,
                        "violations": r.violations(),
                    }
                    for r in rows
                ]
            }
        )
    elif args.markdown:
        print(matrix_markdown(rows), end="")
    else:
        print(
            text_table(
                [
                    (
                        r.case.name,
                        str(r.level),
                        f"{r.max_ex_mm:.2f}",
                        r.outcome_text(),
                        *rest_cells(r),
                        f"{r.off_max_ex_mm:.2f}",
                    )
                    for r in rows
                ],
                (
                    "fault",
                    "level",
                    "max |e_x| mm",
                    "outcome",
                    "to rest ms",
                    "peak speed m/s",
                    "end stop at rest mm",
                    "without: max |e_x| mm",
                ),
            )
        )
    bad = [f"{r.case.name}: {', '.join(r.violations())}" for r in rows if r.violations()]
    for b in bad:
        print(f"pm-axis: warning: {b}", file=sys.stderr)
    return 1 if bad else 0
