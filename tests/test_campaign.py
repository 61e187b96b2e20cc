"""Campaigns: each run's scenario follows from the campaign's seed and the run's index only, so the table
(every column but wall time) is the same serially, on threads and on a Dask cluster of worker processes;
failed and diverged runs are rows; scaling, presets and the TOML form do what they say."""

import math
import os
import signal
import threading
from concurrent.futures import ThreadPoolExecutor

import pytest

pd = pytest.importorskip("pandas")

from pm_axis import InvalidInput, Scenario  # noqa: E402
from pm_axis import campaign as cp  # noqa: E402
from pm_axis.scenario import CONTROLLER_PRESETS, RIG_FRICTION  # noqa: E402

#: A short rig run (one 1 s move): the campaign machinery, not the controller, is under test.
SHORT = {
    **Scenario.builtin("rig").to_dict(),
    "trajectory": {"x0": 0.155, "p_mean0": 4e5, "moves": [{"start": 0.3, "duration": 0.8, "x": 0.2}]},
    "duration": 1.6,
}


def small() -> cp.Campaign:
    return cp.Campaign(
        SHORT,
        grid={"plant.mass": [20.0, 45.0], "plant.friction": ["x0.5", "x2"]},
        samples={"plant.valve.sonic_conductance": "x0.7..1.3", "controller.observer_bandwidth": {"uniform": [40, 80]}},
        n=2,
        seed=7,
    )


def no_timing(t):
    return t.drop(columns=list(cp.TIMING_COLUMNS))


def test_runs_derive_from_seed_and_index_only():
    a, b = small(), small()
    assert len(a) == 2 * 2 * 2
    assert [j.scenario for j in a.jobs()] == [b.job(i).scenario for i in reversed(range(len(b)))][::-1]
    seeds = {j.varied["sensors.seed"] for j in a.jobs()}
    assert len(seeds) == len(a)  # every run draws its own sensor noise
    other = cp.Campaign(SHORT, grid=a.grid, samples=a.samples, n=2, seed=8)
    assert other.job(3).scenario != a.job(3).scenario
    # the grid's last key runs fastest, each point gets its n samples
    assert [(j.varied["plant.mass"], j.varied["plant.friction factor"]) for j in a.jobs()][:4] == [
        (20.0, 0.5),
        (20.0, 0.5),
        (20.0, 2.0),
        (20.0, 2.0),
    ]
    for j in a.jobs():
        f = j.varied["plant.valve.sonic_conductance factor"]
        assert 0.7 <= f <= 1.3
        base = SHORT["plant"]["valve"]["sonic_conductance"]
        assert j.scenario["plant"]["valve"]["sonic_conductance"] == pytest.approx(base * f)
        assert 40 <= j.scenario["controller"]["observer_bandwidth"] <= 80


def test_a_scaled_keys_column_is_named_for_the_factor_it_holds(tmp_path):
    c = cp.Campaign(
        SHORT,
        grid={"plant.valve.sonic_conductance": ["x1.3"], "plant.mass": [25.0]},
        samples={"plant.friction": "x0.5..2"},
        n=1,
    )
    assert c.varied == ["plant.valve.sonic_conductance factor", "plant.mass", "plant.friction factor", "sensors.seed"]
    assert c.grid_keys == ["plant.valve.sonic_conductance factor", "plant.mass"]
    j = c.job(0)
    assert j.varied["plant.valve.sonic_conductance factor"] == 1.3
    assert "plant.valve.sonic_conductance" not in j.varied
    assert j.scenario["plant"]["valve"]["sonic_conductance"] == pytest.approx(
        1.3 * SHORT["plant"]["valve"]["sonic_conductance"]
    )
    header = cp.CampaignResult(c, []).to_csv(tmp_path / "t.csv").read_text().splitlines()[0]
    assert header.startswith("index,plant.valve.sonic_conductance factor,plant.mass,plant.friction factor,")
    with pytest.raises(InvalidInput, match=r"grid.plant.mass: mixes scale factors"):
        cp.Campaign(SHORT, grid={"plant.mass": ["x1.1", 30.0]})


def test_scaling_a_table_scales_every_member_and_false_stays_off():
    c = cp.Campaign(SHORT, grid={"plant.friction": ["x2"]})
    assert c.job(0).scenario["plant"]["friction"] == {k: 2 * v for k, v in RIG_FRICTION.items()}
    off = cp.Campaign("nominal", grid={"plant.friction": ["x2"]})
    assert off.job(0).scenario["plant"]["friction"] is False
    hyst = Scenario.builtin("rig_hard").to_dict()["plant"]["hysteresis"]
    assert hyst
    scaled = cp.Campaign("rig_hard", grid={"plant.hysteresis": ["x2"]}).job(0).scenario["plant"]["hysteresis"]
    assert scaled["elements"] == hyst["elements"]  # a count, not a magnitude
    assert scaled["force"] == 2 * hyst["force"]


