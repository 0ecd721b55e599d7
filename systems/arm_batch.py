"""Batches of independent arms in one Drake Context: the stacking convention of the LeafSystems.

A system built for ``arms`` = N > 1 simulates N independent copies of itself: every vector that
has one value per joint (states, ports, numeric parameters) holds the N arms' values one after
the other, arm-major (entry a n + i is joint i of arm a), and a state made of blocks, like the
plant's [q, theta, dq, dtheta], stacks each block over the arms (the positions of all arms, then
the motor angles of all arms, ...). N = 1 is the ordinary system, with the layout of a single
arm. Nothing couples the arms: each arm's values are those of a single-arm system run alone.
"""

from __future__ import annotations

import numpy as np


class ArmBatchSizes:
    """Mixin of the systems of N independent arms of n joints (the plant, the compensator, the
    controllers): the sizes their constructors store in ``self._n`` and ``self._arms``."""

    @property
    def n(self) -> int:
        """Number of joints."""
        return self._n

    @property
    def arms(self) -> int:
        """Number of arms N in the batch."""
        return self._arms


def arm_count(name: str, value) -> int:
    """``value`` as the number of arms of a batch; ``ValueError`` naming ``name`` unless it is an
    integer >= 1."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ValueError(f"{name} must be an integer >= 1 (number of arms), got {value!r}")
    return int(value)


def arm_selection(name: str, value, arms: int) -> range:
    """The arms a setter addresses: every arm for ``None``, else the one arm ``value`` (an integer
    in 0 .. arms - 1); ``ValueError`` naming ``name`` otherwise."""
    if value is None:
        return range(arms)
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)) \
            or not 0 <= value < arms:
        raise ValueError(f"{name} must be None (every arm) or an arm index in 0..{arms - 1}, got {value!r}")
    return range(int(value), int(value) + 1)


def per_arm(name: str, value, arms: int, shape: tuple[int, ...]) -> np.ndarray:
    """``value`` as a float array of shape (arms,) + ``shape``: one entry per arm, or one shared by
    every arm (broadcast); ``ValueError`` naming ``name`` unless finite and of either shape."""
    a = np.asarray(value, dtype=float)
    if a.shape == shape:
        a = np.broadcast_to(a, (arms,) + shape)
    if a.shape != (arms,) + shape or not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite with shape {shape} or {(arms,) + shape}, "
                         f"got shape {a.shape}")
    return np.array(a)


def per_arm_product(matrix: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """``matrix @ rows[a]`` for every arm a, as (arms, m): numpy's stacked product, which runs the
    single-vector product per arm, so each row equals the single arm's ``matrix @ x`` bit for bit
    (``rows @ matrix.T`` is one matrix-matrix product whose sums are ordered differently, ~1e-12
    relative on a controller's output)."""
    return (matrix[np.newaxis] @ rows[:, :, np.newaxis])[:, :, 0]
