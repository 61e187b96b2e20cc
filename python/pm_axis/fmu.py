"""FMI 3.0 co-simulation FMUs of a scenario's controller and of its simulated rig (docs/fmu.md).

`export` writes an FMU for x86_64-linux: ``modelDescription.xml`` (from the Rust core's variable table),
the Python-free shared library ``_fmu/libpm_axis_fmu.so`` of the wheel as
``binaries/x86_64-linux/<modelIdentifier>.so``, and the scenario as ``resources/scenario.toml`` (also the
FMU's String parameter ``scenario``). The same library serves both kinds; ``resources/kind`` says which.
The files are written with fixed timestamps, so that the same scenario gives the same FMU bytes.
"""

from __future__ import annotations

import os
import platform
import sys
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from . import _core
from .errors import InvalidInput, PmAxisError
from .scenario import Scenario, as_scenario

__all__ = [
    "KINDS",
    "LIBRARY_ENV",
    "LIBRARY_FOLDER",
    "LIBRARY_NAME",
    "PLATFORM",
    "export",
    "library_path",
    "model_description",
    "variables",
    "variables_markdown",
]

#: The two FMUs: the scenario's controller (with its supervisor when enabled) and its simulated rig.
KINDS = ("controller", "rig")
#: The FMU binary's file name inside the package.
LIBRARY_NAME = "libpm_axis_fmu.so"
#: The folder of the package that holds it.
LIBRARY_FOLDER = "_fmu"
#: An environment variable naming another FMU binary (a build of ``cargo build --release -p pm_fmu``).
LIBRARY_ENV = "PM_AXIS_FMU_LIBRARY"
#: The FMI platform tuple of the binary.
PLATFORM = "x86_64-linux"
#: The zip timestamp of every file of an FMU (reproducible bytes).
_STAMP = (1980, 1, 1, 0, 0, 0)


def library_path() -> Path:
    """The FMU binary: `LIBRARY_ENV` if set, else the wheel's ``pm_axis/_fmu/libpm_axis_fmu.so``. `PmAxisError`
    when there is none (an install from the sources without scripts/release.sh), saying how to build it."""
    env = os.environ.get(LIBRARY_ENV)
    if env:
        p = Path(env)
        if not p.is_file():
            raise PmAxisError(f"{LIBRARY_ENV}={env!r}: no such file (the FMU binary, libpm_axis_fmu.so)")
        return p
    # In a folder that is not a package, so that nothing that walks the package takes it for a module.
    p = Path(__file__).with_name(LIBRARY_FOLDER) / LIBRARY_NAME
    if p.is_file():
        return p
    raise PmAxisError(
        f"this installation of pm-axis has no FMU binary ({p} is missing: the wheels of scripts/release.sh "
        f"carry it, an install from the sources does not). Build it with `cargo build --release -p pm_fmu` in "
        f"the repository and set {LIBRARY_ENV}=target/release/libpm_axis_fmu.so"
    )


def _kind(kind: str) -> str:
    if kind not in KINDS:
        raise InvalidInput(f"kind: must be one of {', '.join(KINDS)}, got {kind!r}")
    return kind


def _scenario_text(scenario: Scenario | str | Path | Mapping[str, Any]) -> tuple[Scenario, str]:
    sc = as_scenario(scenario)
    return sc, _core.scenario_toml(sc.resolved())


def model_description(kind: str, scenario: Scenario | str | Path | Mapping[str, Any]) -> str:
    """The ``modelDescription.xml`` of the `kind` FMU of `scenario` (a `Scenario`, a built-in name, a TOML
    file or a dict)."""
    _, text = _scenario_text(scenario)
    xml: str = _core.fmu_model_description(_kind(kind), text)
    return xml


def export(kind: str, scenario: Scenario | str | Path | Mapping[str, Any], path: str | Path) -> Path:
    """Writes the FMI 3.0 co-simulation FMU of `kind` (``controller`` or ``rig``) for `scenario` to `path`
    (replaced if it exists) and returns the path. `InvalidInput` for a bad kind or scenario; `PmAxisError`
    without the FMU binary (see `library_path`) or on another platform than x86_64 Linux."""
    kind = _kind(kind)
    if not (sys.platform.startswith("linux") and platform.machine() in ("x86_64", "AMD64")):
        raise PmAxisError(f"the FMU binary is built for {PLATFORM} only (this is {sys.platform} {platform.machine()})")
    _, text = _scenario_text(scenario)
    xml: str = _core.fmu_model_description(kind, text)
    cs = ET.fromstring(xml).find("CoSimulation")
    identifier = None if cs is None else cs.get("modelIdentifier")
    if identifier is None:
        raise PmAxisError("the model description has no CoSimulation modelIdentifier (a bug of pm-axis)")
    binary = library_path().read_bytes()
    out = Path(path)
    files = [
        ("modelDescription.xml", xml.encode("utf-8"), 0o644),
        (f"binaries/{PLATFORM}/{identifier}.so", binary, 0o755),
        ("resources/scenario.toml", text.encode("utf-8"), 0o644),
        ("resources/kind", f"{kind}\n".encode(), 0o644),
    ]
    fd, tmp = tempfile.mkstemp(prefix=".pm_axis_fmu-", suffix=".fmu", dir=out.parent if str(out.parent) else ".")
    try:
        with os.fdopen(fd, "wb") as f, zipfile.ZipFile(f, "w", zipfile.ZIP_DEFLATED) as z:
            for name, data, mode in files:
                info = zipfile.ZipInfo(name, date_time=_STAMP)
                info.external_attr = (0o100000 | mode) << 16
                info.compress_type = zipfile.ZIP_DEFLATED
                z.writestr(info, data)
        os.chmod(tmp, 0o644)  # mkstemp's 0o600 is no mode for a file to hand on
        os.replace(tmp, out)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return out


def variables(kind: str) -> list[dict[str, Any]]:
    """The Float64 variables of the `kind` FMU after ``time`` (value reference 0) and before the String
    parameter ``scenario``: name, value reference, causality, unit, display unit, start, description."""
    keys = ("name", "value_reference", "causality", "unit", "display_unit", "start", "description")
    return [dict(zip(keys, row, strict=True)) for row in _core.fmu_variables(_kind(kind))]


def variables_markdown() -> str:
    """docs/fmu.md's table of the variables of both FMUs."""
    lines = []
    for kind in KINDS:
        lines += [
            f"**The {kind} FMU** (`modelIdentifier` `pm_axis_{kind}`):",
            "",
            "| variable | value reference | causality | unit | start | description |",
            "| --- | ---: | --- | --- | --- | --- |",
            "| `time` | 0 | independent | s | | the FMU's time |",
        ]
        for v in variables(kind):
            unit = v["unit"] + (f" (shown in {v['display_unit']})" if v["display_unit"] else "")
            lines.append(
                f"| `{v['name']}` | {v['value_reference']} | {v['causality']} | {unit} | {v['start']} | "
                f"{v['description']} |"
            )
        lines += [
            "| `scenario` | 1000 | parameter (fixed, String) | | the exported scenario | the scenario as pm-axis "
            "TOML (also `resources/scenario.toml`) |",
            "",
        ]
    return "\n".join(lines)
