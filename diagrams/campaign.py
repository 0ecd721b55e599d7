"""Run many independent simulations on any ``concurrent.futures.Executor``, Section V campaigns.

A campaign maps a picklable top-level function over items. Each item's outcome is either a result
or a :class:`Failure` (its index, a description of the item, the error and traceback text): a set
whose simulation diverges is reported and the others finish. Results come back in item order, so
they are identical whatever the executor or the number of workers, provided ``func`` itself is
deterministic (every random draw seeded by its item).

:func:`run_batched_campaign` maps a function of a *batch* of items (one simulation of many arms,
:mod:`systems.arm_batch`) the same way: a batch is the executor's unit of work, and the function
returns one outcome per item, an exception instance for an item that failed, so a diverging set
becomes its own :class:`Failure` while the rest of its batch is kept.

Executors: by default a process pool over all cores ("spawn" start method: pydrake is not
fork-safe once threads exist); for clusters, ``dask_executor(address)`` returns the executor of a
``dask.distributed`` client (optional extra ``[dask]``).
"""

from __future__ import annotations

import os
import sys
import traceback
from collections.abc import Callable, Sequence
from concurrent.futures import Executor, as_completed
from dataclasses import dataclass
from typing import Any

from diagrams.parallel import WorkerPool


@dataclass(frozen=True)
class Failure:
    """An item whose evaluation raised."""

    index: int
    item: str
    error: str
    traceback: str


@dataclass(frozen=True)
class CampaignResult:
    """Outcomes in item order; ``results[k]`` is None where ``failures`` has index k."""

    results: list
    failures: list[Failure]

    @property
    def succeeded(self) -> list:
        """Results of the items that did not fail, in item order."""
        failed = {f.index for f in self.failures}
        return [r for k, r in enumerate(self.results) if k not in failed]

    def summary(self) -> str:
        """One line: how many items ran and how many failed."""
        n, f = len(self.results), len(self.failures)
        return f"{n - f} of {n} succeeded, {f} failed"


def _guarded(func: Callable, index: int, item: Any):
    try:
        return index, True, func(item)
    except Exception as err:  # noqa: BLE001 - a campaign reports every failure and goes on
        return index, False, (f"{type(err).__name__}: {err}", traceback.format_exc())


def default_executor(max_workers: int | None = None) -> WorkerPool:
    """Process pool over ``max_workers`` (default: all cores) with the spawn start method, whose
    workers' warnings reach this process (:class:`diagrams.parallel.WorkerPool`)."""
    return WorkerPool(max_workers or os.cpu_count() or 1)


def dask_executor(address: str):
    """Executor of a ``dask.distributed`` client connected to the scheduler at ``address``."""
    try:
        from distributed import Client
    except ImportError as err:  # pragma: no cover - depends on the optional extra
        raise ImportError("the Dask path needs the optional extra: pip install 'elastic-hinf[dask]'") from err
    return Client(address).get_executor()


def run_campaign(func: Callable, items: Sequence, executor: Executor | None = None, *,
                 max_workers: int | None = None, progress: bool | None = None,
                 description: str = "campaign") -> CampaignResult:
    """Evaluate ``func(item)`` for every item and collect results and failures in item order.

    Parameters
    ----------
    func : callable
        Picklable (module-level) function of one item.
    items : sequence
        Picklable items (e.g. ArmParameters sets).
    executor : concurrent.futures.Executor, optional
        Where to run. ``None`` creates (and shuts down) :func:`default_executor`. Pass
        ``concurrent.futures.ThreadPoolExecutor(1)`` to run in-process.
    progress : bool, optional
        tqdm progress bar; default: only when standard error is a terminal.
    """
    items = list(items)
    if not callable(func):
        raise TypeError(f"func must be callable, got {func!r}")
    own = executor is None
    executor = default_executor(max_workers) if own else executor
    show = sys.stderr.isatty() if progress is None else bool(progress)
    results: list = [None] * len(items)
    failures: list[Failure] = []
    try:
        futures = [executor.submit(_guarded, func, k, item) for k, item in enumerate(items)]
        done = as_completed(futures)
        if show:
            from tqdm import tqdm

            done = tqdm(done, total=len(futures), desc=description, file=sys.stderr)
        for _ in done:  # the bar moves as items finish; the outcomes are taken in item order
            pass
        for fut in futures:  # (a worker's warnings are issued as its result is taken: in item order)
            k, ok, value = fut.result()
            if ok:
                results[k] = value
            else:
                failures.append(Failure(k, repr(items[k]), value[0], value[1]))
    finally:
        if own:
            executor.shutdown()
    failures.sort(key=lambda f: f.index)
    return CampaignResult(results, failures)


def batches(n_items: int, batch_size: int) -> list[range]:
    """Contiguous index ranges of at most ``batch_size`` items (>= 1), sizes differing by at most
    one (``ceil(n_items / batch_size)`` batches)."""
    if not isinstance(batch_size, int) or batch_size < 1:
        raise ValueError(f"batch_size must be an integer >= 1, got {batch_size!r}")
    count = max(1, -(-n_items // batch_size))
    edges = [round(k * n_items / count) for k in range(count + 1)]
    return [range(a, b) for a, b in zip(edges[:-1], edges[1:], strict=True) if b > a]


def run_batched_campaign(func: Callable, items: Sequence, executor: Executor | None = None, *,
                         batch_size: int | None = None, max_workers: int | None = None,
                         progress: bool | None = None, description: str = "campaign") -> CampaignResult:
    """Evaluate ``func(batch)`` on contiguous batches of ``items``; outcomes per item in item order.

    Parameters
    ----------
    func : callable
        Picklable function of a list of items returning one outcome per item: a result, or an
        exception instance (not raised) for an item that failed.
    items : sequence
        Picklable items.
    executor : concurrent.futures.Executor, optional
        As :func:`run_campaign`; it receives one task per batch.
    batch_size : int, optional
        Items per batch (default: one batch per worker, ``ceil(len(items) / workers)``).

    Returns
    -------
    CampaignResult
        Indexed by item: a failed item's :class:`Failure` carries its own error; every item of a
        batch whose call raised carries that batch's error.
    """
    items = list(items)
    workers = max_workers or os.cpu_count() or 1
    size = batch_size if batch_size is not None else max(1, -(-len(items) // workers))
    groups = batches(len(items), size)
    done = run_campaign(func, [[items[i] for i in g] for g in groups], executor, max_workers=max_workers,
                        progress=progress, description=description)
    results: list = [None] * len(items)
    failures: list[Failure] = []
    failed_batches = {f.index: f for f in done.failures}
    for b, group in enumerate(groups):
        if b in failed_batches:
            f = failed_batches[b]
            failures += [Failure(i, repr(items[i]), f.error, f.traceback) for i in group]
            continue
        outcomes = list(done.results[b])
        if len(outcomes) != len(group):
            raise RuntimeError(f"{func!r} returned {len(outcomes)} outcomes for a batch of {len(group)} "
                               "items")
        for i, value in zip(group, outcomes, strict=True):
            if isinstance(value, Exception):
                failures.append(Failure(i, repr(items[i]), f"{type(value).__name__}: {value}",
                                        "".join(traceback.format_exception(value))))
            else:
                results[i] = value
    failures.sort(key=lambda f: f.index)
    return CampaignResult(results, failures)
