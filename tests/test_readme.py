"""The README's Python example runs as written, and its first screen gives the two commands."""

import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_example_runs():
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), re.S)
    assert blocks
    for code in blocks:
        exec(compile(code, "README.md", "exec"), {})


def test_first_screen_has_the_two_commands_and_the_test_one_is_ci():
    first = "\n".join(README.read_text().splitlines()[:20])
    assert "pm-axis reproduce" in first and "bash .ci/run" in first
    ci = (README.parent / ".ci" / "run").read_text()
    assert "cargo test" in ci and "pytest" in ci
