"""``pm-axis run``: the scenario's controller against its simulated plant in the fixed-period real-time
runner, with live status on a terminal and the timing statistics at the end."""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable
from typing import Any, TypeVar

from ..runner import LIVE_DEFAULT_ADDR
from .common import SCENARIO_HELP, CliError, add_command, bounded_float, bounded_int, dump, load_scenario, progress

__all__ = ["RUN_SECONDS", "add_parser", "cmd_run"]

T = TypeVar("T")

#: `run --seconds` bounds, s.
RUN_SECONDS = (1e-3, 86400.0)


#: An argparse type: a SCHED_FIFO priority 0..99 (0: the default policy).
_priority = bounded_int(0, 99)


def add_parser(subparsers: argparse._SubParsersAction[Any]) -> None:
    """Register ``run``."""
    lo, hi = RUN_SECONDS
    rn = add_command(
        subparsers,
        "run",
        help="the controller against the simulated plant in the real-time runner, with timing stats",
        description="Runs the scenario's controller against its simulated plant in the fixed-period runner "
        "(absolute deadlines, SCHED_FIFO where allowed) and prints the timing statistics: p50/p99/max of read, "
        "compute and write time, lateness and jitter, overruns and missed deadlines. Live status on a terminal. "
        "Ctrl-C stops the loop with the valves closed.",
    )
    rn.add_argument("scenario", help=SCENARIO_HELP)
    rn.add_argument("--realtime", action="store_true", help="keep to the wall clock (default: as fast as possible)")
    rn.add_argument(
        "--io",
        default="sim",
        metavar="IO",
        help="the plant side: sim (the scenario's simulated rig, default) or udp://HOST:PORT (a pm-axis rig-server; "
        "docs/udp.md)",
    )
    rn.add_argument(
        "--seconds",
        type=bounded_float(lo, hi, "s"),
        default=10.0,
        metavar="S",
        help=f"run time in s, {lo:g} to {hi:g} (default: 10)",
    )
    rn.add_argument(
        "--wait", choices=("sleep", "spin"), default="spin", help="sleep to each deadline, or spin its end (default)"
    )
    rn.add_argument(
        "--spin",
        type=bounded_float(0.0, 1000.0, "us"),
        default=200.0,
        metavar="US",
        help="the spun end of each wait, microseconds, 0 to 1000 (default: 200)",
    )
    rn.add_argument(
        "--priority",
        type=_priority,
        default=80,
        metavar="N",
        help="SCHED_FIFO priority 1..99, 0 for the default policy (default: 80; a warning if refused)",
    )
    rn.add_argument(
        "--record",
        metavar="FILE",
        help="record every cycle into an MCAP file as the loop runs (docs/recording.md)",
    )
    rn.add_argument("--force", action="store_true", help="with --record: replace an existing file")
    rn.add_argument(
        "--live",
        nargs="?",
        const=LIVE_DEFAULT_ADDR,
        metavar="HOST:PORT",
        help="serve the run live to Foxglove or Lichtblick (Foxglove WebSocket) on HOST:PORT "
        f"(default {LIVE_DEFAULT_ADDR}; port 0 picks a free one; docs/runner.md)",
    )
    rn.add_argument("--json", action="store_true", help="machine-readable output")
    rn.add_argument("--quiet", action="store_true", help="no progress messages or live status")
    rn.set_defaults(func=cmd_run)


def _status_line(st: dict[str, Any]) -> str:
    x, _, p_l, p_r = st["measurement"]
    late = st["lateness_us"]
    return (
        f"t {st['t']:8.3f} s  x_S {x * 1e3:7.2f} mm  p {p_l * 1e-5:5.2f}/{p_r * 1e-5:5.2f} bar  "
        f"s {st['command'][0]:+.3f}/{st['command'][1]:+.3f}  level {st['level']}  "
        f"overruns {st['overruns']}  missed {st['missed']}  late {'-' if math.isnan(late) else f'{late:6.1f}'} us"
    )


