"""The runner's cost per IO driver: `--seconds` (default 10 s) real-time runs of the `rig` scenario's supervised
controller (period 1 ms, SCHED_FIFO 80 where allowed, final spin 200 us) against each IO:

- `SimIO`: the simulated rig in the loop's own process and thread;
- `CallbackIO`: the same rig (`_core.SimRig`) behind two Python callbacks (the GIL taken twice per cycle);
- `NativeIO`: the same rig behind the C driver of examples/driver/ (`--driver`, the built library);
- `UdpIO`: the rig of `pm-axis rig-server` in another process, over UDP on loopback (real time).

Prints p99 of the compute time, of read and write (the IO), and of the lateness, with overruns and missed
deadlines, and the machine's context.

    python benches/bench_runner_io.py --driver build/libpmx_driver_sim.so [--seconds 10] [--markdown]
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

from bench_runner_timing import context, print_table  # the sibling script: one machine context, one table

from pm_axis import AxisController, CallbackIO, NativeIO, Runner, Scenario, SimIO, Supervisor, UdpIO, _core


def _scenario() -> Scenario:
    return Scenario.builtin("rig").replace(supervisor={"enabled": True}, duration=60.0)


def _callback_io(sc: Scenario) -> CallbackIO:
    start = AxisController(sc).start_state()
    rig = _core.SimRig(sc.resolved(), [float(v) for v in start])
    return CallbackIO(lambda: tuple(rig.measure()), rig.advance)


def run(io_name: str, seconds: float, driver: str | None) -> dict[str, Any]:
    sc = _scenario()
    sup = Supervisor(sc)
    server = None
    try:
        if io_name == "SimIO":
            io: Any = SimIO(sc, realtime=True)
        elif io_name == "CallbackIO":
            io = _callback_io(sc)
        elif io_name == "NativeIO":
            io = NativeIO(str(driver), 'base = "rig"\n[supervisor]\nenabled = true\n')
        else:
            exe = shutil.which("pm-axis") or str(Path(sys.executable).with_name("pm-axis"))
            server = subprocess.Popen([exe, "rig-server", "rig", "--port", "0"], stdout=subprocess.PIPE, text=True)
            assert server.stdout is not None
            port = int(server.stdout.readline().split(":")[2].split()[0])
            io = UdpIO("127.0.0.1", port)
        return Runner(sup, io, sup.inner_sample_time, wait="spin", spin=2e-4).run(seconds)
    finally:
        if server is not None:
            server.terminate()
            server.wait()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--driver", help="examples/driver's library (libpmx_driver_sim.so); without it no NativeIO row")
    ap.add_argument("--markdown", action="store_true")
    args = ap.parse_args()
    names = ["SimIO", "CallbackIO"] + (["NativeIO"] if args.driver else []) + ["UdpIO"]
    head = ("IO", "compute p99 us", "read p99 us", "write p99 us", "lateness p99 us", "overruns", "missed", "policy")
    rows = []
    for name in names:
        s = run(name, args.seconds, args.driver)
        rows.append(
            (
                name,
                f"{s['compute_us']['p99']:.1f}",
                f"{s['read_us']['p99']:.1f}",
                f"{s['write_us']['p99']:.1f}",
                f"{s['lateness_us']['p99']:.1f}",
                str(s["overruns"]),
                str(s["missed_deadlines"]),
                s["sched"].split(" (")[0],
            )
        )
    print(f"{args.seconds:g} s real-time runs, rig with its supervisor, period 1 ms, final spin 200 us")
    print(context())
    print_table(head, rows, args.markdown)


if __name__ == "__main__":
    main()
