"""Step responses of the structured search's sampled closed loops, one loop or many at once.

Every candidate of the structured search (:mod:`design.control.structured_feedback`) simulates
the rejection of a step disturbance at the plant input, x_{k+1} = A x_k + B, x_0 = 0, over the
settling horizon (750 samples at Ts = 4 ms): about half of a candidate's cost. The search path
is rounding-sensitive, so each sample must be ``A @ x + B`` to the last bit.

- :func:`step_states` simulates one loop: ``A.dot`` writing into the preallocated result makes
  the same BLAS call as ``@`` (gemv for one input, gemm for more), 15-30 % faster than a new array
  per sample.
- :func:`step_states_many` simulates loops of one size together (the points of one
  finite-difference Jacobian): ``np.matmul`` on the stacked matrices makes that BLAS call once per
  loop inside one numpy call, so each loop's states are those of :func:`step_states` bit for bit
  (tests/design/test_step_response.py), at 1/3-1/7 of the time per loop for 12-25 loops of
  20-60 states; for one loop it is slower than :func:`step_states`.
- A goal function that needs step responses is written as a generator that yields a
  :class:`StepRequest` and receives the states: :func:`run_one` serves it with
  :func:`step_states`, :func:`run_many` serves the requests of many such generators with one
  :func:`step_states_many` per size.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class StepRequest:
    """A step response asked for by a goal generator: ``steps`` samples of x_{k+1} = A x_k + B
    (A (states, states), B (states, inputs), each column of B one input's step)."""

    A: np.ndarray
    B: np.ndarray
    steps: int

    @property
    def size(self) -> tuple:
        """What loops must share to be simulated together."""
        return self.A.shape, self.B.shape, self.steps


def step_states(A: np.ndarray, B: np.ndarray, steps: int) -> np.ndarray:
    """(steps, states, inputs) x_0 = 0, ..., x_{steps-1} of x_{k+1} = A x_k + B (one column of B
    per input step), each sample ``A @ x + B`` to the bit."""
    one = B.shape[1] == 1
    b = B[:, 0].copy() if one else B.copy()
    xs = np.empty((steps, *b.shape))
    if steps:
        xs[0] = 0.0
    dot = A.dot
    for k in range(steps - 1):
        nxt = xs[k + 1]
        dot(xs[k], out=nxt)
        nxt += b
    return xs.reshape(steps, *B.shape)


def step_states_many(As: np.ndarray, Bs: np.ndarray, steps: int) -> np.ndarray:
    """:func:`step_states` of every loop p of the stacks ``As`` (p, states, states) and ``Bs``
    (p, states, inputs) together: (steps, p, states, inputs), each loop's states the bits of
    :func:`step_states` (one BLAS call per loop and sample, inside ``np.matmul``)."""
    xs = np.empty((steps, *Bs.shape))
    if steps:
        xs[0] = 0.0
    matmul = np.matmul
    for k in range(steps - 1):
        nxt = xs[k + 1]
        matmul(As, xs[k], out=nxt)
        nxt += Bs
    return xs


def run_one(goal):
    """The value a goal generator returns, its step requests served one by one."""
    try:
        request = next(goal)
        while True:
            request = goal.send(step_states(request.A, request.B, request.steps))
    except StopIteration as done:
        return done.value


def run_many(goals, errors=(ValueError, np.linalg.LinAlgError)) -> list:
    """The values of many goal generators (:func:`run_one` of each, in order), their step
    requests of one size simulated together (:func:`step_states_many`, even a single one, so a
    value does not depend on what it was batched with). A generator that raises one of
    ``errors`` gets that exception as its value; the others go on."""
    out = [None] * len(goals)
    pending = {}  # index -> (generator, request)

    def advance(i, gen, sent):
        try:
            pending[i] = (gen, next(gen) if sent is None else gen.send(sent))
        except StopIteration as done:
            out[i] = done.value
        except errors as e:
            out[i] = e

    for i, gen in enumerate(goals):
        advance(i, gen, None)
    while pending:
        groups: dict = {}
        for i, (_, request) in pending.items():
            groups.setdefault(request.size, []).append(i)
        served = {}
        for members in groups.values():
            requests = [pending[i][1] for i in members]
            states = step_states_many(np.array([r.A for r in requests]), np.array([r.B for r in requests]),
                                      requests[0].steps)
            for p, i in enumerate(members):
                served[i] = np.ascontiguousarray(states[:, p])
        batch, pending = pending, {}
        for i, (gen, _) in batch.items():
            advance(i, gen, served[i])
    return out
