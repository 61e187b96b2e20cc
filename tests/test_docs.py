"""The reference in docs/ is what the code generates, and no text a user reads refers to DESIGN.md."""

import inspect
import pkgutil
import re
from pathlib import Path

import pytest

import pm_axis
from pm_axis import docgen
from pm_axis.cli import build_parser

ROOT = Path(__file__).resolve().parents[1]
GENERATED = docgen.generated(ROOT)


@pytest.mark.parametrize("name", sorted(GENERATED))
def test_committed_docs_are_the_generated_text(name):
    committed = (ROOT / "docs" / name).read_text(encoding="utf-8")
    assert committed == GENERATED[name], f"docs/{name} is stale: run `python -m pm_axis.docgen`"


def test_the_index_lists_every_file_of_docs_and_they_cover_the_reference():
    index = GENERATED["README.md"]
    for p in sorted((ROOT / "docs").iterdir()):
        if p.name != "README.md":
            assert f"]({p.name})" in index, p.name
    cli = GENERATED["cli.md"]
    sub = next(a for a in build_parser()._actions if a.__class__.__name__ == "_SubParsersAction")
    for command, parser in sub.choices.items():
        assert f"## `pm-axis {command}`" in cli
        for action in parser._actions:
            for option in action.option_strings:
                assert option == "-h" or option == "--help" or f"`{option}`" in cli, (command, option)
    api = GENERATED["api.md"]
    for n in pm_axis.__all__:
        assert f"`pm_axis.{n}`" in api
    for m in docgen.API_MODULES:  # the modules the README uses, each public name
        mod = __import__(m, fromlist=["_"])
        for n in mod.__all__:
            assert f"## `{m}.{n}`" in api, (m, n)
    for m in ("identify", "campaign", "tune", "robustness", "faults", "runner"):
        assert f"pm_axis.{m}" in docgen.API_MODULES
    assert "## `pm_axis.lukes.solve`" in api
    metrics = GENERATED["metrics.md"]
    for key in pm_axis.simulate("nominal").metrics:
        assert f"`{key}`" in metrics, key
    for name in pm_axis.BUILTIN_NAMES:
        assert f"## `{name}`" in GENERATED["scenarios.md"]


def _cli_help() -> dict[str, str]:
    p = build_parser()
    sub = next(a for a in p._actions if a.__class__.__name__ == "_SubParsersAction")
    return {"pm-axis": p.format_help(), **{f"pm-axis {c}": sp.format_help() for c, sp in sub.choices.items()}}


def _docstrings() -> dict[str, str]:
    out = {}
    for m in pkgutil.iter_modules(pm_axis.__path__):
        mod = __import__(f"pm_axis.{m.name}", fromlist=["_"])
        out[f"module pm_axis.{m.name}"] = inspect.getdoc(mod) or ""
    for n in pm_axis.__all__:
        obj = getattr(pm_axis, n)
        out[n] = "" if isinstance(obj, str | tuple) else (inspect.getdoc(obj) or "")
        if inspect.isclass(obj):
            for member, v in vars(obj).items():
                if not member.startswith("_") or member == "__init__":
                    out[f"{n}.{member}"] = inspect.getdoc(v) or ""
            for base in obj.__mro__[1:]:
                if base.__module__.startswith("pm_axis"):
                    for member, v in vars(base).items():
                        if not member.startswith("_"):
                            out[f"{n}.{member}"] = inspect.getdoc(v) or ""
        if inspect.ismodule(obj):
            for f in getattr(obj, "__all__", []):
                out[f"{n}.{f}"] = inspect.getdoc(getattr(obj, f)) or ""
    return out


def test_no_user_facing_text_mentions_design():
    texts = {"README.md": (ROOT / "README.md").read_text(encoding="utf-8")}
    texts |= {f"docs/{p.name}": p.read_text(encoding="utf-8") for p in sorted((ROOT / "docs").glob("*.md"))}
    texts |= _cli_help()
    texts |= _docstrings()
    found = [where for where, text in texts.items() if "DESIGN" in text]
    assert not found, f"these mention DESIGN (name the paper's equations instead): {found}"


def test_help_texts_show_no_doubled_percent_and_schema_says_a_shared_note_once():
    doubled = [where for where, text in _cli_help().items() if "%%" in text]
    assert not doubled, f"'%%' shown in the help of: {doubled}"
    schema = GENERATED["schema.md"]
    assert schema.count("serves both sections") == 1, "say it once, on controller.model"
    row = next(line for line in schema.splitlines() if line.startswith("| `controller.model` "))
    assert "serves both sections" in row


def test_every_figure_of_the_readme_and_docs_is_drawn_by_docgen_with_its_numbers():
    texts = {"README.md": (ROOT / "README.md").read_text(encoding="utf-8")}
    texts |= {f"docs/{p.name}": p.read_text(encoding="utf-8") for p in sorted((ROOT / "docs").glob("*.md"))}
    shown = {Path(m).name for t in texts.values() for m in re.findall(r"!\[[^\]]*\]\(([^)]+)\)", t)}
    assert shown and shown <= set(docgen.FIGURES), shown - set(docgen.FIGURES)
    assert {p.name for p in (ROOT / "docs").glob("*.png")} == set(docgen.FIGURES)
    for png in docgen.FIGURES:
        # the figure's numbers file is generated text: stale numbers fail test_committed_docs_are_the_generated_text
        assert docgen.figure_json(png) in GENERATED
        assert (ROOT / "docs" / png).is_file()
