"""One way down: the layers of the Python package (the import-linter contract of pyproject.toml, which
`lint-imports` checks in .ci/run) are the ones docs/architecture.md lists, and no import circle runs
through any modules of pm_axis, the package itself included."""

import re
import tomllib
from pathlib import Path

import grimp
import pytest

ROOT = Path(__file__).resolve().parents[1]
CONFIG = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["tool"]["importlinter"]
ARCHITECTURE = ROOT / "docs" / "architecture.md"
BLOCK = re.compile(r"<!-- begin: python layers -->\n(.*?)<!-- end -->", re.S)
HEADER = "| layer | modules | what |"

#: A line that imports the compiled core, which grimp reads as an import of the package itself.
CORE_IMPORT = re.compile(r"from \.+ import _core")


def _layers_contract() -> dict:
    (contract,) = [c for c in CONFIG["contracts"] if c["type"] == "layers"]
    return contract


def contract_layers() -> list[set[str]]:
    """The modules of each layer of the contract, top first, as full module names."""
    contract = _layers_contract()
    prefixes = [f"{c}." for c in contract.get("containers", [])] or [""]
    return [{p + m.strip() for p in prefixes for m in re.split(r"[|:]", layer)} for layer in contract["layers"]]


def doc_layers(text: str) -> list[set[str]]:
    """The modules of each row of the python-layers table of `text`, top first."""
    m = BLOCK.search(text)
    assert m, "docs/architecture.md has no <!-- begin: python layers --> ... <!-- end --> block"
    lines = [line.strip() for line in m.group(1).strip().splitlines()]
    assert lines[0] == HEADER, f"the python-layers table starts with {lines[0]!r}, not {HEADER!r}"
    assert re.fullmatch(r"\|( *:?-+:? *\|){3}", lines[1]), f"no table separator under the header: {lines[1]!r}"
    rows = [line.strip("|").split("|") for line in lines[2:]]
    return [set(re.findall(r"`([^`]+)`", cells[1])) for cells in rows]


def graph() -> grimp.ImportGraph:
    return grimp.build_graph("pm_axis", cache_dir=None)


def core_imports(g: grimp.ImportGraph) -> set[str]:
    """The modules whose every import of the package `pm_axis` itself is a ``from . import _core``."""
    out = set()
    for m in g.find_modules_that_directly_import("pm_axis"):
        lines = [d["line_contents"] for d in g.get_import_details(importer=m, imported="pm_axis")]
        if lines and all(CORE_IMPORT.fullmatch(line) for line in lines):
            out.add(m)
    return out


def test_the_doc_lists_the_layers_of_the_contract() -> None:
    if not ARCHITECTURE.exists():
        pytest.skip("docs/architecture.md does not exist yet")
    layers = contract_layers()
    assert doc_layers(ARCHITECTURE.read_text(encoding="utf-8")) == layers, (
        "the python-layers table of docs/architecture.md (top first) differs from the layers contract of "
        f"pyproject.toml: {[sorted(layer) for layer in layers]}"
    )


def test_the_doc_table_is_read_row_by_row() -> None:
    text = f"x\n<!-- begin: python layers -->\n{HEADER}\n| --- | --- | --- |\n"
    text += "| top | `pm_axis.cli` | the command line |\n| bottom | `pm_axis.a`, `pm_axis.b` | two |\n<!-- end -->\n"
    assert doc_layers(text) == [{"pm_axis.cli"}, {"pm_axis.a", "pm_axis.b"}]


def test_the_ignored_imports_of_the_layers_only_reach_the_core() -> None:
    g = graph()
    ignored = _layers_contract()["ignored_imports"]
    importers = {i.split("->")[0].strip() for i in ignored}
    assert all(i.split("->")[1].strip() == "pm_axis" for i in ignored), ignored
    assert importers == core_imports(g) - {"pm_axis"}, (
        "ignored_imports of the layers contract must be exactly the modules that import the package only "
        "for `from . import _core`"
    )


def test_no_import_circle_anywhere_in_the_package() -> None:
    g = graph()
    for m in core_imports(g):
        g.remove_import(importer=m, imported="pm_axis")
    circles = set()
    for importer in sorted(g.modules):
        for imported in sorted(g.find_modules_directly_imported_by(importer) - {importer}):
            back = g.find_shortest_chain(importer=imported, imported=importer)
            if back is not None:
                circles.add(" -> ".join([importer, *back]))
    assert not circles, "import circles (each module imports the next):\n" + "\n".join(sorted(circles))


def test_every_module_of_the_package_is_in_one_layer() -> None:
    listed = [m for layer in contract_layers() for m in layer]
    assert sorted(listed) == sorted(graph().find_children("pm_axis")), "a module of pm_axis is in no layer, or two"
