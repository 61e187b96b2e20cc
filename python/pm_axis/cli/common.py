"""The ``pm-axis`` command line.

Never a Python traceback for anything a user can type or give: every failure is one line
``pm-axis: error: ...`` naming the argument, key or file, with the exit codes of `EXIT_CODES`.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

from .analysis import DIVERGED_MM, METRICS, PAPER, RIG_BOUNDS, divergence, failed_bounds, fmt_ex
from .errors import InvalidInput, PmAxisError, SolverError
from .scenario import BUILTIN_NAMES, Scenario, parse_toml

#: Exit codes of every command (the `--help` epilog and docs/cli.md print this table).
EXIT_CODES: tuple[tuple[int, str], ...] = (
    (0, "success (findings, campaign, robustness, tune: also when some runs diverge or fail; the tables say which)"),
    (1, "a run failed (a solver error, or an internal error of pm-axis)"),
    (2, "bad input: an argument, a scenario key or file, an output path or figure format"),
    (3, "simulate: the run diverged or hit an end stop (a warning line says which)"),
    (130, "interrupted (Ctrl-C)"),
)

#: `demo --duration` bounds, s: at least one 1 ms sample, at most what the demo records in memory.
DEMO_DURATION = (1e-3, 600.0)
DEMO_DT = 1e-3


class CliError(PmAxisError):
    """Bad command-line input (exit code 2); the message names the argument or file."""


class _Formatter(argparse.HelpFormatter):
    """Wraps descriptions as usual; keeps the exit-code table of the epilog as written."""

    def _fill_text(self, text: str, width: int, indent: str) -> str:
        if text.startswith("exit codes:"):
            return "".join(indent + line for line in text.splitlines(keepends=True))
        return super()._fill_text(text, width, indent)


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors: ``pm-axis: error: <command>: <message> (see --help)``."""

    def error(self, message: str) -> NoReturn:
        where = self.prog.removeprefix("pm-axis").strip()
        prefix = f"{where}: " if where else ""
        self.exit(2, f"pm-axis: error: {prefix}{message} (see {self.prog} --help)\n")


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
        _progress(f"pm-axis: notice: scenario file {arg!r} is empty: every key takes its default (nominal)")
    data.setdefault("name", p.stem)
    try:
        return Scenario.from_dict(data)
    except InvalidInput as e:
        raise InvalidInput(f"scenario file {arg!r}: {e}") from None


def _bounded_float(lo: float, hi: float, unit: str = "") -> Any:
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


def _bounded_int(lo: int, hi: int) -> Any:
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
    from . import plots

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


def _save(what: str, path: Path, write: Any) -> Path:
    try:
        return Path(write())
    except OSError as e:
        raise CliError(f"{what}: cannot write {str(path)!r} ({e.strerror})") from None


# ---- output --------------------------------------------------------------------------------------------


def _dump(obj: Any) -> None:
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


def _table(rows: Sequence[Sequence[str]], header: Sequence[str]) -> str:
    w = [max(len(r[i]) for r in [header, *rows]) for i in range(len(header))]
    line = "  ".join("-" * n for n in w)

    def fmt(r: Sequence[str]) -> str:
        return "  ".join(c.rjust(n) if i else c.ljust(n) for i, (c, n) in enumerate(zip(r, w, strict=True)))

    return "\n".join([fmt(header), line, *map(fmt, rows)])


def _markdown(rows: Sequence[Sequence[str]], header: Sequence[str], align: str = "---:") -> str:
    sep = ["---", *[align] * (len(header) - 1)]
    cells = [header, *([c.replace("|", "\\|") for c in r] for r in rows)]
    cells[0] = [c.replace("|", "\\|") for c in header]
    return "\n".join("| " + " | ".join(r) + " |" for r in [cells[0], sep, *cells[1:]])


def _label(m: Any) -> str:
    return f"{m.label} [{m.unit}]" if m.unit else m.label


def _value(metrics: dict[str, Any], key: str, fmt: str) -> str:
    """One metric as table text; a diverged run shows its divergence once (first column), never a number."""
    v = metrics[key]
    if isinstance(v, bool):
        return "yes" if v else "no"
    d = divergence(metrics)
    if d:
        return d if key == METRICS[0].name else "-"
    return fmt.format(v)


