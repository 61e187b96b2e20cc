"""What every command of ``pm-axis`` uses: its error (`CliError`), the exit codes and help formatter of each
subcommand, the checks of its inputs (scenario, numbers, output folders and files, done before any run) and
its output (progress lines on stderr, text and markdown tables, JSON on stdout)."""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ..analysis import RIG_BOUNDS
from ..errors import InvalidInput, PmAxisError
from ..scenario import BUILTIN_NAMES, Scenario, parse_toml, with_base
from ..simulation import METRICS, Metric, divergence

__all__ = [
    "EXIT_CODES",
    "SCENARIO_HELP",
    "CliError",
    "Formatter",
    "add_command",
    "bounded_float",
    "bounded_int",
    "bounds_text",
    "dump",
    "exit_codes_text",
    "load_scenario",
    "markdown_table",
    "metric_label",
    "metric_value",
    "out_dir",
    "plot_file",
    "progress",
    "save",
    "text_table",
    "timing_line",
    "writable_file",
]

#: Exit codes of every command (the `--help` epilog and docs/cli.md print this table).
EXIT_CODES: tuple[tuple[int, str], ...] = (
    (0, "success (findings, campaign, robustness, tune: also when some runs diverge or fail; the tables say which)"),
    (1, "a run failed (a solver error, or an internal error of pm-axis)"),
    (2, "bad input: an argument, a scenario key or file, an output path or figure format"),
    (3, "simulate: the run diverged or hit an end stop (a warning line says which)"),
    (130, "interrupted (Ctrl-C)"),
)

#: The help of a scenario argument.
SCENARIO_HELP = f"built-in name ({', '.join(BUILTIN_NAMES)}) or TOML file"


class CliError(PmAxisError):
    """Bad command-line input (exit code 2); the message names the argument or file."""


def need_scipy(what: str) -> None:
    """Raises `CliError` (exit 2, one line) unless scipy is installed: ``what`` needs it."""
    try:
        import scipy  # noqa: F401
    except ImportError:
        raise CliError(f"{what} needs scipy: pip install 'pm-axis[identify]'") from None


class Formatter(argparse.HelpFormatter):
    """Wraps descriptions as usual; keeps the exit-code table of the epilog as written."""

    def _fill_text(self, text: str, width: int, indent: str) -> str:
        if text.startswith("exit codes:"):
            return "".join(indent + line for line in text.splitlines(keepends=True))
        return super()._fill_text(text, width, indent)


def exit_codes_text() -> str:
    return "exit codes:\n" + "\n".join(f"  {code:<4} {what}" for code, what in EXIT_CODES)


def add_command(subparsers: argparse._SubParsersAction[Any], name: str, **kwargs: Any) -> argparse.ArgumentParser:
    """Register the command ``name`` with the exit-code epilog and the formatter every command shares."""
    return subparsers.add_parser(name, epilog=exit_codes_text(), formatter_class=Formatter, **kwargs)


# ---- input ---------------------------------------------------------------------------------------------


def load_scenario(arg: str) -> Scenario:
    """A built-in name or a TOML file, every problem as a `CliError` / `InvalidInput` naming the file."""
    if arg in BUILTIN_NAMES:
        return Scenario.builtin(arg)
    p = Path(arg)
    try:
        raw = p.read_bytes()
    except OSError as e:
        raise CliError(
            f"scenario {arg!r}: neither a built-in ({', '.join(BUILTIN_NAMES)}) nor a readable file ({e.strerror})"
        ) from None
    data = parse_toml(raw, f"scenario file {arg!r}")
    if not data:
        progress(f"pm-axis: notice: scenario file {arg!r} is empty: every key takes its default (nominal)")
    data.setdefault("name", p.stem)
    try:
        return Scenario.from_dict(with_base(data, p.parent))
    except InvalidInput as e:
        raise InvalidInput(f"scenario file {arg!r}: {e}") from None


def bounded_float(lo: float, hi: float, unit: str = "") -> Any:
    """An argparse type: a finite number in [lo, hi]; argparse names the option in the error."""
    u = f" {unit}" if unit else ""

    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
        if not math.isfinite(v) or not lo <= v <= hi:
            raise argparse.ArgumentTypeError(f"must be in [{lo:g}, {hi:g}]{u} (got {text})")
        return v

    return parse


def bounded_int(lo: int, hi: int) -> Any:
    """An argparse type: an integer in [lo, hi]; argparse names the option in the error."""

    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
        if not lo <= v <= hi:
            raise argparse.ArgumentTypeError(f"must be in [{lo}, {hi}] (got {text})")
        return v

    return parse


def out_dir(arg: str, option: str = "--out") -> Path:
    """The output folder of `option`, created (with its parents) if missing; checked before any run."""
    p = Path(arg)
    if p.exists() and not p.is_dir():
        raise CliError(f"{option}: {arg!r} exists and is not a directory")
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise CliError(f"{option}: cannot create directory {arg!r} ({e.strerror})") from None
    if not os.access(p, os.W_OK):
        raise CliError(f"{option}: directory {arg!r} is not writable")
    _need_matplotlib(option)
    return p


