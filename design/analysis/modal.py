"""Resonance and antiresonance frequencies of a linear model, Section III-C.

A resonance is a lightly damped complex pole pair of G, an antiresonance a complex zero pair of a
diagonal element G_ii (collocated motor sensing puts each antiresonance below its resonance).
Frequencies are natural frequencies |p| / (2 pi), in Hz, with damping ratios -Re(p) / |p|.
"""

from __future__ import annotations

import control
import numpy as np


def _pairs(roots, max_damping: float):
    roots = np.asarray(roots, dtype=complex)
    upper = roots[roots.imag > 1e-9]
    wn = np.abs(upper)
    zeta = -upper.real / wn
    keep = zeta < max_damping
    order = np.argsort(wn[keep])
    return wn[keep][order] / (2 * np.pi), zeta[keep][order]


MAX_DAMPING = 0.7
"""Complex pairs with a damping ratio at or above this are not resonances. The elastic modes of
the arms of this project have damping 0.002-0.06; the slow rigid poles of eq (4)'s loop are real."""


def resonances_hz(sys, max_damping: float = MAX_DAMPING, min_frequency_hz: float = 0.0):
    """Natural frequencies (Hz) and damping ratios of the complex pole pairs of ``sys``.

    Parameters
    ----------
    sys : control.LTI
        Continuous-time model (e.g. G(s) of eq (5)).
    max_damping : float
        Pairs with damping ratio at or above this are not resonances.
    min_frequency_hz : float
        Pairs at or below this natural frequency are left out, Hz.

    Returns
    -------
    frequencies_hz, damping : ndarray
        Sorted by frequency.
    """
    if sys.isdtime(strict=True):
        raise ValueError("resonances_hz expects a continuous-time model")
    f, zeta = _pairs(control.poles(sys), max_damping)
    keep = f > min_frequency_hz
    return f[keep], zeta[keep]


def elastic_modes_hz(sys, count: int, min_frequency_hz: float = 0.1) -> np.ndarray:
    """The ``count`` lowest resonances (Hz) of ``sys`` above ``min_frequency_hz``: the elastic
    modes of G(s), one per joint. ``ValueError`` if the model has fewer."""
    f, _ = resonances_hz(sys, min_frequency_hz=min_frequency_hz)
    if f.size < count:
        raise ValueError(f"{sys.nstates}-state model has {f.size} resonances above {min_frequency_hz} Hz, "
                         f"expected {count}")
    return f[:count]


def antiresonances_hz(siso, max_damping: float = 0.7):
    """Natural frequencies (Hz) and damping ratios of the complex zero pairs of a SISO element."""
    if siso.ninputs != 1 or siso.noutputs != 1:
        raise ValueError(f"antiresonances_hz expects a SISO element, got {siso.noutputs}x{siso.ninputs}")
    if siso.isdtime(strict=True):
        raise ValueError("antiresonances_hz expects a continuous-time model")
    return _pairs(control.zeros(control.minreal(control.ss(siso), verbose=False)), max_damping)
