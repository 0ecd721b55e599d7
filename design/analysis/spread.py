"""The spread item of the spec: the arm's corner models for a payload and a parameter spread.

Table II (eqs (28)-(31)) takes its worst peaks over the Section V-A sets from the feedback's own
sensitivity, S = (I + G H_fb)^-1 and T = I - S, at sets with a heavy payload and low damping
(docs/design.md, "Table II"). The spread item bounds sigma_max(S) and sigma_max(T) of the MIMO loop
at the nominal configuration on a few models of the arm, the *corners*: the arm carrying a tip
payload p and its flexible parameters scaled (stiffness K by k, the frictions F_v and F_vm by
1 - s), the compensator of eq (4) keeping the nominal arm. As in Section V-A, p is the whole tip
payload, from the arm's own p_0 (the identified arm's: the payload mounted during the
identification) up to p_max = ``payload_kg``.

Which corners: the peak comes from the closed-loop link mode, whose frequency goes as
sqrt(K / J(p)) and whose damping ratio as F_v / sqrt(K J(p)). At a given frequency the damping is
lowest with the frictions low and K high, so the worst set of each link-mode frequency lies on
the path

- K x (1 + s), p from p_0 + (p_max - p_0) / :data:`PAYLOAD_STEPS` to p_max (the stiff edge), then
- p = p_max, K x (1 - s) up to K x (1 + s) in :data:`STIFFNESS_STEPS` steps (the heavy edge),

frictions x (1 - s) throughout. A spread of 0 or a payload of 0 collapses the path, and repeated
corners are dropped. The corners are numbers here; the models are built where Drake is
(:func:`diagrams.design_inputs.spread_models`) and reach the design and the verification as
plain n x n systems in the order of :func:`spread_corners`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

PAYLOAD_STEPS = 6
"""Corners on the stiff edge: payloads p_0 + (p_max - p_0) k / PAYLOAD_STEPS, k = 1 ..
PAYLOAD_STEPS (0.5 kg apart from 0 to 3 kg: with corners 1 kg apart the peak between them was
0.9 dB above both, docs/design.md)."""

STIFFNESS_STEPS = 4
"""Corners on the heavy edge besides its stiff end: K x (1 - s + 2 s k / STIFFNESS_STEPS),
k = 0 .. STIFFNESS_STEPS - 1."""


@dataclass(frozen=True)
class SpreadCorner:
    """One corner model: the whole tip payload (kg), factor on K, factor on F_v and F_vm."""

    payload_kg: float
    stiffness_factor: float
    friction_factor: float

    def label(self) -> str:
        """Short text for a person, e.g. ``3 kg, K x 1.3, F_v, F_vm x 0.7``."""
        return (f"{self.payload_kg:.3g} kg, K x {self.stiffness_factor:.3g}, "
                f"F_v, F_vm x {self.friction_factor:.3g}")


def spread_corners(spec, own_payload_kg: float = 0.0) -> tuple[SpreadCorner, ...]:
    """The corners of ``spec`` (a :class:`~design.analysis.spec.DesignSpec`) for an arm carrying
    ``own_payload_kg`` (kg): the path of the module docstring for its ``payload_kg`` and
    ``parameter_spread``; empty when the item is off."""
    if not spec.has_spread:
        return ()
    p0 = float(own_payload_kg)
    p, s = max(float(spec.payload_kg), p0), float(spec.parameter_spread)
    stiff = [(p0 + (p - p0) * k / PAYLOAD_STEPS, 1.0 + s) for k in range(1, PAYLOAD_STEPS + 1)]
    heavy = [(p, 1.0 - s + 2.0 * s * k / STIFFNESS_STEPS) for k in range(STIFFNESS_STEPS)]
    out = []
    for payload, kf in stiff + heavy:
        c = SpreadCorner(round(payload, 12), round(kf, 12), round(1.0 - s, 12))
        if c not in out:
            out.append(c)
    return tuple(out)


def sigma_max(m: np.ndarray) -> np.ndarray:
    """Largest singular value of each matrix of a (..., n, n) stack (closed form for 2 x 2)."""
    if m.shape[-2:] == (2, 2):
        return _sigma_max_2x2([[m[..., i, j] for j in range(2)] for i in range(2)])
    return np.linalg.svd(m, compute_uv=False)[..., 0]


def sensitivity_peaks(gresp: np.ndarray, kresp: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Peaks (dB) of sigma_max(S) and sigma_max(T) over the grid, S = (I + G K)^-1, T = I - S.

    Parameters
    ----------
    gresp : ndarray, shape (models, n_freq, n, n)
        The models' frequency responses.
    kresp : ndarray, shape (n_freq, n, n)
        The feedback's K(e^{j w Ts}) on the same grid.

    Returns
    -------
    s_db, t_db : ndarray, shape (models,)
    """
    n = gresp.shape[-1]
    if n != 2:
        S = np.linalg.inv(np.eye(n) + gresp @ kresp[None])
        T = np.eye(n) - S
        return (20 * np.log10(sigma_max(S).max(axis=-1)), 20 * np.log10(sigma_max(T).max(axis=-1)))
    # 2 x 2 in closed form, entry by entry: a batched matmul and inverse of 2 x 2 matrices cost
    # ~10x more (the search evaluates this for every candidate)
    g = [[gresp[..., i, j] for j in range(2)] for i in range(2)]
    k = [[kresp[None, :, i, j] for j in range(2)] for i in range(2)]
    L = [[g[i][0] * k[0][j] + g[i][1] * k[1][j] for j in range(2)] for i in range(2)]
    a, b, c, d = 1.0 + L[0][0], L[0][1], L[1][0], 1.0 + L[1][1]
    inv_det = 1.0 / (a * d - b * c)
    S = ((d * inv_det, -b * inv_det), (-c * inv_det, a * inv_det))
    T = ((1.0 - S[0][0], -S[0][1]), (-S[1][0], 1.0 - S[1][1]))
    return 20 * np.log10(_sigma_max_2x2(S).max(axis=-1)), 20 * np.log10(_sigma_max_2x2(T).max(axis=-1))


def _sigma_max_2x2(m) -> np.ndarray:
    """sigma_max of 2 x 2 matrices given entry by entry, ``m[i][j]`` arrays of one shape."""
    p = np.abs(m[0][0]) ** 2 + np.abs(m[1][0]) ** 2
    q = np.abs(m[0][1]) ** 2 + np.abs(m[1][1]) ** 2
    r = np.conj(m[0][0]) * m[0][1] + np.conj(m[1][0]) * m[1][1]
    return np.sqrt(0.5 * (p + q) + np.sqrt(0.25 * (p - q) ** 2 + np.abs(r) ** 2))
