"""The real-time runner from Python: an unpaced run with `SimIO` reproduces `simulate`; the period and
options are checked; a driver's exception, a bad reading, `stop()`, leaving a `with` block and Ctrl-C all
end with the valves closed. No wall-clock thresholds: paced runs are only checked for their bookkeeping
(their timing is measured by benches/bench_runner_timing.py)."""

from __future__ import annotations

import _thread
import threading
from typing import Any

import numpy as np
import pytest

import pm_axis
from pm_axis import AxisController, CallbackIO, InvalidInput, Runner, Scenario, SimIO, simulate
from pm_axis.cli import main
from pm_axis.runner import stats_table

QUIET = {"position_noise": 0.0, "velocity_noise": 0.0, "pressure_noise": 0.0}


def _scenario(duration: float) -> Scenario:
    return Scenario.builtin("rig").replace(duration=duration, record_interval=1e-3, sensors=QUIET)


class Driver:
    """A Python driver of a simulated plant (`pm_axis.Plant`), recording what it is told."""

    def __init__(self, sc: Scenario, fail_at: int | None = None, bad: Any = None) -> None:
        ctrl = AxisController(sc)
        self.plant = pm_axis.Plant(sc)
        self.plant.set_state(ctrl.start_state())
        self.writes: list[tuple[float, float]] = []
        self.reads = 0
        self.fail_at, self.bad = fail_at, bad

    def read(self) -> Any:
        self.reads += 1
        if self.reads == self.fail_at:
            if self.bad is not None:
                return self.bad
            raise OSError("the sensor bus is down")
        s = self.plant.state
        return (s[0], s[1], s[2], s[3])

    def write(self, s_l: float, s_r: float) -> None:
        self.writes.append((s_l, s_r))
        self.plant.step(s_l, s_r, 1e-3)


def test_unpaced_simio_run_reproduces_simulate_and_ends_with_valves_closed() -> None:
    sc = _scenario(1.5)
    ref = simulate(sc)
    ctrl = AxisController(sc)
    r = Runner(ctrl, SimIO(sc), ctrl.inner_sample_time)
    stats = r.run(1.5)
    st = r.status()
    assert (st["phase"], st["cycles"], st["command"]) == ("stopped", 1500, [0.0, 0.0])
    # The last reading (noise-free sensors) is the true state simulate recorded at the same sample.
    assert st["measurement"][0] == ref.x[-1] and st["measurement"][2] == ref.p_l[-1]
    assert stats["cycles"] == 1500 and stats["overruns"] == 0 and stats["missed_deadlines"] == 0
    assert not stats["paced"] and np.isnan(stats["lateness_us"]["p99"])
    assert stats["compute_us"]["p50"] > 0
    assert "compute" in stats_table(stats)


def test_period_and_options_are_checked() -> None:
    ctrl = AxisController("rig")
    io = SimIO("rig")
    with pytest.raises(InvalidInput, match="period: must equal the controller's inner_sample_time"):
        Runner(ctrl, io, 2e-3)
    with pytest.raises(InvalidInput, match="wait"):
        Runner(ctrl, io, 1e-3, wait="nap")
    with pytest.raises(InvalidInput, match="priority"):
        Runner(ctrl, io, 1e-3, priority=120)
    with pytest.raises(InvalidInput, match="io must be"):
        Runner(ctrl, object(), 1e-3)  # type: ignore[arg-type]
    with pytest.raises(InvalidInput, match="seconds"):
        Runner(ctrl, io, 1e-3).run(float("nan"))
    with pytest.raises(InvalidInput, match="read must be callable"):
        CallbackIO(1, print)  # type: ignore[arg-type]


def test_a_driver_exception_closes_the_valves_and_is_raised() -> None:
    sc = _scenario(1.0)
    d = Driver(sc, fail_at=120)
    r = Runner(AxisController(sc), CallbackIO(d.read, d.write), 1e-3)
    with pytest.raises(OSError, match="sensor bus"):
        r.run(1.0)
    assert len(d.writes) == 120 and d.writes[-1] == (0.0, 0.0)
    assert r.status()["phase"] == "failed"
    assert r.stats()["cycles"] + r.stats()["missed_deadlines"] >= 119


