"""The README is a front page: its one table comes from the command that measures it, its first screen holds
the two commands and it states the toolchain `.ci/run` needs; it is short, with short cells, and links the
pages the rest moved to (docs/findings.md, faults.md, robustness.md, speed.md, python.md, ...), whose
generated sections tests/test_docs.py checks.

The deterministic command (`pm-axis reproduce --markdown`) runs once per session through the installed
console script; the README's generated section (between ``<!-- begin: pm-axis ... -->`` and
``<!-- end -->``) must be exactly its output, and no measured figure stands outside it. The examples of
docs/python.md run, and docs/speed.md names its machine and date.
"""

import re
import shlex
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from pm_axis.docgen import BLOCK

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
TEXT = README.read_text(encoding="utf-8")
DOCS = ROOT / "docs"
COMMANDS = sorted({m.group(2) for m in BLOCK.finditer(TEXT)})

#: A figure a command measures: a number with the unit of a metric, a ratio or a percentage.
MEASURED = re.compile(r"(?<![\w.])\d+(\.\d+)?\s*(mm|bar|%|x\b)")


@pytest.fixture(scope="module")
def outputs() -> dict[str, str]:
    exe = shutil.which("pm-axis") or str(Path(sys.executable).with_name("pm-axis"))
    out = {}
    for command in COMMANDS:
        r = subprocess.run(
            [exe, *shlex.split(command)[1:], "--quiet"], capture_output=True, text=True, timeout=600, check=False
        )
        assert r.returncode == 0, (command, r.stderr)
        out[command] = r.stdout
    return out


def test_the_generated_sections_are_the_commands_output(outputs):
    assert COMMANDS == ["pm-axis reproduce --markdown"]
    for m in BLOCK.finditer(TEXT):
        assert m.group(3) == outputs[m.group(2)], (
            f"README section of `{m.group(2)}` differs from its output: run `python -m pm_axis.docgen`"
        )


def test_the_readme_is_a_front_page():
    assert len(TEXT.splitlines()) <= 200
    cells = [c for line in TEXT.splitlines() if line.startswith("|") for c in line.strip("|").split(" | ")]
    assert cells and max(len(c) for c in cells) <= 300, max(cells, key=len)
    assert len(re.findall(r"!\[[^\]]*\]\(docs/[^)]+\.png\)", TEXT)) == 1  # one figure
    for page in ("findings.md", "faults.md", "robustness.md", "speed.md", "python.md", "install.md", "learning.md"):
        assert f"](docs/{page})" in TEXT, page
        assert (DOCS / page).is_file(), page


def test_the_sections_say_what_the_runs_show():
    findings = BLOCK.search((DOCS / "findings.md").read_text(encoding="utf-8")).group(3)  # type: ignore[union-attr]
    assert "diverged (end stop)" in findings  # M = 8 on rig: named, never a number
    # the intermediate points at 400 1/s meet the position bounds but not the mean-pressure one
    row = next(line for line in findings.splitlines() if "| points [5, 10], 400 1/s |" in line)
    assert re.search(r"fails max \\\|e_p\\\| 0\.\d+ > 0\.05 bar", row), row


def test_no_measured_figure_outside_the_generated_sections_and_the_timing_section():
    text = BLOCK.sub("", TEXT)
    text = re.sub(r"```.*?```", "", text, flags=re.S)  # code: the example, not a claim
    typed = [m.group(0) for m in MEASURED.finditer(text)]
    assert not typed, f"figures typed into the README (generate them instead): {typed}"


def test_the_timing_page_names_its_machine_and_date():
    speed = (DOCS / "speed.md").read_text(encoding="utf-8").split("\n", 1)[1]
    head = " ".join(speed.strip().split("\n\n")[0].split())
    assert re.search(r"\b20\d\d-\d\d-\d\d\b", head) and "2-core" in head, head


PYTHON_TEXT = (DOCS / "python.md").read_text(encoding="utf-8")
PYTHON_BLOCKS = re.findall(r"```python\n(.*?)```", TEXT + PYTHON_TEXT, re.S)


