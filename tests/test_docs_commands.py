"""Every ``pm-axis WORD`` that the README, the docs, the C headers and the package's own texts name (as code,
`` `pm-axis WORD ...` ``, or in a fenced shell line) is a command of the CLI: a user who copies one never
meets "invalid choice"."""

from __future__ import annotations

import argparse
import re
from pathlib import Path

from pm_axis.cli import build_parser

ROOT = Path(__file__).resolve().parent.parent
#: `pm-axis WORD` as code in prose, or a line of a fenced block that runs it.
CODE = re.compile(r"`pm-axis ([a-z][a-z_-]*)")
LINE = re.compile(r"^\s*(?:\$ )?pm-axis ([a-z][a-z_-]*)")


def _named(text: str) -> list[str]:
    words = CODE.findall(text)
    fenced = False
    for line in text.splitlines():
        if line.lstrip().startswith("```"):
            fenced = not fenced
        elif fenced and (m := LINE.match(line)):
            words.append(m.group(1))
    return words


def _commands() -> set[str]:
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return set(sub.choices)


def _texts() -> list[Path]:
    files = [ROOT / "README.md", ROOT / "CONTRIBUTING.md", *sorted((ROOT / "docs").glob("*.md"))]
    files += sorted((ROOT / "include").glob("*.h*"))
    files += sorted((ROOT / "python" / "pm_axis").rglob("*.py"))
    return files


def test_every_pm_axis_command_the_texts_name_exists() -> None:
    commands = _commands()
    named: dict[str, set[str]] = {}
    for path in _texts():
        for word in _named(path.read_text(encoding="utf-8")):
            named.setdefault(word, set()).add(str(path.relative_to(ROOT)))
    assert {"reproduce", "simulate", "faults", "findings"} <= set(named)
    unknown = {w: sorted(f) for w, f in named.items() if w not in commands}
    assert unknown == {}, unknown
