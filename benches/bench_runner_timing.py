"""Real-time timing of the runner: a `--seconds` (default 10 s) real-time run of the `rig` scenario's
controller against its simulated plant (`SimIO(realtime=True)`, period 1 ms) in each of four modes:

- plain sleep (``clock_nanosleep`` to the absolute deadline, default policy),
- final spin (sleep to `--spin` us before the deadline, then spin on the clock),
- SCHED_FIFO with the plain sleep,
- SCHED_FIFO with the final spin.

Prints p50/p99/max of the lateness (wake-up minus deadline) and of the jitter, the compute and IO times,
overruns and missed deadlines, with the machine's context (cores, load, kernel, timer slack).

    python benches/bench_runner_timing.py [--seconds 10] [--spin 200] [--markdown]
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from typing import Any

from pm_axis import AxisController, Runner, Scenario, SimIO

MODES = (
    ("plain sleep", "sleep", 0),
    ("final spin", "spin", 0),
    ("SCHED_FIFO, sleep", "sleep", 80),
    ("SCHED_FIFO, final spin", "spin", 80),
)


def one(wait: str, priority: int, seconds: float, spin_us: float) -> dict[str, Any]:
    sc = Scenario.builtin("rig").replace(duration=max(seconds, 30.0))
    ctrl = AxisController(sc)
    r = Runner(
        ctrl, SimIO(sc, realtime=True), ctrl.inner_sample_time, wait=wait, spin=spin_us * 1e-6, priority=priority
    )
    return r.run(seconds)


def context() -> str:
    try:
        slack = open("/proc/self/timerslack_ns").read().strip()
    except OSError:
        slack = "?"
    load = os.getloadavg()
    return (
        f"{platform.node()}: {os.cpu_count()} cores, Linux {platform.release()}, "
        f"load {load[0]:.2f}/{load[1]:.2f}/{load[2]:.2f}, timer slack {slack} ns (default policy), "
        f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--spin", type=float, default=200.0, help="spun end of each wait, us")
    ap.add_argument("--markdown", action="store_true")
    args = ap.parse_args()
    rows = []
    for name, wait, prio in MODES:
        s = one(wait, prio, args.seconds, args.spin)
        late, jit = s["lateness_us"], s["jitter_us"]
        rows.append(
            (
                name,
                f"{late['p50']:.1f}",
                f"{late['p99']:.1f}",
                f"{late['max']:.0f}",
                f"{jit['p99']:.1f}",
                f"{s['compute_us']['p99']:.1f}",
                f"{s['read_us']['p99'] + s['write_us']['p99']:.1f}",
                str(s["overruns"]),
                str(s["missed_deadlines"]),
                s["sched"].split(" (")[0],
            )
        )
    head = (
        "mode",
        "lateness p50 us",
        "lateness p99 us",
        "lateness max us",
        "jitter p99 us",
        "compute p99 us",
        "IO p99 us",
        "overruns",
        "missed",
        "policy",
    )
    print(f"{args.seconds:g} s real-time runs, rig scenario, SimIO, period 1 ms, spin {args.spin:g} us")
    print(context())
    print_table(head, rows, args.markdown)


def print_table(head: tuple[str, ...], rows: list[tuple[str, ...]], markdown: bool) -> None:
    """``rows`` under ``head``: a markdown table, or aligned columns."""
    if markdown:
        print("| " + " | ".join(head) + " |")
        print("|" + "---|" * len(head))
        for r in rows:
            print("| " + " | ".join(r) + " |")
    else:
        w = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(head)]
        print("  ".join(h.rjust(w[i]) for i, h in enumerate(head)))
        for r in rows:
            print("  ".join(c.rjust(w[i]) for i, c in enumerate(r)))


if __name__ == "__main__":
    main()
