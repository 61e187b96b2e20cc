"""The live view (docs/runner.md, "Watching a run live"): a WebSocket client that is not pm-axis's code (the
``websockets`` package speaking ``foxglove.websocket.v1``) watches ``pm-axis run rig --realtime --live``: the
topics are advertised with JSON schemas, each message validates against its schema, the measurement comes at
>= 100 Hz of the loop's time, and the values are those of the recording written beside it. A viewer that
reads nothing and ten viewers at once cost the recording nothing; what a stalled viewer cannot take is
dropped and counted for it alone."""

from __future__ import annotations

import base64
import json
import os
import shutil
import socket
import struct
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

import pm_axis
from pm_axis import recording

ws_client = pytest.importorskip("websockets.sync.client")
jsonschema = pytest.importorskip("jsonschema")

SUBPROTOCOL = "foxglove.websocket.v1"
WATCHED = ("/pm_axis/measurement", "/pm_axis/command", "/pm_axis/reference", "/pm_axis/supervisor")


def _connect(addr: str) -> Any:
    return ws_client.connect(f"ws://{addr}", subprotocols=[SUBPROTOCOL], open_timeout=10, max_size=None)


def _viewer(addr: str) -> Any:
    """A connection held open outside a ``with`` block (closed by the test)."""
    return _connect(addr).__enter__()


def _stalled_viewer(addr: str, channel_ids: list[int]) -> socket.socket:
    """A viewer by hand on a raw socket with a small receive buffer: the handshake, a subscription to
    ``channel_ids``, then it reads nothing (unlike the ``websockets`` client, whose thread keeps reading)."""
    host, port = addr.rsplit(":", 1)
    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    sock.connect((host, int(port)))
    key = base64.b64encode(os.urandom(16)).decode()
    sock.sendall(
        f"GET / HTTP/1.1\r\nHost: {addr}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
        f"Sec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n"
        f"Sec-WebSocket-Protocol: {SUBPROTOCOL}\r\n\r\n".encode()
    )
    head = b""
    while b"\r\n\r\n" not in head:
        head += sock.recv(1)
    assert head.startswith(b"HTTP/1.1 101"), head
    subs = [{"id": i, "channelId": c} for i, c in enumerate(channel_ids)]
    payload = json.dumps({"op": "subscribe", "subscriptions": subs}).encode()
    mask = os.urandom(4)
    n = len(payload)
    header = bytes([0x81, 0x80 | n]) if n < 126 else bytes([0x81, 0x80 | 126]) + struct.pack(">H", n)
    sock.sendall(header + mask + bytes(b ^ mask[i % 4] for i, b in enumerate(payload)))
    return sock


def _channels(ws: Any) -> dict[str, dict[str, Any]]:
    """The serverInfo, then the advertised channels by topic."""
    info = json.loads(ws.recv(timeout=10))
    assert info["op"] == "serverInfo" and info["name"].startswith("pm-axis")
    adv = json.loads(ws.recv(timeout=10))
    assert adv["op"] == "advertise"
    return {c["topic"]: c for c in adv["channels"]}


def _subscribe(ws: Any, channels: dict[str, dict[str, Any]], topics: tuple[str, ...]) -> dict[int, str]:
    subs = {i: t for i, t in enumerate(topics)}
    ws.send(
        json.dumps(
            {"op": "subscribe", "subscriptions": [{"id": i, "channelId": channels[t]["id"]} for i, t in subs.items()]}
        )
    )
    return subs


def _receive(ws: Any, subs: dict[int, str], seconds: float) -> dict[str, list[tuple[int, dict[str, Any]]]]:
    """Message Data frames for `seconds`: per topic, (log time ns, JSON object)."""
    got: dict[str, list[tuple[int, dict[str, Any]]]] = {t: [] for t in subs.values()}
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        try:
            frame = ws.recv(timeout=max(0.01, end - time.monotonic()))
        except TimeoutError:
            break
        if isinstance(frame, str):
            continue
        assert frame[0] == 0x01
        sub, log = struct.unpack_from("<IQ", frame, 1)
        got[subs[sub]].append((log, json.loads(frame[13:])))
    return got


def _start_cli(tmp: Path, seconds: float, *extra: str) -> tuple[subprocess.Popen[str], str, Path]:
    exe = shutil.which("pm-axis")
    assert exe is not None
    rec = tmp / "live.mcap"
    # The rig with its supervisor on (so that its topic has messages).
    scenario = tmp / "rig_supervised.toml"
    scenario.write_text('base = "rig"\n\n[supervisor]\nenabled = true\n')
    cmd = [
        exe,
        "run",
        str(scenario),
        "--realtime",
        "--seconds",
        str(seconds),
        "--live",
        "127.0.0.1:0",
        "--record",
        str(rec),
        *extra,
    ]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert proc.stderr is not None
    for line in proc.stderr:
        if line.startswith("live view: ws://"):
            return proc, line.split("ws://", 1)[1].split()[0], rec
    proc.wait()
    raise AssertionError(f"no live view address printed (exit {proc.returncode})")