@pytest.mark.parametrize("i", range(len(PYTHON_BLOCKS)))
def test_readme_example_runs_as_a_script(i, tmp_path):
    # pasted into a file and run: in its own process, as `python script.py` (Dask's workers import it again)
    script = tmp_path / f"readme_block_{i}.py"
    script.write_text(PYTHON_BLOCKS[i], encoding="utf-8")
    r = subprocess.run([sys.executable, str(script)], cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, (PYTHON_BLOCKS[i], r.stderr[-3000:])


def test_the_error_examples_are_what_the_package_raises():
    import pm_axis

    with pytest.raises(pm_axis.InvalidInput) as e:
        pm_axis.Scenario.from_dict({"plant": {"valve": {"time_constant": -0.001}}})
    assert f"`{e.value}`" in " ".join(PYTHON_TEXT.split())
    # a move too fast for the pressure limits: the README shows its message with the figures elided
    with pytest.raises(pm_axis.InvalidInput) as e:
        too_fast = {"start": 1.0, "duration": 0.05, "x": 0.02}
        pm_axis.Scenario.from_dict({"trajectory": {"x0": 0.155, "moves": [too_fast]}})
    shown = re.sub(r"moves\[\d+\]", "moves[3]", re.sub(r"= \S+ (Pa|s)\b", r"= ... \1", str(e.value)))
    assert f"`{shown}`" in " ".join(PYTHON_TEXT.split())


def test_first_screen_has_the_two_commands_and_the_test_one_is_ci():
    first = "\n".join(TEXT.splitlines()[:20])
    assert "pm-axis reproduce" in first and "bash .ci/run" in first
    ci = (ROOT / ".ci" / "run").read_text()
    assert "cargo test" in ci and "pytest" in ci


def test_the_toolchain_of_ci_is_stated():
    rust = tomllib.loads((ROOT / "Cargo.toml").read_text())["workspace"]["package"]["rust-version"]
    py = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["requires-python"].removeprefix(">=")
    first = " ".join("\n".join(TEXT.splitlines()[:20]).split())
    assert f"Rust >= {rust}" in first and "rustfmt" in first and "clippy" in first
    assert f"Python {py}" in first and "venv" in first and "pip" in first
    ci = (ROOT / ".ci" / "run").read_text()
    assert "cargo fmt" in ci and "cargo clippy" in ci and "python3 -m venv" in ci


def test_the_main_jobs_output_folder_is_ignored():
    out = re.search(r"pm-axis reproduce --out (\S+)", TEXT)
    assert out
    r = subprocess.run(
        ["git", "check-ignore", "-q", f"{out.group(1)}/fig4_rig.png"], cwd=ROOT, check=False, capture_output=True
    )
    assert r.returncode == 0, f"{out.group(1)}/ is not git-ignored"


def test_the_first_screen_names_the_extras_each_feature_needs():
    extras = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["optional-dependencies"]
    assert any(d.startswith("pyarrow") for d in extras["campaign"])  # Parquet output of a campaign
    names = lambda ds: {re.split(r"[<>=\[]", d)[0] for d in ds}  # noqa: E731
    features = {k for k in extras if k not in ("all", "test", "compare")}
    assert names(extras["all"]) == set().union(*(names(extras[k]) for k in features))
    first = "\n".join(TEXT.splitlines()[:20])
    users_of = {"identify": ["identify"], "campaign": ["campaign", "robustness", "tune"], "dask": ["Dask"]}
    for extra, users in users_of.items():
        line = next((ln for ln in first.splitlines() if f'".[{extra}]"' in ln), "")
        assert all(u in line for u in users), (extra, line)
    assert '".[all]"' in first


def test_the_readme_links_the_hand_written_pages_wherever_it_names_them():
    text = BLOCK.sub("", TEXT)
    unlinked = re.sub(r"\[[^\]]*\]\([^)]*\)", "", text)
    for page in ("effects.md", "supervisor.md", "runner.md", "lukes.md"):
        assert f"](docs/{page})" in text, page
        assert f"docs/{page}" not in unlinked, f"docs/{page} named without a link"
