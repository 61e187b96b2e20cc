"""The reference pages generated whole: ``docs/cli.md`` (the argument parser), ``api.md`` (introspection of
``pm_axis.__all__``), ``metrics.md``, ``scenarios.md`` (the built-ins) and ``schema.md``."""

from __future__ import annotations

import argparse
import inspect
import json
import re
from typing import Any

from ._common import HEADER, columns, table

# ---- docs/cli.md ---------------------------------------------------------------------------------------


def _arguments(p: argparse.ArgumentParser) -> list[tuple[Any, ...]]:
    rows: list[tuple[Any, ...]] = []
    for a in p._actions:
        if isinstance(a, argparse._HelpAction | argparse._SubParsersAction):
            continue
        name = ", ".join(f"`{o}`" for o in a.option_strings) or f"`{a.metavar or a.dest}`"
        if a.option_strings and a.nargs != 0:
            name += f" `{a.metavar or a.dest.upper()}`"
        default = "" if a.default in (None, False, argparse.SUPPRESS) or a.nargs == 0 else f"`{a.default}`"
        rows.append((name, default, a.help or ""))
    return rows


def cli_md() -> str:
    """docs/cli.md: every command and option, from `pm_axis.cli.build_parser`, and the exit codes."""
    from ..cli import EXIT_CODES, build_parser

    with columns():
        p = build_parser()
        sub = next(a for a in p._actions if isinstance(a, argparse._SubParsersAction))
        out = [HEADER, "# Command line: `pm-axis`\n\n", f"{p.description}\n\n"]
        out.append("```text\n" + p.format_usage() + "```\n\n")
        out.append("## Exit codes\n\n" + table(("code", "meaning"), [(str(c), w) for c, w in EXIT_CODES]) + "\n")
        out.append("Every failure is one line on stderr, `pm-axis: error: ...`, naming the argument, key or file.\n\n")
        out.append("## Options of `pm-axis`\n\n" + table(("option", "default", "meaning"), _arguments(p)) + "\n")
        out += _commands(sub, "pm-axis", "##")
    return "".join(out).rstrip() + "\n"


def _commands(sub: argparse._SubParsersAction[Any], prog: str, level: str) -> list[str]:
    """A section per command of ``sub`` (and a subsection per command of its own subcommands)."""
    helps = {c.dest: c.help for c in sub._choices_actions}
    out = []
    for name, sp in sub.choices.items():
        h = helps.get(name) or ""
        out.append(f"{level} `{prog} {name}`\n\n{h[:1].upper()}{h[1:]}.")
        if sp.description:
            out.append(f" {sp.description}")
        out.append("\n\n```text\n" + sp.format_usage() + "```\n\n")
        rows = _arguments(sp)
        if rows:
            out.append(table(("argument", "default", "meaning"), rows) + "\n")
        inner = next((a for a in sp._actions if isinstance(a, argparse._SubParsersAction)), None)
        if inner is not None:
            out += _commands(inner, f"{prog} {name}", level + "#")
    return out


# ---- docs/api.md ---------------------------------------------------------------------------------------


class _Raw:
    """Prints as the given text in a signature (string annotations unquoted, defaults without addresses)."""

    def __init__(self, text: str) -> None:
        self.text = text

    def __repr__(self) -> str:
        return self.text


def _annotation(v: Any) -> Any:
    return _Raw(v) if isinstance(v, str) else v


def _default(v: Any) -> Any:
    if v is Ellipsis:
        return _Raw("...")
    if callable(v) and hasattr(v, "__name__"):
        return _Raw(v.__name__)
    return v


def signature(obj: Any) -> str:
    """The call signature as a user reads it; ``"(...)"`` where Python cannot tell."""
    try:
        sig = inspect.signature(obj)
    except (TypeError, ValueError):
        return "(...)"
    params = []
    for prm in sig.parameters.values():
        ann = prm.annotation if prm.annotation is inspect.Parameter.empty else _annotation(prm.annotation)
        d = prm.default if prm.default is inspect.Parameter.empty else _default(prm.default)
        params.append(prm.replace(annotation=ann, default=d))
    ret = sig.return_annotation
    ret = ret if ret is inspect.Signature.empty else _annotation(ret)
    if ret is not inspect.Signature.empty and repr(ret) == "None":
        ret = inspect.Signature.empty
    return str(sig.replace(parameters=params, return_annotation=ret))


def first_line(obj: Any) -> str:
    doc = inspect.getdoc(obj) or ""
    para = doc.split("\n\n")[0]
    return " ".join(para.split())


