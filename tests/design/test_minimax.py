"""The structured search's optimizer (design.control.minimax): a Jacobian computed ahead through a
parallel map gives the serial run's path bit for bit.

Reference: the same search with the plain (serial) goal function. Exact equality is asserted:
the chunks compute the same deterministic function of the same points, and the bookkeeping
(best point, count, first point that meets the goals) runs in SLSQP's order in both.
"""

from functools import partial

import numpy as np
import pytest

from design.control import minimax
from tests.design.hinf_common import pickled_map


def _goals(scale, x):
    """Three kinked goals whose largest cannot reach 0 below 0.1 * scale; a ValueError far out."""
    if abs(x[0]) > 50:
        raise ValueError("far out")
    return np.array([(x[0] - 1.0) ** 2 + 0.1 * scale, (x[1] + 2.0) ** 2 + 0.01 * x[0] ** 2 + 0.1 * scale,
                     abs(x[0] - x[1]) - 2.5 + 0.1 * scale, np.sin(3 * x[0]) * 0.05 + x[2] ** 2])


def _chunk(task):
    # a chunk_values of PrefetchedGoals: the ValueError in place of the value it raised
    scale, xs = task
    out = []
    for x in xs:
        try:
            out.append(_goals(scale, x))
        except ValueError as e:
            out.append(e)
    return out


def _run(scale, prefetched, x0, restarts=1):
    seen = []

    def count():
        seen.append(1)

    def serial(x):
        count()
        return _goals(scale, x)

    goals = serial
    if prefetched:
        goals = minimax.PrefetchedGoals(partial(_goals, scale), _chunk, scale, pickled_map, count)
    x = minimax.search(goals, lambda x: minimax.score(_goals(scale, x)), x0, 200, restarts, 60)
    return x, len(seen)


@pytest.mark.parametrize("scale", [1.0, -30.0])
def test_a_prefetched_jacobian_is_the_serial_search_bit_for_bit(scale):
    # scale 1: never met, SLSQP runs to its budget or stalls and Nelder-Mead restarts it;
    # scale -30: met at some candidate, where both must stop at the same one
    x0 = np.array([3.0, 1.0, 0.7])
    x_serial, n_serial = _run(scale, False, x0)
    x_ahead, n_ahead = _run(scale, True, x0)
    assert n_serial > 20  # several Jacobians of 4 evaluations
    assert x_ahead.tobytes() == x_serial.tobytes()
    assert n_ahead == n_serial


def test_a_failing_point_in_a_chunk_is_reported_as_the_serial_goals_would():
    out = _chunk((1.0, [np.array([0.0, 0.0, 0.0]), np.array([60.0, 0.0, 0.0])]))
    np.testing.assert_array_equal(out[0], _goals(1.0, np.zeros(3)))
    assert isinstance(out[1], ValueError)
    goals = minimax.PrefetchedGoals(partial(_goals, 1.0), _chunk, 1.0, pickled_map, lambda: None)
    goals.prefetch([np.array([60.0, 0.0, 0.0])])
    with pytest.raises(ValueError, match="far out"):
        goals(np.array([60.0, 0.0, 0.0]))
    goals.forget()
    with pytest.raises(ValueError, match="far out"):  # computed again, here
        goals(np.array([60.0, 0.0, 0.0]))
