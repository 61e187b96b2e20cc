"""Does recording disturb the real-time loop? Alternating `--seconds` (default 60 s) real-time runs of the
`rig` scenario's controller against its simulated plant (`SimIO(realtime=True)`, period 1 ms, SCHED_FIFO 80
where allowed, final spin 200 us), one without and one with ``record=`` (an MCAP file in a temporary folder),
`--pairs` times (default 3). Prints per run the lateness p50/p99/max, the compute p99, overruns, missed
deadlines, the samples recorded and dropped and the file's size, then the medians of the p99 lateness of each
mode and their difference against the issue's bound (10 % or 20 us, whichever is larger).

    python benches/bench_runner_recording.py [--seconds 60] [--pairs 3] [--markdown]
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

from pm_axis import AxisController, Runner, Scenario, SimIO


def one(seconds: float, record: Path | None) -> dict[str, Any]:
    sc = Scenario.builtin("rig").replace(duration=max(seconds, 30.0))
    ctrl = AxisController(sc)
    r = Runner(ctrl, SimIO(sc, realtime=True), ctrl.inner_sample_time, wait="spin", spin=2e-4, priority=80,
               record=record)  # fmt: skip
    stats = r.run(seconds)
    stats["size_mb"] = record.stat().st_size / 1e6 if record else float("nan")
    return stats


def context() -> str:
    load = os.getloadavg()
    return (
        f"{platform.node()}: {os.cpu_count()} cores, Linux {platform.release()}, "
        f"load {load[0]:.2f}/{load[1]:.2f}/{load[2]:.2f}, {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--pairs", type=int, default=3)
    ap.add_argument("--markdown", action="store_true")
    args = ap.parse_args()
    rows, p99 = [], {"off": [], "on": []}
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(args.pairs):
            for mode in ("off", "on"):
                path = Path(tmp) / f"run{i}.mcap" if mode == "on" else None
                s = one(args.seconds, path)
                p99[mode].append(s["lateness_us"]["p99"])
                rec = s["cycles"] - s["recording_dropped"] if mode == "on" else "-"
                rows.append((i + 1, mode, s["lateness_us"]["p50"], s["lateness_us"]["p99"], s["lateness_us"]["max"],
                             s["compute_us"]["p99"], s["overruns"], s["missed_deadlines"], rec,
                             s["recording_dropped"] if mode == "on" else "-", s["size_mb"], s["sched"]))  # fmt: skip
                print(f"pair {i + 1} recording {mode}: p99 lateness {s['lateness_us']['p99']:.1f} us", flush=True)
    sep = "|" if args.markdown else " "
    head = ("pair", "recording", "lateness p50 us", "lateness p99 us", "lateness max us", "compute p99 us",
            "overruns", "missed", "recorded", "dropped", "file MB", "policy")  # fmt: skip
    print()
    print(f"{args.seconds:g} s real-time runs, rig, SimIO, period 1 ms, final spin 200 us, alternating")
    print(context())
    print(sep.join(("", *head, "")) if args.markdown else sep.join(head))
    if args.markdown:
        print("|" + "---|" * len(head))

    def cell(v: Any) -> str:
        return f"{v:.1f}" if isinstance(v, float) else str(v)

    for r in rows:
        print(sep.join(("", *map(cell, r), "")) if args.markdown else sep.join(map(cell, r)))
    off, on = statistics.median(p99["off"]), statistics.median(p99["on"])
    bound = max(0.1 * off, 20.0)
    print()
    print(
        f"median p99 lateness: {off:.1f} us without recording, {on:.1f} us with it; difference {on - off:+.1f} us "
        f"(bound: {bound:.1f} us, {'within' if on - off <= bound else 'OUTSIDE'})"
    )


if __name__ == "__main__":
    main()
