"""``pm-axis identify``: write the test programs (``experiments``), fit recorded experiments to a model
(``fit``), or rehearse the whole identification on a scenario's virtual rig (``demo``). The fits need scipy
(the ``identify`` extra)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from .common import (
    SCENARIO_HELP,
    CliError,
    add_command,
    bounded_int,
    load_scenario,
    need_scipy,
    plot_file,
    progress,
    save,
    writable_file,
)

__all__ = ["add_parser", "cmd_identify", "SECTIONS"]

#: The TOML tables `fit --section` may write the model keys under (the scenario sections taking them).
SECTIONS = ("plant", "controller.model")
#: What `fit` reads: CSV experiments and MCAP recordings.
_SUFFIXES = (".csv", ".mcap")

_DESCRIPTIONS = {
    "identify": "Identifies a rig's model: write the test programs (experiments), fit the recorded experiments to "
    "the model keys of a scenario's [plant] (fit), or rehearse both on a scenario's virtual rig (demo). The fits "
    "need scipy: pip install 'pm-axis[identify]'.",
    "experiments": "Writes one CSV file per test program (the column format `fit` reads) into DIR, created if "
    "missing: force tests, valve fill and vent steps, closed-valve motions, constant-velocity and acceleration runs, "
    "closed-loop sweeps, and hysteresis tests (contraction reversals of a filled muscle on the force bench).",
    "fit": "Fits recorded experiments and writes the model keys as TOML; prints every value with its standard "
    "error, each fit's residual checks and what the data did not determine. Each PATH is a folder (its *.csv "
    "experiments, each with its '# purpose:' line, and its *.mcap recordings of runs) or one such file. With "
    "force tests every fit is made, with hysteresis tests the muscles' force hysteresis too (the element count "
    "and reference pressure fixed, the plant's defaults); from closed-loop runs alone (recordings) the force map's "
    "part that F_l - F_r holds and the friction, the mass fixed, and no volume map or valve unless their experiments "
    "are given too (docs/identify.md, From recordings).",
    "demo": "Identifies a scenario's plant from its virtual rig (the scenario's plant and measuring chain), "
    "prints true against fitted values, and runs the scenario's closed loop with the datasheet and with the "
    "identified controller model (without the hysteresis tests). With --closed-loop-only from the closed-loop "
    "programs alone, as from recordings of the runner.",
}


def add_parser(subparsers: argparse._SubParsersAction[Any]) -> argparse.ArgumentParser:
    """Register ``identify`` and its three commands on ``subparsers``."""
    p = add_command(
        subparsers, "identify", help="identify a rig: test programs, fits, demo", description=_DESCRIPTIONS["identify"]
    )
    sub = p.add_subparsers(dest="action", required=True, metavar="{experiments,fit,demo}")
    e = add_command(
        sub, "experiments", help="write the test programs as CSV files", description=_DESCRIPTIONS["experiments"]
    )
    e.add_argument("--out", required=True, metavar="DIR", help="folder to write the programs to (no existing file)")
    f = add_command(
        sub,
        "fit",
        help="fit recorded experiments (CSV files, MCAP recordings) to a model",
        description=_DESCRIPTIONS["fit"],
    )
    f.add_argument(
        "paths",
        nargs="+",
        metavar="PATH",
        help="a folder of recorded experiments (*.csv) and recordings (*.mcap), or one such file; several may be given",
    )
    f.add_argument("--out", required=True, metavar="FILE", help="model TOML file to write")
    f.add_argument(
        "--report", metavar="FILE", help="figure of data against the fitted model; format from the extension"
    )
    f.add_argument(
        "--section", choices=SECTIONS, default=None, help="write the keys under this TOML table (default: none)"
    )
    f.add_argument(
        "--reference-volume",
        nargs=2,
        type=float,
        metavar=("CONTRACTION", "VOLUME"),
        help="the muscle's volume (m^3) at one contraction (m), at atmospheric pressure; default the datasheet's",
    )
    d = add_command(
        sub,
        "demo",
        help="identify a scenario's plant from its virtual rig; print true vs fitted",
        description=_DESCRIPTIONS["demo"],
    )
    d.add_argument("--scenario", default="rig", help=f"{SCENARIO_HELP} (default: rig)")
    d.add_argument(
        "--seed", type=bounded_int(0, 2**63 - 1), default=0, help="seed of the virtual rig's noise, >= 0 (default: 0)"
    )
    d.add_argument("--out", metavar="FILE", help="also write the fitted model TOML here")
    d.add_argument(
        "--closed-loop-only",
        action="store_true",
        help="only the closed-loop programs (what the runner plays and records): the force map's part in F_l - F_r "
        "and the friction, the mass fixed, no valve or volume map",
    )
    d.add_argument(
        "--markdown", action="store_true", help="markdown tables, with the closed loop of the identified model"
    )
    d.add_argument("--quiet", action="store_true", help="no progress messages")
    p.set_defaults(func=cmd_identify)
    return p


def _probe(arg: str, option: str) -> Path:
    """`writable_file`, and a file really opened for writing there (removed again if it did not exist)."""
    p = writable_file(arg, option)
    existed = p.exists()
    try:
        with open(p, "a", encoding="utf-8"):
            pass
    except OSError as e:
        raise CliError(f"{option}: cannot write {arg!r} ({e.strerror})") from None
    if not existed:
        p.unlink()
    return p


def _program_folder(arg: str) -> Path:
    """The folder of ``experiments --out``, created if missing, a file really written there (and removed)."""
    p = Path(arg)
    if not p.is_dir():
        if p.exists():
            raise CliError(f"--out: {arg!r} exists and is not a directory")
        try:
            p.mkdir(parents=True)
        except OSError as e:
            raise CliError(f"--out: cannot create directory {arg!r} ({e.strerror})") from None
    _probe(str(p / ".pm-axis-write-check"), "--out")
    return p


def _experiments(args: argparse.Namespace) -> int:
    from ..identify import experiments

    out = _program_folder(args.out)
    progs = experiments()
    for prog in progs:
        path = out / f"{prog.name}.csv"
        save("--out", path, lambda prog=prog, path=path: (prog.to_csv(path), path)[1])
    print(f"wrote {len(progs)} programs to {out}")
    return 0


def _inputs(paths: list[str]) -> list[Path]:
    """The experiment files of ``paths``: each a folder (its *.csv and *.mcap, sorted) or one such file."""
    files: list[Path] = []
    for arg in paths:
        p = Path(arg)
        if p.is_dir():
            found = sorted(f for f in p.iterdir() if f.suffix in _SUFFIXES and f.is_file())
            if not found:
                raise CliError(f"PATH: {arg!r}: no *.csv experiment files or *.mcap recordings")
            files += found
        elif p.is_file():
            if p.suffix not in _SUFFIXES:
                raise CliError(f"PATH: {arg!r}: neither a folder, a *.csv experiment nor a *.mcap recording")
            files.append(p)
        else:
            raise CliError(f"PATH: {arg!r} does not exist")
    seen: set[Path] = set()
    unique = []
    for f in files:  # a file given twice (itself and in its folder) is read once
        if f.resolve() not in seen:
            seen.add(f.resolve())
            unique.append(f)
    return unique


def _read_experiment(path: Path) -> Any:
    """A `RigData` of a CSV experiment or of a recording (its program's name and purpose, else closed_loop)."""
    from ..identify import RigData

    if path.suffix == ".csv":
        return RigData.from_csv(path)
    from ..recording import read

    rec = read(path)
    if rec.truncated:
        progress(f"pm-axis: warning: {path}: truncated (read up to its last complete chunk)")
    return rec.to_rigdata()


def _fit(args: argparse.Namespace) -> int:
    files = _inputs(args.paths)
    out = _probe(args.out, "--out")
    report = plot_file(args.report, "--report") if args.report else None
    need_scipy("identification")
    from ..identify import DATASHEET_VOLUME, identify_rig

    data = [_read_experiment(f) for f in files]
    ref = tuple(args.reference_volume) if args.reference_volume else DATASHEET_VOLUME
    model = identify_rig(data, reference_volume=ref)
    save("--out", out, lambda: (model.to_toml(out, section=args.section), out)[1])
    print(model.summary())
    for w in model.warnings():
        progress(f"pm-axis: warning: {w}")
    print(f"wrote {out}")
    if report is not None:

        def draw() -> Path:
            model.report(report)
            return report

        save("--report", report, draw)
        print(f"wrote {report}")
    return 0


def _demo(args: argparse.Namespace) -> int:
    sc = load_scenario(args.scenario)
    out = _probe(args.out, "--out") if args.out else None
    need_scipy("identification")
    from ..identify import comparison, experiments, format_table, identify_rig, truth_of, virtual_rig
    from ..identify.compare import closed_loop, format_markdown

    if not args.quiet:
        progress(f"identifying {sc.name} on its virtual rig ...")
    # the force tests' route does not use the sweeps (purpose closed_loop); closed-loop only: no force test; the
    # demo leaves the hysteresis tests out (`fit_hysteresis_of` runs them)
    progs = [
        p
        for p in experiments(hysteresis_tests=())
        if (p.kind == "closed_loop" if args.closed_loop_only else p.purpose != "closed_loop")
    ]
    data = virtual_rig(sc, progs, seed=args.seed)
    model = identify_rig(data)
    rows = comparison(model, truth_of(sc))
    loop = closed_loop(model, sc)
    what = "closed-loop virtual-rig runs alone" if args.closed_loop_only else "virtual-rig experiments"
    if args.markdown:
        print(f"`{sc.name}`'s plant identified from {len(data)} {what} (seed {args.seed}):\n")
        print(format_markdown(rows))
        if model.notes:
            print("\n" + "\n".join(f"- {n}" for n in model.notes))
        print("\nThe paper's controller with the identified model as `[controller.model]` (max |e_x|, mm):\n")
        print("| scenario | datasheet model | identified model |\n| --- | ---: | ---: |")
        for name, before, after in loop:
            print(f"| {name} | {before:.3f} | {after:.3f} |")
    else:
        print(f"scenario {sc.name}: {len(data)} {what}, seed {args.seed}")
        print(format_table(rows))
        for n in model.notes:
            print(f"note: {n}")
        print()
        for name, before, after in loop:
            print(f"{name}: max |e_x| {before:.3f} mm with the datasheet model, {after:.3f} mm identified")
    for w in model.warnings():
        progress(f"pm-axis: warning: {w}")
    if out is not None:
        save("--out", out, lambda: (model.to_toml(out), out)[1])
    return 0


def cmd_identify(args: argparse.Namespace) -> int:
    """Run the parsed ``identify`` command; returns the exit code."""
    return {"experiments": _experiments, "fit": _fit, "demo": _demo}[args.action](args)
