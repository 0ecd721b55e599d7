"""One process pool shared by the stages of a run, so that independent work uses every core.

``elastic-hinf reproduce`` runs its stages on one timeline; :class:`Jobs` lets a stage hand
independent pieces (the four-block designs beside the structured one, the inversion-based
controller's experiments, the identification batches and fits) to worker processes and collect
them later. The pool is created on first use, reused by every stage (the workers' imports are
paid once) and shut down at the end. With one worker (``workers=1``, or one CPU) there is no
pool: :meth:`Jobs.submit` runs the function in this process at once and returns a finished
future, so the results are the same either way (every function handed over is deterministic).
:meth:`Jobs.background` runs a function that itself submits work and waits for it (a campaign)
on a thread of this process, so that this process goes on with its own stage meanwhile.

Worker processes start with the "spawn" method (pydrake is not fork-safe once threads exist).
python-control 0.10's ``StateSpace`` holds two lambdas and does not pickle; this module registers
a reducer with multiprocessing's pickler only (not with :mod:`copyreg`, so ``pickle``, ``copy``
and ``deepcopy`` are unchanged) that sends the matrices, names and sample time and rebuilds the
same object on the other side.

Warnings a worker raises (python-control's, scipy's, this project's UserWarnings) come back with
the job's result, or with its exception, and are issued again in this process when the caller
takes the result (:meth:`WorkerPool.submit`), so they go where this process's own warnings go:
``elastic-hinf`` shows them once after the command succeeds and drops them when it fails
(:func:`diagrams.cli.main`). A worker prints none itself.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import signal
import warnings
from concurrent.futures import Executor, Future, ProcessPoolExecutor, ThreadPoolExecutor
from multiprocessing.reduction import ForkingPickler

import numpy as np


def _rebuild_statespace(cls, state: dict):
    """A StateSpace with ``state`` as its attributes and the two update/output lambdas that
    ``StateSpace.__init__`` creates (they only read the matrices)."""
    sys = cls.__new__(cls)
    sys.__dict__.update(state)
    sys.updfcn = lambda t, x, u, params: sys.A @ np.atleast_1d(x) + sys.B @ np.atleast_1d(u)
    sys.outfcn = lambda t, x, u, params: sys.C @ np.atleast_1d(x) + sys.D @ np.atleast_1d(u)
    return sys


def _reduce_statespace(sys):
    state = {k: v for k, v in vars(sys).items() if k not in ("updfcn", "outfcn")}
    return _rebuild_statespace, (type(sys), state)


def register_pickling() -> None:
    """Let multiprocessing send ``control.StateSpace`` objects (idempotent)."""
    import control

    ForkingPickler.register(control.StateSpace, _reduce_statespace)


register_pickling()


def _call(fn, args, kwargs):
    # the task every submission sends: unpickling it imports this module in the worker, so the
    # worker can send StateSpace results back
    return fn(*args, **kwargs)


def _sealed(fn, args, kwargs) -> bytes:
    """``(fn, args, kwargs)`` pickled here and now, in the submitting thread.

    A process pool pickles a job on its queue's feeder thread, some time after ``submit``
    returned; a caller that goes on computing meanwhile (:func:`local_first_map` runs the first
    item here) may change an argument while it is being pickled: a memo filled as the job is
    sent raised "OrderedDict mutated during iteration" in CI, and the worker could have seen a
    state the caller never submitted. Pickled at submission, the job is the arguments as they
    were then, and an argument that does not pickle raises in the caller's ``submit``.
    """
    return bytes(ForkingPickler.dumps((fn, args, kwargs)))


def _call_sealed(job: bytes):
    """:func:`_call` of a :func:`_sealed` job."""
    fn, args, kwargs = ForkingPickler.loads(job)
    return fn(*args, **kwargs)


def _call_sealed_keeping_warnings(job: bytes):
    """:func:`_call_keeping_warnings` of a :func:`_sealed` job."""
    fn, args, kwargs = ForkingPickler.loads(job)
    return _call_keeping_warnings(fn, args, kwargs)


_CAUGHT: list = []
"""In a worker of a :class:`WorkerPool`: the warnings shown since the last job returned, as
(text, category, filename, lineno)."""

WARNINGS_ATTRIBUTE = "worker_warnings"
"""Attribute of an exception raised in a :class:`WorkerPool` job: the job's warnings."""


