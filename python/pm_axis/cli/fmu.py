"""``pm-axis fmu``: FMI 3.0 co-simulation FMUs of a scenario's controller and of its simulated rig."""

from __future__ import annotations

import argparse
from typing import Any

from .common import CliError, add_command, load_scenario, progress, save, writable_file

__all__ = ["add_parser", "cmd_fmu", "cmd_variables"]


def add_parser(subparsers: argparse._SubParsersAction[Any]) -> None:
    """Register ``fmu`` and its commands."""
    p = add_command(
        subparsers,
        "fmu",
        help="FMI 3.0 FMUs of a scenario's controller and simulated rig (docs/fmu.md)",
        description="Writes FMI 3.0 co-simulation FMUs for x86_64 Linux: the scenario's controller (with its "
        "supervisor when [supervisor] is on), or its simulated rig (truth plant, sensors, faults). The "
        "communication step is a whole multiple of the scenario's inner sample time.",
    )
    sub = p.add_subparsers(dest="fmu_command", required=True, metavar="KIND")
    for kind, what in (
        ("controller", "the controller FMU: the measurement in, the spool commands out"),
        ("rig", "the rig FMU: the spool commands in, the measurement and the truth out"),
    ):
        k = add_command(
            sub, kind, help=what, description=f"Writes the {kind} FMU of SCENARIO to FILE, which it replaces."
        )
        k.add_argument("scenario", metavar="SCENARIO", help="a built-in scenario or a TOML file")
        k.add_argument("-o", "--output", required=True, metavar="FILE", help="the FMU to write (replaced)")
        k.set_defaults(func=cmd_fmu, kind=kind)
    v = add_command(
        sub,
        "variables",
        help="the variables of both FMUs",
        description="Prints the variables of both FMUs: value reference, causality, unit, start, description.",
    )
    v.add_argument("--markdown", action="store_true", help="a markdown table (the default)")
    v.set_defaults(func=cmd_variables)


def cmd_fmu(args: argparse.Namespace) -> int:
    """Writes the FMU of ``args.kind`` for ``args.scenario`` to ``args.output``."""
    from .. import fmu
    from ..errors import PmAxisError

    out = writable_file(args.output, "--output")
    scenario = load_scenario(args.scenario)
    try:
        fmu.library_path()
    except PmAxisError as e:
        raise CliError(f"fmu {args.kind}: {e}") from None
    path = save("--output", out, lambda: fmu.export(args.kind, scenario, out))
    progress(f"wrote {path} (the {args.kind} FMU of {scenario.name})")
    return 0


def cmd_variables(args: argparse.Namespace) -> int:
    """Prints the variables of both FMUs as a markdown table."""
    from .. import fmu

    print(fmu.variables_markdown(), end="")
    return 0
