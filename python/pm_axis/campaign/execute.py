"""Running a campaign: `run_one` (one run as a table row, what the workers execute) and `run` (every run,
on a thread pool, any `concurrent.futures.Executor` or a Dask client; Ctrl-C keeps the finished rows and
stops the running simulations on threads only)."""

from __future__ import annotations

import math
import os
import sys
import time
from concurrent.futures import Executor, Future, ThreadPoolExecutor, as_completed
from typing import Any

from ..errors import InvalidInput, PmAxisError, SolverError
from ..scenario import Scenario
from ..simulation import ARRAYS, METRICS, CancelToken, divergence, simulate
from .result import CampaignResult
from .spec import Campaign

__all__ = ["STATUSES", "CampaignInterrupted", "run", "run_one"]

#: The status of a row: ok; diverged (see docs/metrics.md); end_stop (the carriage hit an end stop);
#: invalid (the run's scenario was refused, the message names the key); failed (a solver error); error
#: (any other exception, named in the message).
STATUSES = ("ok", "diverged", "end_stop", "invalid", "failed", "error")


def run_one(index: int, scenario: dict[str, Any], arrays: bool = False, cancel: Any = None) -> dict[str, Any]:
    """One run as a table row: status, message, the metrics (NaN if the run did not finish) and wall time;
    never raises but for a cancelled run (``KeyboardInterrupt``). What `run` sends to its workers."""
    t0 = time.perf_counter()
    row: dict[str, Any] = {"index": index}
    out: dict[str, Any] = {m.name: math.nan for m in METRICS}
    out["end_stop_hit"] = None
    status, message = "ok", ""
    result = None
    try:
        result = simulate(Scenario.from_dict(scenario), cancel=cancel)
    except InvalidInput as e:
        status, message = "invalid", str(e)
    except SolverError as e:
        status, message = "failed", str(e)
    except PmAxisError as e:
        status, message = "error", str(e)
    except Exception as e:  # a run must never end a campaign: the row says what went wrong
        status, message = "error", f"{type(e).__name__}: {e}"
    if result is not None:
        out = dict(result.metrics)
        d = divergence(out)
        if d:
            status = "end_stop" if out["end_stop_hit"] else "diverged"
            message = d
    row.update(out)
    row["status"] = status
    row["message"] = message
    row["wall_s"] = time.perf_counter() - t0
    if arrays and result is not None:
        row["_arrays"] = {k: getattr(result, k) for k in ARRAYS}
    return row


class CampaignInterrupted(KeyboardInterrupt):
    """Ctrl-C during `run`: ``result`` holds the finished rows (which runs were stopped: `run`)."""

    def __init__(self, result: CampaignResult) -> None:
        super().__init__(f"campaign interrupted after {len(result.table)} of {len(result.campaign)} runs")
        self.result = result


def _is_dask_client(ex: Any) -> bool:
    return type(ex).__module__.startswith("distributed") and hasattr(ex, "gather") and hasattr(ex, "submit")


class _Bar:
    """A tqdm bar on a terminal, nothing otherwise."""

    def __init__(self, total: int, show: bool, desc: str) -> None:
        self._bar = None
        if show and sys.stderr.isatty():
            try:
                from tqdm import tqdm
            except ImportError:  # pragma: no cover - tqdm comes with the campaign extra
                return
            self._bar = tqdm(total=total, desc=desc, unit="run", file=sys.stderr)

    def update(self) -> None:
        if self._bar is not None:
            self._bar.update(1)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()


def run(
    c: Campaign,
    executor: Executor | str | Any | None = None,
    progress: bool = True,
    arrays: bool = False,
) -> CampaignResult:
    """Run every case of ``c`` and return its table.

    ``executor``: None, a local thread pool with one thread per core (`simulate` releases the GIL);
    ``"serial"``; any `concurrent.futures.Executor`; or a ``dask.distributed.Client``. ``arrays=True``
    keeps each run's recorded arrays (``result.arrays``); otherwise runs record none. A run that fails or
    diverges is a row with its status.

    Ctrl-C raises `CampaignInterrupted` holding the rows of the runs that had finished. What happens to the
    others depends on where they run:

    - ``"serial"``, the own thread pool (None) or a `concurrent.futures.ThreadPoolExecutor`: the running
      simulations stop at their next inner sample (a shared cancel token) and the queued ones never start;
      the own pool is shut down before `run` returns.
    - any other `concurrent.futures.Executor` (a ``ProcessPoolExecutor``): the queued runs are cancelled,
      but the token does not reach other processes, so the runs already executing go on to their end in
      their workers (unless the workers receive the Ctrl-C themselves, as a terminal's foreground process
      group does) and their rows are lost; the executor is the caller's and stays open.
    - a Dask client: the runs are cancelled with ``client.cancel``; Dask drops the queued ones, but a run
      already executing on a worker cannot be interrupted there and runs to its end, its row discarded.
    """
    jobs = c.jobs(arrays)
    token = CancelToken()
    rows: list[dict[str, Any]] = []
    bar = _Bar(len(jobs), progress, c.name)
    own: Executor | None = None
    pending: list[Any] = []
    client: Any = executor if _is_dask_client(executor) else None
    try:
        if executor == "serial":
            for j in jobs:
                rows.append(run_one(j.index, j.scenario, arrays, token))
                bar.update()
        elif client is not None:
            from distributed import as_completed as dask_completed

            pending = [client.submit(run_one, j.index, j.scenario, arrays, pure=False) for j in jobs]
            for f in dask_completed(pending):
                rows.append(f.result())
                bar.update()
        else:
            if executor is None:
                own = ThreadPoolExecutor(max_workers=os.cpu_count() or 1, thread_name_prefix="pm-axis-campaign")
            elif isinstance(executor, str) or not isinstance(executor, Executor):
                raise InvalidInput(
                    "executor: must be None, 'serial', a concurrent.futures.Executor or a dask Client, "
                    f"got {executor!r}"
                )
            ex = own or executor
            assert isinstance(ex, Executor)
            # The cancel token is shared memory: it reaches threads, not other processes.
            tok = token if isinstance(ex, ThreadPoolExecutor) else None
            futs: list[Future[dict[str, Any]]] = [ex.submit(run_one, j.index, j.scenario, arrays, tok) for j in jobs]
            pending = futs
            for f in as_completed(futs):
                rows.append(f.result())
                bar.update()
    except KeyboardInterrupt:
        token.cancel()
        if client is not None:
            client.cancel(pending)
        else:
            for f in pending:
                f.cancel()
        if own is not None:
            own.shutdown(wait=True, cancel_futures=True)
        rows = _finished(rows, pending, client is not None)
        bar.close()
        raise CampaignInterrupted(CampaignResult(c, rows, interrupted=True)) from None
    finally:
        bar.close()
    if own is not None:
        own.shutdown(wait=True)
    return CampaignResult(c, rows)


def _finished(rows: list[dict[str, Any]], futures: list[Any], dask: bool) -> list[dict[str, Any]]:
    """``rows`` and every other run that finished (a run stopped by the cancel token has no row)."""
    have = {r["index"] for r in rows}
    out = list(rows)
    for f in futures:
        ok = f.status == "finished" if dask else f.done() and not f.cancelled() and f.exception() is None
        if ok:
            r = f.result()
            if r["index"] not in have:
                out.append(r)
    return out
