"""Bad data gets an `InvalidInput` naming the column or the experiment; CSV round trip; the CLI; the end-to-end
path CSV files -> model.toml -> simulate."""

from __future__ import annotations

import argparse
import tomllib
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("scipy")

from identify_common import CUSTOM_PLANT, scenario, short_programs  # noqa: E402

import pm_axis  # noqa: E402
from pm_axis import identify  # noqa: E402
from pm_axis.cli import identify as cli  # noqa: E402


def _arrays(n: int = 50) -> dict[str, np.ndarray]:
    t = np.arange(n) * 1e-3
    return {
        "t": t,
        "x": np.full(n, 0.1),
        "p_l": np.linspace(1e5, 6e5, n),
        "p_r": np.full(n, 1e5),
        "s_l": np.full(n, 0.2),
        "s_r": np.zeros(n),
    }


def test_csv_round_trip_and_arrays(tmp_path: Path) -> None:
    d = identify.virtual_rig("rig", short_programs()[:1], seed=3)[0]
    d.to_csv(tmp_path / "a.csv")
    back = identify.RigData.from_csv(tmp_path / "a.csv")
    assert (back.name, back.purpose, back.muscle) == (d.name, d.purpose, d.muscle)
    for k, v in d.arrays().items():
        np.testing.assert_allclose(back.arrays()[k], v, rtol=1e-9)
    again = identify.RigData.from_arrays(d.name, d.purpose, d.arrays(), muscle=d.muscle)
    assert again.columns == d.columns


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda a: a.pop("p_r"), "column p_r: missing"),
        (lambda a: a["t"].__setitem__(10, a["t"][9]), "column t: time must be strictly increasing"),
        (lambda a: a["x"].__setitem__(5, np.nan), "column x: nan at row 5"),
        (lambda a: a.__setitem__("p_l", a["p_l"] / 1e5), "column p_l: value 1 at row 0"),
        (lambda a: a.__setitem__("x", a["x"] * 1e3), "millimetres"),
        (lambda a: a.__setitem__("t", a["t"] * 1e3), "milliseconds"),
        (lambda a: a.__setitem__("s_l", a["s_l"] * 100), "percent"),
    ],
)
def test_bad_columns_are_named(change: object, message: str) -> None:
    a = _arrays()
    change(a)  # type: ignore[operator]
    with pytest.raises(pm_axis.InvalidInput, match="experiment 'bad'") as e:
        identify.RigData.from_arrays("bad", "valve", a)
    assert message in str(e.value)


def test_pressures_in_bar_name_the_unit() -> None:
    a = _arrays()
    a["p_l"] = a["p_l"] / 1e5
    with pytest.raises(pm_axis.InvalidInput, match="bar"):
        identify.RigData.from_arrays("bad", "valve", a)


def test_csv_without_purpose_is_refused(tmp_path: Path) -> None:
    p = tmp_path / "x.csv"
    p.write_text("t,x,p_l,p_r,s_l,s_r\n0,0.1,1e5,1e5,0,0\n0.001,0.1,1e5,1e5,0,0\n")
    with pytest.raises(pm_axis.InvalidInput, match="purpose: missing"):
        identify.RigData.from_csv(p)
    assert identify.RigData.from_csv(p, purpose="valve").name == "x"


def _force_tests(contractions: tuple[float, ...], n: int) -> list[identify.RigData]:
    out = []
    for c in contractions:
        a = _arrays(n)
        a["x"] = np.full(n, c)
        a["force"] = np.linspace(0.0, 800.0, n)
        out.append(identify.RigData.from_arrays(f"force_{c}", "force_map", a, muscle="l"))
    return out


