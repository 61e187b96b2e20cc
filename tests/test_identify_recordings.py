"""Identification from recordings (issue 21): closed-loop runs of a free carriage alone, what the runner records
with `SimIO` on `rig` (no load cell, no held carriage), give through `identify_rig` and `pm-axis identify fit`
the force map's part that F_l - F_r holds and the friction, the mass fixed, no valve or volume map; and a
controller model as good as the CSV route's: on `rig` max |e_x| 0.426 mm with it (seed 300; 0.423 mm at the
demo's seed 0; at most 0.6 mm asked; the datasheet model 1.056 mm, the true force map 0.424 mm, the CSV route
0.426 mm).

The closed-loop programs run on `virtual_rig` (the measurement chain `SimIO` has) where the runner cannot
record yet; the runner's own recordings are checked when `Runner` takes ``record=``."""

from __future__ import annotations

import dataclasses
import tomllib
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("scipy")
pytest.importorskip("mcap")
pytest.importorskip("pandas")

import pm_axis  # noqa: E402
from pm_axis import InvalidInput, identify, recording  # noqa: E402
from pm_axis.cli import main  # noqa: E402
from pm_axis.identify import _model  # noqa: E402
from pm_axis.identify.compare import closed_loop, force_difference_error  # noqa: E402
from pm_axis.identify.fit_force_motion import odd_part  # noqa: E402

TRUE_MAP = _model.plant_force_map("martens")  # rig's plant; the rest of rig's plant is the datasheet's
TRUE_FRICTION = {"coulomb": 15.0, "static": 20.0, "stribeck_velocity": 0.02, "viscous": 50.0}
#: The noise seeds of the coverage test (fixed: the test is deterministic); the first one's model is checked in closed
#: loop and against the plant's force difference.
SEEDS = range(300, 320)


def _closed_loop_programs() -> list[identify.Program]:
    return [p for p in identify.experiments() if p.kind == "closed_loop"]


def _max_ex(model: dict) -> float:
    """rig's max |e_x| (mm) with ``model`` as the controller's model, every other setting rig's."""
    sc = pm_axis.Scenario.builtin("rig").replace(controller={"model": model})
    return float(pm_axis.simulate(sc).metrics["max_abs_ex_mm"])


@pytest.fixture(scope="module")
def seeds() -> list[identify.RigModel]:
    progs = _closed_loop_programs()
    return [identify.identify_rig(identify.virtual_rig("rig", progs, seed=s)) for s in SEEDS]


def test_closed_loop_runs_alone_give_a_controller_model_as_good_as_the_csv_route(seeds) -> None:
    model = seeds[0]
    d = model.to_dict()
    assert model.from_motion and set(d) == {"force_map", "mass", "friction"}, d.keys()
    assert d["mass"] == 30.0 and isinstance(model.mass, float)
    assert set(model.fits) == {"force_map", "friction"}
    text = model.summary()
    for what in ("force_map: from closed-loop motion alone", "mass: 30 kg, fixed", "volume_map: not identified"):
        assert f"note: {what}" in text, text
    assert "note: valve: not identified" in text and model.warnings() == []
    after = _max_ex(d)
    assert after <= 0.6, f"rig with the model from closed-loop runs: {after:.3f} mm"
    rows = {name: (before, after) for name, before, after in closed_loop(model)}
    assert rows["rig"][0] > 1.0 and rows["rig"][1] == pytest.approx(after)
    assert rows["rig_no_observer"][1] < rows["rig_no_observer"][0]  # the observer's work done by the model


def test_the_force_difference_is_the_plants_over_the_working_range(seeds) -> None:
    """F_l - F_r of the fitted map against the plant's, every position and each pressure on its own over the
    working range: 0.12 % of the largest |F_l - F_r| (seed 300; the datasheet map's is off by 11.5 %)."""
    fitted = seeds[0].to_dict()["force_map"]
    err = force_difference_error(fitted, TRUE_MAP)
    assert err < 0.01, f"force difference error {err:.3%}"
    assert force_difference_error(_model.plant_force_map("datasheet"), TRUE_MAP) > 0.1
    fbar = np.array(fitted["fbar"])
    assert np.allclose(fbar, TRUE_MAP["fbar"], rtol=0.05, atol=1e-4)
    assert np.allclose(odd_part(fitted["f"]), odd_part(TRUE_MAP["f"]), rtol=0.05)
    # the even part of f about mid-stroke is the datasheet's: not identifiable from motion
    half = _model.DL_MAX / 2
    even = [np.polyval(m["f"][::-1], half) for m in (fitted, _model.plant_force_map("datasheet"))]
    assert even[0] == pytest.approx(even[1])


