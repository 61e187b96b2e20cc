"""Recordings of `simulate` (docs/recording.md): read by the upstream `mcap` reader, read back by
`pm_axis.recording` with the same metrics as the run, and the bad inputs refused with one clear error."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import pm_axis
from pm_axis import InvalidInput, recording

mcap_reader = pytest.importorskip("mcap.reader")

DT = 0.001


def _scenario(interval: float = DT) -> pm_axis.Scenario:
    return pm_axis.Scenario.builtin("rig").replace(duration=3.0, record_interval=interval)


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> tuple[pm_axis.SimResult, Path]:
    path = tmp_path_factory.mktemp("rec") / "run.mcap"
    return pm_axis.simulate(_scenario(), record=path), path


def test_the_upstream_reader_validates_every_crc_and_none_is_zero(run) -> None:
    _, path = run
    from mcap.records import DataEnd, Footer
    from mcap.stream_reader import StreamReader

    with path.open("rb") as fh:
        messages = sum(1 for _ in mcap_reader.make_reader(fh, validate_crcs=True).iter_messages())
    assert messages > 0
    with path.open("rb") as fh:
        records = list(StreamReader(fh, validate_crcs=True).records)
    data_end = next(r for r in records if isinstance(r, DataEnd))
    footer = next(r for r in records if isinstance(r, Footer))
    assert data_end.data_section_crc != 0 and footer.summary_crc != 0


def test_a_damaged_chunk_is_one_clear_error(run, tmp_path: Path) -> None:
    _, path = run
    b = bytearray(path.read_bytes())
    # The first chunk record (opcode 0x06) after the magic; its CRC follows start, end and size.
    at = 8
    while b[at] != 0x06:
        at += 9 + int.from_bytes(b[at + 1 : at + 9], "little")
    bad, huge = bytearray(b), bytearray(b)
    bad[at + 33] ^= 0xFF
    huge[at + 25 : at + 33] = (64 << 30).to_bytes(8, "little")
    for name, data, why in (("bad.mcap", bad, "CRC-32 does not match"), ("huge.mcap", huge, "declares")):
        (tmp_path / name).write_bytes(bytes(data))
        with pytest.raises(InvalidInput, match=why):
            recording.read(tmp_path / name)


def test_upstream_reader_finds_every_topic_a_schema_each_and_one_message_per_sample(run) -> None:
    res, path = run
    with path.open("rb") as fh:
        reader = mcap_reader.make_reader(fh)
        summary = reader.get_summary()
        assert summary is not None
        topics = {c.topic: c for c in summary.channels.values()}
        assert set(topics) == {t[0] for t in recording.TOPICS}
        for c in topics.values():
            schema = summary.schemas[c.schema_id]
            assert schema.encoding == "jsonschema" and c.message_encoding == "json"
            props = json.loads(schema.data)["properties"]
            topic = next(t for t in recording.TOPICS if t[0] == c.topic)
            assert list(props) == [f[0] for f in topic[3]]
        counts: dict[str, int] = {}
        for _, channel, message in reader.iter_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            assert json.loads(message.data)["t"] is not None
    n = len(res.t)
    for name in ("measurement", "command", "reference", "controller", "truth"):
        assert counts[f"/pm_axis/{name}"] == n
    # The NMPC runs every t_s = 5 Dt; the supervisor is off in `rig`.
    assert counts["/pm_axis/nmpc"] == len(range(0, n, 5))
    assert "/pm_axis/supervisor" not in counts
    assert summary.statistics is not None and summary.statistics.message_count == sum(counts.values())


def test_metrics_recomputed_from_the_samples_equal_the_run_and_are_stored(run) -> None:
    res, path = run
    rec = recording.read(path)
    assert not rec.truncated
    assert rec.stored_metrics == res.metrics
    again = rec.metrics()
    for k, v in res.metrics.items():
        if isinstance(v, bool):
            assert again[k] == v, k
        else:
            assert again[k] == pytest.approx(v, rel=1e-12, abs=0.0), k


def test_the_stored_scenario_is_a_scenario_file_that_runs_the_same_run_again(run, tmp_path: Path) -> None:
    res, path = run
    with path.open("rb") as fh:
        meta = {m.name: dict(m.metadata) for m in mcap_reader.make_reader(fh).iter_metadata()}
    text = meta["pm_axis.run"]["scenario"]
    assert text.startswith('name = "rig"')  # TOML text, the keys of a scenario file
    (tmp_path / "again.toml").write_text(text)
    again = pm_axis.simulate(pm_axis.Scenario.from_toml(tmp_path / "again.toml"))
    assert again.metrics == res.metrics
    assert recording.read(path).scenario.resolved() == _scenario().resolved()


def test_frames_equal_the_result_arrays(run) -> None:
    res, path = run
    rec = recording.read(path)
    truth, cmd, ref = rec.frame("truth"), rec.frame("/pm_axis/command"), rec.frame("reference")
    np.testing.assert_array_equal(truth.index.to_numpy(), res.t)
    for col, arr in (("x", res.x), ("v", res.v), ("p_l", res.p_l), ("p_r", res.p_r)):
        np.testing.assert_array_equal(truth[col].to_numpy(), arr)
    np.testing.assert_array_equal(cmd["s_l"].to_numpy(), res.valve_l)
    np.testing.assert_array_equal(cmd["s_r"].to_numpy(), res.valve_r)
    np.testing.assert_array_equal(ref["x_d"].to_numpy(), res.x_ref)
    np.testing.assert_array_equal(ref["p_mean_d"].to_numpy(), res.p_mean_ref)
    ctrl = rec.frame("controller")
    np.testing.assert_array_equal(ctrl["p_l_des"].to_numpy(), res.extra["p_l_des"])
    np.testing.assert_array_equal(ctrl["f_hat"].to_numpy(), res.f_hat)
    meas = rec.frame("measurement")
    np.testing.assert_array_equal(meas["k"].to_numpy(), np.arange(len(res.t)))
    # The measurement is the truth through the sensors: close, not equal.
    assert np.max(np.abs(meas["x_s"].to_numpy() - res.x)) < 1e-3
    assert not np.array_equal(meas["x_s"].to_numpy(), res.x)
    assert rec.scenario.resolved() == _scenario().resolved()
    assert rec.version == pm_axis.__version__


def test_to_rigdata_holds_the_measurements_and_commands(run) -> None:
    res, path = run
    rec = recording.read(path)
    rd = rec.to_rigdata()
    meas = rec.frame("measurement")
    np.testing.assert_array_equal(rd.x, meas["x_s"].to_numpy())
    np.testing.assert_array_equal(rd.s_l, res.valve_l)
    assert rd.purpose == "closed_loop" and rd.name == path.stem  # no program in the meta: any closed-loop run


def test_a_coarser_interval_still_reports_the_runs_metrics(tmp_path: Path) -> None:
    res = pm_axis.simulate(_scenario(0.01), record=tmp_path / "coarse.mcap")
    rec = recording.read(tmp_path / "coarse.mcap")
    assert rec.stored_metrics == res.metrics
    assert len(rec.frame("measurement")) == len(res.t)


def test_a_truncated_file_reads_up_to_its_last_chunk_and_says_so(run, tmp_path: Path) -> None:
    res, path = run
    data = path.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    rec = recording.read(cut)
    assert rec.truncated and rec.stored_metrics is None
    meas = rec.frame("measurement")
    # Whole chunks of 1000 samples (1 s at 1 kHz) each: at least one, fewer than all.
    assert 1000 <= len(meas) < len(res.t)
    np.testing.assert_array_equal(meas.index.to_numpy(), res.t[: len(meas)])


def test_a_file_cut_before_its_first_chunk_holds_no_samples_and_is_refused(run, tmp_path: Path) -> None:
    _, path = run
    data = path.read_bytes()
    cut = tmp_path / "early.mcap"
    # The header, schemas, channels and the run's metadata (a few kB), and part of the first chunk (1 s of
    # samples, some 200 kB).
    at = data.index(b"pm_axis.run")
    cut.write_bytes(data[: at + 20000])
    with pytest.raises(InvalidInput, match="holds no samples \\(cut short before its first complete chunk\\)"):
        recording.read(cut)


def test_an_existing_file_is_kept_without_force_and_replaced_with_it(tmp_path: Path) -> None:
    path = tmp_path / "old.mcap"
    path.write_bytes(b"keep me")
    with pytest.raises(InvalidInput, match="exists"):
        pm_axis.simulate(_scenario(), record=path)
    assert path.read_bytes() == b"keep me"
    pm_axis.simulate(_scenario(0.01), record=path, force=True)
    assert not recording.read(path).truncated


@pytest.mark.parametrize(
    ("where", "match"),
    [("missing/run.mcap", "folder .* does not exist"), ("/proc/pm_axis_run.mcap", "cannot write")],
)
def test_a_path_that_cannot_be_written_is_refused_before_the_run(tmp_path: Path, where: str, match: str) -> None:
    path = tmp_path / where if not where.startswith("/") else Path(where)
    with pytest.raises(InvalidInput, match=match):
        pm_axis.simulate(_scenario(), record=path)
    assert not path.exists()


def test_recording_needs_a_record_interval(tmp_path: Path) -> None:
    with pytest.raises(InvalidInput, match="record_interval"):
        pm_axis.simulate(_scenario(0.0), record=tmp_path / "r.mcap")


def test_files_that_are_not_pm_axis_recordings_are_refused(tmp_path: Path) -> None:
    from mcap_files import other_programs_recording

    with pytest.raises(InvalidInput, match="does not exist"):
        recording.read(tmp_path / "none.mcap")
    text = tmp_path / "notes.mcap"
    text.write_text("not a recording\n")
    with pytest.raises(InvalidInput, match="not an MCAP file"):
        recording.read(text)
    other = other_programs_recording(tmp_path / "other.mcap")
    with pytest.raises(InvalidInput, match="without pm-axis topics"):
        recording.read(other)


def test_with_arrays_off_the_samples_are_only_written(tmp_path: Path) -> None:
    res = pm_axis.simulate(_scenario(), record=tmp_path / "only.mcap", arrays=False)
    assert len(res.t) == 0 and len(res.x) == 0
    rec = recording.read(tmp_path / "only.mcap")
    assert len(rec.frame("measurement")) == 3000
    assert rec.stored_metrics == res.metrics


def test_a_directory_is_named_as_one_not_as_missing(run, tmp_path: Path) -> None:
    _, path = run
    with pytest.raises(InvalidInput, match=r"is a directory, not an MCAP file \(it holds run\.mcap\)"):
        recording.read(path.parent)
    with pytest.raises(InvalidInput, match="is a directory, not an MCAP file$"):
        recording.read(tmp_path)
    with pytest.raises(InvalidInput, match="does not exist"):
        recording.read(tmp_path / "missing.mcap")


def test_a_file_missing_only_its_last_byte_reads_as_cut_short(run, tmp_path: Path) -> None:
    res, path = run
    cut = tmp_path / "last.mcap"
    cut.write_bytes(path.read_bytes()[:-1])
    rec = recording.read(cut)
    # Every sample is there, but the file did not end as a closed recording does: it says so.
    assert rec.truncated and len(rec.frame("measurement")) == len(res.t)
    assert not recording.read(path).truncated
