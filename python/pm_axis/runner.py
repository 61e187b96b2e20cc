"""The real-time runner: `Runner(controller, io, period)` runs a controller against an IO every period on
absolute deadlines, in a Rust thread without the GIL, with timing statistics like acados' ``get_stats``.

IO: `SimIO(scenario, realtime=False)` puts the scenario's simulated plant and sensors in the loop (paced to
the wall clock with ``realtime=True``; unpaced it reproduces `simulate` sample for sample);
`CallbackIO(read, write)` wraps a Python driver of real hardware (the loop then takes the GIL twice per
cycle, for the two calls, so other Python threads add to its latency); `UdpIO(host, port)` drives a rig
server in another process (`RigServer`, `pm-axis rig-server`; docs/udp.md) and `NativeIO(library, config)`
a driver in C from a shared library, both without the GIL. ``stop()``, an
exception in the IO, a controller error and Ctrl-C all end with both valves closed. See docs/runner.md.

``Runner(..., record="run.mcap")`` records every cycle of the run into an MCAP file (docs/recording.md): the
loop pushes each cycle into a preallocated lock-free ring, a writer thread outside the loop writes the file.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any, cast

from . import _core
from .errors import InvalidInput
from .scenario import Scenario, as_scenario

__all__ = ["CallbackIO", "NativeIO", "RigServer", "Runner", "SimIO", "UdpIO", "stats_table"]

#: The address ``Runner(live=...)`` and ``pm-axis run --live`` listen on unless told (pm_record::live).
LIVE_DEFAULT_ADDR: str = _core.LIVE_DEFAULT_ADDR
#: The most messages per second per topic that the live view sends (the cycles are decimated to it).
LIVE_RATE_HZ: float = _core.LIVE_RATE_HZ


def _scenario_of(controller: object, io: object) -> Scenario:
    for owner in (controller, io):
        sc = getattr(owner, "scenario", None)
        if isinstance(sc, Scenario):
            return sc
    raise InvalidInput(
        "record: needs the run's scenario: a controller made with pm_axis.AxisController(scenario) or "
        "pm_axis.Supervisor(scenario), or a pm_axis.SimIO(scenario)"
    )


class Runner(_core.Runner):
    """The real-time loop: reads ``io``, steps ``controller`` and writes the spool commands every ``period``
    s on absolute deadlines, in its own thread without the GIL (docs/runner.md). ``period`` must equal the
    controller's inner sample time; ``stop()``, Ctrl-C, an IO exception and a controller error all end with
    the valves closed.

    ``record``: an MCAP file (docs/recording.md) that gets every cycle of the run: the measurement, the
    commands, the reference, the controller's desired pressures and observer, the NMPC's diagnostics, the
    supervisor's state and the loop's timing. The path is checked here (its folder must exist; an existing
    file is replaced only with ``force``) and the file written when the run starts. One recording holds one
    run. ``record_meta``: text pairs stored with it (the ``pm_axis.user`` metadata, `Recording.meta`). The
    run's scenario (stored too) is the controller's, else the SimIO's.

    ``live``: ``"HOST:PORT"`` to watch the run in Foxglove or Lichtblick (docs/runner.md, "Watching a run
    live"): a Foxglove WebSocket server listening from here on, streaming the recording's topics (at most
    200 messages per second per topic) while the loop runs, with or without ``record``. A slow viewer never
    slows the loop: what it cannot take is dropped for it (``stats()["live_viewers"]``). Port 0 picks a
    free port (`live_address`).
    """

    def __new__(
        cls,
        controller: _core.AxisController | _core.Supervisor,
        io: _core.SimIO | _core.CallbackIO | _core.UdpIO | _core.NativeIO,
        period: float,
        *,
        wait: str = "spin",
        spin: float = 2e-4,
        priority: int = 80,
        settle_limit: float = 5.0,
        record: str | Path | None = None,
        force: bool = False,
        record_meta: Mapping[str, str] | None = None,
        live: str | None = None,
    ) -> Runner:
        opts: dict[str, Any] = {"wait": wait, "spin": spin, "priority": priority, "settle_limit": settle_limit}
        if live is not None:
            opts["live"] = str(live)
        if record is not None:
            sc = _scenario_of(controller, io)
            meta = {str(k): str(v) for k, v in (record_meta or {}).items()}
            info = (_core.scenario_toml(sc.resolved()), _core.__version__)
            opts.update(record=str(record), force=bool(force), run_info=info, record_meta=meta)
        return cast("Runner", super().__new__(cls, controller, io, period, **opts))

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        pass


class SimIO(_core.SimIO):
    """The truth plant and sensors of a scenario as the runner's IO, started as `simulate` starts them.

    Each write holds the spool commands over one inner sample time and advances the plant by it; with
    ``realtime=True`` the runner keeps to the wall clock, otherwise it runs as fast as it can.
    """

    def __new__(cls, scenario: Scenario | str | dict[str, Any] | None = None, realtime: bool = False) -> SimIO:
        sc = as_scenario(scenario)
        self = cast("SimIO", super().__new__(cls, sc.resolved(), bool(realtime)))
        self.scenario = sc
        return self

    scenario: Scenario

    def __init__(self, scenario: Scenario | str | dict[str, Any] | None = None, realtime: bool = False) -> None:
        pass


class CallbackIO(_core.CallbackIO):
    """A Python driver as the runner's IO: ``read() -> (x_S, v_S, p_l, p_r)`` and ``write(s_l, s_r)``.

    The loop calls them from its own thread, taking the GIL for each call. An exception in either ends the
    run: the runner closes the valves (one last ``write(0, 0)``) and raises it from ``run``/``stop``.
    """

    def __new__(cls, read: Callable[[], Sequence[float]], write: Callable[[float, float], object]) -> CallbackIO:
        return cast("CallbackIO", super().__new__(cls, read, write))

    def __init__(self, read: Callable[[], Sequence[float]], write: Callable[[float, float], object]) -> None:
        pass


class UdpIO(_core.UdpIO):
    """The runner's driver of a rig server at ``host:port`` (docs/udp.md): connects at once (a hello answered
    within ``timeout`` s, else `InvalidInput`). In lockstep the loop is unpaced and reproduces `SimIO`; in
    real time a reading that does not come within the sample is NaN (the supervisor's sensor dropout), and
    0.5 s without one ends the run in the safe stop. One Runner takes it."""

    def __new__(cls, host: str, port: int, timeout: float = 2.0) -> UdpIO:
        return cast("UdpIO", super().__new__(cls, str(host), int(port), float(timeout)))

    def __init__(self, host: str, port: int, timeout: float = 2.0) -> None:
        pass


class NativeIO(_core.NativeIO):
    """A driver in C from the shared library ``library`` (it exports ``pmx_driver_open``; examples/driver/ is one
    to copy), opened with the driver's own ``config`` text. The runner calls its read and write from the loop
    thread without the GIL, so other Python threads do not add to the loop's latency. One Runner takes it."""

    def __new__(cls, library: str | Path, config: str = "") -> NativeIO:
        return cast("NativeIO", super().__new__(cls, str(library), str(config)))

    def __init__(self, library: str | Path, config: str = "") -> None:
        pass


class RigServer(_core.RigServer):
    """A scenario's simulated rig (truth plant, sensors, faults) served over UDP on ``host:port`` (port 0: a
    free one, see ``port``): in real time on its own clock, or in ``lockstep``, one sample per command.
    ``serve(token)`` blocks until the `CancelToken` is cancelled and returns what the server saw."""

    def __new__(
        cls,
        scenario: Scenario | str | dict[str, Any] | None = None,
        host: str = "127.0.0.1",
        port: int = 0,
        lockstep: bool = False,
    ) -> RigServer:
        sc = as_scenario(scenario)
        return cast("RigServer", super().__new__(cls, sc.resolved(), str(host), int(port), bool(lockstep)))

    def __init__(
        self,
        scenario: Scenario | str | dict[str, Any] | None = None,
        host: str = "127.0.0.1",
        port: int = 0,
        lockstep: bool = False,
    ) -> None:
        pass


STAT_ROWS = (
    ("read_us", "read"),
    ("compute_us", "compute"),
    ("write_us", "write"),
    ("lateness_us", "lateness (wake-up - deadline)"),
    ("jitter_us", "jitter (|wake-up interval - period|)"),
)


def _us(x: float) -> str:
    return "-" if not math.isfinite(x) else f"{x:.1f}"


def stats_table(stats: dict[str, Any]) -> str:
    """``Runner.stats()`` as a text table (microseconds) with the counters below it."""
    rows = [(label, *(_us(float(stats[key][q])) for q in ("p50", "p99", "max"))) for key, label in STAT_ROWS]
    w = max(len(r[0]) for r in rows)
    lines = [f"{'us':<{w}}  {'p50':>9} {'p99':>9} {'max':>9}"]
    lines += [f"{r[0]:<{w}}  {r[1]:>9} {r[2]:>9} {r[3]:>9}" for r in rows]
    lines.append(
        f"cycles {stats['cycles']}, overruns {stats['overruns']}, missed deadlines {stats['missed_deadlines']}; "
        f"period {stats['period_us']:g} us, wait {stats['wait']}"
        + (f" (spin {stats['spin_us']:g} us)" if stats["wait"] == "spin" else "")
        + f", {stats['sched']}"
        + ("" if stats["paced"] else ", unpaced")
    )
    return "\n".join(lines)