def test_a_campaign_can_fix_the_sensor_seed():
    c = cp.Campaign(SHORT, grid={"sensors.seed": [5]}, n=3)
    assert {j.scenario["sensors"]["seed"] for j in c.jobs()} == {5}


@pytest.mark.parametrize(
    ("kw", "needle"),
    [
        ({"grid": {"plant.mas": [1.0]}}, "grid.plant.mas: unknown scenario key (did you mean plant.mass"),
        ({"grid": {"plant.mass": [-1.0]}}, "grid.plant.mass[0]: must be within"),
        ({"grid": {"controller.observer": ["x2"]}}, "a bool key cannot be scaled"),
        ({"samples": {"plant.mass": {"gamma": [1, 2]}}}, "unknown distribution 'gamma'"),
        ({"samples": {"plant.mass": {"uniform": [3, 1]}}}, "needs lo <= hi"),
        ({"samples": {"plant.mass": "x1..2..3"}}, "x<lo>..<hi>"),
        ({"n": 0}, "campaign.n"),
    ],
)
def test_bad_definitions_name_the_key(kw, needle):
    with pytest.raises(InvalidInput, match=None) as e:
        cp.Campaign(SHORT, **kw)
    assert needle in str(e.value)


def test_a_campaign_reads_from_toml(tmp_path):
    (tmp_path / "base.toml").write_text('name = "mine"\n[plant]\nmass = 35.0\n')
    spec = tmp_path / "c.toml"
    spec.write_text(
        'base = "base.toml"\nn = 2\nseed = 3\n[grid]\n"controller.preset" = ["paper", "tuned"]\n'
        '[samples]\n"plant.friction" = {scale = {log_uniform = [0.5, 2.0]}}\n"plant.mass" = {normal = [30, 2]}\n'
    )
    c = cp.Campaign.from_toml(spec)
    assert len(c) == 4 and c.name == "mine"
    same = cp.Campaign(
        tmp_path / "base.toml",
        grid={"controller.preset": ["paper", "tuned"]},
        samples={"plant.friction": {"scale": {"log_uniform": [0.5, 2.0]}}, "plant.mass": {"normal": [30, 2]}},
        n=2,
        seed=3,
    )
    assert [j.scenario for j in c.jobs()] == [j.scenario for j in same.jobs()]
    assert c.job(3).scenario["controller"]["horizon"] == CONTROLLER_PRESETS["tuned"]["horizon"]
    assert c.job(0).scenario["plant"]["friction"] is False  # the base has none: scaled, it stays off


def test_failed_and_diverged_runs_are_rows():
    # a normal mass sample can fall below zero (refused by the schema) and M = 2 with Heun diverges
    c = cp.Campaign(
        SHORT,
        grid={"controller.horizon": [2, 15], "controller.discretisation": ["heun"]},
        samples={"plant.mass": {"normal": [1.0, 2.0]}},
        n=3,
        seed=1,
    )
    t = cp.run(c, "serial", progress=False).table
    assert len(t) == len(c)
    assert set(t["status"]) <= set(cp.STATUSES)
    invalid = t[t["status"] == "invalid"]
    assert len(invalid) and all("plant.mass" in m for m in invalid["message"])
    assert invalid["max_abs_ex_mm"].isna().all()
    assert (t["status"] != "ok").any() and (t["status"] == "ok").any()


def test_the_table_is_the_same_serially_on_threads_and_on_an_executor():
    c = small()
    serial = cp.run(c, "serial", progress=False).table
    threads = cp.run(c, progress=False).table
    with ThreadPoolExecutor(3) as ex:
        pool = cp.run(c, ex, progress=False).table
    assert list(serial.columns[:4]) == [
        "index",
        "plant.mass",
        "plant.friction factor",
        "plant.valve.sonic_conductance factor",
    ]
    assert (serial["status"] == "ok").all()
    assert no_timing(serial).equals(no_timing(threads))
    assert no_timing(serial).equals(no_timing(pool))
    # a row is the run of its scenario alone
    alone = cp.run_one(5, c.job(5).scenario)
    assert alone["max_abs_ex_mm"] == serial.loc[5, "max_abs_ex_mm"]


def test_the_table_is_the_same_on_a_dask_cluster_of_two_processes():
    distributed = pytest.importorskip("distributed")
    c = small()
    serial = cp.run(c, "serial", progress=False).table
    with (
        distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cl,
        distributed.Client(cl) as client,
    ):
        dask = cp.run(c, client, progress=False).table
    assert no_timing(serial).equals(no_timing(dask))


