"""Recordings of the real-time runner (docs/recording.md): every cycle reaches the file through the writer
thread, the upstream `mcap` reader finds every topic, an unpaced `SimIO` run records exactly the samples a
`simulate` recording holds, a run killed with SIGKILL leaves every second but the last and a run stopped with
Ctrl-C leaves every sample and the summary. No wall-clock thresholds: the loop's timing with and without
recording is measured by benches/bench_runner_recording.py."""

from __future__ import annotations

import json
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import pm_axis
from pm_axis import AxisController, CallbackIO, InvalidInput, Runner, SimIO, Supervisor, _core, recording

mcap_reader = pytest.importorskip("mcap.reader")
pytest.importorskip("pandas")

SECONDS = 3.0
EVERY_CYCLE = ("measurement", "command", "reference", "controller", "timing")


def _scenario(**kw: object) -> pm_axis.Scenario:
    return pm_axis.Scenario.builtin("rig").replace(duration=SECONDS, **kw)


@pytest.fixture(scope="module")
def runner_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict, Path, Path]:
    tmp = tmp_path_factory.mktemp("rr")
    sc = _scenario()
    ctrl = AxisController(sc)
    path = tmp / "runner.mcap"
    runner = Runner(ctrl, SimIO(sc), ctrl.inner_sample_time, record=path, record_meta={"program": "p", "n": "1"})
    stats = runner.run(SECONDS)
    sim = tmp / "simulate.mcap"
    pm_axis.simulate(sc.replace(record_interval=ctrl.inner_sample_time), record=sim)
    return stats, path, sim


def _counts(path: Path) -> tuple[dict[str, int], object]:
    with path.open("rb") as fh:
        reader = mcap_reader.make_reader(fh)
        summary = reader.get_summary()
        counts: dict[str, int] = {}
        for _, channel, _ in reader.iter_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
    return counts, summary


def test_the_upstream_reader_finds_one_message_per_cycle_on_every_topic(runner_run) -> None:
    stats, path, _ = runner_run
    n = stats["cycles"]
    assert n == 3000 and stats["recording_dropped"] == 0
    counts, summary = _counts(path)
    assert summary is not None, "a clean stop writes the summary"
    for c in summary.channels.values():
        assert summary.schemas[c.schema_id].encoding == "jsonschema" and c.message_encoding == "json"
    for name in EVERY_CYCLE:
        assert counts[f"/pm_axis/{name}"] == n, name
    assert counts["/pm_axis/nmpc"] == n // 5  # every t_s = 5 Dt
    assert "/pm_axis/truth" not in counts and "/pm_axis/supervisor" not in counts
    assert {ci.compression for ci in summary.chunk_indexes} == {"zstd"}


def test_an_unpaced_simio_run_records_what_simulate_records(runner_run) -> None:
    _, path, sim = runner_run
    run, ref = recording.read(path), recording.read(sim)
    assert (run.source, ref.source) == ("runner", "simulate")
    assert run.meta == {"program": "p", "n": "1"} and ref.meta == {}
    assert not run.truncated and run.stored_metrics is None
    for topic in ("measurement", "command", "reference", "controller", "nmpc"):
        a, b = run.frame(topic), ref.frame(topic)
        np.testing.assert_array_equal(a.index.to_numpy(), b.index.to_numpy())
        np.testing.assert_array_equal(a.to_numpy(np.float64), b.to_numpy(np.float64), err_msg=topic)
    # Without a truth plant the metrics come from the measurement.
    assert run.metrics()["max_abs_ex_mm"] == pytest.approx(1.06, abs=0.05)
    timing = run.frame("timing")
    assert len(timing) == 3000 and timing["lateness_us"].isna().all()  # not paced
    # Every cycle's step was timed (none left at a default 0) and every time is a number.
    assert (timing["compute_us"] > 0).all() and np.isfinite(timing[["read_us", "write_us"]]).all().all()


