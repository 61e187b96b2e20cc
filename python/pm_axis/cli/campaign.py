"""The campaign commands of ``pm-axis``: ``campaign`` (a TOML campaign to a CSV or Parquet table),
``robustness`` (the built-in robustness campaign) and ``tune`` (the search that found the ``tuned`` preset,
or its report). Failed or diverged runs are rows of the table and the exit code stays 0; Ctrl-C writes the
finished rows and exits 130."""

from __future__ import annotations

import argparse
from collections import Counter
from pathlib import Path
from typing import Any

from ..errors import InvalidInput
from .common import CliError, add_command, bounded_int, out_dir, plot_file, progress, save, writable_file

__all__ = ["add_parser", "cmd_campaign", "cmd_robustness", "cmd_tune", "executor"]

#: An argparse type: a count in [1, 1024] (workers, passes, starts).
_count = bounded_int(1, 1024)


def _need_pandas() -> None:
    try:
        import pandas  # noqa: F401
    except ImportError:
        raise CliError("campaigns need pandas and tqdm: pip install 'pm-axis[campaign]'") from None


def executor(args: argparse.Namespace) -> tuple[Any, Any]:
    """The executor of ``--workers`` / ``--scheduler`` (None: one thread per core) and what to close."""
    if args.workers is not None and args.scheduler is not None:
        raise CliError("--workers and --scheduler exclude each other (--workers sets the local thread pool)")
    if args.scheduler is not None:
        try:
            from distributed import Client
        except ImportError:
            raise CliError("--scheduler needs dask.distributed: pip install 'pm-axis[dask]'") from None
        try:
            client = Client(args.scheduler, timeout="10s")
        except (OSError, TimeoutError, ValueError) as e:
            raise CliError(f"--scheduler: cannot connect to {args.scheduler!r} ({e})") from None
        return client, client
    if args.workers is not None:
        from concurrent.futures import ThreadPoolExecutor

        pool = ThreadPoolExecutor(args.workers, thread_name_prefix="pm-axis-campaign")
        return pool, pool
    return None, None


def _close(obj: Any) -> None:
    if obj is None:
        return
    if hasattr(obj, "shutdown"):
        obj.shutdown(wait=False, cancel_futures=True)
    else:
        obj.close()


def _out_table(arg: str) -> Path:
    p = Path(arg)
    if p.suffix.lower() not in (".csv", ".parquet"):
        raise CliError(f"--out: {arg!r}: the table is written as .csv or .parquet")
    if p.suffix.lower() == ".parquet":
        try:
            import pyarrow  # noqa: F401
        except ImportError:
            raise CliError("--out: Parquet needs pyarrow: pip install pyarrow") from None
    return writable_file(arg, "--out")


def _write(result: Any, path: Path) -> Path:
    write = result.to_parquet if path.suffix.lower() == ".parquet" else result.to_csv
    return save("--out", path, lambda: write(path))


def _summary(result: Any) -> str:
    t = result.table
    counts = Counter(t["status"])
    parts = ", ".join(f"{n} {s}" for s, n in sorted(counts.items()))
    ok = t[t["status"] == "ok"]
    worst = f"; worst max |e_x| of the finished runs {ok['max_abs_ex_mm'].max():.3f} mm" if len(ok) else ""
    return f"{len(t)} runs: {parts}{worst}"


def _campaign_plot(result: Any, spec: dict[str, Any], path: Path) -> Path:
    c = result.campaign
    p = spec.get("plot", {})
    if not isinstance(p, dict):
        raise InvalidInput("plot: must be a table {kind, x, y, hue, metric}")
    kind = p.get("kind", "heatmap" if len(c.grid_keys) >= 2 else "scatter")
    if kind == "heatmap":
        keys = c.grid_keys
        if len(keys) < 2 and ("x" not in p or "y" not in p):
            raise InvalidInput("plot: a heatmap needs two grid keys (give plot.x and plot.y)")
        x, y = p.get("x", keys[0] if keys else None), p.get("y", keys[1] if len(keys) > 1 else None)
        metric = p.get("metric", "max_abs_ex_mm")
        return save("--plot", path, lambda: (result.heatmap(x, y, metric, path=path), path)[1])
    if kind != "scatter":
        raise InvalidInput(f"plot.kind: must be 'heatmap' or 'scatter', got {kind!r}")
    x = p.get("x", c.varied[0])
    y = p.get("y", p.get("metric", "max_abs_ex_mm"))
    hue = p.get("hue", c.varied[1] if len(c.varied) > 2 else None)
    return save("--plot", path, lambda: (result.plot(x, y, hue, path=path), path)[1])


def cmd_campaign(args: argparse.Namespace) -> int:
    """Run a TOML campaign and write its table; failed runs are rows (exit 0)."""
    from ..campaign import Campaign, CampaignInterrupted, run
    from ..scenario import read_toml

    _need_pandas()
    out = _out_table(args.out)
    plot = plot_file(args.plot) if args.plot else None
    spec_path = Path(args.spec)
    c = Campaign.from_toml(spec_path)
    spec = read_toml(spec_path)
    ex, close = executor(args)
    if not args.quiet:
        progress(f"campaign {c.name}: {len(c)} runs")
    try:
        result = run(c, ex, progress=not args.quiet)
    except CampaignInterrupted as e:
        _write(e.result, out)
        progress(f"interrupted: wrote the {len(e.result.table)} finished runs of {len(c)} to {out}")
        raise KeyboardInterrupt from None
    finally:
        _close(close)
    _write(result, out)
    print(f"{c.name}: {_summary(result)}; table: {out}")
    if plot is not None:
        progress(f"figure: {_campaign_plot(result, spec, plot)}")
    return 0


