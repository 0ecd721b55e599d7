"""The search's step responses: one loop, many loops at once, and the goal generators' protocol.

The structured search's path is rounding-sensitive (docs/design.md, "Performance"), so every
simulation here must be the sample-by-sample ``A @ x + B`` to the last bit, alone or batched.
"""

import numpy as np
import pytest

from design.control import step_response
from design.control.step_response import StepRequest, run_many, run_one, step_states, step_states_many

STEPS = 300


def _loop(rng, n, nin):
    a = rng.normal(size=(n, n))
    a *= 0.98 / np.abs(np.linalg.eigvals(a)).max()
    b = np.vstack([rng.normal(size=(n // 2, nin)), np.zeros((n - n // 2, nin))])
    return a, b


def _matmul_recursion(a, b, steps):
    x, ref = np.zeros(b.shape), np.empty((steps, *b.shape))
    for k in range(steps):
        ref[k] = x
        x = a @ x + b
    return ref


@pytest.mark.parametrize(("n", "nin"), [(16, 1), (23, 2), (9, 1), (44, 2)])
def test_step_states_are_the_matmul_recursion_bit_for_bit(n, nin):
    a, b = _loop(np.random.default_rng(5 + n), n, nin)
    got = step_states(a, b, STEPS)
    ref = _matmul_recursion(a, b, STEPS)
    assert got.shape == ref.shape == (STEPS, n, nin)
    assert got.tobytes() == ref.tobytes()


@pytest.mark.parametrize(("n", "nin", "loops"), [(20, 1, 13), (44, 2, 7), (18, 1, 1)])
def test_loops_simulated_together_are_each_loop_alone_bit_for_bit(n, nin, loops):
    rng = np.random.default_rng(n * loops)
    pairs = [_loop(rng, n, nin) for _ in range(loops)]
    got = step_states_many(np.array([a for a, _ in pairs]), np.array([b for _, b in pairs]), STEPS)
    assert got.shape == (STEPS, loops, n, nin)
    for p, (a, b) in enumerate(pairs):
        assert np.ascontiguousarray(got[:, p]).tobytes() == step_states(a, b, STEPS).tobytes(), p


def test_zero_steps_give_empty_responses():
    a, b = _loop(np.random.default_rng(0), 6, 1)
    assert step_states(a, b, 0).shape == (0, 6, 1)
    assert step_states_many(a[None], b[None], 0).shape == (0, 1, 6, 1)


def _goal(a, b, fail_at=None):
    # a goal generator of two step requests (the second on a loop of another size), as the
    # search's goals are written; it raises ValueError at request ``fail_at``
    if fail_at == 0:
        raise ValueError("before any request")
    first = yield StepRequest(a, b, STEPS)
    if fail_at == 1:
        raise ValueError("after the first request")
    second = yield StepRequest(a[:4, :4], b[:4], STEPS // 2)
    return float(first[-1].sum() + second[-1].sum())


def test_run_many_gives_each_goal_its_run_one_value_and_keeps_the_others_when_one_raises():
    rng = np.random.default_rng(11)
    loops = [_loop(rng, 12, 1) for _ in range(5)] + [_loop(rng, 9, 2)]
    fails = [None, 1, None, 0, None, None]
    got = run_many([_goal(a, b, f) for (a, b), f in zip(loops, fails, strict=True)])
    for (a, b), f, v in zip(loops, fails, got, strict=True):
        if f is None:
            assert v == run_one(_goal(a, b))  # the same bits
        else:
            assert isinstance(v, ValueError)
            with pytest.raises(ValueError):
                run_one(_goal(a, b, f))


def test_run_many_lets_other_errors_through():
    def broken():
        yield StepRequest(np.eye(2), np.ones((2, 1)), 3)
        raise KeyError("a bug")

    with pytest.raises(KeyError):
        run_many([broken()])


def test_a_goal_without_requests_is_its_return_value():
    def plain():
        return 3.5
        yield  # pragma: no cover

    assert run_one(plain()) == 3.5
    assert run_many([plain(), plain()]) == [3.5, 3.5]
    assert step_response.StepRequest(np.eye(3), np.ones((3, 2)), 7).size == ((3, 3), (3, 2), 7)
