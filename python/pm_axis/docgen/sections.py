"""The generated sections of the hand-written pages of ``docs/`` (``<!-- begin: keys ... -->``, ``values``,
``defaults``, ``thresholds``, ``topics``, ``measured``, ``pm-axis ...``)."""

from __future__ import annotations

import contextlib
import inspect
import io
import re
import shlex
from typing import Any

from ._common import table
from .reference import _value

#: A generated section of a hand-written page: ``<!-- begin: keys PREFIX -->`` (the schema's rows of the
#: keys under PREFIX), ``<!-- begin: measured friction_feedforward -->`` (closed-loop runs, `_measured`) or
#: ``<!-- begin: pm-axis ... -->`` (the command's output).
SECTION = re.compile(
    r"(<!-- begin: ((?:keys|values|defaults|thresholds|topics|measured|pm-axis) [^>]*?) -->\n)(.*?)(<!-- end -->)",
    re.S,
)

#: docs/ pages written by hand -> title; their marked sections are generated (`sections`).
PAGES: dict[str, str] = {
    "findings.md": "the paper's findings measured on `rig`, and learning (`pm-axis findings`)",
    "own_rig.md": "your own rig: identification, recordings, learning",
    "faults.md": "the fault matrix with and without the supervisor (`pm-axis faults`)",
    "robustness.md": "robustness over mass, valve and friction, and the tuned settings (`pm-axis robustness`, `tune`)",
    "speed.md": "how fast: the timing figures, their machine and method",
    "python.md": "using pm-axis from Python: the closed loop, the cascade, the NMPC, scenarios, errors",
    "install.md": "installing from a wheel, and the C package",
    "layout.md": "what is where: the paper's equations in the code",
    "architecture.md": "how the code is layered, one inner sample through it, where to add things",
    "effects.md": "the plant and sensor effects: equations, and the values of `rig_hard`",
    "supervisor.md": "the supervisor: contract, ladder, thresholds, safe actions, faults",
    "runner.md": "the real-time runner: loop, timing, IO, Ctrl-C, from C and C++",
    "udp.md": "the simulated rig over UDP: the rig server, the datagram layout, missed readings",
    "lukes.md": "Lukes' H2-optimal law: the scalar law and the multivariable solver",
    "recording.md": "recordings of runs (MCAP): topics, fields, units, Foxglove, PlotJuggler, pandas",
    "identify.md": "rig identification: the standard errors, flagged fits, what closed-loop recordings determine",
    "learning.md": "the controller that learns its rig: what is learned and what a closed loop cannot determine, "
    "the friction and hysteresis feedforward, when it does not help",
    "fmu.md": "FMI 3.0 FMUs of the controller and the simulated rig: variables, step rule, FMPy, Simulink, "
    "OpenModelica",
    "c_api.md": "the C and C++ interface: every function, status codes, real-time rules, a periodic task "
    "(its status and function tables are generated from include/pm_axis.h by `cargo test -p pm_capi`)",
}


def _at(d: Any, path: str) -> Any:
    for k in path.split("."):
        if not isinstance(d, dict) or k not in d:
            return None
        d = d[k]
    return d


def _values(name: str, prefixes: list[str]) -> str:
    """The keys under ``prefixes`` (schema leaves) with their value in ``nominal`` and in the built-in ``name``."""
    from ..scenario import Scenario
    from ..schema import KEYS

    base, sc = Scenario.builtin("nominal").to_dict(), Scenario.builtin(name).to_dict()
    rows = []
    for p, k in KEYS.items():
        if "[]" in p or k["kind"] == "table" or not any(p == q or p.startswith(q + ".") for q in prefixes):
            continue
        a, b = _at(base, p), _at(sc, p)
        rows.append((f"`{p}`", "(off)" if a is None else _value(a), "(off)" if b is None else _value(b), k["unit"]))
    return table(("key", "nominal", name, "unit"), rows)


