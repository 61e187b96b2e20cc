"""The simulated rig over UDP in another process (docs/udp.md): `pm-axis run rig --io udp://...` against
`pm-axis rig-server rig --lockstep` records, sample for sample, what `pm-axis run rig` records in process, also
while random datagrams are sent at the server; in real time a server killed mid-run ends the run in the safe
stop (one clear line, exit 1, the recording readable up to the kill) within one second of loop time, and a
server paused for 50 ms gives the supervisor's sensor-dropout path, not a crash. `UdpIO` refuses an address
where no server answers."""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import pm_axis
from pm_axis import InvalidInput, recording

pytest.importorskip("pandas")

TOPICS = ("measurement", "command", "reference", "controller", "supervisor", "nmpc", "truth")


def _exe() -> str:
    return shutil.which("pm-axis") or str(Path(sys.executable).with_name("pm-axis"))


def _server(scenario: str, *args: str) -> tuple[subprocess.Popen[str], int]:
    """A rig server of ``scenario`` on a free port, and its port (from the line it prints when it serves)."""
    p = subprocess.Popen([_exe(), "rig-server", scenario, "--port", "0", *args], stdout=subprocess.PIPE, text=True)
    assert p.stdout is not None
    line = p.stdout.readline()
    if not (line.startswith("serving ") and " on udp://127.0.0.1:" in line):
        p.kill()
        pytest.fail(f"the rig server did not start: {line!r}")
    return p, int(line.split(":")[2].split()[0])


def _supervised(tmp_path: Path) -> str:
    """The rig with its supervisor (which treats a missed reading as a sensor dropout)."""
    path = tmp_path / "supervised.toml"
    path.write_text('base = "rig"\n[supervisor]\nenabled = true\n')
    return str(path)


def _noise(port: int, stop: threading.Event) -> None:
    """Garbage, cut datagrams and well-formed commands from another peer, at the server."""
    rng = np.random.default_rng(7)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        seq = 0
        while not stop.is_set():
            seq += 1
            s.sendto(rng.bytes(int(rng.integers(1, 90))), ("127.0.0.1", port))
            s.sendto(b"PMXU" + rng.bytes(40), ("127.0.0.1", port))
            time.sleep(0.0005)


def _run(scenario: str, *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [_exe(), "run", scenario, "--priority", "0", "--quiet", *args], capture_output=True, text=True, timeout=300
    )


@pytest.mark.parametrize("supervised", [False, True], ids=["rig", "rig with its supervisor"])
def test_a_lockstep_run_over_udp_records_the_in_process_run(tmp_path: Path, supervised: bool) -> None:
    sc = _supervised(tmp_path) if supervised else "rig"
    server, port = _server(sc, "--lockstep")
    stop = threading.Event()
    noise = threading.Thread(target=_noise, args=(port, stop), daemon=True)
    noise.start()
    try:
        over = _run(sc, "--io", f"udp://127.0.0.1:{port}", "--seconds", "2", "--record", str(tmp_path / "udp.mcap"))
    finally:
        stop.set()
        noise.join()
        server.send_signal(signal.SIGINT)
        out, _ = server.communicate(timeout=60)
    assert over.returncode == 0, over.stderr
    local = _run(sc, "--seconds", "2", "--record", str(tmp_path / "local.mcap"))
    assert local.returncode == 0, local.stderr
    a, b = recording.read(tmp_path / "udp.mcap"), recording.read(tmp_path / "local.mcap")
    assert a.runner is not None and a.runner["cycles"] == 2000 and not a.runner["paced"]
    for topic in TOPICS:
        for name, col in b.columns[f"/pm_axis/{topic}"].items():
            got = a.column(topic, name)
            if isinstance(col, np.ndarray) and col.dtype.kind == "f":
                np.testing.assert_allclose(got, col, rtol=1e-12, atol=0.0, err_msg=f"{topic}.{name}")
            else:
                assert list(got) == list(col), f"{topic}.{name}"
    assert server.returncode == 0


def _realtime_run(tmp_path: Path, name: str, seconds: str) -> tuple[subprocess.Popen[str], subprocess.Popen[str], Path]:
    sc = _supervised(tmp_path)
    server, port = _server(sc)
    path = tmp_path / name
    run = subprocess.Popen(
        [_exe(), "run", sc, "--io", f"udp://127.0.0.1:{port}", "--seconds", seconds, "--priority", "0"]
        + ["--wait", "sleep", "--record", str(path)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    return server, run, path


def _wait_recorded(path: Path, t: float) -> None:
    """Until the run's own clock has reached ``t`` s on disk (a loaded machine runs late: the log time says)."""
    deadline = time.monotonic() + 120.0
    while time.monotonic() < deadline:
        try:
            if float(recording.read(path).frame("measurement").index[-1]) >= t:
                return
        except (InvalidInput, FileNotFoundError, IndexError):
            pass
        time.sleep(0.1)
    pytest.fail(f"the run did not record {t} s")


def test_a_killed_server_ends_the_run_in_the_safe_stop_within_one_second(tmp_path: Path) -> None:
    server, run, path = _realtime_run(tmp_path, "killed.mcap", "30")
    try:
        _wait_recorded(path, 1.5)
        server.kill()
        _, err = run.communicate(timeout=60)
    finally:
        server.kill()
        server.wait()
    assert run.returncode == 1, err
    lines = [ln for ln in err.splitlines() if ln.startswith("pm-axis: error:")]
    assert len(lines) == 1 and "is it gone" in lines[0], err
    assert "Traceback" not in err
    rec = recording.read(path)
    meas = rec.frame("measurement")
    good = np.flatnonzero(np.isfinite(meas["x_s"].to_numpy()))
    assert 0 < len(good) < len(meas)
    # From the last reading that came (the kill) to the end of the run: at most 1 s of the loop's cycles.
    assert len(meas) - good[-1] <= 1000
    cmd = rec.frame("command")
    assert len(cmd) > 1000


def test_a_paused_server_is_a_sensor_dropout_not_a_crash(tmp_path: Path) -> None:
    server, run, path = _realtime_run(tmp_path, "paused.mcap", "3")
    try:
        _wait_recorded(path, 1.0)
        os.kill(server.pid, signal.SIGSTOP)
        time.sleep(0.05)
        os.kill(server.pid, signal.SIGCONT)
        _, err = run.communicate(timeout=60)
    finally:
        server.send_signal(signal.SIGINT)
        server.communicate(timeout=60)
    assert run.returncode == 0, err
    rec = recording.read(path)
    meas = rec.frame("measurement")
    assert np.isnan(meas["x_s"].to_numpy()).sum() >= 10
    level = rec.frame("supervisor")["level"].to_numpy()
    assert level.max() >= 2
    assert np.isfinite(rec.frame("command")["s_l"].to_numpy()).all()


def test_no_server_is_one_clear_error() -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    with pytest.raises(InvalidInput, match="no rig server answered"):
        pm_axis.UdpIO("127.0.0.1", port, timeout=0.3)
    r = _run("rig", "--io", "udp://127.0.0.1:0x", "--seconds", "1")
    assert r.returncode == 2 and "--io: must be sim or udp://HOST:PORT" in r.stderr
