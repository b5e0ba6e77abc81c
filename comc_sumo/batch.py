"""Batches of runs: every spec once, one SUMO per process, locally or on a Dask cluster.

Complete runs are skipped (``force`` redoes them); a run that fails is reported with its logs
kept beside the results and the others carry on.
"""

from __future__ import annotations

import json
import logging
import time
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from multiprocessing import get_context
from pathlib import Path

from comc_sumo import layout
from comc_sumo.errors import ComcError
from comc_sumo.experiment import RunSpec, package_version
from comc_sumo.single_run import run_one

_logger = logging.getLogger(__name__)


class ResultsError(ComcError):
    """A results folder that cannot be used as it is; the message says what to do."""


def read_summary(folder: Path) -> dict | None:
    """The summary of a complete run folder, or None if missing or unreadable."""
    try:
        data = json.loads((folder / layout.SUMMARY_FILE).read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError):
        return None
    return data if isinstance(data, dict) and "all_delay_s" in data else None


def _run_task(spec: RunSpec, out_root: Path, keep: bool) -> dict:
    try:
        return run_one(spec, out_root, keep_sumo_output=keep)
    except Exception as exc:
        # libsumo's exceptions do not pickle: pass the message back from a worker process
        raise RuntimeError(f"{type(exc).__name__}: {exc}") from None


@dataclass(frozen=True)
class RunFailure:
    """A run that raised: which one, why, and where its logs were kept."""

    scenario: str
    case: str
    seed: int
    error: str
    folder: Path


@dataclass
class BatchResult:
    summaries: list[dict]  # complete runs (skipped or new), in the order of the specs
    failed: list[RunFailure]


def run_batch(
    specs: Sequence[RunSpec],
    out_root: Path,
    *,
    workers: int = 1,
    force: bool = False,
    keep_sumo_output: bool = False,
    executor=None,
    log=_logger.info,
) -> BatchResult:
    """Run every spec, one SUMO per process; skip complete runs unless ``force``.

    ``executor``: anything with ``submit(fn, *args)`` returning a future (a
    ``concurrent.futures`` pool, a ``dask.distributed.Client``); by default a local process
    pool of ``workers`` (or this process when ``workers == 1``). A run that raises is
    reported, its logs kept beside the results, and the others carry on.
    """
    summaries, todo = _complete_runs(specs, out_root, force)
    if len(todo) < len(specs):
        log(f"{len(specs) - len(todo)} complete run(s) skipped (use --force to redo them)")
    failed: list[RunFailure] = []
    progress = _Progress(len(todo), log)

    def settle(i: int, get) -> None:
        spec = specs[i]
        try:
            summaries[i] = get()
            progress.done(summaries[i])
        except Exception as exc:  # a crashed run must not stop the batch
            failure = RunFailure(
                spec.scenario.name,
                spec.case.label,
                spec.seed,
                str(exc) if type(exc) is RuntimeError else f"{type(exc).__name__}: {exc}",
                layout.failed_folder(spec.folder(out_root)),
            )
            failed.append(failure)
            progress.failed(failure)

    if executor is None and (workers <= 1 or len(todo) <= 1):
        for i in todo:
            settle(i, lambda i=i: _run_task(specs[i], out_root, keep_sumo_output))
    else:
        own = executor is None
        pool = executor or ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn"))
        try:
            futures = {
                pool.submit(_run_task, specs[i], out_root, keep_sumo_output): i for i in todo
            }
            for future in _as_completed(futures):
                settle(futures[future], future.result)
        finally:
            if own:
                pool.shutdown()
    return BatchResult([summaries[i] for i in sorted(summaries)], failed)


def _complete_runs(
    specs: Sequence[RunSpec], out_root: Path, force: bool
) -> tuple[dict[int, dict], list[int]]:
    """The summaries of the specs already complete (by index) and the indices still to run;
    refuses a folder that holds runs of another package version."""
    summaries: dict[int, dict] = {}
    todo = []
    for i, spec in enumerate(specs):
        done = None if force else read_summary(spec.folder(out_root))
        if done is not None:
            summaries[i] = done
        else:
            todo.append(i)
    other = sorted(
        {s.get("package_version", "unknown") for s in summaries.values()} - {package_version()}
    )
    if other:
        raise ResultsError(
            f"{out_root} holds runs made by comc_sumo {', '.join(other)} (this is "
            f"{package_version()}); refusing to mix them: choose another --out or use --force"
        )
    return summaries, todo


class DaskExecutor:
    """A dask.distributed cluster as a batch executor: each run is one task, and the workers
    write the run folders themselves (so ``--out`` must be a folder they all see).

    Start the workers with one thread each (``dask worker tcp://HOST:PORT --nthreads 1``):
    libsumo runs one simulation per process.
    """

    connect_timeout_s = 10.0

    def __init__(self, scheduler: str) -> None:
        try:
            from distributed import Client
        except ImportError:
            raise ComcError(
                "--scheduler needs dask.distributed: pip install -e '.[dask]'"
            ) from None
        try:
            self.client = Client(scheduler, timeout=f"{self.connect_timeout_s}s")
        except (OSError, TimeoutError) as exc:
            raise ComcError(f"cannot reach the Dask scheduler at {scheduler}: {exc}") from None

    def submit(self, fn, *args):
        return self.client.submit(fn, *args, pure=False)  # a run is not a cacheable value

    def shutdown(self) -> None:
        self.client.close()


def _as_completed(futures):
    """concurrent.futures or dask futures, in the order they finish."""
    first = next(iter(futures), None)
    if first is not None and type(first).__module__.startswith("distributed"):
        from distributed import as_completed

        return as_completed(list(futures))
    from concurrent.futures import as_completed

    return as_completed(futures)


class _Progress:
    """One line per finished run, with an ETA from the mean wall time so far."""

    def __init__(self, total: int, log) -> None:
        self.total, self.count, self.log, self.t0 = total, 0, log, time.perf_counter()

    def _eta(self) -> str:
        elapsed = time.perf_counter() - self.t0
        left = elapsed / self.count * (self.total - self.count)
        return f"elapsed {elapsed / 60:.1f} min, ETA {left / 60:.1f} min"

    def done(self, s: dict) -> None:
        self.count += 1
        self.log(
            f"[{self.count}/{self.total}] {s['scenario']} {s['case']} seed {s['seed']}: all "
            f"delay {s['all_delay_s']:.2f} s, collisions {s['collisions']}, teleports "
            f"{s['teleports']}, wall {s['wall_s']:.1f} s; {self._eta()}"
        )

    def failed(self, f: RunFailure) -> None:
        self.count += 1
        self.log(
            f"[{self.count}/{self.total}] {f.scenario} {f.case} seed {f.seed} FAILED: "
            f"{f.error} (logs in {f.folder}); {self._eta()}"
        )