def _defaults(name: str) -> str:
    """The parameters of the public callable ``pm_axis.NAME`` that have defaults, with them."""
    import pm_axis

    obj: Any = pm_axis
    for part in name.removeprefix("pm_axis.").split("."):
        obj = getattr(obj, part)
    sig = inspect.signature(obj)
    rows = [(f"`{p.name}`", f"`{p.default!r}`") for p in sig.parameters.values() if p.default is not p.empty]
    return table(("parameter", "default"), rows)


def _thresholds(which: str) -> str:
    """The supervisor's detector (``detectors``) or trigger (``triggers``) table, its numbers from the core's
    constants (`pm_axis._core.supervisor_thresholds`)."""
    from .. import _core

    t = _core.supervisor_thresholds()
    noise, tol = t["noise_margin"], t["stuck_tolerance"]
    if which == "detectors":
        rows = [
            ("`non_finite`", "NaN or inf"),
            (
                "`out_of_range`",
                f"a position more than {t['x_range'] * 1e3:g} mm outside the stroke [0, {t['stroke']:g} m]; a speed "
                f"above {t['v_range']:g} m/s; a pressure below {t['p_range_low'] / 1e5:g} bar or above twice the "
                "supply: readings no sound sensor of the axis gives",
            ),
            (
                "`spike`",
                "a jump from the value used at the previous step larger than the physics allows in the time between "
                f"them: `rate_max * elapsed + noise`, with `rate_max` a speed of {t['v_physical']:g} m/s (five times "
                "the paper's peak speed), the largest muscle force over the mass, and the largest pressure rate (3) "
                f"through a fully open valve at {t['v_physical']:g} m/s; `noise` {noise[0] * 1e3:g} mm, "
                f"{noise[1]:g} m/s, {noise[2] / 1e5:g} bar. A faulty channel whose reading agrees within that bound "
                "with its own previous reading is sound again, so a step change is a one-sample fault and then left "
                "to level 3",
            ),
            (
                "`stuck`",
                f"a reading bit-identical for {t['stuck_time'] * 1e3:g} ms while the model's rate at the last used "
                f"measurement and command says it must have moved by more than {tol[0] * 1e3:g} mm, {tol[1]:g} m/s "
                f"or {tol[2] / 1e5:g} bar over that time; a stuck channel stays faulty until its reading changes",
            ),
        ]
        return table(("detector", "threshold"), rows)
    rows = [
        ("`fault_timeout`", "a measurement fault lasts longer than `hold_time`"),
        ("`end_stop`", "the position within `stop_margin` of an end stop"),
        ("`tracking_error`", "|e_x| of the used position above `max_tracking_error`"),
        (
            "`pressure_limit`",
            f"a sound pressure below {t['p_limit_low']:g} p_atm or above {t['p_limit_high']:g} times the supply",
        ),
        (
            "`pressure_lost`",
            f"a pressure loop at full opening more than {t['pressure_lost'] / 1e5:g} bar from its desired pressure "
            "for longer than `hold_time`",
        ),
        ("`watchdog`", "`max_overruns` overruns in a row"),
        ("`controller_failure`", "no fallback of the cascade gives a finite command"),
        ("`not_reset`", "a step before `reset`"),
    ]
    return table(("trigger (`safe_reason`)", "threshold"), rows)


def _topics(which: str) -> str:
    """The topics of a recording (``list``) or the fields of each (``fields``), from the writer's own table
    (`pm_axis._core.recording_topics`)."""
    from .. import _core

    topics = _core.recording_topics()
    if which == "list":
        return table(("topic", "schema", "written"), [(f"`{t}`", f"`{s}`", doc) for t, s, doc, _ in topics])
    parts = []
    for t, _, _, fields in topics:
        rows = [(f"`{n}`", kind, unit or "-", doc) for n, kind, unit, doc in fields]
        parts.append(f"`{t}`:\n\n" + table(("field", "kind", "unit", "meaning"), rows))
    return "\n".join(parts)