def test_results_write_csv_and_parquet_and_draw(tmp_path):
    r = cp.run(small(), "serial", progress=False)
    back = pd.read_csv(r.to_csv(tmp_path / "r.csv"))
    assert list(back.columns) == list(r.table.columns)
    assert back["max_abs_ex_mm"].tolist() == pytest.approx(r.table["max_abs_ex_mm"].tolist())
    pytest.importorskip("pyarrow")
    pq = pd.read_parquet(r.to_parquet(tmp_path / "r.parquet"))
    assert pq["status"].tolist() == r.table["status"].tolist()
    w = r.worst("plant.mass", "plant.friction")
    worst = r.table.query("`plant.mass` == 45 and `plant.friction factor` == 2")["max_abs_ex_mm"].max()
    assert w.loc[2.0, 45.0] == worst
    pytest.importorskip("matplotlib")
    r.heatmap("plant.mass", "plant.friction", path=tmp_path / "h.png")
    r.plot("plant.mass", "max_abs_ex_mm", hue="plant.friction", path=tmp_path / "p.png")
    assert (tmp_path / "h.png").stat().st_size > 0 and (tmp_path / "p.png").stat().st_size > 0


def test_ctrl_c_keeps_the_finished_rows_and_stops_the_running_ones():
    c = cp.Campaign("rig", n=8, seed=1)  # the paper's 31 s trajectory: long runs
    done = threading.Event()

    def interrupt():
        done.wait(30)
        os.kill(os.getpid(), signal.SIGINT)

    t = threading.Thread(target=interrupt)
    t.start()
    with pytest.raises(cp.CampaignInterrupted) as e:
        with ThreadPoolExecutor(2) as ex:
            orig = ex.submit

            def submit(fn, *a, **k):
                f = orig(fn, *a, **k)
                f.add_done_callback(lambda _: done.set())
                return f

            ex.submit = submit  # type: ignore[method-assign]
            cp.run(c, ex, progress=False)
    t.join()
    r = e.value.result
    assert r.interrupted and 1 <= len(r.table) < len(c)
    assert (r.table["status"] == "ok").all() and not r.table["max_abs_ex_mm"].isna().any()


def test_the_tuned_preset_and_keys_beside_it():
    tuned = Scenario.from_dict({"controller": {"preset": "tuned", "horizon": 12}}).to_dict()["controller"]
    for k, v in CONTROLLER_PRESETS["tuned"].items():
        assert tuned[k] == (12 if k == "horizon" else v)
    given = Scenario.from_dict({"controller": {"preset": "tuned", "horizon": 12}})
    back = given.replace(controller={"preset": "paper"})
    c = back.to_dict()["controller"]
    assert c["horizon"] == 12 and c["discretisation"] == CONTROLLER_PRESETS["paper"]["discretisation"]
    with pytest.raises(InvalidInput, match="controller.preset"):
        Scenario.from_dict({"controller": {"preset": "fast"}})


def test_the_tuned_preset_meets_the_targets_on_rig():
    m = cp.run_one(0, Scenario.builtin("rig").replace(controller={"preset": "tuned"}, record_interval=0.0).to_dict())
    assert m["status"] == "ok"
    assert m["max_abs_ex_mm"] <= 0.3
    assert m["max_abs_ep_bar"] <= 0.05 and m["ss_abs_ex_mm"] <= 0.1 and m["ss_abs_ep_bar"] <= 0.02
    assert not math.isnan(m["rms_ex_mm"])


def test_the_tuned_preset_halves_the_paper_settings_error_on_rig_hard():
    def max_ex(preset):
        s = Scenario.builtin("rig_hard").replace(controller={"preset": preset}, record_interval=0.0)
        m = cp.run_one(0, s.to_dict())
        assert m["status"] == "ok"
        return m["max_abs_ex_mm"]

    assert max_ex("tuned") <= 0.5 * max_ex("paper")


def _factors(values):
    return [float(str(v).lstrip("x")) for v in values]


def test_tunes_held_out_cases_lie_inside_and_outside_the_training_box():
    from pm_axis import tune

    for k, train in tune.TRAINING.items():
        lo, hi = min(_factors(train)), max(_factors(train))
        assert all(lo < v < hi for v in _factors(tune.HELD_OUT[k])), k
        assert all(v < lo or v > hi for v in _factors(tune.OUTSIDE[k])), k
    assert "mass 15 and 50 kg, valve x0.6 and x1.4" in tune._points_text(tune.OUTSIDE)


def test_robustness_worst_off_the_corners_leaves_out_the_training_cases():
    import itertools

    from pm_axis import robustness, tune

    grid = [_factors(v) for v in robustness.GRID.values()]
    table = pd.DataFrame(list(itertools.product(*grid)), columns=robustness.COLUMNS)
    off = robustness.off_corners(table)
    assert len(table) - len(off) == 8
    corners = set(itertools.product(*(_factors(v) for v in tune.TRAINING.values())))
    assert corners == set(map(tuple, table.drop(off.index).to_numpy().tolist()))