def _keep_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """``warnings.showwarning`` of a worker: keep the warning for the job's caller (only what the
    filters let through reaches it; numpy's floating-point warnings stay ignored)."""
    try:
        ForkingPickler.dumps(category)
    except Exception:  # noqa: BLE001 - a class the parent could not import: its text still goes
        category = UserWarning
    _CAUGHT.append((str(message), category, str(filename), int(lineno)))


def _start_worker() -> None:
    """Initializer of a :class:`WorkerPool` process: its warnings are kept, never printed, and it
    ignores SIGINT (Ctrl-C reaches the whole process group: the parent stops its workers and
    prints the one line, a worker printed its own KeyboardInterrupt traceback)."""
    warnings.showwarning = _keep_warning
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _taken() -> tuple:
    """The warnings kept since the last call, and forget them."""
    caught = tuple(_CAUGHT)
    _CAUGHT.clear()
    return caught


def _call_keeping_warnings(fn, args, kwargs):
    """``fn(*args, **kwargs)`` in a worker: (its result, its warnings); an exception carries them
    as :data:`WARNINGS_ATTRIBUTE`."""
    try:
        value = fn(*args, **kwargs)
    except BaseException as err:
        with contextlib.suppress(AttributeError, TypeError):  # an exception without a __dict__
            setattr(err, WARNINGS_ATTRIBUTE, _taken())
        raise
    return value, _taken()


_REGISTRIES: dict = {}
"""Per source file, the warning registry of the warnings issued again here: the same warning from
several jobs or workers is shown once, as it is when raised in this process."""


def issue_again(caught) -> None:
    """Issue the (text, category, filename, lineno) warnings of a worker job in this process."""
    for text, category, filename, lineno in caught:
        warnings.warn_explicit(text, category, filename, lineno,
                               registry=_REGISTRIES.setdefault(filename, {}))


class _JobFuture(Future):
    """The future of a :class:`WorkerPool` job: the job's result or exception, its warnings issued
    in the thread that takes it (:meth:`result`), in the order the caller takes the results."""

    def __init__(self, job: Future):
        super().__init__()
        self._job = job
        self._caught = ()
        job.add_done_callback(self._finish)

    def _finish(self, job: Future) -> None:
        if job.cancelled():
            super().cancel()
            self.set_running_or_notify_cancel()
            return
        err = job.exception()
        if err is not None:
            self._caught = getattr(err, WARNINGS_ATTRIBUTE, ())
            self.set_exception(err)
            return
        value, self._caught = job.result()
        self.set_result(value)

    def cancel(self) -> bool:
        return self._job.cancel()

    def result(self, timeout=None):
        try:
            return super().result(timeout)
        finally:
            if self.done():
                caught, self._caught = self._caught, ()
                issue_again(caught)


class WorkerPool(ProcessPoolExecutor):
    """A "spawn" process pool whose jobs' warnings reach the caller (module docstring).

    Parameters
    ----------
    max_workers : int
        Worker processes.
    """

    def __init__(self, max_workers: int):
        super().__init__(max_workers=max_workers, mp_context=multiprocessing.get_context("spawn"),
                         initializer=_start_worker)

    def _spawn_process(self):
        # a worker starts with SIGINT blocked (the mask survives fork and exec), so that a Ctrl-C
        # during its start-up (its imports, before _start_worker ignores it) is never delivered
        old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
        try:
            super()._spawn_process()
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, old)

    def submit(self, fn, /, *args, **kwargs) -> Future:
        """``fn(*args, **kwargs)`` in a worker; the future's :meth:`~Future.result` issues the
        job's warnings here."""
        return _JobFuture(super().submit(_call_sealed_keeping_warnings, _sealed(fn, args, kwargs)))


def submit(executor: Executor | None, fn, /, *args, **kwargs) -> Future:
    """``fn(*args, **kwargs)`` on ``executor`` (picklable module-level ``fn`` for a process pool),
    or, without one, here and now: a finished future holding the result or the exception."""
    if isinstance(executor, WorkerPool):
        return executor.submit(fn, *args, **kwargs)
    if isinstance(executor, ProcessPoolExecutor):
        return executor.submit(_call_sealed, _sealed(fn, args, kwargs))
    if executor is not None:
        return executor.submit(_call, fn, args, kwargs)
    done: Future = Future()
    try:
        done.set_result(fn(*args, **kwargs))
    except Exception as err:  # noqa: BLE001 - re-raised by done.result()
        done.set_exception(err)
    return done


