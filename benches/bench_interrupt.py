"""Time from Ctrl-C (SIGINT) to exit of a running `pm-axis simulate`: issue 8 asks for at most 0.2 s.

Starts the installed console script on a long scenario, waits until the run is under way (its progress
line, then `--delay` seconds), sends SIGINT and measures until the process has exited. Repeats `--runs`
times and prints every latency, the median and the largest, and whether each exit was the documented one
(code 130, `interrupted` on stderr, no traceback). Exit status 1 if any run missed the bound or the
documented exit.

    python benches/bench_interrupt.py [--runs 5] [--delay 2.0] [--duration 2000] [--bound 0.2]
"""

from __future__ import annotations

import argparse
import os
import platform
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def _exe() -> str:
    exe = shutil.which("pm-axis") or str(Path(sys.executable).with_name("pm-axis"))
    if not Path(exe).exists():
        raise SystemExit("bench_interrupt: the pm-axis console script is not installed")
    return exe


def one(scenario: Path, delay: float) -> tuple[float, bool, str]:
    """(seconds from SIGINT to exit, exit as documented, stderr after the progress line)."""
    p = subprocess.Popen(
        [_exe(), "simulate", str(scenario)], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True
    )
    assert p.stderr is not None
    p.stderr.readline()  # "simulating ...": the run has started
    time.sleep(delay)
    if p.poll() is not None:
        raise SystemExit("bench_interrupt: the run ended before the signal: raise --duration")
    t0 = time.perf_counter()
    os.kill(p.pid, signal.SIGINT)
    p.wait()
    dt = time.perf_counter() - t0
    err = p.stderr.read()
    ok = p.returncode == 130 and err.strip() == "interrupted"
    return dt, ok, err.strip()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--delay", type=float, default=2.0, help="seconds between the progress line and SIGINT")
    ap.add_argument("--duration", type=float, default=2000.0, help="simulated time of the scenario, s")
    ap.add_argument("--bound", type=float, default=0.2, help="the latency bound, s")
    a = ap.parse_args()
    print(f"bench_interrupt: {platform.node()}, {os.cpu_count()} cores, {time.strftime('%Y-%m-%d %H:%M')}")
    with tempfile.TemporaryDirectory() as d:
        sc = Path(d) / "long.toml"
        sc.write_text(f'name = "long"\nduration = {a.duration!r}\n')
        lat = []
        all_ok = True
        for i in range(a.runs):
            dt, ok, err = one(sc, a.delay)
            lat.append(dt)
            all_ok &= ok
            print(
                f"  run {i + 1}: {dt * 1e3:8.1f} ms from SIGINT to exit; exit as documented: {ok}"
                + ("" if ok else f" ({err!r})")
            )
    med, worst = statistics.median(lat), max(lat)
    within = worst <= a.bound
    verdict = "met" if within else "MISSED"
    print(f"median {med * 1e3:.1f} ms, max {worst * 1e3:.1f} ms; bound {a.bound * 1e3:.0f} ms: {verdict}")
    return 0 if within and all_ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
