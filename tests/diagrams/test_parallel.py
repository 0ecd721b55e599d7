"""The process pool shared by a run's stages: StateSpace through multiprocessing, the one-worker
fallback, and the same results in a worker as here."""

import pickle
import threading
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from multiprocessing.reduction import ForkingPickler

import control
import numpy as np
import pytest

from diagrams.parallel import Jobs, available_workers, local_first_map, submit


def _system():
    return control.ss([[-1.0, 2.0], [0.0, -3.0]], [[1.0], [0.5]], [[1.0, 0.0]], [[0.25]], 0.004,
                      inputs=["u"], outputs=["y"], name="plant")


def _steady_state_gain(sys) -> float:
    return float(np.real(control.dcgain(sys)))


def test_a_statespace_crosses_the_multiprocessing_pickler_as_the_same_system():
    sys = _system()
    # plain pickle is left alone (python-control 0.10's StateSpace holds lambdas)
    with pytest.raises((AttributeError, pickle.PicklingError)):
        pickle.dumps(sys)
    back = pickle.loads(ForkingPickler.dumps(sys))
    assert type(back) is type(sys) and back.name == "plant" and back.dt == sys.dt
    assert back.input_labels == ["u"] and back.output_labels == ["y"]
    for k in "ABCD":
        np.testing.assert_array_equal(getattr(back, k), getattr(sys, k))
    # the rebuilt update and output functions read the rebuilt system's matrices
    x, u = np.array([1.0, -2.0]), np.array([3.0])
    np.testing.assert_array_equal(back.updfcn(0, x, u, {}), sys.A @ x + sys.B @ u)
    np.testing.assert_array_equal(back.outfcn(0, x, u, {}), sys.C @ x + sys.D @ u)
    assert _steady_state_gain(back) == _steady_state_gain(sys)


def _pid(_item) -> int:
    import os

    return os.getpid()


def test_local_first_map_without_a_pool_runs_every_item_here_in_order():
    run = local_first_map(None)
    assert run(_steady_state_gain, [_system(), control.feedback(_system(), 1)]) == [
        _steady_state_gain(_system()), _steady_state_gain(control.feedback(_system(), 1))]
    assert run(_pid, range(3)) == [_pid(0)] * 3 and run(_pid, []) == []


def test_one_worker_runs_here_and_keeps_the_exception_for_result():
    jobs = Jobs(1)
    assert not jobs.parallel and jobs.executor is None
    assert jobs.map(_steady_state_gain, [_system()]) == [_steady_state_gain(_system())]
    failed = submit(None, int, "not a number")
    assert failed.done() and isinstance(failed.exception(), ValueError)
    with pytest.raises(ValueError, match="max_workers"):
        available_workers(0)


@pytest.mark.slow
def test_a_worker_process_returns_what_this_process_computes():
    with Jobs(2) as jobs:
        assert jobs.parallel
        # a StateSpace goes to the worker and one comes back
        back = jobs.submit(control.feedback, _system(), 1).result()
        gains = jobs.map(_steady_state_gain, [_system(), back])
        done = jobs.background(lambda: 7).result()
    here = control.feedback(_system(), 1)
    for k in "ABCD":
        np.testing.assert_array_equal(getattr(back, k), getattr(here, k))
    assert gains == [_steady_state_gain(_system()), _steady_state_gain(here)] and done == 7


class _PickledOn:
    """An argument that records the thread that pickled it, and how many times it was changed."""

    def __init__(self):
        self.changes = 0

    def __getstate__(self) -> dict:
        return {"thread": threading.get_ident(), "changes": self.changes}


def _pickled_state(item: _PickledOn) -> tuple[int, int]:
    return item.thread, item.changes


def _change_and_report(item: _PickledOn) -> tuple[int | None, int]:
    # the first item of a local_first_map runs here (never pickled) while the others are on their
    # way to the workers
    before, item.changes = item.changes, item.changes + 1
    return getattr(item, "thread", None), before


