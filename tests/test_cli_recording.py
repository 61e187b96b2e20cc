"""``pm-axis simulate --record``, ``pm-axis metrics`` and ``pm-axis plot`` on recordings: the recomputed
metrics equal the run's, and every bad path or file is one ``pm-axis: error:`` line with exit code 2."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from pm_axis.cli import main

pytest.importorskip("mcap")


def _scenario(tmp: Path) -> str:
    path = tmp / "short.toml"
    path.write_text('base = "rig"\nduration = 2.0\nrecord_interval = 0.001\n')
    return str(path)


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:
    tmp = tmp_path_factory.mktemp("cli")
    out = tmp / "run.mcap"
    code = main(["simulate", _scenario(tmp), "--record", str(out), "--json", "--quiet"])
    assert code == 0
    return out, {}


def test_metrics_of_a_recording_equal_the_runs(recorded, capsys: pytest.CaptureFixture[str]) -> None:
    out, _ = recorded
    capsys.readouterr()
    assert main(["metrics", str(out), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["truncated"] is False
    for k, v in d["run_metrics"].items():
        assert d["metrics"][k] == pytest.approx(v, rel=1e-12, abs=0.0), k
    assert main(["metrics", str(out)]) == 0
    assert "from the samples" in capsys.readouterr().out


def test_plot_of_a_recording(recorded, tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    out, _ = recorded
    fig = tmp_path / "fig.png"
    assert main(["plot", str(out), "--out", str(fig)]) == 0
    assert fig.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def _one_error(capsys: pytest.CaptureFixture[str], match: str) -> None:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("pm-axis: error:") and match in err[0], err


def test_record_to_an_existing_file_needs_force(recorded, tmp_path: Path, capsys) -> None:
    out, _ = recorded
    before = out.read_bytes()
    sc = _scenario(tmp_path)
    capsys.readouterr()
    assert main(["simulate", sc, "--record", str(out), "--quiet"]) == 2
    _one_error(capsys, "exists")
    assert out.read_bytes() == before
    again = tmp_path / "again.mcap"
    again.write_bytes(b"old")
    assert main(["simulate", sc, "--record", str(again), "--force", "--quiet", "--json"]) == 0
    assert again.read_bytes()[:5] == b"\x89MCAP"


@pytest.mark.parametrize("where", ["missing/run.mcap", "/proc/pm_axis_cli.mcap"])
def test_record_to_a_path_that_cannot_be_written(tmp_path: Path, capsys, where: str) -> None:
    path = tmp_path / where if not where.startswith("/") else Path(where)
    assert main(["simulate", _scenario(tmp_path), "--record", str(path), "--quiet"]) == 2
    _one_error(capsys, "record:")


def test_bad_recordings_are_one_line_and_exit_2(recorded, tmp_path: Path, capsys) -> None:
    from mcap.writer import Writer

    out, _ = recorded
    text = tmp_path / "a.mcap"
    text.write_text("hello")
    other = tmp_path / "other.mcap"
    with other.open("wb") as fh:
        w = Writer(fh)
        w.start()
        w.finish()
    for path, match in (
        (tmp_path / "none.mcap", "does not exist"),
        (text, "not an MCAP file"),
        (other, "without pm-axis topics"),
    ):
        for cmd in (["metrics", str(path)], ["plot", str(path), "--out", str(tmp_path / "f.png")]):
            capsys.readouterr()
            assert main(cmd) == 2, cmd
            _one_error(capsys, match)


def test_a_truncated_recording_is_read_with_a_warning(recorded, tmp_path: Path, capsys) -> None:
    out, _ = recorded
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(out.read_bytes()[: out.stat().st_size // 2])
    capsys.readouterr()
    assert main(["metrics", str(cut), "--json"]) == 0
    c = capsys.readouterr()
    assert json.loads(c.out)["truncated"] is True and "truncated" in c.err


def _damaged(data: bytes) -> dict[str, bytes]:
    """A recording's first chunk damaged three ways: its CRC, its records cut short (the chunk's record
    shortened by 100 bytes, its declared sizes kept, the file still tiling), a declared size of 64 GiB."""
    b = bytearray(data)
    at = 8
    while b[at] != 0x06:
        at += 9 + int.from_bytes(b[at + 1 : at + 9], "little")
    n = int.from_bytes(b[at + 1 : at + 9], "little")
    bad, huge, short = bytearray(b), bytearray(b), bytearray(b)
    bad[at + 33] ^= 0xFF
    huge[at + 25 : at + 33] = (64 << 30).to_bytes(8, "little")
    short[at + 1 : at + 9] = (n - 100).to_bytes(8, "little")
    del short[at + 9 + n - 100 : at + 9 + n]
    return {"bad_crc": bytes(bad), "truncated_chunk": bytes(short), "huge_chunk": bytes(huge)}


def test_a_damaged_recording_is_one_line_and_exit_2_also_under_1_gib_of_address_space(recorded, tmp_path: Path) -> None:
    import resource
    import shutil
    import subprocess

    out, _ = recorded
    exe = shutil.which("pm-axis")
    assert exe is not None

    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (1 << 30, 1 << 30))

    whys = {
        "bad_crc": "CRC-32 does not match",
        "truncated_chunk": "chunk is truncated",
        "huge_chunk": "declares 68719476736 bytes",
    }
    for name, data in _damaged(out.read_bytes()).items():
        path = tmp_path / f"{name}.mcap"
        path.write_bytes(data)
        r = subprocess.run([exe, "metrics", str(path)], capture_output=True, text=True, preexec_fn=limit, check=False)
        assert r.returncode == 2, (name, r.stderr)
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith(f"pm-axis: error: recording: {path} is damaged: "), r.stderr
        assert whys[name] in lines[0], lines[0]
