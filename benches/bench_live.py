"""What the live view costs the loop (benches/RESULTS-live.md): paired real-time runs of the `rig` scenario's
supervised controller (period 1 ms, SCHED_FIFO 80 where allowed, final spin 200 us), recorded, in rounds of
three taken back to back: without viewers, with one viewer that subscribes to every topic and then reads
nothing (a raw socket with a small receive buffer), and with ten viewers (the `websockets` client) that read
the measurement, command, reference and supervisor topics. Prints per configuration the median over the
rounds of the lateness p99 and the compute p99, their ratio to the run without viewers, the recording's drops
and the messages sent to and dropped for the viewers, and the machine's context.

    python benches/bench_live.py [--seconds 10] [--rounds 3] [--markdown]
"""

from __future__ import annotations

import argparse
import base64
import json
import os
import socket
import statistics
import struct
import tempfile
import threading
from pathlib import Path
from typing import Any

from bench_runner_timing import context, print_table  # the sibling script: one machine context, one table
from websockets.sync.client import connect

from pm_axis import Runner, Scenario, SimIO, Supervisor, recording

SUBPROTOCOL = "foxglove.websocket.v1"
WATCHED = ("/pm_axis/measurement", "/pm_axis/command", "/pm_axis/reference", "/pm_axis/supervisor")


def _stalled(addr: str) -> socket.socket:
    host, port = addr.rsplit(":", 1)
    s = socket.socket()
    s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    s.connect((host, int(port)))
    key = base64.b64encode(os.urandom(16)).decode()
    s.sendall(
        f"GET / HTTP/1.1\r\nHost: {addr}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Key: {key}\r\n"
        f"Sec-WebSocket-Version: 13\r\nSec-WebSocket-Protocol: {SUBPROTOCOL}\r\n\r\n".encode()
    )
    head = b""
    while b"\r\n\r\n" not in head:
        head += s.recv(1)
    payload = json.dumps(
        {"op": "subscribe", "subscriptions": [{"id": c, "channelId": c} for c in range(1, 10)]}
    ).encode()
    mask = os.urandom(4)
    n = len(payload)
    header = bytes([0x81, 0x80 | n]) if n < 126 else bytes([0x81, 0x80 | 126]) + struct.pack(">H", n)
    s.sendall(header + mask + bytes(b ^ mask[i % 4] for i, b in enumerate(payload)))
    return s


def _reader(addr: str, stop: threading.Event) -> threading.Thread:
    ws = connect(f"ws://{addr}", subprotocols=[SUBPROTOCOL], max_size=None)
    json.loads(ws.recv())
    channels = {c["topic"]: c["id"] for c in json.loads(ws.recv())["channels"]}
    ws.send(
        json.dumps(
            {"op": "subscribe", "subscriptions": [{"id": i, "channelId": channels[t]} for i, t in enumerate(WATCHED)]}
        )
    )

    def read() -> None:
        while not stop.is_set():
            try:
                ws.recv(timeout=0.1)
            except TimeoutError:
                continue
            except Exception:
                return
        ws.close()

    t = threading.Thread(target=read, daemon=True)
    t.start()
    return t


def run(config: str, seconds: float, tmp: Path) -> dict[str, Any]:
    sc = Scenario.builtin("rig").replace(supervisor={"enabled": True})
    sup = Supervisor(sc)
    path = tmp / f"{config}.mcap"
    live = None if config == "no viewer" else "127.0.0.1:0"
    runner = Runner(sup, SimIO(sc, realtime=True), sup.inner_sample_time, record=path, force=True, live=live)
    stop = threading.Event()
    socks, threads = [], []
    if config == "stalled viewer":
        socks.append(_stalled(str(runner.live_address())))
    elif config == "ten viewers":
        threads = [_reader(str(runner.live_address()), stop) for _ in range(10)]
    stats = runner.run(seconds)
    stop.set()
    for t in threads:
        t.join()
    for s in socks:
        s.close()
    stats["in_file"] = len(recording.read(path).frame("measurement"))
    return stats


def _spread(values: list[float]) -> str:
    """Every value (up to five rounds), else the quartiles and the extremes."""
    if len(values) <= 5:
        return " / ".join(f"{v:.2f}" for v in values)
    q = statistics.quantiles(values, n=4)
    return f"min {min(values):.2f}, quartiles {q[0]:.2f} / {q[2]:.2f}, max {max(values):.2f}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--markdown", action="store_true")
    args = ap.parse_args()
    configs = ("no viewer", "stalled viewer", "ten viewers")
    got: dict[str, list[dict[str, Any]]] = {c: [] for c in configs}
    with tempfile.TemporaryDirectory() as d:
        for _ in range(args.rounds):
            for c in configs:
                got[c].append(run(c, args.seconds, Path(d)))

    def med(c: str, key: str) -> float:
        return statistics.median(s[key]["p99"] for s in got[c])

    head = (
        "viewers", "lateness p99 us", "ratio", "compute p99 us", "ratio", "missed", "recording dropped",
        "cycles = samples in file", "live sent", "live dropped", "lateness p99 of the rounds us",
    )  # fmt: skip
    rows = []
    for c in configs:
        viewers = [v for s in got[c] for v in s.get("live_viewers", [])]
        rows.append(
            (
                c,
                f"{med(c, 'lateness_us'):.1f}",
                f"{med(c, 'lateness_us') / med('no viewer', 'lateness_us'):.2f}",
                f"{med(c, 'compute_us'):.1f}",
                f"{med(c, 'compute_us') / med('no viewer', 'compute_us'):.2f}",
                str(sum(s["missed_deadlines"] for s in got[c])),
                str(sum(s["recording_dropped"] for s in got[c])),
                str(all(s["cycles"] == s["in_file"] for s in got[c])),
                str(sum(v["sent"] for v in viewers)),
                str(sum(v["dropped"] for v in viewers)),
                _spread([s["lateness_us"]["p99"] for s in got[c]]),
            )
        )
    print(
        f"{args.rounds} rounds of {args.seconds:g} s real-time runs per configuration, back to back; rig with its "
        "supervisor, period 1 ms, final spin 200 us, recorded; medians over the rounds"
    )
    print(context(), "; policy:", got["no viewer"][0]["sched"].split(" (")[0])
    print_table(head, rows, args.markdown)


if __name__ == "__main__":
    main()
