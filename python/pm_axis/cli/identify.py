"""``pm-axis identify``: write the test programs, fit recorded experiments, or rehearse on a virtual rig.

- ``identify experiments --out DIR``: one CSV file per test program (the `RigData` column format);
- ``identify fit DIR --out model.toml [--report report.png]``: fit every ``*.csv`` in DIR (recorded
  experiments with their ``# purpose:`` line) and write the model keys;
- ``identify demo``: identify a scenario's plant (default ``rig``) from its virtual rig and print true
  against fitted values.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from ..errors import InvalidInput

__all__ = ["add_parser", "cmd_identify"]


def add_parser(subparsers: argparse._SubParsersAction[Any]) -> argparse.ArgumentParser:
    """Register ``identify`` and its three commands on ``subparsers``."""
    p = subparsers.add_parser("identify", help="identify a rig: test programs, fits, demo", description=__doc__)
    sub = p.add_subparsers(dest="identify_command", required=True)
    e = sub.add_parser("experiments", help="write the test programs as CSV files")
    e.add_argument("--out", required=True, type=Path, help="directory to write the programs to")
    f = sub.add_parser("fit", help="fit recorded experiments (CSV files) to a model")
    f.add_argument("dir", type=Path, help="directory of recorded experiments (*.csv)")
    f.add_argument("--out", required=True, type=Path, help="model TOML file to write")
    f.add_argument("--report", type=Path, help="figure of data against the fitted model (needs matplotlib)")
    f.add_argument("--section", default=None, help="write the keys under this TOML table, e.g. plant")
    f.add_argument(
        "--reference-volume",
        nargs=2,
        type=float,
        metavar=("CONTRACTION", "VOLUME"),
        help="the muscle's volume (m^3) at one contraction (m), at atmospheric pressure; default the datasheet's",
    )
    d = sub.add_parser("demo", help="identify a scenario's plant from its virtual rig; print true vs fitted")
    d.add_argument("--scenario", default="rig", help="built-in name or TOML path (default rig)")
    d.add_argument("--seed", type=int, default=0)
    d.add_argument("--out", type=Path, help="also write the fitted model TOML here")
    d.add_argument(
        "--markdown", action="store_true", help="markdown tables, with the closed loop of the identified model"
    )
    d.add_argument("--quiet", action="store_true", help="no progress messages")
    p.set_defaults(func=cmd_identify)
    return p


def cmd_identify(args: argparse.Namespace) -> int:
    """Run the parsed ``identify`` command; returns the exit code."""
    from ..identify import (
        DATASHEET_VOLUME,
        RigData,
        comparison,
        experiments,
        format_table,
        identify_rig,
        truth_of,
        virtual_rig,
    )
    from ..identify.compare import closed_loop, format_markdown

    if args.identify_command == "experiments":
        args.out.mkdir(parents=True, exist_ok=True)
        progs = experiments()
        for prog in progs:
            prog.to_csv(args.out / f"{prog.name}.csv")
        print(f"wrote {len(progs)} programs to {args.out}")
    elif args.identify_command == "fit":
        files = sorted(args.dir.glob("*.csv"))
        if not files:
            raise InvalidInput(f"{args.dir}: no *.csv experiment files")
        data = [RigData.from_csv(f) for f in files]
        ref = tuple(args.reference_volume) if args.reference_volume else DATASHEET_VOLUME
        model = identify_rig(data, reference_volume=ref)
        model.to_toml(args.out, section=args.section)
        print(model.summary())
        print(f"wrote {args.out}")
        if args.report:
            model.report(args.report)
            print(f"wrote {args.report}")
    else:
        if not args.quiet:
            print(f"identifying {args.scenario} on its virtual rig ...", file=sys.stderr, flush=True)
        data = virtual_rig(args.scenario, experiments(), seed=args.seed)
        model = identify_rig(data)
        rows = comparison(model, truth_of(args.scenario))
        loop = closed_loop(model)
        if args.markdown:
            print(
                f"`{args.scenario}`'s plant identified from {len(data)} virtual-rig experiments (seed {args.seed}):\n"
            )
            print(format_markdown(rows))
            print("\nThe paper's controller with the identified model as `[controller.model]` (max |e_x|, mm):\n")
            print("| scenario | datasheet model | identified model |\n| --- | ---: | ---: |")
            for name, before, after in loop:
                print(f"| {name} | {before:.3f} | {after:.3f} |")
        else:
            print(f"scenario {args.scenario}: {len(data)} virtual-rig experiments, seed {args.seed}")
            print(format_table(rows))
            print()
            for name, before, after in loop:
                print(f"{name}: max |e_x| {before:.3f} mm with the datasheet model, {after:.3f} mm identified")
        if args.out:
            model.to_toml(args.out)
    return 0
