"""A driver in C from a shared library (`pm_axis.NativeIO`, examples/driver/sim_driver.c built by `.ci/run`
against the C package, which points ``PMX_DRIVER`` at it): the runner calls it without the GIL. A Python
thread that holds the GIL for a second at a time runs freely beside a 10 s run, which misses no deadline,
while the same thread makes a loop that takes the GIL (`CallbackIO`) miss most of them. A library without
the constructor, or a driver that refuses its config, is one clear `InvalidInput`."""

from __future__ import annotations

import os
import sys
import threading
from pathlib import Path

import pytest

import pm_axis
from pm_axis import CallbackIO, InvalidInput, NativeIO, Runner, Supervisor


def _driver() -> Path:
    p = os.environ.get("PMX_DRIVER", "")
    if not Path(p).is_file():
        if os.environ.get("CI") == "true":
            pytest.fail("PMX_DRIVER must name examples/driver's library (.ci/run builds it)")
        pytest.skip("no driver library: build examples/ with CMake and set PMX_DRIVER")
    return Path(p)


class _GilHog:
    """A Python thread that keeps the GIL for up to a second at a time (the switch interval), counting."""

    def __init__(self) -> None:
        self.count = 0
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._spin, daemon=True)

    def _spin(self) -> None:
        while not self.stop.is_set():
            self.count += 1

    def __enter__(self) -> _GilHog:
        self.interval = sys.getswitchinterval()
        sys.setswitchinterval(1.0)
        self.thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop.set()
        self.thread.join()
        sys.setswitchinterval(self.interval)


def test_the_native_driver_runs_10_s_without_the_gil_beside_a_gil_holding_thread() -> None:
    sc = pm_axis.Scenario.builtin("rig").replace(supervisor={"enabled": True})
    sup = Supervisor(sc)
    io = NativeIO(_driver(), "rig")
    assert io.paced and io.period == sup.inner_sample_time
    with _GilHog() as hog:
        stats = Runner(sup, io, sup.inner_sample_time, wait="sleep").run(10.0)
        native_count = hog.count
    assert stats["cycles"] + stats["missed_deadlines"] == 10_000
    assert native_count > 0, "the Python thread did not run during the loop"
    # Every deadline served but for scheduling noise (1 %: the loop itself never waits for the GIL).
    assert stats["missed_deadlines"] <= 100, stats
    # The same thread against a loop that takes the GIL twice per cycle: most deadlines are missed.
    at_rest = (0.155, 0.0, 4e5, 4e5)
    io_cb = CallbackIO(lambda: at_rest, lambda s_l, s_r: None)
    with _GilHog():
        slow = Runner(Supervisor(sc), io_cb, sup.inner_sample_time, wait="sleep").run(2.0)
    assert slow["missed_deadlines"] > slow["cycles"], slow


def test_a_library_without_the_constructor_or_a_refused_config_is_one_clear_error(tmp_path: Path) -> None:
    with pytest.raises(InvalidInput, match="cannot load it"):
        NativeIO(tmp_path / "no-such.so", "rig")
    libm = "libm.so.6"
    with pytest.raises(InvalidInput, match="exports no pmx_driver_open"):
        NativeIO(libm, "")
    with pytest.raises(InvalidInput, match="pmx_driver_open failed"):
        NativeIO(_driver(), "not a scenario = [")
    io = NativeIO(_driver(), "rig")
    sup = Supervisor(pm_axis.Scenario.builtin("rig"))
    Runner(sup, io, sup.inner_sample_time)
    with pytest.raises(InvalidInput, match="another Runner's"):
        Runner(sup, io, sup.inner_sample_time)
