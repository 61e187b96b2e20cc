"""The installed console script: every input a user can type or give ends in one line and an exit code.

Each case runs `pm-axis` as a subprocess (the script pip installed, found on PATH or next to this Python),
so what is checked is what a user sees: the message on stderr, no traceback, and the documented exit code.
"""

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import pm_axis
from pm_axis import SolverError
from pm_axis.cli import EXIT_CODES, main


def _exe() -> str:
    exe = shutil.which("pm-axis") or str(Path(sys.executable).with_name("pm-axis"))
    assert Path(exe).exists(), "the pm-axis console script is not installed"
    return exe


def _run(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run([_exe(), *args], capture_output=True, text=True, timeout=300, check=False, cwd=cwd)


def _one_error_line(r: subprocess.CompletedProcess[str]) -> str:
    """The stderr of a failed command: exactly one line, `pm-axis: error: ...`, and no traceback."""
    assert "Traceback" not in r.stderr, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("pm-axis: error: "), r.stderr
    return lines[0]


# (arguments, files to create in the working folder, exit code, what the message must contain)
BAD_INPUT = [
    (["simulate", "latin1.toml"], {"latin1.toml": b'name = "x"\n# caf\xe9\n'}, "'latin1.toml': not UTF-8 text"),
    (["simulate", "nominal", "--plot", "f.xyz"], {}, "--plot: 'f.xyz': unknown figure format 'xyz'"),
    (["simulate", "nominal", "--plot", "f"], {}, "--plot: 'f': no extension"),
    (
        ["simulate", "nominal", "--plot", "missing/f.png"],
        {},
        "--plot: 'missing/f.png': folder 'missing' does not exist",
    ),
    (["reproduce", "--out", "/dev/null/x"], {}, "--out: cannot create directory '/dev/null/x' (Not a directory)"),
    (["findings", "--out", "/dev/null/x"], {}, "--out: cannot create directory '/dev/null/x' (Not a directory)"),
    (["reproduce", "--out", "afile"], {"afile": b"x"}, "--out: 'afile' exists and is not a directory"),
    (["demo", "--duration", "nan"], {}, "argument --duration: must be in [0.001, 600] s (got nan)"),
    (["demo", "--duration", "1e9"], {}, "argument --duration: must be in [0.001, 600] s (got 1e9)"),
    (["demo", "--duration", "-1"], {}, "argument --duration: must be in [0.001, 600] s (got -1)"),
    (["demo", "--duration", "abc"], {}, "argument --duration: not a number: 'abc'"),
    (["demo", "--opening", "5"], {}, "argument --opening: must be in [0, 1] (got 5)"),
    (["demo", "--opening", "inf"], {}, "argument --opening: must be in [0, 1] (got inf)"),
    (
        ["simulate", "rigg"],
        {},
        "scenario 'rigg': neither a built-in (nominal, rig, rig_no_observer, rig_hard, "
        "rig_hard_no_observer) nor a readable",
    ),
    (
        ["demo", "rigg"],
        {},
        "scenario 'rigg': neither a built-in (nominal, rig, rig_no_observer, rig_hard, rig_hard_no_observer)",
    ),
    (["simulate", "d"], {"d/": b""}, "scenario 'd': neither a built-in"),
    (["simulate", "bad.toml"], {"bad.toml": b"duration = \n"}, "scenario file 'bad.toml': not valid TOML"),
    (
        ["simulate", "key.toml"],
        {"key.toml": b'[controller]\nhorizon = "a"\n'},
        "scenario file 'key.toml': controller.horizon",
    ),
    (["simulate", "typo.toml"], {"typo.toml": b"[controler]\n"}, "scenario file 'typo.toml': "),
    (["simulate"], {}, "simulate: the following arguments are required: scenario"),
    (["no-such-command"], {}, "invalid choice: 'no-such-command'"),
    (["reproduce", "--json", "--markdown"], {}, "argument --markdown: not allowed with argument --json"),
]


@pytest.mark.parametrize(("args", "files", "message"), BAD_INPUT, ids=[" ".join(c[0]) for c in BAD_INPUT])
def test_bad_input_is_one_line_and_exit_code_2(tmp_path, args, files, message):
    for name, content in files.items():
        if name.endswith("/"):
            (tmp_path / name).mkdir()
        else:
            (tmp_path / name).write_bytes(content)
    r = _run(*args, cwd=tmp_path)
    line = _one_error_line(r)
    assert r.returncode == 2, (r.returncode, line)
    assert message in line, line
    assert r.stdout == ""


def test_version_and_help_state_the_exit_codes():
    r = _run("--version")
    assert r.returncode == 0 and r.stdout.strip() == f"pm-axis {pm_axis.__version__}"
    r = _run("--help")
    assert r.returncode == 0
    for c in ("reproduce", "findings", "simulate", "demo", "schema", "--version"):
        assert c in r.stdout
    for code, _ in EXIT_CODES:
        assert f"  {code} " in r.stdout, code
    r = _run("demo", "--help")
    assert r.returncode == 0 and "simulated time in s, 0.001 to 600" in " ".join(r.stdout.split())


def test_demo_runs_open_loop():
    r = _run("demo", "rig", "--duration", "1.0", "--json")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert len(d["t"]) == len(d["x"]) == 5 and not d["end_stop_hit"]
    assert d["t"][-1] == pytest.approx(1.0)
    assert d["p_l"][-1] > d["p_l"][0] and d["p_r"][-1] < d["p_r"][0], "left fills, right vents"


def test_an_empty_scenario_file_gets_a_notice_and_runs_the_defaults(tmp_path):
    (tmp_path / "empty.toml").write_text("# nothing here\n")
    r = _run("simulate", "empty.toml", "--quiet", "--json", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert r.stderr.strip().splitlines() == [
        "pm-axis: notice: scenario file 'empty.toml' is empty: every key takes its default (nominal)"
    ]
    nominal = pm_axis.simulate("nominal").metrics
    assert json.loads(r.stdout)["metrics"] == pytest.approx(nominal)


def test_a_diverged_run_exits_3_with_a_warning_and_no_number(tmp_path):
    (tmp_path / "h8.toml").write_text('name = "h8"\n[controller]\nhorizon = 8\n')
    r = _run("simulate", "h8.toml", "--quiet", cwd=tmp_path)
    assert r.returncode == 3
    assert "Traceback" not in r.stderr
    assert r.stderr.strip().splitlines() == [
        "pm-axis: warning: h8: the run diverged: the carriage hit an end stop (exit code 3)"
    ]
    row = next(line for line in r.stdout.splitlines() if line.startswith("max |e_x|"))
    assert row.split()[-3:] == ["diverged", "(end", "stop)"], row
    r = _run("simulate", "h8.toml", "--quiet", "--json", cwd=tmp_path)
    assert r.returncode == 3 and json.loads(r.stdout)["diverged"] is True


def test_a_figure_in_any_matplotlib_format(tmp_path):
    r = _run("simulate", "nominal", "--quiet", "--plot", "f.svg", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "f.svg").read_text().lstrip().startswith("<?xml")


def test_a_solver_error_exits_1(monkeypatch, capsys):
    def fail(_scenario):
        raise SolverError("non-finite prediction error")

    monkeypatch.setattr("pm_axis.simulation.simulate", fail)
    assert main(["simulate", "nominal", "--quiet"]) == 1
    assert capsys.readouterr().err == "pm-axis: error: the run failed: non-finite prediction error\n"


def test_ctrl_c_exits_130_with_interrupted_and_no_traceback(tmp_path):
    # Long enough (hours of simulated time, metrics only) that no machine finishes it within the second
    # before the signal.
    (tmp_path / "long.toml").write_text('name = "long"\nduration = 20000.0\nrecord_interval = 0.0\n')
    p = subprocess.Popen(
        [_exe(), "simulate", "long.toml"], cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    assert p.stderr is not None
    first = p.stderr.readline()  # the progress line: the run has started
    assert first.startswith("simulating long"), first
    time.sleep(1.0)  # into the Rust call (not a threshold: any delay must give the same result)
    os.kill(p.pid, signal.SIGINT)
    out, err = p.communicate(timeout=300)
    assert p.returncode == 130, (p.returncode, err)
    assert err.strip().splitlines() == ["pm-axis: error: interrupted"], err
    assert out == ""


def test_schema_prints_every_key_as_markdown_and_json():
    md = _run("schema", "--markdown")
    assert md.returncode == 0, md.stderr
    assert "controller.horizon" in md.stdout and "trajectory.moves" in md.stdout
    assert _run("schema").stdout == md.stdout
    js = _run("schema", "--json")
    assert js.returncode == 0, js.stderr
    keys = json.loads(js.stdout)
    assert isinstance(keys, list) and all(isinstance(k, dict) for k in keys)
    assert any("controller.horizon" in json.dumps(k) for k in keys)


def test_tune_names_a_diverged_search_diverged_never_inf_mm(monkeypatch, capsys):
    import math

    from pm_axis import tune
    from pm_axis.simulation import mm_text

    assert mm_text(math.inf) == "diverged" and mm_text(math.nan) == "diverged" and mm_text(1.0564) == "1.056 mm"
    monkeypatch.setattr(tune, "search", lambda *a, **k: tune.Search({"horizon": 8}, math.inf, []))
    monkeypatch.setattr(tune, "report", lambda *a, **k: [])
    monkeypatch.setattr(tune, "report_markdown", lambda rows: "")
    assert main(["tune", "--quiet", "--workers", "1"]) == 0
    out = capsys.readouterr().out
    assert "found (worst training max |e_x| diverged, 0 candidates)" in out and "inf" not in out, out


def test_tunes_progress_names_diverged_starts_diverged(monkeypatch):
    import math

    from pm_axis import tune

    monkeypatch.setattr(tune, "evaluate", lambda *a, **k: {"worst": math.inf, "rig_fails": []})
    lines: list[str] = []
    tune.search(passes=1, starts=2, progress=lines.append)
    assert lines and all("inf" not in line for line in lines), lines
    assert "start 1/2: diverged (best diverged)" in lines


def test_simulate_shows_its_progress_on_a_terminal_only(monkeypatch, capsys):
    assert main(["simulate", "nominal"]) == 0
    assert "% of" not in capsys.readouterr().err  # not a terminal: the start line only
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True)
    assert main(["simulate", "nominal"]) == 0
    err = capsys.readouterr().err
    assert "nominal: 100.0 % of" in err, err
    assert main(["simulate", "nominal", "--quiet"]) == 0
    assert "% of" not in capsys.readouterr().err


def test_simulate_reads_a_scenario_file_with_a_base(tmp_path):
    (tmp_path / "rig_m20.toml").write_text('base = "rig"\n[controller]\nhorizon = 20\n')
    r = _run("simulate", "rig_m20.toml", "--json", "--quiet", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    want = pm_axis.simulate(pm_axis.Scenario.builtin("rig").replace(name="rig_m20", controller={"horizon": 20}))
    assert json.loads(r.stdout)["metrics"]["max_abs_ex_mm"] == want.metrics["max_abs_ex_mm"]


@pytest.mark.parametrize(
    ("args", "what"),
    [(["findings", "--quiet"], "findings"), (["identify", "demo", "--quiet"], "identification")],
)
def test_a_command_that_needs_scipy_says_which_extra_without_it(args: list[str], what: str) -> None:
    # scipy hidden from the import system, as on an install without the identify extra.
    code = f"import sys; sys.modules['scipy'] = None; from pm_axis.cli import main; sys.exit(main({args!r}))"
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert p.returncode == 2, p.stderr
    assert p.stderr.strip().splitlines() == [
        f"pm-axis: error: {what}{' (its learning study fits a hysteresis)' if what == 'findings' else ''} needs "
        "scipy: pip install 'pm-axis[identify]'"
    ]
