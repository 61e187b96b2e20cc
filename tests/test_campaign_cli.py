"""`pm-axis campaign`: a TOML campaign to a table (failed runs are rows, exit 0), its option rules and
its one-line errors."""

import pytest

pd = pytest.importorskip("pandas")

from pm_axis.cli import main  # noqa: E402

SPEC = """
n = 2
seed = 5
[base]
name = "short"
duration = 1.6
trajectory = {x0 = 0.155, p_mean0 = 4e5, moves = [{start = 0.3, duration = 0.8, x = 0.2}]}
[grid]
"plant.mass" = [20.0, 45.0]
"controller.horizon" = [2, 15]
"controller.discretisation" = ["heun"]
"""


def test_a_campaign_writes_its_table_with_failed_runs_as_rows(tmp_path, capsys):
    spec = tmp_path / "c.toml"
    spec.write_text(SPEC)
    out = tmp_path / "r.csv"
    assert main(["campaign", str(spec), "--out", str(out), "--workers", "2", "--quiet"]) == 0
    t = pd.read_csv(out)
    assert len(t) == 8
    assert list(t.columns[:4]) == ["index", "plant.mass", "controller.horizon", "controller.discretisation"]
    assert set(t.loc[t["controller.horizon"] == 15, "status"]) == {"ok"}
    assert "8 runs" in capsys.readouterr().out


def test_workers_with_scheduler_is_an_error(tmp_path, capsys):
    spec = tmp_path / "c.toml"
    spec.write_text(SPEC)
    code = main(["campaign", str(spec), "--out", str(tmp_path / "r.csv"), "--workers", "2", "--scheduler", "tcp://h:1"])
    assert code == 2
    err = capsys.readouterr().err
    assert err.startswith("pm-axis: error: --workers and --scheduler exclude each other") and err.count("\n") == 1


def test_a_bad_worker_count_is_an_argument_error(tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        main(["campaign", "c.toml", "--out", str(tmp_path / "r.csv"), "--workers", "0"])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert "--workers: must be in [1, 1024]" in err and err.count("\n") == 1


def test_bad_spec_and_output_name_the_problem(tmp_path, capsys):
    spec = tmp_path / "c.toml"
    spec.write_text('[grid]\n"plant.mas" = [1.0]\n')
    assert main(["campaign", str(spec), "--out", str(tmp_path / "r.csv")]) == 2
    assert "grid.plant.mas: unknown scenario key" in capsys.readouterr().err
    assert main(["campaign", str(spec), "--out", str(tmp_path / "r.txt")]) == 2
    assert "--out" in capsys.readouterr().err