def test_the_loops_counters_are_stored_at_the_end(runner_run) -> None:
    stats, path, _ = runner_run
    with path.open("rb") as fh:
        meta = {m.name: dict(m.metadata) for m in mcap_reader.make_reader(fh).iter_metadata()}
    counters = json.loads(meta["pm_axis.runner"]["json"])
    assert counters["cycles"] == stats["cycles"] and counters["recording_dropped"] == 0
    assert counters["paced"] is False and counters["period_us"] == 1000.0
    assert recording.read(path).runner == counters


def test_the_supervisors_state_is_recorded_every_cycle(tmp_path: Path) -> None:
    sc = _scenario(supervisor={"enabled": True})
    sup = Supervisor(sc)
    path = tmp_path / "sup.mcap"
    stats = Runner(sup, SimIO(sc), sup.inner_sample_time, record=path).run(1.0)
    frame = recording.read(path).frame("supervisor")
    assert len(frame) == stats["cycles"] == 1000
    assert (frame["level"] == 0).all() and not frame["safe"].any() and frame["reason"].isna().all()


def test_a_recording_holds_one_run(tmp_path: Path) -> None:
    sc = _scenario()
    ctrl = AxisController(sc)
    runner = Runner(ctrl, SimIO(sc), ctrl.inner_sample_time, record=tmp_path / "one.mcap")
    runner.run(0.1)
    with pytest.raises(InvalidInput, match="recording holds one run"):
        runner.run(0.1)


def test_the_output_path_is_checked_when_the_runner_is_made_and_written_when_it_runs(tmp_path: Path) -> None:
    sc = _scenario()
    ctrl = AxisController(sc)
    kept = tmp_path / "kept.mcap"
    kept.write_bytes(b"keep me")
    with pytest.raises(InvalidInput, match="exists"):
        Runner(ctrl, SimIO(sc), ctrl.inner_sample_time, record=kept)
    assert kept.read_bytes() == b"keep me"
    with pytest.raises(InvalidInput, match="does not exist"):
        Runner(ctrl, SimIO(sc), ctrl.inner_sample_time, record=tmp_path / "no" / "such.mcap")
    # Checked, not touched, until the run starts: a runner that never runs leaves nothing behind.
    replacing = Runner(ctrl, SimIO(sc), ctrl.inner_sample_time, record=kept, force=True)
    Runner(ctrl, SimIO(sc), ctrl.inner_sample_time, record=tmp_path / "never.mcap")
    assert kept.read_bytes() == b"keep me" and not (tmp_path / "never.mcap").exists()
    replacing.run(0.05)
    assert recording.read(kept).frame("measurement").shape[0] == 50


def test_recording_needs_the_runs_scenario(tmp_path: Path) -> None:
    sc = _scenario()
    bare = _core.AxisController(sc.resolved())
    io = CallbackIO(lambda: (0.155, 0.0, 4e5, 4e5), lambda s_l, s_r: None)
    with pytest.raises(InvalidInput, match="needs the run's scenario"):
        Runner(bare, io, 1e-3, record=tmp_path / "x.mcap")
    assert not (tmp_path / "x.mcap").exists()