@pytest.mark.parametrize(
    ("bad", "match"),
    [(("a", 1), "four numbers"), ((float("nan"), 0.0, 4e5, 4e5), "measurement.x_S"), ((0.1, 0, 1e9, 4e5), "p_l")],
)
def test_a_bad_reading_closes_the_valves_and_raises_invalid_input(bad: Any, match: str) -> None:
    sc = _scenario(1.0)
    d = Driver(sc, fail_at=30, bad=bad)
    r = Runner(AxisController(sc), CallbackIO(d.read, d.write), 1e-3)
    with pytest.raises(InvalidInput, match=match):
        r.run(1.0)
    assert d.writes[-1] == (0.0, 0.0) and len(d.writes) == 30


def test_paced_callback_run_serves_or_counts_every_deadline() -> None:
    sc = _scenario(0.2)
    d = Driver(sc)
    r = Runner(AxisController(sc), CallbackIO(d.read, d.write), 1e-3, priority=0, wait="sleep")
    s = r.run(0.2)
    assert s["cycles"] + s["missed_deadlines"] == 200
    assert len(d.writes) == s["cycles"] + 1 and d.writes[-1] == (0.0, 0.0)
    assert s["sched"] == "SCHED_OTHER" and s["paced"]
    assert np.isfinite(s["lateness_us"]["p99"])


def _when(r: Runner, cycles: int, action: Any) -> threading.Thread:
    def watch() -> None:
        while r.status()["cycles"] < cycles:
            threading.Event().wait(1e-3)
        action()

    t = threading.Thread(target=watch)
    t.start()
    return t


def test_start_stop_and_with_block_leave_the_valves_closed() -> None:
    sc = _scenario(1.0)
    ctrl = AxisController(sc)
    r = Runner(ctrl, SimIO(sc), 1e-3)
    r.start()
    assert r.running
    with pytest.raises(InvalidInput, match="already running"):
        r.start()
    _when(r, 500, lambda: None).join()
    s = r.stop()
    assert not r.running and s["cycles"] >= 500
    assert r.status()["command"] == [0.0, 0.0] and r.status()["phase"] == "stopped"
    with Runner(ctrl, SimIO(sc), 1e-3) as r2:
        r2.start()
        _when(r2, 100, lambda: None).join()
    assert r2.status()["phase"] == "stopped" and r2.status()["command"] == [0.0, 0.0]


def test_ctrl_c_stops_the_loop_safely_and_raises_keyboard_interrupt() -> None:
    sc = _scenario(1.0)
    r = Runner(AxisController(sc), SimIO(sc), 1e-3)
    t = _when(r, 2000, _thread.interrupt_main)
    with pytest.raises(KeyboardInterrupt):
        r.run(1e5)
    t.join()
    st = r.status()
    assert st["phase"] == "stopped" and st["command"] == [0.0, 0.0] and st["cycles"] >= 2000


def test_cli_run_prints_the_stats_table(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", "rig", "--seconds", "0.5", "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "lateness" in out and "cycles 500, overruns 0, missed deadlines 0" in out
    with pytest.raises(SystemExit) as e:
        main(["run", "rig", "--seconds", "0"])
    assert e.value.code == 2
    assert "--seconds" in capsys.readouterr().err


def test_cli_run_ctrl_c_exits_130_interrupted() -> None:
    import shutil
    import signal
    import subprocess
    import sys
    from pathlib import Path

    exe = shutil.which("pm-axis") or str(Path(sys.executable).with_name("pm-axis"))
    p = subprocess.Popen(
        [exe, "run", "rig", "--realtime", "--seconds", "600"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    assert p.stderr is not None
    assert p.stderr.readline().startswith("running rig")  # the loop is started right after this line
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=60)
    assert p.returncode == 130
    assert err.strip().splitlines()[-1] == "pm-axis: error: interrupted" and "Traceback" not in err
    assert "lateness" in out and "overruns" in out  # the timing statistics gathered before Ctrl-C


def test_runner_takes_the_supervisor_and_stops_in_its_safe_state() -> None:
    from pm_axis import Supervisor

    sc = pm_axis.Scenario.from_dict(
        {"name": "sup", "duration": 5.0, "plant": {"force_map": "martens"}, "supervisor": {"enabled": True}}
    )
    sup = Supervisor(sc)
    r = Runner(sup, SimIO(sc), sup.inner_sample_time)
    r.start()
    _when(r, 1500, lambda: None).join()
    r.stop()
    s = r.status()
    # stop() asks the supervisor for its safe state (sensors sound: brake to rest), then closes the valves
    assert s["phase"] == "stopped" and s["level"] == 3, s
    assert s["command"] == [0.0, 0.0]
    assert abs(s["measurement"][1]) < 5e-3, "the carriage was braked to rest before the valves closed"
