"""The FMI 3.0 FMUs of pm-axis (docs/fmu.md), tested the way modelica/Reference-FMUs tests its own: FMPy
validates each, simulates each alone, and a co-simulation of the controller FMU and the rig FMU in
Gauss-Seidel order at the inner sample time is compared with the reference output, `pm_axis.simulate`
(the true position equal to 1e-9 m at every recorded sample). Then: a saved state replays bit for bit
against a rig the controller was not built for, the step rule, the String parameter, and a C importer
under AddressSanitizer and UndefinedBehaviorSanitizer with bad calls.

The FMU binary is the wheel's (``pm_axis/_fmu/libpm_axis_fmu.so``, which scripts/release.sh puts there). In a
checkout without it the tests build it with cargo (``cargo build --release -p pm_fmu``); with neither they
fail, in CI and elsewhere, unless ``PM_AXIS_FMU_SKIP=1`` says to skip them (never set in CI).
"""

from __future__ import annotations

import ctypes
import os
import re
import shutil
import subprocess
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import pm_axis
from pm_axis import fmu
from pm_axis.cli import main

ROOT = Path(__file__).resolve().parents[1]
FMI3_HEADERS = ROOT / "examples" / "fmu" / "fmi3"
MEASUREMENT = ("x_S", "v_S", "p_l", "p_r")
COMMAND = ("s_l", "s_r")
#: Every fault that the FMUs split between them: on the measurement (rig), the controller's own (NMPC
#: failure, overrun: controller), the plant (rig); the last one drives the supervisor to its safe state.
FAULTS = [
    {"kind": "sensor_dropout", "channel": "x", "start": 2.5, "end": 2.55, "value": 0.0},
    {"kind": "sensor_spike", "channel": "p_l", "start": 4.0, "end": 4.0, "value": 150000.0},
    {"kind": "nmpc_failure", "start": 5.0, "end": 5.2, "value": 0.0},
    {"kind": "overrun", "start": 7.0, "end": 7.02, "value": 0.003},
    {"kind": "leak", "channel": "l", "start": 9.0, "end": 10.0, "value": 2e-9},
    {"kind": "sensor_dropout", "channel": "p_l", "start": 12.0, "end": 12.5, "value": 0.0},
]


def faulty(supervisor: bool) -> pm_axis.Scenario:
    """``rig`` with `FAULTS`, the supervisor on or off (off: a refused measurement keeps the command)."""
    return pm_axis.Scenario.builtin("rig").replace(supervisor={"enabled": supervisor}, faults=FAULTS, name="faulty")


@pytest.fixture(scope="session")
def fmu_binary() -> Path:
    """The FMU binary: the installed one, else one built with cargo in this checkout."""
    try:
        return fmu.library_path()
    except pm_axis.PmAxisError as missing:
        cargo = shutil.which("cargo")
        if cargo is None or not (ROOT / "crates" / "pm_fmu").is_dir():
            if os.environ.get("PM_AXIS_FMU_SKIP") == "1" and os.environ.get("CI") != "true":
                pytest.skip(f"PM_AXIS_FMU_SKIP=1: {missing}")
            pytest.fail(f"no FMU binary and no cargo to build one: {missing}")
        env = dict(os.environ, CARGO_PROFILE_RELEASE_LTO="off", CARGO_PROFILE_RELEASE_CODEGEN_UNITS="16")
        subprocess.run([cargo, "build", "--release", "-q", "-p", "pm_fmu"], cwd=ROOT, env=env, check=True)
        built = ROOT / "target" / "release" / fmu.LIBRARY_NAME
        os.environ[fmu.LIBRARY_ENV] = str(built)
        return fmu.library_path()


