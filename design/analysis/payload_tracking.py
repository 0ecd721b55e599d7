"""The payload-tracking goal of a coupled H_fb: what its cross terms do to an unmodeled payload.

Section IV-B2 of the paper runs experiment 1 with and without an unmodeled 1-kg tip payload
(Fig. 8) and finds its impact "very limited thanks to the robustness properties" of the loop.
The link-mode cross terms of a coupled H_fb (:mod:`design.control.cross_feedback`) can undo that:
the payload pulls the link mode down towards the tracking frequencies, where the cross terms
then couple the joints' responses (docs/design.md, "Payload tracking goal").

With a feedforward that inverts the nominal model exactly (u_ff = G_0^-1 theta_ref, which the
preview H_ff approaches in the tracking band), the plant G_p carrying the payload tracks with the
error e = theta_ref - theta

    e = E_p theta_ref,   E_p = (I + G_p K)^-1 (G_0 - G_p) G_0^-1,

G_0 and G_p the sampled models at the nominal configuration, K the whole discrete feedback
(diag H_fb plus the cross terms, u = K e). Row i of E_p maps the references to joint i's error.
The goal compares each row's norm with the coupled K and with its diagonal alone (the same
per-joint H_fb, cross terms removed) over the tracking band:

    r_i = max over f in the band of ||E_p,i(K)|| / ||E_p,i(diag K)||,

the factor by which the cross terms raise joint i's payload error. A diagonal K has r_i = 1.
"""

from __future__ import annotations

import numpy as np

TRACKING_BAND_HZ = (0.1, 2.0)
"""The band of the goal, Hz: experiment 1's references are at 0.2 Hz and 2 Hz (Fig. 7)."""

SEARCH_POINTS = 30
"""Log-spaced frequencies of the band in the search."""

VERIFICATION_POINTS = 400
"""Log-spaced frequencies of the band in the verification."""


def band_frequencies(points: int) -> np.ndarray:
    """``points`` log-spaced angular frequencies (rad/s) over :data:`TRACKING_BAND_HZ`."""
    if isinstance(points, bool) or not isinstance(points, (int, np.integer)) or points < 2:
        raise ValueError(f"points must be an integer >= 2, got {points!r}")
    lo, hi = np.log10(TRACKING_BAND_HZ[0]), np.log10(TRACKING_BAND_HZ[1])
    return 2 * np.pi * np.logspace(lo, hi, int(points))


def relative_model_error(gp: np.ndarray, g0: np.ndarray) -> np.ndarray:
    """(G_0 - G_p) G_0^-1 per frequency, (n_freq, n, n), from the responses of both models."""
    gp, g0 = _responses(gp, "gp"), _responses(g0, "g0")
    if gp.shape != g0.shape:
        raise ValueError(f"gp and g0 must have the same shape, got {gp.shape} and {g0.shape}")
    return (g0 - gp) @ np.linalg.inv(g0)


def model_error_response(gp: np.ndarray, delta: np.ndarray, k: np.ndarray) -> np.ndarray:
    """E_p = (I + G_p K)^-1 (G_0 - G_p) G_0^-1 per frequency (n_freq, n, n) of the module
    docstring, ``delta`` from :func:`relative_model_error`, ``k`` the feedback K's response."""
    gp, delta, k = _responses(gp, "gp"), _responses(delta, "delta"), _responses(k, "k")
    n = gp.shape[-1]
    return np.linalg.solve(np.eye(n)[None] + gp @ k, delta)


def cross_payload_ratio(gp: np.ndarray, delta: np.ndarray, k: np.ndarray, kdiag: np.ndarray) -> np.ndarray:
    """r_i of the module docstring per joint, (n,): the largest ratio over the grid of the norms
    of row i of E_p with the coupled feedback ``k`` and with its diagonal ``kdiag``."""
    coupled = np.linalg.norm(model_error_response(gp, delta, k), axis=2)
    diagonal = np.linalg.norm(model_error_response(gp, delta, kdiag), axis=2)
    return (coupled / diagonal).max(axis=0)


def _responses(values, name: str) -> np.ndarray:
    """``values`` as a (n_freq, n, n) complex stack of square matrices; ValueError otherwise."""
    a = np.asarray(values, dtype=complex)
    if a.ndim != 3 or a.shape[1] != a.shape[2] or a.shape[0] < 1:
        raise ValueError(f"{name} must be a (n_freq, n, n) frequency response, got shape {a.shape}")
    return a
