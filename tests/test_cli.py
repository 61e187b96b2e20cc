"""The installed console script: `pm-axis --help` and the open-loop demo."""

import json
import shutil
import subprocess
import sys

import pytest


def _run(*args: str) -> subprocess.CompletedProcess[str]:
    exe = shutil.which("pm-axis")
    cmd = [exe, *args] if exe else [sys.executable, "-m", "pm_axis.cli", *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=120, check=False)


def test_help_lists_the_commands():
    r = _run("--help")
    assert r.returncode == 0
    for c in ("reproduce", "findings", "simulate", "demo"):
        assert c in r.stdout


def test_demo_runs_open_loop():
    r = _run("demo", "rig", "--duration", "1.0", "--json")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert len(d["t"]) == len(d["x"]) == 5 and not d["end_stop_hit"]


@pytest.mark.parametrize("bad", [["simulate", "no-such.toml"], ["demo", "rigg"]])
def test_errors_exit_2_with_a_message(bad):
    r = _run(*bad)
    assert r.returncode == 2 and "pm-axis: error:" in r.stderr
