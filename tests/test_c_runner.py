"""The runner from C and C++ (``examples/c/runner.c``, ``examples/cpp/runner.cpp``, built against the C package
and run by `.ci/run`, which points ``PMX_C_RUNS`` at their output): the C runner's recording holds, sample for
sample, every topic the Python `Runner` records on the same scenario (unpaced on the simulated rig), with the
scenario text, the program's metadata and the runner's counters, and the same run against `pm-axis rig-server
--lockstep` in another process over UDP records the same; the learned models both programs saved are
scenarios of their own that run. Without ``PMX_C_RUNS`` these tests are skipped, except under ``CI=true``."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

import pm_axis
from pm_axis import Runner, SimIO, Supervisor, recording

pytest.importorskip("pandas")

#: The topics the runner writes every cycle (the supervisor's too: the examples run it).
TOPICS = ("measurement", "command", "reference", "controller", "supervisor", "nmpc", "learning")


def _runs() -> Path:
    d = os.environ.get("PMX_C_RUNS")
    if d is None or not (Path(d) / "runner-plain.mcap").is_file():
        if os.environ.get("CI") == "true":
            pytest.fail("PMX_C_RUNS must name the folder where .ci/run ran examples/c/runner.c")
        pytest.skip("no runs of examples/c/runner.c: run .ci/run (or set PMX_C_RUNS)")
    return Path(d)


def test_the_c_runner_records_what_the_python_runner_records(tmp_path: Path) -> None:
    c = recording.read(_runs() / "runner-plain.mcap")
    assert c.source == "runner" and not c.truncated
    assert c.meta == {"program": "examples/c/runner.c"}
    sc = c.scenario
    sup = Supervisor(sc)
    path = tmp_path / "python.mcap"
    stats = Runner(sup, SimIO(sc), sup.inner_sample_time, record=path).run(3.0)
    py = recording.read(path)
    assert c.runner is not None and py.runner is not None
    assert c.runner["cycles"] == py.runner["cycles"] == stats["cycles"] == 3000
    for topic in TOPICS:
        for name, col in py.columns[f"/pm_axis/{topic}"].items():
            got = c.column(topic, name)
            if isinstance(col, np.ndarray) and col.dtype.kind == "f":
                np.testing.assert_array_equal(got, col, err_msg=f"{topic}.{name}")
            else:
                assert list(got) == list(col), f"{topic}.{name}"


def test_the_c_runner_over_udp_records_what_it_records_in_process() -> None:
    local = recording.read(_runs() / "runner-plain.mcap")
    udp = recording.read(_runs() / "runner-udp.mcap")
    assert udp.runner is not None and udp.runner["cycles"] == 3000 and not udp.runner["paced"]
    for topic in ("measurement", "command", "reference", "supervisor", "learning"):
        for name, col in local.columns[f"/pm_axis/{topic}"].items():
            got = udp.column(topic, name)
            if isinstance(col, np.ndarray) and col.dtype.kind == "f":
                np.testing.assert_array_equal(got, col, err_msg=f"{topic}.{name}")
            else:
                assert list(got) == list(col), f"{topic}.{name}"


@pytest.mark.parametrize(
    "name",
    [
        "learned-plain.toml",
        "learned-sanitize.toml",
        "learned-cpp-plain.toml",
        "learned-udp.toml",
        "learned-cpp-udp.toml",
    ],
)
def test_the_saved_model_is_a_scenario_of_its_own_that_runs(name: str) -> None:
    path = _runs() / name
    text = path.read_text()
    assert "base =" not in text
    learned = pm_axis.Scenario.from_toml(path)
    prior = recording.read(_runs() / "runner-plain.mcap").scenario
    assert learned.to_dict()["controller"]["model"]["force_map"] != prior.to_dict()["controller"]["model"]["force_map"]
    r = pm_axis.simulate(learned.replace(duration=1.0))
    assert np.isfinite(r.metrics["max_abs_ex_mm"])