#: The model frictions of the friction-feedforward table: (label, ``[controller.model] friction``).
_MODEL_FRICTIONS: list[tuple[str, Any]] = [
    ("none (default)", False),
    ("true (the plant's)", True),
    ("x0.5", {"coulomb": 7.5, "static": 10.0, "stribeck_velocity": 0.02, "viscous": 25.0}),
    ("x2", {"coulomb": 30.0, "static": 40.0, "stribeck_velocity": 0.02, "viscous": 100.0}),
    ("true, viscous 0", {"coulomb": 15.0, "static": 20.0, "stribeck_velocity": 0.02, "viscous": 0.0}),
]


def _measured(which: str) -> str:
    """A table of closed-loop figures (``friction_feedforward``): max and rms |e_x| and max |e_x| while the carriage
    is held through the paper trajectory's mean-pressure moves, for the model frictions of `_MODEL_FRICTIONS` on
    `rig` and `rig_hard` (paper and tuned settings), and with and without the plant's friction in the model on
    `rig_no_observer` and on `nominal` with the plant's friction on, and `nominal` itself (a frictionless plant)."""
    import numpy as np

    from ..scenario import Scenario
    from ..simulation import simulate

    if which == "learning_offsets":
        from ..learning_study import offsets_markdown

        return offsets_markdown()
    if which != "friction_feedforward":
        raise ValueError(f"unknown measured section {which!r}")
    cases: list[tuple[str, str, dict[str, Any]]] = [(n, p, {}) for n in ("rig", "rig_hard") for p in ("paper", "tuned")]
    cases += [("rig_no_observer", "paper", {}), ("nominal", "paper", {"plant": {"friction": True}})]
    cases.append(("nominal", "paper", {}))
    rows = []
    for name, preset, more in cases:
        for label, friction in _MODEL_FRICTIONS:
            if name in ("nominal", "rig_no_observer") and label not in ("none (default)", "true (the plant's)"):
                continue
            if name == "nominal" and not more and friction is not False:
                continue
            sc = Scenario.builtin(name).replace(controller={"preset": preset, "model": {"friction": friction}}, **more)
            r = simulate(sc)
            e = np.abs(r.x - r.x_ref) * 1e3
            held = ((r.t >= 10.0) & (r.t < 11.9)) | ((r.t >= 16.6) & (r.t < 18.5))
            where = f"`{name}`" + (", plant friction on" if more else "")
            rows.append(
                (
                    where,
                    preset,
                    label,
                    f"{r.metrics['max_abs_ex_mm']:.3f}",
                    f"{r.metrics['rms_ex_mm']:.3f}",
                    f"{float(e[held].max()):.3f}",
                )
            )
    header = ("scenario", "settings", "model friction", "max \\|e_x\\| (mm)", "rms e_x (mm)", "held (mm)")
    return table(header, rows)


def _section(marker: str) -> str:
    from .. import schema

    kind, _, rest = marker.partition(" ")
    if kind == "keys":
        return str(schema.markdown(rest.strip()))
    if kind == "values":
        name, *prefixes = rest.split()
        return _values(name, prefixes)
    if kind == "defaults":
        return _defaults(rest.strip())
    if kind == "thresholds":
        return _thresholds(rest.strip())
    if kind == "topics":
        return _topics(rest.strip())
    if kind == "measured":
        return _measured(rest.strip())
    return command_output(marker)


def sections(text: str) -> str:
    """A hand-written page with every generated section replaced by its generated text."""
    return SECTION.sub(lambda m: m.group(1) + _section(m.group(2)) + m.group(4), text)


#: docs/ file -> (title, generator).


def command_output(command: str) -> str:
    """What `command` (``pm-axis ...``) prints on stdout, run in this process."""
    from ..cli import main

    buf = io.StringIO()
    args = shlex.split(command)[1:]
    with contextlib.redirect_stdout(buf):
        code = main([*args, "--quiet"] if args[0] in ("reproduce", "findings", "robustness", "tune") else args)
    if code != 0:
        raise RuntimeError(f"{command}: exit code {code}")
    return buf.getvalue()