def test_a_foxglove_client_watches_a_realtime_run_and_sees_the_recordings_values(tmp_path: Path) -> None:
    proc, addr, rec = _start_cli(tmp_path, 4.0)
    with _connect(addr) as ws:
        assert ws.subprotocol == SUBPROTOCOL
        channels = _channels(ws)
        for t in WATCHED:
            c = channels[t]
            assert c["encoding"] == "json" and c["schemaEncoding"] == "jsonschema"
            json.loads(c["schema"])  # a JSON schema, as text
        assert "/pm_axis/truth" not in channels  # the simulation's, not the rig's
        got = _receive(ws, _subscribe(ws, channels, WATCHED), 2.5)
    out, err = proc.communicate(timeout=30)
    assert proc.returncode == 0, err
    assert "live view: 1 viewers" in out

    run = recording.read(rec)
    start_ns = run.start_time_ns
    for topic in WATCHED:
        schema = json.loads(channels[topic]["schema"])
        msgs = got[topic]
        assert len(msgs) > 100, topic
        for _, m in msgs:
            jsonschema.validate(m, schema)
        frame = run.frame(topic.rsplit("/", 1)[1])
        for log, m in msgs:
            assert log == start_ns + round(m["t"] * 1e9)
            row = frame.loc[m["t"]]
            for k, v in m.items():
                if k != "t" and v is not None:
                    assert row[k] == v, (topic, k, row[k], v)
    t = [m["t"] for _, m in got["/pm_axis/measurement"]]
    rate = (len(t) - 1) / (t[-1] - t[0])
    assert rate >= 100.0, rate
    assert all(b > a for a, b in zip(t[:-1], t[1:], strict=True)), "in order, none twice"


def _runner(tmp: Path, name: str, seconds: float) -> tuple[pm_axis.Runner, str]:
    sc = pm_axis.Scenario.builtin("rig")
    ctrl = pm_axis.Supervisor(sc) if sc["supervisor"]["enabled"] else pm_axis.AxisController(sc)
    runner = pm_axis.Runner(
        ctrl,
        pm_axis.SimIO(sc, realtime=True),
        ctrl.inner_sample_time,
        record=tmp / name,
        live="127.0.0.1:0",
        priority=0,
    )
    addr = runner.live_address()
    assert addr is not None and not addr.endswith(":0")
    return runner, addr


def test_a_stalled_viewer_and_ten_viewers_cost_the_recording_nothing(tmp_path: Path) -> None:
    runner, addr = _runner(tmp_path, "ten.mcap", 5.0)
    socks = []
    try:
        # A viewer that subscribes to everything and then reads nothing for the whole run.
        for _ in range(10):
            v = _viewer(addr)
            channels = _channels(v)
            _subscribe(v, channels, WATCHED)
            socks.append(v)
        stalled = _stalled_viewer(addr, [c["id"] for c in channels.values()])
        runner.start(5.0)
        # The ten read what comes, the stalled one nothing.
        while runner.running:
            for v in socks:
                try:
                    while True:
                        v.recv(timeout=0.001)
                except TimeoutError:
                    pass
        stats = runner.stop()
    finally:
        for s in socks:
            s.close()
        stalled.close()
    assert stats["recording_dropped"] == 0
    run = recording.read(tmp_path / "ten.mcap")
    k = run.frame("measurement")["k"].tolist()
    # Every cycle the loop ran is in the file (a missed deadline is a cycle skipped, not one lost).
    assert k == list(range(stats["cycles"])) and stats["cycles"] + stats["missed_deadlines"] == 5000
    viewers = stats["live_viewers"]
    assert len(viewers) == 11
    # The stalled viewer (the last to connect) lost what its socket and queue could not hold, counted for
    # it alone.
    assert max(v["dropped"] for v in viewers) > 0
    assert sorted(v["dropped"] for v in viewers)[:10] == [0] * 10


def test_the_live_view_refuses_a_bad_address_with_one_line() -> None:
    sc = pm_axis.Scenario.builtin("rig")
    ctrl = pm_axis.AxisController(sc)
    with pytest.raises(pm_axis.InvalidInput, match="live: cannot listen on nonsense"):
        pm_axis.Runner(ctrl, pm_axis.SimIO(sc), ctrl.inner_sample_time, live="nonsense")
    r = subprocess.run(
        [sys.executable, "-m", "pm_axis.cli", "run", "rig", "--seconds", "0.1", "--live", "256.1.1.1:99999"],
        capture_output=True,
        text=True,
        env={**os.environ},
        check=False,
    )
    assert r.returncode == 2 and r.stderr.strip().splitlines()[-1].startswith("pm-axis: error: live: cannot listen on")
    assert "Traceback" not in r.stderr