PAPER_COLUMN = {
    "max_abs_ex_mm": f"~{PAPER['max_abs_ex_mm']:g} / ~{PAPER['max_abs_ex_mm_no_observer']:g}",
    "max_abs_ep_bar": f"~{PAPER['max_abs_ep_bar']:g}",
    "ss_abs_ex_mm": "negligible",
    "ss_abs_ep_bar": f"< {PAPER['ss_abs_ep_bar']:g}",
}


def _metric_rows(results: dict[str, Any]) -> list[tuple[str, ...]]:
    return [
        (_label(m), *(_value(r.metrics, m.name, m.fmt) for r in results.values()), PAPER_COLUMN.get(m.name, ""))
        for m in METRICS
    ]


def _bounds_text() -> str:
    units = {m.name: (m.label, m.unit) for m in METRICS}
    return ", ".join(f"{units[k][0]} <= {v:g} {units[k][1]}" for k, v in RIG_BOUNDS.items())


def reproduce_markdown(results: dict[str, Any]) -> str:
    """The README's table of `pm-axis reproduce` (deterministic: no timing)."""
    header = ("metric (after 0.5 s)", *results, "paper (rig / no observer)")
    lines = [_markdown(_metric_rows(results), header), ""]
    for name in ("rig", "rig_no_observer"):
        if name in results:
            fails = failed_bounds(results[name].metrics)
            verdict = "meets every rig bound" if not fails else "fails " + ", ".join(fails)
            lines.append(f"- `{name}` {verdict}.")
    on, off = results.get("rig"), results.get("rig_no_observer")
    if on and off and not (divergence(on.metrics) or divergence(off.metrics)):
        a, b = on.metrics["max_abs_ex_mm"], off.metrics["max_abs_ex_mm"]
        lines.append(
            f"- Without the observer the maximum position error is {b / a:.1f}x larger ({b:.2f} vs {a:.2f} mm)."
        )
    hard, hard_off = results.get("rig_hard"), results.get("rig_hard_no_observer")
    if hard and hard_off:
        lines.append(
            f"- On `rig_hard` (every plant and sensor effect on, docs/effects.md) the paper's controller gets "
            f"{fmt_ex(hard.metrics)} against the paper's ~{PAPER['max_abs_ex_mm']:g} mm on its rig, and "
            f"{fmt_ex(hard_off.metrics)} without the observer against the paper's "
            f"~{PAPER['max_abs_ex_mm_no_observer']:g} mm."
        )
    lines.append(f"- The rig bounds: {_bounds_text()}.")
    return "\n".join(lines)


def _run_row(r: dict[str, Any]) -> tuple[str, ...]:
    d = divergence(r)
    if d:
        return (r["case"], d, "-", "-", "-")
    fails = r["failed_bounds"]
    bounds = "all met" if not fails else "fails " + ", ".join(fails)
    return (
        r["case"],
        f"{r['max_abs_ex_mm']:.3f}",
        f"{r['max_abs_ep_bar']:.4f}",
        f"{r['ss_abs_ex_mm']:.4f}",
        bounds,
    )


_RUN_HEADER = ("case", "max |e_x| [mm]", "max |e_p| [bar]", "steady |e_x| [mm]", "rig bounds")


def findings_markdown(fs: Sequence[Any]) -> str:
    """The README's findings: one summary table, then every run of every study."""
    summary = [(f.title, f.paper, f.verdict) for f in fs]
    lines = [_markdown(summary, ("finding", "paper", "measured on `rig`"), align="---"), ""]
    lines.append(f"Every run (the rig bounds: {_bounds_text()}):")
    lines.append("")
    rows = [(f.title, *_run_row(r)) for f in fs for r in f.rows()]
    lines.append(_markdown(rows, ("finding", *_RUN_HEADER)))
    return "\n".join(lines)


def _timing_line(name: str, r: Any) -> str:
    t = r.timing
    return (
        f"{name}: {r.scenario.duration:g} s simulated in {t['wall_s'] * 1e3:.0f} ms "
        f"({t['real_time_factor']:.0f}x real time); controller step median {t['step_p50_us']:.2f} us, "
        f"p99 {t['step_p99_us']:.2f} us, NMPC samples median {t['nmpc_step_p50_us']:.2f} us"
    )


def _t_p_ms(sc: Scenario) -> float:
    c = sc.to_dict()["controller"]
    return float(c["horizon"] * c["sample_time"] * 1e3)


# ---- commands ------------------------------------------------------------------------------------------