@pytest.mark.slow
def test_a_job_is_pickled_by_the_submitting_thread_as_it_was_submitted():
    # A process pool pickles on a feeder thread after submit returned: the structured search's
    # memo, filled by the first item running here, raised "OrderedDict mutated during iteration"
    # in CI. Sealed at submission, the worker sees the argument as it was submitted.
    here = threading.get_ident()
    with Jobs(2) as jobs:
        item = _PickledOn()
        job = jobs.submit(_pickled_state, item)
        item.changes = 5
        assert job.result() == (here, 0)
        shared = _PickledOn()
        assert local_first_map(jobs.executor)(_change_and_report, [shared, shared, shared]) == [
            (None, 0), (here, 0), (here, 0)]
        # an argument that does not pickle fails in the caller's submit, not later in a thread
        with pytest.raises((AttributeError, pickle.PicklingError, TypeError)):
            jobs.submit(_pickled_state, lambda: 0)
    with ProcessPoolExecutor(1, mp_context=get_context("spawn")) as plain:
        item = _PickledOn()
        job = submit(plain, _pickled_state, item)
        item.changes = 3
        assert job.result() == (here, 0)


def _worker_command(fail: bool):
    """A command's ``run`` that hands three warning jobs to two worker processes, then a campaign
    of two whose first item finishes last."""
    from diagrams.campaign import run_campaign
    from tests.support.campaign_tasks import warn_and_return

    def run(args):
        with Jobs(2) as jobs:
            jobs3 = [jobs.submit(warn_and_return, "a note from a worker") for _ in range(3)]
            got = [f.result() for f in jobs3]
            done = run_campaign(_first_slow, ["first of a campaign", "second of a campaign"], jobs.executor,
                                progress=False)
        assert got == ["a note from a worker"] * 3 and not done.failures
        if fail:
            raise ValueError("the one line")
        return 0
    return run


def _first_slow(text: str) -> str:
    from tests.support.campaign_tasks import warn_and_return

    return warn_and_return(text, 1.0 if text.startswith("first") else 0.0)


@pytest.mark.slow
def test_worker_warnings_are_shown_once_after_success_and_dropped_on_failure(tmp_path, capfd, monkeypatch):
    # workers printed their warnings to standard error themselves, once per worker, at once and
    # whether or not the command then failed; the main process shows its own once after success
    import warnings

    import diagrams.commands.arm as arm_command
    from diagrams.cli import main

    monkeypatch.setattr(arm_command, "run", _worker_command(False))
    with warnings.catch_warnings(record=True) as shown:
        assert main(["arm", "--out", str(tmp_path / "a.json")]) == 0
    assert [str(w.message) for w in shown] == ["a note from a worker", "first of a campaign",
                                               "second of a campaign"], [str(w.message) for w in shown]
    assert all(w.category is UserWarning and w.filename.endswith("campaign_tasks.py") for w in shown)
    assert not capfd.readouterr().err.strip()  # nothing printed by the workers themselves
    monkeypatch.setattr(arm_command, "run", _worker_command(True))
    with warnings.catch_warnings(record=True) as shown:
        assert main(["arm", "--out", str(tmp_path / "b.json")]) == 2
    assert not shown
    assert capfd.readouterr().err.splitlines() == ["elastic-hinf arm: error: the one line"]


@pytest.mark.slow
def test_local_first_map_runs_the_first_item_here_and_the_others_on_the_workers():
    import os

    with Jobs(2) as jobs:
        run = local_first_map(jobs.executor)
        pids = run(_pid, range(3))
        gains = run(_steady_state_gain, [_system(), control.feedback(_system(), 1)])
    assert pids[0] == os.getpid() and os.getpid() not in pids[1:]
    assert gains == [_steady_state_gain(_system()), _steady_state_gain(control.feedback(_system(), 1))]


def test_a_worker_ignores_sigint_from_its_start():
    # Ctrl-C reaches the whole process group: a worker printed its own KeyboardInterrupt traceback
    # (issue 34); it starts with SIGINT blocked and ignores it once started, the parent stops it
    import signal

    from diagrams.parallel import WorkerPool

    pool = WorkerPool(1)
    try:
        assert pool.submit(signal.getsignal, signal.SIGINT).result(timeout=60) == signal.SIG_IGN
        assert signal.SIGINT in pool.submit(signal.pthread_sigmask, signal.SIG_BLOCK, []).result(timeout=60)
    finally:
        pool.shutdown()
    assert signal.SIGINT not in signal.pthread_sigmask(signal.SIG_BLOCK, [])  # the parent's mask restored