def _warning_lines(call: Callable[[], T]) -> T:
    """``call()``, its warnings (SCHED_FIFO refused, a recording's troubles) printed as ``pm-axis: warning:``
    lines."""
    import warnings

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        out = call()
    for w in caught:
        progress(f"pm-axis: warning: {w.message}")
    return out


def _io(spec: str, sc: Any, realtime: bool) -> Any:
    """The IO of ``--io``: the scenario's simulated rig, or the driver of a rig server at udp://HOST:PORT."""
    from ..runner import SimIO, UdpIO

    if spec == "sim":
        return SimIO(sc, realtime=realtime)
    if spec.startswith("udp://"):
        host, sep, port = spec.removeprefix("udp://").rpartition(":")
        if sep and host and port.isdigit() and 0 < int(port) < 65536:
            if realtime:
                raise CliError("--realtime: a rig server keeps its own time (start it without --lockstep)")
            return UdpIO(host.strip("[]"), int(port))
    raise CliError(f"--io: must be sim or udp://HOST:PORT, got {spec!r}")


def cmd_run(args: argparse.Namespace) -> int:
    """The scenario's controller against its simulated plant in the real-time runner: live status on a
    terminal, then the timing table. Ctrl-C stops the loop with the valves closed (exit code 130)."""
    import time

    from ..runner import Runner, stats_table
    from ..simulation import AxisController
    from ..supervisor import Supervisor

    sc = load_scenario(args.scenario)
    ctrl: AxisController | Supervisor = Supervisor(sc) if sc["supervisor"]["enabled"] else AxisController(sc)
    runner = Runner(
        ctrl,
        _io(args.io, sc, args.realtime),
        ctrl.inner_sample_time,
        wait=args.wait,
        spin=args.spin * 1e-6,
        priority=args.priority,
        record=args.record,
        force=args.force,
        live=args.live,
    )
    live = sys.stderr.isatty() and not args.quiet and not args.json
    interrupted = False
    try:
        if not args.quiet:
            pace = "real time" if args.realtime else "as fast as possible"
            if args.io != "sim":
                pace = f"the rig at {args.io}"
            progress(
                f"running {sc.name} for {args.seconds:g} s ({pace}, period {ctrl.inner_sample_time * 1e3:g} ms) ..."
            )
            if args.record:
                progress(f"recording: {args.record}")
        if args.live:
            # Printed even with --quiet: the address is what a viewer needs (port 0 picks one).
            print(
                f"live view: ws://{runner.live_address()} (Foxglove or Lichtblick: Open connection, Foxglove "
                "WebSocket; layout docs/foxglove/pm_axis_layout.json)",
                file=sys.stderr,
                flush=True,
            )
        _warning_lines(lambda: runner.start(args.seconds))
        while runner.running:
            if live:
                print("\r" + _status_line(runner.status()), end="", file=sys.stderr, flush=True)
            time.sleep(0.2)
    except KeyboardInterrupt:
        interrupted = True
    stats = _warning_lines(runner.stop)
    if live:
        print("\r" + _status_line(runner.status()), file=sys.stderr, flush=True)
    if args.json:
        dump({"scenario": sc.name, "status": runner.status(), "stats": stats, "interrupted": interrupted})
    else:
        print(stats_table(stats))
        if args.record:
            print(f"recorded {args.record} ({stats['recording_dropped']} samples dropped)")
        if args.live:
            viewers = stats.get("live_viewers", [])
            sent, dropped = sum(v["sent"] for v in viewers), sum(v["dropped"] for v in viewers)
            print(f"live view: {len(viewers)} viewers, {sent} messages sent, {dropped} dropped for slow viewers")
    if interrupted:  # the statistics gathered until Ctrl-C are printed, then exit code 130
        raise KeyboardInterrupt
    return 0