def test_standard_errors_cover_the_truth_over_many_seeds(seeds) -> None:
    """(fit - true) / std error over the seeds, for what motion determines (Fbar's coefficients, f's odd part
    g1, g3, the friction): spread 0.7..1.4, at least 90 % of |z| below 2, mean within 3 standard errors of 0,
    as for the CSV route's fits."""
    odd = np.array([odd_part(e) for e in np.eye(4)]).T  # (g1, g3) = odd @ f, linear
    pick = np.zeros((6, 8))
    pick[:4, :4] = np.eye(4)
    pick[4:, 4:] = odd
    true = {
        "force_map": np.concatenate([TRUE_MAP["fbar"], odd_part(TRUE_MAP["f"])]),
        "friction": np.array(list(TRUE_FRICTION.values())),
    }
    for fit, names in (("force_map", ["fbar0", "fbar1", "fbar2", "fbar3", "g1", "g3"]), ("friction", None)):
        zs = []
        for m in seeds:
            f = m.fits[fit]
            a = pick if fit == "force_map" else np.eye(4)
            zs.append((a @ f.values - true[fit]) / np.sqrt(np.diag(a @ f.covariance @ a.T)))
        z = np.array(zs)
        names = names or seeds[0].fits[fit].names
        spread = dict(zip(names, z.std(axis=0).round(2), strict=True))
        mean = dict(zip(names, z.mean(axis=0).round(2), strict=True))
        inside = float(np.mean(np.abs(z) < 2))
        where = f"{fit}: z spreads {spread}, means {mean}, |z| < 2 in {inside:.0%}"
        assert all(0.7 <= s <= 1.4 for s in spread.values()) and inside >= 0.9, where
        assert all(abs(v) <= 3 / np.sqrt(len(z)) for v in mean.values()), where


def test_runs_at_one_mean_pressure_do_not_excite_the_force_map() -> None:
    progs = [p for p in _closed_loop_programs() if p.purpose != "closed_loop"]  # friction and mass: 4 bar
    data = identify.virtual_rig("rig", progs, seed=1)
    with pytest.raises(InvalidInput, match="do not excite the force map: their mean pressures"):
        identify.identify_rig(data)


# ---- recordings and the command line -----------------------------------------------------------------------

#: A closed-loop run like the sweeps: moves over the stroke while the mean pressure moves (rig's trajectory keys).
SWEEP = {
    "x0": 0.155,
    "p_mean0": 4.1e5,
    "moves": [
        {"start": 0.3, "duration": 0.9, "x": 0.03},
        {"start": 0.75, "duration": 1.0, "p_mean": 4.5e5},
        {"start": 1.5, "duration": 1.1, "x": 0.28},
        {"start": 2.1, "duration": 1.0, "p_mean": 3.75e5},
        {"start": 2.9, "duration": 0.7, "x": 0.08},
        {"start": 3.3, "duration": 1.0, "p_mean": 5.0e5},
        {"start": 3.9, "duration": 0.6, "x": 0.23},
        {"start": 4.8, "duration": 0.5, "x": 0.155},
    ],
}


def _run(capsys: pytest.CaptureFixture[str], argv: list[str]) -> tuple[int, str, str]:
    try:
        code = main(argv)
    except SystemExit as e:  # argparse's own errors
        code = int(e.code or 0)
    out = capsys.readouterr()
    return code, out.out, out.err