def cmd_demo(args: argparse.Namespace) -> int:
    """Open-loop plant demo: fill the left muscle, vent the right one, then reverse."""
    from .plant import Plant

    plant = Plant(load_scenario(args.scenario))
    n = max(1, int(round(args.duration / DEMO_DT)))
    t = np.arange(n) * DEMO_DT
    s = np.where((t % 2.0) < 1.0, args.opening, -args.opening)
    states = plant.simulate(np.column_stack([s, -s]), DEMO_DT)
    tt = np.arange(n + 1) * DEMO_DT
    every = max(1, int(round(0.25 / DEMO_DT)))
    idx = list(range(0, n + 1, every))
    if idx[-1] != n:
        idx.append(n)
    if args.json:
        _dump(
            {
                "t": tt[idx].tolist(),
                "x": states[idx, 0].tolist(),
                "p_l": states[idx, 2].tolist(),
                "p_r": states[idx, 3].tolist(),
                "end_stop_hit": plant.end_stop_hit,
            },
        )
    else:
        rows = [
            (
                f"{tt[i]:.3f}",
                f"{states[i, 0] * 1e3:.1f}",
                f"{states[i, 1]:.3f}",
                f"{states[i, 2] / 1e5:.3f}",
                f"{states[i, 3] / 1e5:.3f}",
            )
            for i in idx
        ]
        print(f"open-loop demo on '{plant.scenario.name}': spools +-{args.opening:g}, reversing every 1 s")
        print(_table(rows, ("t [s]", "x_S [mm]", "v_S [m/s]", "p_l [bar]", "p_r [bar]")))
        print(f"end stop hit: {'yes' if plant.end_stop_hit else 'no'}")
    return 0


def cmd_reproduce(args: argparse.Namespace) -> int:
    """Every built-in scenario: table, markdown or JSON, optional figures like the paper's."""
    from .analysis import reproduce

    out = out_dir(args.out) if args.out else None
    results = reproduce(progress=None if args.quiet else _progress)
    if args.json:
        _dump(
            {
                "scenarios": {n: r.metrics for n, r in results.items()},
                "timing": {n: r.timing for n, r in results.items()},
            },
        )
    elif args.markdown:
        print(reproduce_markdown(results))
    else:
        print("pm-axis reproduce: the paper's experiment (Fig. 4 trajectory) in simulation\n")
        print(_table(_metric_rows(results), ("metric", *results, "paper: rig / no observer")))
        print()
        for n, r in results.items():
            print(_timing_line(n, r))
    if out is not None:
        from . import plots
        from .figures_lukes import plot_feedback_law

        files = [
            _save("--out", out / f"fig4_{n}.png", lambda r=r, n=n: plots.fig4(r, out / f"fig4_{n}.png"))
            for n, r in results.items()
        ]
        f5 = out / "fig5_observer.png"
        files.append(_save("--out", f5, lambda: plots.fig5(results["rig"], results["rig_no_observer"], f5)))
        f2 = out / "fig2_lukes_law.png"
        _save("--out", f2, lambda: (plot_feedback_law(path=f2), f2)[1])
        files.append(f2)
        _progress("figures: " + ", ".join(str(f) for f in files))
    return 0


def cmd_findings(args: argparse.Namespace) -> int:
    """The paper's findings measured on the rig scenario; diverged runs are reported, not an error."""
    from .analysis import findings

    out = out_dir(args.out) if args.out else None
    fs = findings(progress=None if args.quiet else _progress)
    if args.json:
        _dump(
            {"findings": [{"title": f.title, "paper": f.paper, "verdict": f.verdict, "runs": f.rows()} for f in fs]},
        )
    elif args.markdown:
        print(findings_markdown(fs))
    else:
        for f in fs:
            print(f"== {f.title}\n   paper:    {f.paper}\n   measured: {f.verdict}")
            print(_table([_run_row(r) for r in f.rows()], _RUN_HEADER))
            print()
    if out is not None:
        from . import plots

        files = [
            _save(
                "--out",
                out / f"finding_{f.slug}.png",
                lambda f=f: plots.finding_figure(f, out / f"finding_{f.slug}.png"),
            )
            for f in fs
        ]
        _progress("figures: " + ", ".join(str(f) for f in files))
    return 0