def _members(cls: type) -> list[tuple[str, Any]]:
    """Public methods and properties that pm-axis itself defines on `cls` or its pm-axis bases."""
    seen: dict[str, Any] = {}
    for base in cls.__mro__:
        if not base.__module__.startswith("pm_axis"):
            continue
        for name, v in base.__dict__.items():
            if not name.startswith("_") and name not in seen:
                seen[name] = v
    return sorted(seen.items())


def _member_row(cls: type, name: str, v: Any) -> tuple[str, str]:
    if isinstance(v, property) or type(v).__name__ == "getset_descriptor":
        return (f"`{name}` (property)", first_line(v))
    if isinstance(v, classmethod | staticmethod):
        v = getattr(cls, name)
    if callable(v):
        sig = signature(getattr(cls, name))
        sig = re.sub(r"^\((self|cls)(, )?", "(", sig)
        sig = re.sub(r"^\(/(, )?", "(", sig)
        return (f"`{name}{sig}`", first_line(v))
    return (f"`{name}`", first_line(v))


#: The modules of the public API beyond ``pm_axis.__all__``: each name of their ``__all__`` is documented.
API_MODULES = (
    "pm_axis.lukes",
    "pm_axis.runner",
    "pm_axis.campaign",
    "pm_axis.robustness",
    "pm_axis.tune",
    "pm_axis.faults",
    "pm_axis.identify",
)


def _entry(qual: str, obj: Any) -> str:
    """One name's section of docs/api.md: its signature, first doc line and (a class) its members."""
    name = qual.rsplit(".", 1)[-1]
    out = [f"\n## `{qual}`\n\n"]
    if inspect.isclass(obj):
        bases = [b.__name__ for b in obj.__bases__ if b is not object and not b.__module__.endswith("._core")]
        base = f" ({', '.join(bases)})" if bases else ""
        sig = "" if issubclass(obj, BaseException) else signature(obj)
        out.append(f"```python\nclass {name}{sig}{base}\n```\n\n{first_line(obj)}\n")
        rows = [_member_row(obj, m, v) for m, v in _members(obj)]
        if rows:
            out.append("\n" + table(("member", "what"), rows))
    elif inspect.ismodule(obj):
        out.append(f"{first_line(obj)}\n\n")
        fns = [(f"`{f}{signature(getattr(obj, f))}`", first_line(getattr(obj, f))) for f in obj.__all__]
        out.append(table(("function", "what"), fns))
    elif callable(obj):
        out.append(f"```python\n{name}{signature(obj)}\n```\n\n{first_line(obj)}\n")
    else:
        out.append(f"`{name} = {_short_repr(obj)}`\n")
    return "".join(out)


def _short_repr(obj: Any, limit: int = 200) -> str:
    text = " ".join(repr(obj).split())
    return text if len(text) <= limit else text[: limit - 5] + " ...)"


def api_md() -> str:
    """docs/api.md: each name of `pm_axis.__all__` and of the `API_MODULES`' ``__all__`` with its signature and
    first doc line, by introspection."""
    import importlib

    import pm_axis

    out = [HEADER, "# Python API: `pm_axis`\n\n", first_line(pm_axis) + "\n\n"]
    out.append(
        table(("name", "kind", "what"), [(f"`{n}`", _kind(getattr(pm_axis, n)), _what(n)) for n in pm_axis.__all__])
    )
    mods = [(m, importlib.import_module(m)) for m in API_MODULES]
    out.append("\nModules (each name of their `__all__` is below):\n\n")
    out.append(table(("module", "what"), [(f"[`{m}`](#{m.replace('.', '')})", first_line(mod)) for m, mod in mods]))
    for n in pm_axis.__all__:
        if f"pm_axis.{n}" not in API_MODULES:
            out.append(_entry(f"pm_axis.{n}", getattr(pm_axis, n)))
    for m, mod in mods:
        out.append(f"\n# `{m}`\n\n{first_line(mod)}\n")
        for n in mod.__all__:
            out.append(_entry(f"{m}.{n}", getattr(mod, n)))
    return "".join(out).rstrip() + "\n"


def _kind(obj: Any) -> str:
    if inspect.isclass(obj):
        return "exception" if issubclass(obj, BaseException) else "class"
    if inspect.ismodule(obj):
        return "module"
    return "function" if callable(obj) else "constant"


def _what(name: str) -> str:
    import pm_axis

    obj = getattr(pm_axis, name)
    if _kind(obj) == "constant":
        return {"BUILTIN_NAMES": "the built-in scenario names", "__version__": "the package version"}.get(name, "")
    return first_line(obj)


