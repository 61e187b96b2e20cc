"""The user reference in ``docs/``, generated from the code: ``python -m pm_axis.docgen [--check] [ROOT]``.

Each file of `FILES` comes from one source: the command line from the argument parser, the API from
introspection of ``pm_axis.__all__``, the metrics from `pm_axis.simulation.METRICS`, the built-in scenarios
from `pm_axis.scenario.BUILTINS`. The README's generated sections (between ``<!-- begin: pm-axis ... -->``
and ``<!-- end -->``) are the output of the command their marker names. ``--check`` writes nothing and
exits 1 if a file differs from its generated text.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ._common import BLOCK, HEADER, table
from .figures import FIGURES, _numbers_text, figure_json, figures
from .reference import API_MODULES, api_md, cli_md, first_line, metrics_md, scenarios_md, schema_md, signature
from .sections import PAGES, SECTION, command_output, sections

__all__ = [
    "API_MODULES",
    "BLOCK",
    "FIGURES",
    "FILES",
    "HEADER",
    "PAGES",
    "SECTION",
    "command_output",
    "figure_json",
    "first_line",
    "generated",
    "main",
    "readme",
    "sections",
    "signature",
]

FILES: dict[str, tuple[str, Callable[[], str]]] = {
    "cli.md": ("the command line: every command, option and exit code", cli_md),
    "api.md": ("the Python API: every public name with its signature", api_md),
    "metrics.md": ("the metrics of a run and how each is computed", metrics_md),
    "scenarios.md": ("the built-in scenarios and what each changes", scenarios_md),
    "schema.md": ("every scenario key: type, unit, default, range, meaning", schema_md),
}


# Folders of files for other programs, written by hand and checked by their own tests.
FOLDERS: dict[str, str] = {
    "foxglove": "the Foxglove and Lichtblick layout of a run, live or recorded (`pm_axis_layout.json`, docs/runner.md)",
}


def index_md() -> str:
    """docs/README.md: the index of every page and figure of docs/."""
    rows = [(f"[{f}]({f})", title) for f, (title, _) in FILES.items()]
    pages = [(f"[{f}]({f})", title) for f, title in PAGES.items()]
    figs = [
        (f"[{f}]({f})", f"{what}; its numbers: [{figure_json(f)}]({figure_json(f)})") for f, what in FIGURES.items()
    ]
    return (
        HEADER + "# pm-axis reference\n\nGenerated from the code (`python -m pm_axis.docgen`; a test fails when a "
        "file here and its generated text differ).\n\n"
        + table(("file", "what"), rows)
        + "\nWritten by hand; their tables of keys, thresholds, defaults and measured figures are generated "
        "sections (between `<!-- begin: ... -->` and `<!-- end -->`):\n\n"
        + table(("file", "what"), pages)
        + "\nFigures, drawn by `python -m pm_axis.docgen` with the numbers each shows (the test compares "
        "those with a fresh run):\n\n"
        + table(("figure", "what"), figs)
        + "\nFor other programs:\n\n"
        + table(("folder", "what"), [(f"[{f}]({f})", w) for f, w in FOLDERS.items()])
    )


def _generate(root: Path | None = None) -> tuple[dict[str, str], dict[str, Callable[[Path], Any]]]:
    """Every docs/ file's generated text by file name (the hand-written pages of ``root``'s docs/ with their
    sections filled in), and the figures' drawing functions."""
    root = Path(".") if root is None else root
    out = {f: gen() for f, (_, gen) in FILES.items()}
    out["README.md"] = index_md()
    for page in PAGES:
        p = root / "docs" / page
        if p.exists():
            out[page] = sections(p.read_text(encoding="utf-8"))
    draws = {}
    for png, (numbers, draw) in figures().items():
        out[figure_json(png)] = _numbers_text(png, numbers)
        draws[png] = draw
    return out, draws


def generated(root: Path | None = None) -> dict[str, str]:
    """Every docs/ file's generated text, by file name (the figures' numbers files included); the
    hand-written pages are read from ``root`` (default: the current folder)."""
    return _generate(root)[0]


def readme(text: str) -> str:
    """The README with every generated section replaced by its command's output."""
    return BLOCK.sub(lambda m: m.group(1) + command_output(m.group(2)) + m.group(4), text)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m pm_axis.docgen", description=__doc__.splitlines()[0])
    ap.add_argument("root", nargs="?", default=".", help="the repository (default: the current folder)")
    ap.add_argument("--check", action="store_true", help="write nothing; exit 1 if a file is stale")
    a = ap.parse_args(argv)
    root = Path(a.root)
    texts, draws = _generate(root)
    files = {root / "docs" / f: text for f, text in texts.items()}
    rd = root / "README.md"
    files[rd] = readme(rd.read_text(encoding="utf-8"))
    stale = [p for p, text in files.items() if not p.exists() or p.read_text(encoding="utf-8") != text]
    # a figure is redrawn when the numbers it shows changed, or it is missing
    redraw = [png for png in draws if root / "docs" / figure_json(png) in stale or not (root / "docs" / png).exists()]
    for p in stale:
        if a.check:
            print(f"stale: {p}", file=sys.stderr)
        else:
            p.parent.mkdir(parents=True, exist_ok=True)
            p.write_text(files[p], encoding="utf-8")
            print(f"wrote {p}")
    for png in redraw:
        if a.check:
            print(f"stale: {root / 'docs' / png}", file=sys.stderr)
        else:
            draws[png](root / "docs" / png)
            print(f"drew {root / 'docs' / png}")
    return 1 if a.check and (stale or redraw) else 0