def cmd_faults(args: argparse.Namespace) -> int:
    """The fault matrix; exit 1 if a case breaks the matrix's rules."""
    from .faults import matrix_markdown, run_matrix

    rows = run_matrix(progress=None if args.quiet else _progress)
    if args.json:
        _dump(
            {
                "cases": [
                    {
                        "name": r.case.name,
                        "fault": r.case.fault,
                        "level": r.level,
                        "max_abs_ex_mm": r.max_ex_mm,
                        "outcome": r.outcome_text(),
                        "without_supervisor_max_abs_ex_mm": r.off_max_ex_mm,
                        "without_supervisor_end_stop_hit": r.off_end_stop,
                        "violations": r.violations(),
                    }
                    for r in rows
                ]
            }
        )
    elif args.markdown:
        print(matrix_markdown(rows), end="")
    else:
        print(
            _table(
                [
                    (r.case.name, str(r.level), f"{r.max_ex_mm:.2f}", r.outcome_text(), f"{r.off_max_ex_mm:.2f}")
                    for r in rows
                ],
                ("fault", "level", "max |e_x| mm", "outcome", "without: max |e_x| mm"),
            )
        )
    bad = [f"{r.case.name}: {', '.join(r.violations())}" for r in rows if r.violations()]
    for b in bad:
        print(f"pm-axis: warning: {b}", file=sys.stderr)
    return 1 if bad else 0


def cmd_simulate(args: argparse.Namespace) -> int:
    """One scenario: metrics table or JSON, optional Fig. 4-like plot; exit 3 if the run diverged."""
    from .simulation import simulate

    sc = load_scenario(args.scenario)
    plot = plot_file(args.plot) if args.plot else None
    if not args.quiet:
        _progress(f"simulating {sc.name} ({sc.duration:g} s, T_P = {_t_p_ms(sc):g} ms) ...")
    r = simulate(sc)
    d = divergence(r.metrics)
    if args.json:
        _dump({"scenario": sc.name, "metrics": r.metrics, "diverged": d is not None, "timing": r.timing})
    else:
        rows = [(_label(m), _value(r.metrics, m.name, m.fmt)) for m in METRICS]
        print(_table(rows, (sc.name, "value")))
        print(_timing_line(sc.name, r))
    if plot is not None:
        from . import plots

        _progress(f"figure: {_save('--plot', plot, lambda: plots.fig4(r, plot))}")
    if d:
        why = (
            "the carriage hit an end stop"
            if r.metrics["end_stop_hit"]
            else f"its position error is non-finite or above {DIVERGED_MM:g} mm"
        )
        _progress(f"pm-axis: warning: {sc.name}: the run diverged: {why} (exit code 3)")
        return 3
    return 0


#: `run --seconds` bounds, s.
RUN_SECONDS = (1e-3, 86400.0)


#: An argparse type: a SCHED_FIFO priority 0..99 (0: the default policy).
_priority = _bounded_int(0, 99)


def _status_line(st: dict[str, Any]) -> str:
    x, _, p_l, p_r = st["measurement"]
    late = st["lateness_us"]
    return (
        f"t {st['t']:8.3f} s  x_S {x * 1e3:7.2f} mm  p {p_l * 1e-5:5.2f}/{p_r * 1e-5:5.2f} bar  "
        f"s {st['command'][0]:+.3f}/{st['command'][1]:+.3f}  level {st['level']}  "
        f"overruns {st['overruns']}  missed {st['missed']}  late {'-' if math.isnan(late) else f'{late:6.1f}'} us"
    )


def cmd_run(args: argparse.Namespace) -> int:
    """The scenario's controller against its simulated plant in the real-time runner: live status on a
    terminal, then the timing table. Ctrl-C stops the loop with the valves closed (exit code 130)."""
    import time
    import warnings

    from .runner import Runner, SimIO, stats_table
    from .simulation import AxisController
    from .supervisor import Supervisor

    sc = load_scenario(args.scenario)
    ctrl: AxisController | Supervisor = Supervisor(sc) if sc["supervisor"]["enabled"] else AxisController(sc)
    runner = Runner(
        ctrl,
        SimIO(sc, realtime=args.realtime),
        ctrl.inner_sample_time,
        wait=args.wait,
        spin=args.spin * 1e-6,
        priority=args.priority,
    )
    live = sys.stderr.isatty() and not args.quiet and not args.json
    if not args.quiet:
        pace = "real time" if args.realtime else "as fast as possible"
        _progress(f"running {sc.name} for {args.seconds:g} s ({pace}, period {ctrl.inner_sample_time * 1e3:g} ms) ...")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        runner.start(args.seconds)
    for w in caught:
        _progress(f"pm-axis: warning: {w.message}")
    try:
        while runner.running:
            if live:
                print("\r" + _status_line(runner.status()), end="", file=sys.stderr, flush=True)
            time.sleep(0.2)
        stats = runner.stop()
    except KeyboardInterrupt:
        runner.stop()
        if live:
            print(file=sys.stderr)
        raise
    if live:
        print("\r" + _status_line(runner.status()), file=sys.stderr, flush=True)
    if args.json:
        _dump({"scenario": sc.name, "status": runner.status(), "stats": stats})
    else:
        print(stats_table(stats))
    return 0