@pytest.fixture(scope="session")
def fmus(fmu_binary: Path, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Both FMUs of ``rig``."""
    d = tmp_path_factory.mktemp("fmus")
    return {kind: fmu.export(kind, "rig", d / f"{kind}.fmu") for kind in fmu.KINDS}


class Slave:
    """An FMU instantiated by FMPy's `FMU3Slave`, initialised at t = 0, its value references by name;
    the log messages it sent."""

    def __init__(self, path: Path, name: str, **start: Any) -> None:
        from fmpy import extract, read_model_description
        from fmpy.fmi3 import FMU3Slave

        md = read_model_description(str(path))
        self.md = md
        self.dt = float(md.defaultExperiment.stepSize)
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.messages: list[tuple[int, str]] = []

        def logger(env: Any, status: int, category: bytes, message: bytes) -> None:
            self.messages.append((status, message.decode()))

        self.dir = extract(str(path))
        self.s = FMU3Slave(
            guid=md.guid,
            unzipDirectory=self.dir,
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName=name,
        )
        self.s.instantiate(logMessage=logger)
        for k, v in start.items():
            self.s.setString([self.vr[k]], [v])
        self.s.enterInitializationMode(startTime=0.0)
        self.s.exitInitializationMode()

    def get(self, names: tuple[str, ...]) -> list[float]:
        return list(self.s.getFloat64([self.vr[n] for n in names]))

    def set(self, names: tuple[str, ...], values: list[float]) -> None:
        self.s.setFloat64([self.vr[n] for n in names], values)

    def free(self) -> None:
        self.s.terminate()
        self.s.freeInstance()
        shutil.rmtree(self.dir, ignore_errors=True)


def gauss_seidel(c: Slave, r: Slave, k0: int, k1: int, out: tuple[str, ...] = ("x_true",)) -> np.ndarray:
    """Samples k0 .. k1 - 1 of the pair: the rig's measurement into the controller, the controller's step,
    its command into the rig, the rig's step; the rig's `out` at each sample before its step."""
    rows = np.empty((k1 - k0, len(out)))
    for k in range(k0, k1):
        t = k * c.dt
        y = r.get(MEASUREMENT + out)
        rows[k - k0] = y[4:]
        c.set(MEASUREMENT, y[:4])
        c.s.doStep(t, c.dt)
        r.set(COMMAND, c.get(COMMAND))
        r.s.doStep(t, r.dt)
    return rows


# ---- FMPy: validate, simulate alone --------------------------------------------------------------------


@pytest.mark.parametrize("kind", fmu.KINDS)
def test_fmpy_validates_each_fmu_without_a_problem(fmus: dict[str, Path], kind: str) -> None:
    from fmpy import read_model_description
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(fmus[kind])) == []
    md = read_model_description(str(fmus[kind]))
    assert md.fmiVersion == "3.0" and md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    for v in md.modelVariables:
        assert v.description, v.name
        if v.type == "Float64":
            assert v.unit, v.name
    assert float(md.coSimulation.fixedInternalStepSize) == float(md.defaultExperiment.stepSize) == 1e-3
    with zipfile.ZipFile(fmus[kind]) as z:
        names = set(z.namelist())
        scenario = z.read("resources/scenario.toml").decode()
    assert names == {
        "modelDescription.xml",
        f"binaries/x86_64-linux/pm_axis_{kind}.so",
        "resources/scenario.toml",
        "resources/kind",
    }
    (start,) = [v.start for v in md.modelVariables if v.name == "scenario"]
    assert start == scenario and 'name = "rig"' in scenario


def test_fmpy_simulates_each_fmu_alone(fmus: dict[str, Path]) -> None:
    from fmpy import simulate_fmu

    rig = simulate_fmu(str(fmus["rig"]), stop_time=1.0)
    # Closed valves, the plant at rest at the start state: it stays there; the sensors read it noisily.
    assert rig["time"][-1] == pytest.approx(1.0)
    assert np.all(rig["x_true"] == rig["x_true"][0]) and np.all(rig["v_true"] == 0.0)
    assert 0 < np.std(rig["x_S"]) < 1e-3 and np.all(np.abs(rig["x_S"] - rig["x_true"]) < 1e-2)
    ctrl = simulate_fmu(str(fmus["controller"]), stop_time=1.0)
    # The measurement held at the start state while the reference moves: the commands stay in [-1, 1],
    # the reference is the trajectory's.
    assert np.all(np.abs(ctrl["s_l"]) <= 1) and np.all(np.abs(ctrl["s_r"]) <= 1)
    assert np.all(np.isfinite(ctrl["F_hat"])) and np.any(ctrl["s_l"] != 0.0)
    ref = pm_axis.simulate(pm_axis.Scenario.builtin("rig").replace(duration=1.0))
    # After the step from sample k, x_d is the reference of sample k; simulate records every 5 samples.
    k = np.rint(ctrl["time"][1:] / 1e-3).astype(int) - 1
    every = k % 5 == 0
    assert np.array_equal(ctrl["x_d"][1:][every], ref.x_ref[k[every] // 5])


# ---- the co-simulation against pm_axis.simulate -------------------------------------------------------


@pytest.mark.parametrize("name", ["rig", "rig_hard", "faulty_supervised", "faulty_plain"])
def test_gauss_seidel_cosimulation_reproduces_simulate(fmu_binary: Path, tmp_path: Path, name: str) -> None:
    sc = faulty(name == "faulty_supervised") if name.startswith("faulty") else pm_axis.Scenario.builtin(name)
    c = Slave(fmu.export("controller", sc, tmp_path / "c.fmu"), "controller")
    r = Slave(fmu.export("rig", sc, tmp_path / "r.fmu"), "rig")
    n = round(sc.duration / c.dt)
    rows = gauss_seidel(c, r, 0, n, out=("x_true",))
    level = c.get(("level",))[0]
    c.free(), r.free()
    ref = pm_axis.simulate(sc)
    k = np.rint(ref.t / c.dt).astype(int)
    assert len(k) > 1000 and k[-1] < n
    err = np.abs(rows[k, 0] - ref.x)
    assert err.max() <= 1e-9, f"{name}: |x_true - simulate's x| up to {err.max()} m"
    if name == "faulty_supervised":
        assert ref.metrics["safe_state_entered"] and level == 3.0


def test_a_master_that_saves_at_10_s_and_restores_replays_against_a_rig_of_another_scenario(
    fmu_binary: Path, tmp_path: Path
) -> None:
    # rig_hard's plant with a payload: 45 kg where the controller's model has 30 kg.
    heavy = pm_axis.Scenario.builtin("rig_hard").replace(plant={"mass": 45.0}, name="rig_hard_45kg")
    c = Slave(fmu.export("controller", "rig", tmp_path / "c.fmu"), "controller")
    r = Slave(fmu.export("rig", heavy, tmp_path / "r.fmu"), "rig")
    k10, k14 = round(10.0 / c.dt), round(14.0 / c.dt)
    out = ("x_true", "p_l_true", "x_S")
    gauss_seidel(c, r, 0, k10, out)
    cs, rs = c.s.getFMUState(), r.s.getFMUState()
    cb, rb = c.s.serializeFMUState(cs), r.s.serializeFMUState(rs)
    first = gauss_seidel(c, r, k10, k14, out)
    c.s.setFMUState(cs), r.s.setFMUState(rs)
    second = gauss_seidel(c, r, k10, k14, out)
    c.s.setFMUState(c.s.deserializeFMUState(cb)), r.s.setFMUState(r.s.deserializeFMUState(rb))
    third = gauss_seidel(c, r, k10, k14, out)
    assert np.array_equal(first, second) and np.array_equal(first, third)
    assert np.ptp(first[:, 0]) > 1e-2, "the carriage moves between 10 s and 14 s"
    # The plant is not the controller's: the run is not the controller's own scenario's.
    own = pm_axis.simulate(pm_axis.Scenario.builtin("rig").replace(duration=14.0))
    assert np.abs(first[::5, 0] - own.x[2000:2800]).max() > 1e-4
    for s in (cs, rs):
        (c if s is cs else r).s.freeFMUState(s)
    c.free(), r.free()


# ---- the step rule, the scenario parameter, errors -----------------------------------------------------


def test_a_step_of_n_samples_runs_n_samples_and_another_step_is_an_error_with_a_message(
    fmus: dict[str, Path],
) -> None:
    from fmpy.fmi1 import FMICallException

    a, b = Slave(fmus["rig"], "a"), Slave(fmus["rig"], "b")
    out = ("x_S", "v_S", "p_l", "p_r", "x_true", "p_l_true")
    for s in (a, b):
        s.set(COMMAND, [0.4, -0.3])
    a.s.doStep(0.0, 10 * a.dt)
    for k in range(10):
        b.s.doStep(k * b.dt, b.dt)
    assert a.get(out) == b.get(out) and a.s.getFloat64([0]) == [0.01]
    with pytest.raises(FMICallException):
        a.s.doStep(0.01, 2.5 * a.dt)
    assert "not a whole multiple of the inner sample time" in a.messages[-1][1] and a.messages[-1][0] == 3
    with pytest.raises(FMICallException):
        a.s.doStep(0.02, a.dt)
    assert "is not the FMU's time" in a.messages[-1][1]
    with pytest.raises(FMICallException):
        a.s.getFloat64([99])
    assert "no Float64 variable has value reference 99" in a.messages[-1][1]
    with pytest.raises(FMICallException):
        a.s.setFloat64([a.vr["x_true"]], [0.0])
    assert "not an input" in a.messages[-1][1]
    with pytest.raises(FMICallException):
        a.s.fmi3GetNumberOfContinuousStates(a.s.component, ctypes.byref(ctypes.c_size_t()))
    assert "not supported" in a.messages[-1][1]
    # A command the rig refuses is the core's message (the C ABI's text), and the instance then stops.
    a.set(COMMAND, [1.5, 0.0])
    with pytest.raises(FMICallException):
        a.s.doStep(0.01, a.dt)
    # The same text as the Python and C interfaces' error for that command (the core's message).
    sim = pm_axis._core.SimRig(
        pm_axis.Scenario.builtin("rig").resolved(), list(pm_axis.AxisController("rig").start_state())
    )
    with pytest.raises(pm_axis.InvalidInput) as refused:
        sim.advance(1.5, 0.0)
    assert a.messages[-1][1] == f"fmi3DoStep: at t = 0.01 s: {refused.value}"
    a.set(COMMAND, [0.0, 0.0])
    with pytest.raises(FMICallException):
        a.s.doStep(0.01, a.dt)
    assert "failed before" in a.messages[-1][1]
    a.free(), b.free()


def test_the_scenario_parameter_swaps_the_scenario_without_exporting_again(
    fmus: dict[str, Path], tmp_path: Path
) -> None:
    from fmpy.fmi1 import FMICallException

    hard = fmu.export("rig", "rig_hard", tmp_path / "hard.fmu")
    with zipfile.ZipFile(hard) as z:
        hard_text = z.read("resources/scenario.toml").decode()
    swapped, own = Slave(fmus["rig"], "swapped", scenario=hard_text), Slave(hard, "own")
    plain = Slave(fmus["rig"], "plain")
    out = ("x_S", "p_l", "x_true")
    for s in (swapped, own, plain):
        s.set(COMMAND, [0.5, -0.5])
        s.s.doStep(0.0, 200 * s.dt)
    assert swapped.get(out) == own.get(out) != plain.get(out)
    assert swapped.s.getString([1000]) == [hard_text]
    with pytest.raises(FMICallException):
        swapped.s.setString([1000], ['name = "x"'])
    assert "fixed parameter" in swapped.messages[-1][1]
    for s in (swapped, own, plain):
        s.free()


def test_a_wrong_instantiation_token_is_refused_with_a_message(fmus: dict[str, Path]) -> None:
    from fmpy import extract, read_model_description
    from fmpy.fmi3 import FMU3Slave

    md = read_model_description(str(fmus["rig"]))
    messages: list[str] = []
    s = FMU3Slave(
        guid="pm-axis/0.0.0/rig/0000000000000000",
        unzipDirectory=extract(str(fmus["rig"])),
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName="wrong",
    )
    with pytest.raises(Exception, match="Failed to instantiate"):
        s.instantiate(logMessage=lambda env, status, cat, msg: messages.append(msg.decode()))
    assert messages and "is not this FMU's" in messages[-1] and md.guid in messages[-1]


def test_the_export_is_reproducible_and_refuses_bad_kinds(fmu_binary: Path, tmp_path: Path) -> None:
    assert (fmu.export("controller", "rig", tmp_path / "a.fmu").stat().st_mode & 0o777) == 0o644
    a = (tmp_path / "a.fmu").read_bytes()
    b = fmu.export("controller", "rig", tmp_path / "b.fmu").read_bytes()
    assert a == b
    with pytest.raises(pm_axis.InvalidInput, match="kind"):
        fmu.export("plant", "rig", tmp_path / "c.fmu")
    assert not (tmp_path / "c.fmu").exists()


def test_all_75_functions_of_fmi3functions_h_are_exported(fmu_binary: Path) -> None:
    header = (FMI3_HEADERS / "fmi3Functions.h").read_text()
    names = re.findall(r"^FMI3_Export\s+fmi3\w+TYPE\s+(fmi3\w+);", header, re.M)
    assert len(names) == 75
    lib = ctypes.CDLL(str(fmu_binary))
    missing = [n for n in names if not hasattr(lib, n)]
    assert not missing
    lib.fmi3GetVersion.restype = ctypes.c_char_p
    assert lib.fmi3GetVersion() == b"3.0"


# ---- the command line and the docs ---------------------------------------------------------------------


def test_the_cli_writes_both_fmus(fmu_binary: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from fmpy.validation import validate_fmu

    for kind in fmu.KINDS:
        assert main(["fmu", kind, "rig_hard", "-o", str(tmp_path / f"{kind}.fmu")]) == 0
        assert validate_fmu(str(tmp_path / f"{kind}.fmu")) == []
    assert main(["fmu", "rig", "no_such_scenario", "-o", str(tmp_path / "x.fmu")]) == 2
    assert main(["fmu", "rig", "rig", "-o", str(tmp_path / "missing" / "x.fmu")]) == 2
    err = capsys.readouterr().err
    assert err.count("pm-axis: error:") == 2 and "no_such_scenario" in err and "--output" in err


def test_without_the_binary_the_export_says_how_to_build_it(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setenv(fmu.LIBRARY_ENV, str(tmp_path / "nothing.so"))
    with pytest.raises(pm_axis.PmAxisError, match="no such file"):
        fmu.export("rig", "rig", tmp_path / "x.fmu")
    assert main(["fmu", "rig", "rig", "-o", str(tmp_path / "x.fmu")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("pm-axis: error: fmu rig:") and "libpm_axis_fmu.so" in err[0]


def test_the_variable_table_is_the_model_descriptions() -> None:
    from xml.etree import ElementTree as ET

    for kind in fmu.KINDS:
        md = ET.fromstring(fmu.model_description(kind, "rig"))
        xml = [
            (v.get("name"), int(v.get("valueReference")), v.get("causality"), v.get("unit"), v.get("description"))
            for v in md.find("ModelVariables").iter("Float64")  # type: ignore[union-attr]
            if v.get("name") != "time"
        ]
        table = [
            (v["name"], v["value_reference"], v["causality"], v["unit"], v["description"]) for v in fmu.variables(kind)
        ]
        assert xml == table
        (scenario,) = md.find("ModelVariables").iter("String")  # type: ignore[union-attr]
        assert (scenario.get("name"), scenario.get("valueReference")) == ("scenario", "1000")
        assert md.find("ModelVariables").find("Float64").get("valueReference") == "0"  # type: ignore[union-attr]
    assert fmu.variables_markdown() in (ROOT / "docs" / "fmu.md").read_text(encoding="utf-8")


# ---- a C importer under ASan + UBSan -------------------------------------------------------------------


def test_a_c_importer_under_asan_and_ubsan_gets_an_error_and_a_message_for_each_bad_call(
    fmus: dict[str, Path], tmp_path: Path
) -> None:
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        if os.environ.get("CI") == "true":
            pytest.fail("no C compiler on PATH")
        pytest.skip("no C compiler")
    exe = tmp_path / "importer"
    san = ["-fsanitize=address,undefined", "-fno-sanitize-recover=all", "-fno-omit-frame-pointer", "-g"]
    subprocess.run(
        [
            cc,
            "-std=c11",
            "-Wall",
            "-Wextra",
            "-Werror",
            *san,
            f"-I{FMI3_HEADERS}",
            str(ROOT / "examples/fmu/importer.c"),
            "-ldl",
            "-lm",
            "-o",
            str(exe),
        ],
        check=True,
    )
    dirs = []
    for kind in fmu.KINDS:
        d = tmp_path / kind
        with zipfile.ZipFile(fmus[kind]) as z:
            z.extractall(d)
        (d / "binaries/x86_64-linux" / f"pm_axis_{kind}.so").chmod(0o755)
        dirs.append(str(d))
    env = dict(os.environ, ASAN_OPTIONS="detect_leaks=1:abort_on_error=0", UBSAN_OPTIONS="print_stacktrace=1")
    p = subprocess.run([str(exe), *dirs, "1.0"], capture_output=True, text=True, env=env, timeout=600)
    assert p.returncode == 0, p.stdout + p.stderr
    assert "0 check(s) failed" in p.stdout and "FAILED" not in p.stdout
    refused = [line for line in p.stdout.splitlines() if "-> fmi3Error with a log message" in line]
    assert len(refused) >= 12, p.stdout
    assert "instance is NULL" in p.stderr and "AddressSanitizer" not in p.stderr and "runtime error" not in p.stderr


def test_the_fmpy_example_of_docs_fmu_md_runs(
    fmu_binary: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    text = (ROOT / "docs" / "fmu.md").read_text(encoding="utf-8")
    block = text.split("<!-- fmpy example -->\n```python\n", 1)[1].split("```\n<!-- end fmpy example -->", 1)[0]
    monkeypatch.chdir(tmp_path)
    exec(compile(block, "docs/fmu.md", "exec"), {"__name__": "docs_fmu_example"})
    out = capsys.readouterr().out
    assert re.fullmatch(r"largest \|x_true - simulate's x\|: 0\.0 m\n", out), out


# ---- the release (scripts/release.sh; .ci/run points PM_AXIS_DIST at its output) -------------------------


def test_the_release_writes_the_fmus_and_the_wheel_carries_a_binary_for_glibc_2_17(tmp_path: Path) -> None:
    from fmpy.validation import validate_fmu

    d = os.environ.get("PM_AXIS_DIST")
    if d is None or not Path(d).is_dir():
        if os.environ.get("CI") == "true":
            pytest.fail("PM_AXIS_DIST must name the folder scripts/release.sh built (.ci/run sets it)")
        pytest.skip("no release artefacts: run scripts/release.sh and set PM_AXIS_DIST")
    dist = Path(d)
    (wheel,) = dist.glob("pm_axis-*.whl")
    with zipfile.ZipFile(wheel) as z:
        binary = z.read(f"pm_axis/{fmu.LIBRARY_FOLDER}/{fmu.LIBRARY_NAME}")
    (tmp_path / fmu.LIBRARY_NAME).write_bytes(binary)
    out = subprocess.run(
        ["readelf", "--dyn-syms", "-W", str(tmp_path / fmu.LIBRARY_NAME)], capture_output=True, text=True, check=True
    ).stdout
    versions = {tuple(int(p) for p in v.split(".")) for v in re.findall(r"@GLIBC_([\d.]+)", out)}
    assert versions and max(versions) <= (2, 17), max(versions)
    names = ["pm_axis_controller_rig.fmu", *(f"pm_axis_rig_{s}.fmu" for s in pm_axis.BUILTIN_NAMES)]
    for name in names:
        path = dist / name
        assert validate_fmu(str(path)) == [], name
        kind = "controller" if "controller" in name else "rig"
        with zipfile.ZipFile(path) as z:
            assert z.read(f"binaries/x86_64-linux/pm_axis_{kind}.so") == binary, name
            assert z.read("resources/kind").decode().strip() == kind
