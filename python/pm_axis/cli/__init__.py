"""The ``pm-axis`` command line.

Never a Python traceback for anything a user can type or give: every failure is one line
``pm-axis: error: ...`` naming the argument, key or file, with the exit codes of `EXIT_CODES`.

One module per command group registers its commands (``add_parser``) and runs them; `common` holds what
they all use. This module assembles the parser and runs the console script, `main`.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from typing import NoReturn

from .. import __version__
from ..errors import InvalidInput, PmAxisError, SolverError
from . import campaign, faults, findings, fmu, identify, recording, reproduce, rig_server, run, schema, simulate
from .common import EXIT_CODES, CliError, Formatter, exit_codes_text

__all__ = ["EXIT_CODES", "CliError", "build_parser", "main"]

#: The command groups, in the order of ``pm-axis --help``.
GROUPS = (reproduce, findings, simulate, recording, run, rig_server, fmu, schema, faults, identify, campaign)


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors: ``pm-axis: error: <command>: <message> (see --help)``."""

    def error(self, message: str) -> NoReturn:
        where = self.prog.removeprefix("pm-axis").strip()
        prefix = f"{where}: " if where else ""
        self.exit(2, f"pm-axis: error: {prefix}{message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    """The parser of ``pm-axis`` and every command (docs/cli.md is generated from it)."""
    p = _Parser(
        prog="pm-axis",
        description="NMPC of a pneumatic-muscle linear axis (Aschemann & Schindele), Rust core.",
        epilog=exit_codes_text(),
        formatter_class=Formatter,
    )
    p.add_argument("--version", action="version", version=f"pm-axis {__version__}")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for group in GROUPS:
        group.add_parser(sub)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """The console script: the exit code of `EXIT_CODES`; errors are one line on stderr, never a traceback."""
    try:
        args = build_parser().parse_args(argv)
        return int(args.func(args))
    except KeyboardInterrupt:
        print("pm-axis: error: interrupted", file=sys.stderr)
        return 130
    except (CliError, InvalidInput) as e:
        print(f"pm-axis: error: {e}", file=sys.stderr)
        return 2
    except SolverError as e:
        print(f"pm-axis: error: the run failed: {e}", file=sys.stderr)
        return 1
    except PmAxisError as e:
        print(f"pm-axis: error: {e}", file=sys.stderr)
        return 1
    except BrokenPipeError:  # output piped into `head` and the like
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0
    except MemoryError:
        print("pm-axis: error: out of memory", file=sys.stderr)
        return 1
    except Exception as e:  # a bug of pm-axis: one line, and the traceback on request
        if os.environ.get("PM_AXIS_TRACEBACK"):
            raise
        print(
            f"pm-axis: error: internal error: {type(e).__name__}: {e} (PM_AXIS_TRACEBACK=1 shows the traceback)",
            file=sys.stderr,
        )
        return 1
