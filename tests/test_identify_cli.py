"""`pm-axis identify` like every other command: bad input is exit 2 with one ``pm-axis: error:`` line naming
the argument, output paths checked before any work, a missing extra named with its pip command."""

from __future__ import annotations

import builtins
import sys
from pathlib import Path
from typing import Any

import pytest

from pm_axis.cli import build_parser, main


def _error(capsys: pytest.CaptureFixture[str], argv: list[str]) -> str:
    try:
        code = main(argv)
    except SystemExit as e:  # argparse's own errors
        code = int(e.code or 0)
    assert code == 2, argv
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("pm-axis: error: "), err
    assert "internal error" not in err and "identify_command" not in err
    return lines[0]


def _csvs(tmp_path: Path) -> Path:
    rec = tmp_path / "rec"
    rec.mkdir()
    (rec / "a.csv").write_text("# purpose: valve\nt,x\n0,0\n", encoding="utf-8")
    return rec


def test_bad_output_paths_are_named_before_any_work(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    afile = tmp_path / "afile"
    afile.write_text("x", encoding="utf-8")
    assert "--out" in _error(capsys, ["identify", "experiments", "--out", str(afile)])
    assert "--out" in _error(capsys, ["identify", "experiments", "--out", "/proc/pm-axis/programs"])
    rec = _csvs(tmp_path)
    assert "--out" in _error(capsys, ["identify", "fit", str(rec), "--out", "/proc/pm-axis.toml"])
    assert "--out" in _error(capsys, ["identify", "fit", str(rec), "--out", str(tmp_path / "no" / "m.toml")])
    report = ["identify", "fit", str(rec), "--out", str(tmp_path / "m.toml"), "--report"]
    assert "--report" in _error(capsys, [*report, str(tmp_path / "r.nosuchformat")])
    assert "--report" in _error(capsys, [*report, str(tmp_path / "no" / "r.png")])
    assert not (tmp_path / "m.toml").exists()  # nothing fitted, nothing written
    assert "--out" in _error(capsys, ["identify", "demo", "--out", "/proc/pm-axis.toml"])


def test_bad_arguments_and_inputs_are_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert "--seed" in _error(capsys, ["identify", "demo", "--seed", "-1"])
    assert "--section" in _error(capsys, ["identify", "fit", str(tmp_path), "--out", "m.toml", "--section", "nosuch"])
    assert "does not exist" in _error(capsys, ["identify", "fit", str(tmp_path / "missing"), "--out", "m.toml"])
    assert "no *.csv" in _error(capsys, ["identify", "fit", str(tmp_path), "--out", str(tmp_path / "m.toml")])
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "x.csv").write_bytes(b"\xff\xfe# purpose: valve\n")
    assert "not UTF-8" in _error(capsys, ["identify", "fit", str(bad), "--out", str(tmp_path / "m.toml")])
    assert "{experiments,fit,demo}" in _error(capsys, ["identify"])
    assert "scenario 'nosuch'" in _error(capsys, ["identify", "demo", "--scenario", "nosuch"])


def test_without_scipy_the_extra_is_named(monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    real = builtins.__import__

    def no_scipy(name: str, *args: Any, **kwargs: Any) -> Any:
        if name == "scipy" or name.startswith("scipy."):
            raise ImportError(f"No module named {name!r}")
        return real(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_scipy)
    monkeypatch.delitem(sys.modules, "scipy", raising=False)
    assert "pip install 'pm-axis[identify]'" in _error(capsys, ["identify", "demo", "--quiet"])


def test_every_identify_command_has_a_description_exit_codes_and_helped_options() -> None:
    p = build_parser()
    sub = next(a for a in p._actions if a.dest == "command")
    ident = sub.choices["identify"]
    assert "``" not in ident.format_help() and "exit codes:" in ident.format_help()
    inner = next(a for a in ident._actions if a.dest == "action")
    assert set(inner.choices) == {"experiments", "fit", "demo"}
    for sp in inner.choices.values():
        text = sp.format_help()
        assert sp.description and "exit codes:" in text and "``" not in text
        for a in sp._actions:
            assert a.help, (sp.prog, a.dest)