def _start_recording_run(path: Path) -> subprocess.Popen[str]:
    exe = shutil.which("pm-axis") or str(Path(sys.executable).with_name("pm-axis"))
    p = subprocess.Popen(
        [exe, "run", "rig", "--realtime", "--seconds", "30", "--record", str(path), "--json"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert p.stderr is not None
    assert p.stderr.readline().startswith("running rig")
    assert p.stderr.readline().startswith("recording:")  # the loop starts right after these lines
    return p


_KILLED_CHILD = """
import sys, time
import pm_axis
sc = pm_axis.Scenario.builtin("rig")
ctrl = pm_axis.AxisController(sc)
r = pm_axis.Runner(ctrl, pm_axis.SimIO(sc, realtime=True), ctrl.inner_sample_time, record=sys.argv[1], priority=0)
r.start(30.0)
while True:
    # The loop's own time, then this process's monotonic clock (the test's is the same clock).
    print(r.status()["t"], time.monotonic(), flush=True)
    time.sleep(0.02)
"""


def _chunk_ends(path: Path) -> list[float]:
    """The log times (s from the first message) at which the file's whole chunks end."""
    from mcap.records import Chunk
    from mcap.stream_reader import StreamReader

    ends = []
    with path.open("rb") as fh:
        try:
            for r in StreamReader(fh, emit_chunks=True).records:
                if isinstance(r, Chunk) and r.message_end_time:
                    ends.append(r.message_end_time)
        except Exception:  # the file ends inside its last chunk: the whole ones are read
            pass
    return [(e - ends[0]) * 1e-9 for e in ends]


def test_a_killed_run_loses_at_most_the_last_second(tmp_path: Path) -> None:
    """SIGKILL mid-run: the last recorded time is within one second (plus what the chunk interval measured
    in the file exceeds it by) of the loop's time at the kill. The loop's time at the kill is bounded from
    the loop's own status, printed by the child with its monotonic clock: a real-time loop's time cannot
    run ahead of the wall clock, so at the kill it is at most the status's time plus the monotonic time
    elapsed since that status was taken."""
    path = tmp_path / "killed.mcap"
    p = subprocess.Popen([sys.executable, "-c", _KILLED_CHILD, str(path)], stdout=subprocess.PIPE, text=True)
    assert p.stdout is not None
    deadline = time.monotonic() + 120.0
    t_loop = 0.0
    while t_loop < 4.5:
        assert time.monotonic() < deadline and p.poll() is None, "the run did not get to 4.5 s"
        t_status, when = (float(x) for x in p.stdout.readline().split())
        t_loop = t_status
    p.kill()
    killed_at = time.monotonic()
    p.communicate(timeout=60)
    t_kill_max = t_status + (killed_at - when) + 1e-3  # one cycle: the status is the last cycle's
    rec = recording.read(path)
    assert rec.truncated
    meas = rec.frame("measurement")
    np.testing.assert_array_equal(meas["k"].to_numpy(), np.arange(len(meas)))
    ends = _chunk_ends(path)
    intervals = [b - a for a, b in zip(ends[:-1], ends[1:], strict=True)]
    interval = max(intervals)
    # Chunks close every second of the run (none of a few samples between them: the wall-time close is
    # only for a stalled loop).
    assert 0.99 <= interval < 1.5 and min(intervals) > 0.5, ends
    lost = t_kill_max - float(meas.index[-1])
    assert lost <= 1.0 + max(0.0, interval - 1.0) + 0.01, (lost, interval, t_kill_max, ends)


def test_a_run_stopped_with_ctrl_c_leaves_every_sample_and_the_summary(tmp_path: Path) -> None:
    path = tmp_path / "stopped.mcap"
    p = _start_recording_run(path)
    time.sleep(2.0)
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=60)
    assert p.returncode == 130, err
    stats = json.loads(out)["stats"]
    rec = recording.read(path)
    assert not rec.truncated
    counts, summary = _counts(path)
    assert summary is not None
    assert stats["recording_dropped"] == 0
    assert counts["/pm_axis/measurement"] == stats["cycles"] == len(rec.frame("timing"))


@pytest.mark.parametrize("where", ["exists", "missing/run.mcap", "/proc/pm_axis_run.mcap"])
def test_cli_run_record_to_a_bad_path_is_one_line_and_exit_2(tmp_path: Path, capsys, where: str) -> None:
    from pm_axis.cli import main

    path = Path(where) if where.startswith("/") else tmp_path / where
    if where == "exists":
        path.write_bytes(b"keep me")
    assert main(["run", "rig", "--seconds", "0.01", "--record", str(path), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("pm-axis: error: record:"), err
    if where == "exists":
        assert path.read_bytes() == b"keep me"
        assert main(["run", "rig", "--seconds", "0.01", "--record", str(path), "--force", "--quiet"]) == 0
        assert recording.read(path).source == "runner"


def test_cli_metrics_of_a_runner_recording_shows_the_loops_counters(runner_run, capsys) -> None:
    from pm_axis.cli import main

    _, path, _ = runner_run
    capsys.readouterr()
    assert main(["metrics", str(path)]) == 0
    out = capsys.readouterr().out
    assert "runner: 3000 cycles, 0 overruns, 0 missed deadlines, 0 samples dropped by the recording" in out
