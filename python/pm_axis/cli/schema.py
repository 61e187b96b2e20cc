"""``pm-axis schema``: every scenario key with its type, unit, default, range or choices and what it does."""

from __future__ import annotations

import argparse
from typing import Any

from .common import add_command, dump

__all__ = ["add_parser", "cmd_schema"]


def add_parser(subparsers: argparse._SubParsersAction[Any]) -> None:
    """Register ``schema``."""
    sc = add_command(
        subparsers,
        "schema",
        help="every scenario key: type, unit, default, range, meaning",
        description="Prints the scenario schema: every key as a dotted path with its type, unit, default, "
        "allowed range or choices and what it does.",
    )
    g = sc.add_mutually_exclusive_group()
    g.add_argument("--markdown", action="store_true", help="a markdown table (the default)")
    g.add_argument("--json", action="store_true", help="machine-readable: a list of keys")
    sc.set_defaults(func=cmd_schema)


def cmd_schema(args: argparse.Namespace) -> int:
    """Every scenario key: type, unit, default, range or choices, and what it does."""
    from .. import schema

    if args.json:
        dump(schema.as_json())
    else:
        print(schema.markdown())
    return 0