# ---- docs/metrics.md -----------------------------------------------------------------------------------


def metrics_md() -> str:
    """docs/metrics.md: every metric and how it is computed, from `pm_axis.simulation`; the rig bounds of
    `pm_axis.analysis`."""
    from ..analysis import RIG_BOUNDS
    from ..simulation import DIVERGED_MM, ERRORS_DOC, METRICS, TIMING_DOC

    out = [HEADER, "# Metrics of a run\n\n"]
    out.append(
        "`pm_axis.simulate(scenario).metrics` (and `pm-axis simulate --json`) holds these, computed by the Rust "
        f"core as the run goes. The errors are {ERRORS_DOC}. They are deterministic for a scenario and its "
        "seed.\n\n"
    )
    out.append(
        table(
            ("metric", "unit", "table label", "how it is computed"),
            [(f"`{m.name}`", m.unit, m.label, m.doc) for m in METRICS],
        )
    )
    out.append("\n## Diverged runs\n\n")
    out.append(
        "A run counts as diverged when the carriage hit an end stop, a metric is non-finite or "
        f"`max_abs_ex_mm` exceeds {DIVERGED_MM:g} mm. Its errors are then chaotic (they move with any change "
        'in floating-point order), so tables print "diverged (end stop)" or "diverged" instead of its '
        "numbers, and `pm-axis simulate` exits with code 3 and a warning.\n\n"
    )
    out.append("## The rig bounds\n\n`pm-axis findings` and `pm-axis reproduce` check every `rig` run against:\n\n")
    units = {m.name: m.unit for m in METRICS}
    out.append(table(("metric", "bound"), [(f"`{k}`", f"<= {v:g} {units[k]}") for k, v in RIG_BOUNDS.items()]))
    out.append("\n## Timing\n\n`metrics` never holds wall-clock figures; `SimResult.timing` does ")
    out.append("(they vary from run to run):\n\n")
    out.append(table(("key", "what"), [(f"`{k}`", v) for k, v in TIMING_DOC.items()]))
    return "".join(out).rstrip() + "\n"


# ---- docs/scenarios.md ---------------------------------------------------------------------------------


def _diff(a: Any, b: Any, key: str = "") -> list[tuple[str, Any, Any]]:
    """The dotted keys where `b` differs from `a`, descending only where both sides are tables."""
    if isinstance(a, dict) and isinstance(b, dict) and not key.endswith("trajectory"):
        rows = []
        for k in [*a, *(k for k in b if k not in a)]:
            rows += _diff(a.get(k), b.get(k), f"{key}.{k}" if key else k)
        return rows
    return [] if a == b else [(key, a, b)]


def _value(v: Any) -> str:
    return "(none)" if v is None else f"`{json.dumps(v)}`"


def scenarios_md() -> str:
    """docs/scenarios.md: each built-in scenario and every key it changes, from `BUILTINS`."""
    from ..scenario import BUILTIN_DOCS, BUILTINS, Scenario

    base = Scenario.builtin("nominal").to_dict()
    out = [HEADER, "# Built-in scenarios\n\n"]
    out.append(
        "`pm-axis simulate NAME`, `pm_axis.simulate(NAME)` and `pm_axis.Scenario.builtin(NAME)` take these "
        "names. `nominal` is every key at its default (an empty scenario file is `nominal`); the others are "
        "given as overrides of it, listed here key by key.\n\n"
    )
    for name, overrides in BUILTINS.items():
        rows = [r for r in _diff(base, Scenario.builtin(name).to_dict()) if r[0] != "name"]
        given = ", ".join(f"`{k}`" for k in overrides if k != "name") or "nothing"
        out.append(f"## `{name}`\n\n{BUILTIN_DOCS[name].capitalize()}. Overrides: {given}.")
        if not rows:
            out.append(" Every key at its default.\n\n")
            continue
        cells = [(f"`{k}`", _value(a), _value(b)) for k, a, b in rows]
        out.append("\n\n" + table(("key", "nominal", name), cells) + "\n")
    nominal = base
    out.append("## Every key of `nominal`\n\n```json\n" + json.dumps(nominal, indent=2) + "\n```\n")
    return "".join(out).rstrip() + "\n"


# ---- docs/schema.md ------------------------------------------------------------------------------------


def schema_md() -> str:
    """docs/schema.md: every scenario key, from `pm_axis.schema.markdown()` (also `pm-axis schema`)."""
    from .. import schema

    return HEADER + "# Scenario keys\n\n" + str(schema.markdown()).rstrip() + "\n"