def cmd_schema(args: argparse.Namespace) -> int:
    """Every scenario key: type, unit, default, range or choices, and what it does."""
    from . import schema  # type: ignore[attr-defined, unused-ignore]

    if args.json:
        _dump(schema.as_json())
    else:
        print(schema.markdown())
    return 0


def _progress(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


# ---- parser --------------------------------------------------------------------------------------------


def exit_codes_text() -> str:
    return "exit codes:\n" + "\n".join(f"  {code:<4} {what}" for code, what in EXIT_CODES)


def build_parser() -> argparse.ArgumentParser:
    from . import __version__

    p = _Parser(
        prog="pm-axis",
        description="NMPC of a pneumatic-muscle linear axis (Aschemann & Schindele), Rust core.",
        epilog=exit_codes_text(),
        formatter_class=_Formatter,
    )
    p.add_argument("--version", action="version", version=f"pm-axis {__version__}")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    common: dict[str, Any] = {"epilog": exit_codes_text(), "formatter_class": _Formatter}
    scenario_help = f"built-in name ({', '.join(BUILTIN_NAMES)}) or TOML file"

    r = sub.add_parser(
        "reproduce",
        **common,
        help="the paper's experiment: the built-in scenarios",
        description="Runs the built-in scenarios on the paper's trajectory and prints their metrics.",
    )
    g = r.add_mutually_exclusive_group()
    g.add_argument(
        "--json", action="store_true", help='machine-readable: {"scenarios": {name: metrics}, "timing": ...}'
    )
    g.add_argument("--markdown", action="store_true", help="the README's table (markdown, no timing)")
    r.add_argument(
        "--out", metavar="DIR", help="write figures like the paper's Figs. 2, 4 and 5 (PNG) to DIR (created)"
    )
    r.add_argument("--quiet", action="store_true", help="no progress messages")
    r.set_defaults(func=cmd_reproduce)

    f = sub.add_parser(
        "findings",
        **common,
        help="the paper's findings measured: observer, horizon, Lukes degree, Euler/Heun",
        description="Measures the paper's findings on the rig scenario. Runs that diverge are reported in "
        "the table, and the exit code stays 0.",
    )
    g = f.add_mutually_exclusive_group()
    g.add_argument("--json", action="store_true", help="machine-readable output")
    g.add_argument("--markdown", action="store_true", help="the README's findings tables (markdown)")
    f.add_argument("--out", metavar="DIR", help="write one figure per finding (PNG) to DIR (created)")
    f.add_argument("--quiet", action="store_true", help="no progress messages")
    f.set_defaults(func=cmd_findings)

    s = sub.add_parser(
        "simulate",
        **common,
        help="one scenario (built-in name or TOML file)",
        description="Runs one scenario's closed loop. Exit code 3 (with a warning) if the run diverged or "
        "hit an end stop.",
    )
    s.add_argument("scenario", help=scenario_help)
    s.add_argument("--json", action="store_true", help="machine-readable output")
    s.add_argument(
        "--plot", metavar="FILE", help="write a Fig. 4-like figure; the format from the extension (png, pdf, svg, ...)"
    )
    s.add_argument("--quiet", action="store_true", help="no progress messages")
    s.set_defaults(func=cmd_simulate)

    lo, hi = DEMO_DURATION
    d = sub.add_parser(
        "demo",
        **common,
        help="open-loop plant demo (valves driven, no controller)",
        description="Drives both valves open loop (+-OPENING, reversing every 1 s) and prints the plant state "
        "every 0.25 s.",
    )
    d.add_argument("scenario", nargs="?", default="nominal", help=f"{scenario_help} (default: nominal)")
    d.add_argument(
        "--duration",
        type=_bounded_float(lo, hi, "s"),
        default=4.0,
        metavar="S",
        help=f"simulated time in s, {lo:g} to {hi:g} (default: 4)",
    )
    d.add_argument(
        "--opening",
        type=_bounded_float(0.0, 1.0),
        default=0.05,
        help="spool opening, a fraction of full opening in [0, 1] (default: 0.05)",
    )
    d.add_argument("--json", action="store_true", help="machine-readable output")
    d.set_defaults(func=cmd_demo)

    lo, hi = RUN_SECONDS
    rn = sub.add_parser(
        "run",
        **common,
        help="the controller against the simulated plant in the real-time runner, with timing stats",
        description="Runs the scenario's controller against its simulated plant in the fixed-period runner "
        "(absolute deadlines, SCHED_FIFO where allowed) and prints the timing statistics: p50/p99/max of read, "
        "compute and write time, lateness and jitter, overruns and missed deadlines. Live status on a terminal. "
        "Ctrl-C stops the loop with the valves closed.",
    )
    rn.add_argument("scenario", help=scenario_help)
    rn.add_argument("--realtime", action="store_true", help="keep to the wall clock (default: as fast as possible)")
    rn.add_argument(
        "--seconds",
        type=_bounded_float(lo, hi, "s"),
        default=10.0,
        metavar="S",
        help=f"run time in s, {lo:g} to {hi:g} (default: 10)",
    )
    rn.add_argument(
        "--wait", choices=("sleep", "spin"), default="spin", help="sleep to each deadline, or spin its end (default)"
    )
    rn.add_argument(
        "--spin",
        type=_bounded_float(0.0, 1000.0, "us"),
        default=200.0,
        metavar="US",
        help="the spun end of each wait, microseconds, 0 to 1000 (default: 200)",
    )
    rn.add_argument(
        "--priority",
        type=_priority,
        default=80,
        metavar="N",
        help="SCHED_FIFO priority 1..99, 0 for the default policy (default: 80; a warning if refused)",
    )
    rn.add_argument("--json", action="store_true", help="machine-readable output")
    rn.add_argument("--quiet", action="store_true", help="no progress messages or live status")
    rn.set_defaults(func=cmd_run)

    sc = sub.add_parser(
        "schema",
        **common,
        help="every scenario key: type, unit, default, range, meaning",
        description="Prints the scenario schema: every key as a dotted path with its type, unit, default, "
        "allowed range or choices and what it does.",
    )
    g = sc.add_mutually_exclusive_group()
    g.add_argument("--markdown", action="store_true", help="a markdown table (the default)")
    g.add_argument("--json", action="store_true", help="machine-readable: a list of keys")
    sc.set_defaults(func=cmd_schema)

    fm = sub.add_parser(
        "faults",
        **common,
        help="the fault matrix: every fault kind on rig, with and without the supervisor",
        description="Runs every fault kind on the rig scenario, starting in the middle of a move, with the "
        "supervisor on and off, and checks the outcome of each. Exit code 1 if a case breaks a rule.",
    )
    g = fm.add_mutually_exclusive_group()
    g.add_argument("--json", action="store_true", help="machine-readable output")
    g.add_argument("--markdown", action="store_true", help="the README's table (markdown)")
    fm.add_argument("--quiet", action="store_true", help="no progress messages")
    fm.set_defaults(func=cmd_faults)

    from .identify import cli as identify_cli

    identify_cli.add_parser(sub)
    from . import cli_campaign

    cli_campaign.add_parsers(sub)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """The console script: the exit code of `EXIT_CODES`; errors are one line on stderr, never a traceback."""
    try:
        args = build_parser().parse_args(argv)
        return int(args.func(args))
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except (CliError, InvalidInput) as e:
        print(f"pm-axis: error: {e}", file=sys.stderr)
        return 2
    except SolverError as e:
        print(f"pm-axis: error: the run failed: {e}", file=sys.stderr)
        return 1
    except PmAxisError as e:
        print(f"pm-axis: error: {e}", file=sys.stderr)
        return 1
    except BrokenPipeError:  # output piped into `head` and the like
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0
    except MemoryError:
        print("pm-axis: error: out of memory", file=sys.stderr)
        return 1
    except Exception as e:  # a bug of pm-axis: one line, and the traceback on request
        if os.environ.get("PM_AXIS_TRACEBACK"):
            raise
        print(
            f"pm-axis: error: internal error: {type(e).__name__}: {e} (PM_AXIS_TRACEBACK=1 shows the traceback)",
            file=sys.stderr,
        )
        return 1


if __name__ == "__main__":
    raise SystemExit(main())