def _error(capsys: pytest.CaptureFixture[str], argv: list[str]) -> str:
    code, _, err = _run(capsys, argv)
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and lines[0].startswith("pm-axis: error: "), (code, err)
    return lines[0]


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A folder with a `simulate` recording of rig on a sweep (every inner sample) and the mass run as CSV."""
    folder = tmp_path_factory.mktemp("recorded")
    sc = pm_axis.Scenario.builtin("rig").replace(trajectory=SWEEP, duration=5.6, record_interval=1e-3)
    pm_axis.simulate(sc, record=folder / "sweep_rig.mcap")
    mass = [p for p in _closed_loop_programs() if p.purpose == "mass"]
    for d in identify.virtual_rig("rig", mass, seed=3):
        d.to_csv(folder / f"{d.name}.csv")
    return folder


def test_a_recording_reads_as_a_closed_loop_run_named_by_its_program(recorded: Path) -> None:
    rec = recording.read(recorded / "sweep_rig.mcap")
    assert rec.meta == {}
    rd = rec.to_rigdata()
    assert (rd.name, rd.purpose) == ("sweep_rig", "closed_loop")  # simulate stores no program
    named = dataclasses.replace(rec, meta={"program": "sweep_030_280mm", "purpose": "closed_loop"}).to_rigdata()
    assert (named.name, named.purpose) == ("sweep_030_280mm", "closed_loop")
    mass = dataclasses.replace(rec, meta={"program": "mass", "purpose": "mass"})
    assert (mass.to_rigdata().purpose, mass.to_rigdata("friction", "f").purpose) == ("mass", "friction")


def test_fit_reads_recordings_beside_csv_files(recorded: Path, tmp_path: Path, capsys) -> None:
    out, fig = tmp_path / "model.toml", tmp_path / "report.png"
    again = recorded / "sweep_rig.mcap"  # given again beside its folder: read once
    code, text, err = _run(
        capsys, ["identify", "fit", str(recorded), str(again), "--out", str(out), "--report", str(fig)]
    )
    assert code == 0, err
    model = tomllib.loads(out.read_text())
    assert set(model) == {"force_map", "mass", "friction"} and model["mass"] == 30.0
    assert "note: valve: not identified" in text and "note: volume_map: not identified" in text
    assert "warning" not in err and fig.stat().st_size > 10_000
    assert force_difference_error(model["force_map"], TRUE_MAP) < 0.01
    assert _max_ex(model) <= 0.6
    code, _, err = _run(capsys, ["identify", "fit", str(again), "--out", str(out), "--section", "controller.model"])
    assert code == 0  # one recording alone: the Stribeck peak barely seen, and the warning says so
    assert "pm-axis: warning: friction: " in err and "[controller.model]" in out.read_text()


def test_bad_recordings_and_paths_are_one_line_and_exit_2(tmp_path: Path, capsys) -> None:
    from mcap_files import other_programs_recording

    out = str(tmp_path / "m.toml")
    text = tmp_path / "notes.mcap"
    text.write_text("not a recording\n")
    assert "is not an MCAP file" in _error(capsys, ["identify", "fit", str(text), "--out", out])
    (tmp_path / "other").mkdir()
    other = other_programs_recording(tmp_path / "other" / "other.mcap")
    assert "without pm-axis topics" in _error(capsys, ["identify", "fit", str(other.parent), "--out", out])
    notes = tmp_path / "notes.txt"
    notes.write_text("x")
    assert "neither a folder" in _error(capsys, ["identify", "fit", str(notes), "--out", out])
    (tmp_path / "texts").mkdir()
    (tmp_path / "texts" / "a.txt").write_text("x")
    assert "no *.csv experiment files or *.mcap" in _error(
        capsys, ["identify", "fit", str(tmp_path / "texts"), "--out", out]
    )
    still = tmp_path / "still.mcap"
    pm_axis.simulate(pm_axis.Scenario.builtin("rig").replace(trajectory={"moves": []}, duration=1.0), record=still)
    assert "usable windows" in _error(capsys, ["identify", "fit", str(still), "--out", out])
    assert not Path(out).exists()


# ---- the runner's recordings ---------------------------------------------------------------------------------


def _play(prog: identify.Program, path: Path, seed: int) -> None:
    """Play a closed-loop program with the runner on rig's `SimIO`, recording every cycle with the program's name
    and purpose."""
    sc, ctrl = identify.closed_loop_setup("rig", prog, seed=seed)
    meta = {"program": prog.name, "purpose": prog.purpose}
    runner = pm_axis.Runner(ctrl, pm_axis.SimIO(sc), ctrl.inner_sample_time, record=path, record_meta=meta)
    runner.run(prog.duration)


def test_closed_loop_setup_starts_the_plant_where_the_program_starts() -> None:
    prog = next(p for p in _closed_loop_programs() if p.name == "friction_080mm_s")
    sc, ctrl = identify.closed_loop_setup("rig", prog, seed=3)
    assert sc["duration"] == pytest.approx(prog.duration) and sc["sensors"]["seed"] == 3
    start = ctrl.start_state()
    assert start[0] == pytest.approx(prog.columns["x_ref"][0])
    res = pm_axis.simulate(sc)  # what SimIO starts from: simulate's start
    assert (res.x[0], res.p_l[0], res.p_r[0]) == pytest.approx(tuple(start[[0, 2, 3]]))
    bench = next(p for p in identify.experiments() if p.kind == "bench")
    with pytest.raises(InvalidInput, match="only closed-loop programs run on a free carriage"):
        identify.closed_loop_setup("rig", bench)


def test_programs_played_by_the_runner_and_recorded_fit_a_model_as_good(tmp_path: Path, capsys) -> None:
    """The loop closes: every closed-loop program of `pm-axis identify experiments` (the sweeps, the friction
    runs, the acceleration run) played by the runner with SimIO on rig, recorded, fitted by `pm-axis identify
    fit`, gives a controller model within 0.6 mm."""
    progs = _closed_loop_programs()
    for i, prog in enumerate(progs):
        _play(prog, tmp_path / f"{prog.name}.mcap", seed=i + 1)
    rd = recording.read(tmp_path / f"{progs[0].name}.mcap").to_rigdata()
    assert (rd.name, rd.purpose) == (progs[0].name, progs[0].purpose)
    out = tmp_path / "model.toml"
    code, text, err = _run(capsys, ["identify", "fit", str(tmp_path), "--out", str(out)])
    assert code == 0, err
    model = tomllib.loads(out.read_text())
    assert set(model) == {"force_map", "mass", "friction"}
    assert force_difference_error(model["force_map"], TRUE_MAP) < 0.01
    assert _max_ex(model) <= 0.6