def plot_file(arg: str, option: str = "--plot") -> Path:
    """The figure file of `option`: a format matplotlib writes, in a folder that exists; checked before any run."""
    from .. import plots

    _need_matplotlib(option)
    p = Path(arg)
    formats = plots.formats()
    fmt = p.suffix.removeprefix(".").lower()
    if not fmt:
        raise CliError(f"{option}: {arg!r}: no extension to choose the figure format (e.g. .png, .pdf, .svg)")
    if fmt not in formats:
        raise CliError(f"{option}: {arg!r}: unknown figure format {fmt!r} (known: {', '.join(sorted(formats))})")
    return writable_file(arg, option)


def writable_file(arg: str, option: str) -> Path:
    """The path `arg` of `option` if a file can be written there: its folder exists and is writable, and it
    is not itself a folder; checked before any run."""
    p = Path(arg)
    parent = p.parent
    if not parent.is_dir():
        why = "is not a directory" if parent.exists() else "does not exist"
        raise CliError(f"{option}: {arg!r}: folder {str(parent)!r} {why}")
    if p.is_dir():
        raise CliError(f"{option}: {arg!r} is a directory")
    if not os.access(parent, os.W_OK):
        raise CliError(f"{option}: folder {str(parent)!r} is not writable")
    return p


def _need_matplotlib(option: str) -> None:
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        raise CliError(f"{option}: figures need matplotlib: pip install 'pm-axis[plot]'") from None


# ---- output --------------------------------------------------------------------------------------------


def progress(msg: str) -> None:
    """A progress or warning line on stderr."""
    print(msg, file=sys.stderr, flush=True)


def save(what: str, path: Path, write: Any) -> Path:
    """The path ``write()`` returns; an error writing ``path`` is a `CliError` naming ``what`` (an option)."""
    try:
        return Path(write())
    except OSError as e:
        raise CliError(f"{what}: cannot write {str(path)!r} ({e.strerror})") from None


def dump(obj: Any) -> None:
    """JSON to stdout; non-finite numbers (a diverged run) become null, so the output stays valid JSON."""

    def clean(o: Any) -> Any:
        if isinstance(o, float) and not math.isfinite(o):
            return None
        if isinstance(o, dict):
            return {k: clean(v) for k, v in o.items()}
        if isinstance(o, list | tuple):
            return [clean(v) for v in o]
        return o

    json.dump(clean(obj), sys.stdout, indent=2, allow_nan=False)
    print()


def text_table(rows: Sequence[Sequence[str]], header: Sequence[str]) -> str:
    """A plain-text table: the first column left-aligned, the others right-aligned."""
    w = [max(len(r[i]) for r in [header, *rows]) for i in range(len(header))]
    line = "  ".join("-" * n for n in w)

    def fmt(r: Sequence[str]) -> str:
        return "  ".join(c.rjust(n) if i else c.ljust(n) for i, (c, n) in enumerate(zip(r, w, strict=True)))

    return "\n".join([fmt(header), line, *map(fmt, rows)])


def markdown_table(rows: Sequence[Sequence[str]], header: Sequence[str], align: str = "---:") -> str:
    """A markdown table (``|`` in a cell escaped); every column but the first aligned by ``align``."""
    sep = ["---", *[align] * (len(header) - 1)]
    cells = [header, *([c.replace("|", "\\|") for c in r] for r in rows)]
    cells[0] = [c.replace("|", "\\|") for c in header]
    return "\n".join("| " + " | ".join(r) + " |" for r in [cells[0], sep, *cells[1:]])


def metric_label(m: Metric) -> str:
    """A metric's table label with its unit: ``"max |e_x| [mm]"``."""
    return f"{m.label} [{m.unit}]" if m.unit else m.label


def metric_value(metrics: dict[str, Any], key: str, fmt: str) -> str:
    """One metric as table text; a diverged run shows its divergence once (first column), never a number."""
    v = metrics[key]
    if isinstance(v, bool):
        return "yes" if v else "no"
    d = divergence(metrics)
    if d:
        return d if key == METRICS[0].name else "-"
    return fmt.format(v)


def bounds_text() -> str:
    """The rig bounds as text: ``"max |e_x| <= 1.5 mm, ..."``."""
    units = {m.name: (m.label, m.unit) for m in METRICS}
    return ", ".join(f"{units[k][0]} <= {v:g} {units[k][1]}" for k, v in RIG_BOUNDS.items())


def timing_line(name: str, r: Any) -> str:
    """A run's wall-clock figures in one line (they vary from run to run)."""
    t = r.timing
    return (
        f"{name}: {r.scenario.duration:g} s simulated in {t['wall_s'] * 1e3:.0f} ms "
        f"({t['real_time_factor']:.0f}x real time); controller step median {t['step_p50_us']:.2f} us, "
        f"p99 {t['step_p99_us']:.2f} us, NMPC samples median {t['nmpc_step_p50_us']:.2f} us"
    )
