"""Run independent work units on a local process pool or a Ray cluster; results in input order.

One function, :func:`run_units`, for ``harness sweep`` and ``harness regress --workers``:
``fn(unit) -> result`` must be a module-level function and ``unit`` picklable. Workers are
separate processes (``spawn``: no inherited threads or model sessions), each running one unit at a
time with one BLAS/OpenMP thread per unit when there are several workers (two 2-thread units on
2 cores only fight). An exception inside a unit is caught *in the worker* and comes back as a
:class:`UnitFailure` in that unit's place, so one bad sequence never stops the others.

Ray (optional: ``pip install ray``): ``ray_address=""`` starts a local Ray, any other string
joins that cluster (``ray.init(address=...)``). The same ``fn`` runs as a Ray task with
``num_cpus=1``.
"""

from __future__ import annotations

import os
import traceback
from dataclasses import dataclass
from typing import Any, Callable, Sequence

from harness.errors import HarnessError


@dataclass
class UnitFailure:
    """A unit that raised: the one-line message and the worker's traceback (for a log)."""

    message: str
    traceback: str = ""


def _guarded(fn: Callable[[Any], Any], unit: Any, threads: int | None) -> Any:
    if threads is not None:
        _limit_threads(threads)
    try:
        return fn(unit)
    except Exception as exc:  # noqa: BLE001 - reported as the unit's result
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        return UnitFailure(f"{type(exc).__name__}: {msg}" if not isinstance(exc, HarnessError) else msg,
                           traceback.format_exc())  # fmt: skip


def _limit_threads(n: int) -> None:
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[var] = str(n)
    try:
        import torch

        torch.set_num_threads(n)
    except ImportError:  # pragma: no cover - torch is a hard dependency
        pass
    try:
        import cv2

        cv2.setNumThreads(n)
    except ImportError:  # pragma: no cover
        pass


def default_workers() -> int:
    """One worker per logical core."""
    return max(1, os.cpu_count() or 1)


def run_units(fn: Callable[[Any], Any], units: Sequence[Any], workers: int | None = None,
              ray_address: str | None = None,
              progress: Callable[[int, int, Any, Any], None] | None = None) -> list[Any]:
    """``[fn(u) for u in units]`` (a :class:`UnitFailure` where one raised), spread over workers.

    ``workers``: processes of the local pool (default: one per core; 1 runs in this process, no
    pool). ``ray_address``: None for the local pool, ``""`` for a local Ray, else a cluster
    address. ``progress(done, total, unit, result)`` is called as units finish (any order).
    """
    units = list(units)
    if not units:
        return []
    if ray_address is not None:
        return _run_ray(fn, units, ray_address, progress)
    workers = default_workers() if workers is None else int(workers)
    if workers < 1:
        raise HarnessError(f"--workers must be >= 1, got {workers}")
    results: list[Any] = [None] * len(units)
    if workers == 1:
        for i, u in enumerate(units):
            results[i] = _guarded(fn, u, None)
            if progress is not None:
                progress(i + 1, len(units), u, results[i])
        return results
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor, as_completed

    threads = max(1, default_workers() // workers)
    with ProcessPoolExecutor(max_workers=min(workers, len(units)), mp_context=mp.get_context("spawn")) as pool:
        futs = {pool.submit(_guarded, fn, u, threads): i for i, u in enumerate(units)}
        done = 0
        for f in as_completed(futs):
            i = futs[f]
            try:
                results[i] = f.result()
            except Exception as exc:  # noqa: BLE001 - a worker that died (killed, out of memory)
                results[i] = UnitFailure(f"worker died: {type(exc).__name__}: {exc}")
            done += 1
            if progress is not None:
                progress(done, len(units), units[i], results[i])
    return results


def _run_ray(fn, units, address: str, progress) -> list[Any]:
    try:
        import ray
    except ImportError:
        raise HarnessError("--ray needs Ray: pip install ray (or the harness's [ray] extra)") from None
    started = False
    if not ray.is_initialized():
        ray.init(address=address or None, include_dashboard=False, log_to_driver=False,
                 ignore_reinit_error=True)  # fmt: skip
        started = True
    try:
        task = ray.remote(num_cpus=1)(_guarded)
        refs = [task.remote(fn, u, 1) for u in units]
        index = {r: i for i, r in enumerate(refs)}
        results: list[Any] = [None] * len(units)
        pending, done = list(refs), 0
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            for r in ready:
                i = index[r]
                try:
                    results[i] = ray.get(r)
                except Exception as exc:  # noqa: BLE001 - a task that died
                    results[i] = UnitFailure(f"ray task died: {type(exc).__name__}: {str(exc).splitlines()[0]}")
                done += 1
                if progress is not None:
                    progress(done, len(units), units[i], results[i])
        return results
    finally:
        if started:
            ray.shutdown()