def test_fits_refuse_too_few_points_and_unexciting_experiments() -> None:
    with pytest.raises(pm_axis.InvalidInput, match="force_map: 4 usable points for 8 parameters"):
        identify.fit_force_map(_force_tests((0.02, 0.1, 0.2, 0.29), 2))
    with pytest.raises(pm_axis.InvalidInput, match="do not excite the cubic map"):
        identify.fit_force_map(_force_tests((0.1, 0.1, 0.1, 0.1), 50))
    a = _arrays()
    a["s_l"] = np.zeros(50)
    idle = identify.RigData.from_arrays("idle_valve", "valve", a)
    with pytest.raises(pm_axis.InvalidInput, match="experiment 'idle_valve': does not excite the valve"):
        identify.fit_valve([idle], identify.fit_volume._NOM)
    held = identify.RigData.from_arrays("held_volume", "volume_map", {**a, "p_l": np.full(50, 3e5)})
    with pytest.raises(pm_axis.InvalidInput, match="experiment 'held_volume': does not excite the volume map"):
        identify.fit_volume_map([held])
    fm = identify.fit_force._model.plant_force_map("martens")
    with pytest.raises(pm_axis.InvalidInput, match="friction: the runs do not excite the friction"):
        one_way = [p for p in short_programs() if p.purpose == "friction"][:1]
        data = identify.virtual_rig("rig", one_way, seed=1)
        d = data[0]
        cut = identify.RigData.from_arrays(d.name, "friction", {k: v[: len(v) // 2] for k, v in d.arrays().items()})
        identify.fit_friction([cut], fm)
    with pytest.raises(pm_axis.InvalidInput, match="no experiment for volume_map, valve, friction, mass"):
        identify.identify_rig(_force_tests((0.02, 0.1, 0.2, 0.29), 50))


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="pm-axis")
    cli.add_parser(p.add_subparsers(dest="command", required=True))
    return p


def _run(argv: list[str]) -> int:
    """The command through the pm-axis CLI's own error handling (one line on stderr, exit code)."""
    from pm_axis.cli import main

    return main(argv)


def test_cli_writes_the_programs(tmp_path: Path) -> None:
    assert _run(["identify", "experiments", "--out", str(tmp_path / "progs")]) == 0
    files = sorted((tmp_path / "progs").glob("*.csv"))
    assert len(files) == len(identify.experiments())
    prog = identify.Program.from_csv(files[0])
    assert prog.kind in ("valve", "bench", "closed_loop") and prog.dt == pytest.approx(1e-3)


def test_csv_files_to_model_toml_to_simulate(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    sc = scenario(CUSTOM_PLANT)
    rec = tmp_path / "recorded"
    rec.mkdir()
    for d in identify.virtual_rig(sc, short_programs(), seed=4):
        d.to_csv(rec / f"{d.name}.csv")
    out, fig = tmp_path / "model.toml", tmp_path / "report.png"
    assert _run(["identify", "fit", str(rec), "--out", str(out), "--report", str(fig)]) == 0
    assert fig.stat().st_size > 10_000
    model = tomllib.loads(out.read_text())
    assert set(model) == set(identify.MODEL_KEYS)
    assert model["mass"] == pytest.approx(34.0, rel=0.03)
    plant = identify.as_plant(model)
    assert plant["volume_map"] == model["volume_map"]
    traj = {"x0": 0.155, "p_mean0": 4e5, "moves": [{"start": 0.2, "duration": 0.6, "x": 0.1}]}
    res = pm_axis.simulate({"plant": plant, "trajectory": traj, "duration": 1.2})
    assert res.scenario["plant"]["mass"] == pytest.approx(model["mass"])
    assert np.all(np.isfinite(res.x)) and abs(res.x[-1] - 0.1) < 2e-3
    assert _run(["identify", "fit", str(tmp_path / "missing"), "--out", str(out)]) == 2
    assert "does not exist" in capsys.readouterr().err
    (tmp_path / "empty").mkdir()
    assert _run(["identify", "fit", str(tmp_path / "empty"), "--out", str(out)]) == 2
    assert "no *.csv" in capsys.readouterr().err


def test_demo_prints_true_against_fitted(capsys: pytest.CaptureFixture[str]) -> None:
    assert _run(["identify", "demo"]) == 0
    text = capsys.readouterr().out
    assert "scenario rig" in text and "friction coulomb" in text and "valve sonic_conductance" in text