def cmd_robustness(args: argparse.Namespace) -> int:
    """The robustness campaign on the scenarios, tables and figures."""
    from .. import robustness as rb
    from ..campaign import CampaignInterrupted

    _need_pandas()
    out = out_dir(args.out) if args.out else None
    ex, close = executor(args)
    results = {}
    try:
        for s in args.scenarios:
            if not args.quiet:
                progress(f"robustness on {s}: {len(rb.campaign(s))} runs")
            results[s] = rb.run(rb.campaign(s), ex, progress=not args.quiet)
    except CampaignInterrupted as e:
        if out is not None:
            _write(e.result, out / "robustness_interrupted.csv")
        raise KeyboardInterrupt from None
    finally:
        _close(close)
    if args.markdown:
        print(rb.markdown(results))
    else:
        for s, r in results.items():
            print(f"{s}: {_summary(r)}")
        print()
        print(rb.markdown(results))
    if out is not None:
        files = [_write(r, out / f"robustness_{s}.csv") for s, r in results.items()]
        fig = out / "robustness.png"
        files.append(save("--out", fig, lambda: rb.figure(results, fig)))
        progress("written: " + ", ".join(str(f) for f in files))
    return 0


def cmd_tune(args: argparse.Namespace) -> int:
    """Search the controller settings (or, with --report, compare the shipped presets)."""
    from .. import tune
    from ..scenario import CONTROLLER_PRESETS
    from ..simulation import mm_text

    _need_pandas()
    ex, close = executor(args)
    report = None if args.quiet else progress
    try:
        settings = {k: CONTROLLER_PRESETS[k] for k in ("paper", "tuned")}
        if not args.report:
            found = tune.search(ex, passes=args.passes, starts=args.starts, progress=report)
            print(f"found (worst training max |e_x| {mm_text(found.cost)}, {len(found.tried)} candidates):")
            print(f"  [controller] {tune.settings_text(found.settings)}")
            settings = {"paper": CONTROLLER_PRESETS["paper"], "found": found.settings}
        rows = tune.report(settings, ex)
    finally:
        _close(close)
    print(tune.report_markdown(rows))
    return 0


def _execution_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--workers", type=_count, metavar="N", help="local thread pool of N threads (default: one per core)")
    p.add_argument(
        "--scheduler", metavar="ADDRESS", help="run on a Dask cluster (e.g. tcp://host:8786); excludes --workers"
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar or messages")


def add_parser(subparsers: argparse._SubParsersAction[Any]) -> None:
    """Register ``campaign``, ``robustness`` and ``tune``."""
    c = add_command(
        subparsers,
        "campaign",
        help="a campaign of runs over a grid and/or samples of scenario keys (TOML) to a table",
        description="Runs a campaign (base scenario, grid, samples, n, seed; see pm_axis.campaign) and writes one "
        "row per run. Runs that fail or diverge are rows with their status, and the exit code stays 0.",
    )
    c.add_argument("spec", metavar="SPEC.toml", help="the campaign file")
    c.add_argument("--out", required=True, metavar="FILE", help="the table: .csv, or .parquet (needs pyarrow)")
    c.add_argument("--plot", metavar="FILE", help="a heatmap over the first two grid keys (or the spec's [plot] table)")
    _execution_options(c)
    c.set_defaults(func=cmd_campaign)

    from ..robustness import SCENARIOS

    r = add_command(
        subparsers,
        "robustness",
        help="the paper's and the tuned controller over mass, valve and friction, with and without observer",
        description="Runs the built-in robustness campaign: carriage mass 20 to 45 kg, valve conductance +-30 %, "
        "friction 0.5x to 2x, observer on and off, presets paper and tuned. Diverged runs are reported, exit 0.",
    )
    r.add_argument(
        "--scenarios",
        type=lambda s: [x for x in s.split(",") if x],
        default=list(SCENARIOS),
        metavar="A,B",
        help=f"scenarios (default: {','.join(SCENARIOS)})",
    )
    r.add_argument("--markdown", action="store_true", help="only the tables of docs/robustness.md (markdown)")
    r.add_argument("--out", metavar="DIR", help="write the tables (CSV) and the figure robustness.png to DIR")
    _execution_options(r)
    r.set_defaults(func=cmd_robustness)

    t = add_command(
        subparsers,
        "tune",
        help="search the controller settings over a training set of robustness cases",
        description="Coordinate search of horizon, pressure loops, initialisation, discretisation, observer "
        "bandwidth and iterations minimising the worst max |e_x| over training cases, then a report on rig, "
        "rig_hard and held-out cases. --report only compares the shipped presets paper and tuned.",
    )
    t.add_argument("--report", action="store_true", help="no search: the shipped presets' report")
    t.add_argument("--passes", type=_count, default=2, metavar="N", help="coordinate passes (default: 2)")
    t.add_argument("--starts", type=_count, default=24, metavar="N", help="random starts (default: 24)")
    t.add_argument("--markdown", action="store_true", help="the report as markdown (the default output)")
    _execution_options(t)
    t.set_defaults(func=cmd_tune)