def available_workers(max_workers: int | None = None) -> int:
    """``max_workers`` (>= 1), default: the CPUs this process may use."""
    if max_workers is not None:
        if int(max_workers) < 1:
            raise ValueError(f"max_workers must be >= 1, got {max_workers!r}")
        return int(max_workers)
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        return os.cpu_count() or 1


class Jobs:
    """Worker processes for the independent work of a run (module docstring).

    Parameters
    ----------
    max_workers : int, optional
        Worker processes (default: the CPUs available). 1: no pool, every function runs in this
        process when submitted.
    """

    def __init__(self, max_workers: int | None = None):
        self.workers = available_workers(max_workers)
        self._pool: WorkerPool | None = None
        self._threads: ThreadPoolExecutor | None = None

    @property
    def parallel(self) -> bool:
        """True when work runs in worker processes."""
        return self.workers > 1

    @property
    def executor(self) -> Executor | None:
        """The process pool (created on first use), or None with one worker."""
        if not self.parallel:
            return None
        if self._pool is None:
            self._pool = WorkerPool(self.workers)
        return self._pool

    def submit(self, fn, /, *args, **kwargs) -> Future:
        """``fn(*args, **kwargs)`` in a worker (picklable module-level ``fn``), or here and now."""
        return submit(self.executor, fn, *args, **kwargs)

    def background(self, fn, /, *args, **kwargs) -> Future:
        """``fn(*args, **kwargs)`` on a thread of this process while the caller goes on (``fn``
        submits its work to :attr:`executor` and waits for it); with one worker, here and now."""
        if not self.parallel:
            return submit(None, fn, *args, **kwargs)
        if self._threads is None:
            self._threads = ThreadPoolExecutor(4, thread_name_prefix="jobs")
        return self._threads.submit(fn, *args, **kwargs)

    def map(self, fn, items) -> list:
        """``[fn(item) for item in items]``, the items spread over the workers; in item order."""
        return [f.result() for f in [self.submit(fn, item) for item in items]]

    def close(self, wait: bool = True) -> None:
        """Shut the threads and the pool down (``wait``: for their running jobs)."""
        if self._threads is not None:
            self._threads.shutdown(wait=wait, cancel_futures=True)
            self._threads = None
        if self._pool is not None:
            self._pool.shutdown(wait=wait, cancel_futures=True)
            self._pool = None

    def __enter__(self) -> Jobs:
        return self

    def __exit__(self, kind, err, tb) -> None:
        self.close(wait=not _stopping(err))


def _stopping(err) -> bool:
    """Whether ``err`` stops the run (Ctrl-C, SIGTERM: a BaseException that is no Exception), so
    that nothing waits for a running job."""
    return err is not None and not isinstance(err, Exception)


@contextlib.contextmanager
def local_threads(workers: int = 1):
    """A ``ThreadPoolExecutor(workers)`` for work run in this process, shut down when the block
    ends: after its jobs, or at once when Ctrl-C or SIGTERM stops the run (a ``with
    ThreadPoolExecutor`` waited for the batch it was simulating: 2-7 s after the one line)."""
    pool = ThreadPoolExecutor(workers)
    try:
        yield pool
    except BaseException as err:
        pool.shutdown(wait=not _stopping(err), cancel_futures=True)
        raise
    pool.shutdown()


def local_first_map(executor: Executor | None):
    """A ``parallel_map(fn, items)`` (:mod:`design.mapping`) on ``executor``: every item but the
    first goes to the workers, the first runs here meanwhile (so that this process keeps working
    while a worker is busy with other pieces of the run); the results in item order. With no
    executor (one worker), every item here, one after the other."""

    def run(fn, items) -> list:
        items = list(items)
        if executor is None or len(items) < 2:
            return [fn(item) for item in items]
        rest = [submit(executor, fn, item) for item in items[1:]]
        return [fn(items[0])] + [f.result() for f in rest]

    return run
