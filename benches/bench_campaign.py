"""Campaign throughput: runs per second serially and on a thread pool (issue 11 asks for at least 1.8x
serial with 2 threads on a 2-core machine).

Runs the same campaign (``rig`` runs differing in sensor seed, arrays off) alternately serially and on a
`ThreadPoolExecutor` of ``--threads`` threads, ``--repeats`` times each, and prints the median runs/s of
each, their ratio, the same ratio for a GIL-free reference load (sha256), the cores the process got (CPU
time over wall time) and the load average before and after: on a shared machine the speed-up is bounded
by the cores the scheduler gives the process. Also checks that both tables agree in every column but
wall time.

    python benches/bench_campaign.py [--runs 16] [--repeats 3] [--threads 2] [--scenario rig]
"""

from __future__ import annotations

import argparse
import hashlib
import os
import platform
import statistics
import time
from concurrent.futures import ThreadPoolExecutor

from pm_axis import campaign as cp


def once(c: cp.Campaign, executor: object) -> tuple[float, float, object]:
    """(runs per second, cores used: process CPU time over wall time, the table)."""
    t0, c0 = time.perf_counter(), time.process_time()
    r = cp.run(c, executor, progress=False)
    wall = time.perf_counter() - t0
    return len(c) / wall, (time.process_time() - c0) / wall, r.table


def control(threads: int, repeats: int) -> float:
    """The speed-up of a GIL-free reference load (sha256 of 64 MB, which releases the GIL) on ``threads``
    threads: what the machine gives a process right now, independent of pm-axis."""
    data = b"x" * (64 << 20)

    def work(k: int) -> None:
        for _ in range(k):
            hashlib.sha256(data).digest()

    ratios = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        work(2 * threads)
        serial = time.perf_counter() - t0
        t0 = time.perf_counter()
        with ThreadPoolExecutor(threads) as ex:
            list(ex.map(work, [2] * threads))
        ratios.append(serial / (time.perf_counter() - t0))
    return statistics.median(ratios)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=16)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--scenario", default="rig")
    a = ap.parse_args()
    c = cp.Campaign(a.scenario, n=a.runs, seed=11)
    load0 = os.getloadavg()
    serial, pool, cores_s, cores_p = [], [], [], []
    tables = []
    for _ in range(a.repeats):
        s, us, ts = once(c, "serial")
        with ThreadPoolExecutor(a.threads) as ex:
            p, up, tp = once(c, ex)
        serial.append(s)
        pool.append(p)
        cores_s.append(us)
        cores_p.append(up)
        tables.append((ts, tp))
    load1 = os.getloadavg()
    ctl = control(a.threads, a.repeats)
    drop = list(cp.TIMING_COLUMNS)
    same = all(ts.drop(columns=drop).equals(tp.drop(columns=drop)) for ts, tp in tables)  # type: ignore[attr-defined]
    ms, mp = statistics.median(serial), statistics.median(pool)
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, python {platform.python_version()}")
    print(f"load average (1, 5, 15 min) before: {load0[0]:.1f} {load0[1]:.1f} {load0[2]:.1f}")
    print(f"load average (1, 5, 15 min) after:  {load1[0]:.1f} {load1[1]:.1f} {load1[2]:.1f}")
    print(f"campaign: {len(c)} runs of {a.scenario}, {a.repeats} repeats")
    print(f"serial:    median {ms:.2f} runs/s  ({', '.join(f'{x:.2f}' for x in serial)})")
    print(f"{a.threads} threads: median {mp:.2f} runs/s  ({', '.join(f'{x:.2f}' for x in pool)})")
    ratios = ", ".join(f"{p / s:.2f}" for s, p in zip(serial, pool, strict=True))
    print(f"speed-up: {mp / ms:.2f}x (per repeat: {ratios})")
    print(
        f"cores used (CPU time / wall time), median: serial {statistics.median(cores_s):.2f}, "
        f"{a.threads} threads {statistics.median(cores_p):.2f}"
    )
    cpu_s = statistics.median(u / r for u, r in zip(cores_s, serial, strict=True)) * 1e3
    cpu_p = statistics.median(u / r for u, r in zip(cores_p, pool, strict=True)) * 1e3
    print(f"CPU time per run, median: serial {cpu_s:.0f} ms, {a.threads} threads {cpu_p:.0f} ms")
    print(f"reference GIL-free load (sha256) on {a.threads} threads: {ctl:.2f}x serial (what the machine gives now)")
    print(f"tables identical but for wall time: {same}")
    return 0 if same else 1


if __name__ == "__main__":
    raise SystemExit(main())
