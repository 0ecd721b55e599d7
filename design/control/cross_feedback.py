"""Link-mode cross feedback: the off-diagonal terms of a coupled H_fb.

With every motor loop stiff, the closed-loop link mode tends to the transmission zeros of the
n x n G(s) (motor torques to motor angles under eq (4)), damped only by the link friction: 0.58
1/s at 3.4 Hz on a sampled arm with 0.91 kg mounted. A decentralized H_fb can move that pole
only by softening its own loop near the zero, which costs the margins and |T_y| of Table I
(docs/design.md). A term from joint j's error to joint i's command moves it without touching the
diagonal loops:

    u_i += C_ij(s) e_j,
    C_ij(s) = g_i 2 zeta w_0 (a_ij s + b_ij s^2 / w_0) / ((s^2 + 2 zeta w_0 s + w_0^2) (1 + s / (r w_0))),

a band-pass at the nominal transmission zero w_0 (:func:`link_mode_frequency_hz`) with an
in-phase part a_ij and a quadrature part b_ij (its response at w_0 is g_i (a_ij + j b_ij)), no
DC gain (the integral action stays diagonal), rolled off above r w_0. ``g_i`` is joint i's
|H_fb,i(j w_0)| when the search starts, so a and b are dimensionless and O(1).
:func:`design.control.structured_feedback.tune_structured` tunes a and b together with the
diagonal shapes against the MIMO goals of the spec (decay, settling); the diagonal loops, and so
Table I, are unchanged by the cross terms. Each term is discretized by Tustin, as the diagonal.
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np
import scipy.signal as sig

from design.control.structured_feedback import positive_finite
from design.sample_time import check_period

BAND_DAMPING = 0.5
"""zeta of the band-pass: wide enough to cover the spread of w_0 over the configurations (3.3-4.5
Hz on one sampled arm)."""

ROLLOFF_RATIO = 5.0
"""r: the roll-off pole at r w_0, so the quadrature part has no feedthrough."""

LINK_BAND_HZ = (1.0, 15.0)
"""Band searched for the link-mode transmission zero, Hz."""


def link_mode_frequency_hz(G0: control.StateSpace, band_hz=LINK_BAND_HZ) -> float:
    """Natural frequency (Hz) of the least damped transmission zero of ``G0`` in ``band_hz``.

    Raises ValueError when ``G0`` has no complex zero there (no link mode to damp)."""
    z = np.asarray(control.zeros(control.ss(G0)), dtype=complex)
    f = np.abs(z) / (2 * np.pi)
    pick = z[(f > band_hz[0]) & (f < band_hz[1]) & (z.imag > 0)]
    if not pick.size:
        raise ValueError(f"G0 has no complex transmission zero in {band_hz} Hz: no link mode for the "
                         "cross feedback")
    return float(np.abs(pick[np.argmin(-pick.real)]) / (2 * np.pi))


@dataclass(frozen=True)
class CrossFeedback:
    """The cross terms C_ij of the module docstring.

    Attributes
    ----------
    n : int
        Number of joints.
    frequency_hz : float
        w_0 / 2 pi, Hz.
    scales : tuple of float
        g_i per receiving joint i (rad/s^2 per rad).
    terms : tuple of (int, int, float, float)
        (i, j, a_ij, b_ij) per term: receiving joint i, sensed joint j (0-based, i != j).
    damping, rolloff_ratio : float
        zeta and r.
    """

    n: int
    frequency_hz: float
    scales: tuple
    terms: tuple
    damping: float = BAND_DAMPING
    rolloff_ratio: float = ROLLOFF_RATIO

    def __post_init__(self):
        if isinstance(self.n, bool) or not isinstance(self.n, (int, np.integer)) or self.n < 2:
            raise ValueError(f"CrossFeedback.n must be an integer >= 2, got {self.n!r}")
        positive_finite("CrossFeedback.frequency_hz", self.frequency_hz)
        positive_finite("CrossFeedback.damping", self.damping)
        positive_finite("CrossFeedback.rolloff_ratio", self.rolloff_ratio)
        scales = tuple(positive_finite(f"CrossFeedback.scales[{i}]", g) for i, g in enumerate(self.scales))
        if len(scales) != self.n:
            raise ValueError(f"CrossFeedback.scales needs {self.n} entries, got {len(scales)}")
        terms = []
        for k, t in enumerate(self.terms):
            if len(t) != 4:
                raise ValueError(f"CrossFeedback.terms[{k}] must be (i, j, a, b), got {t!r}")
            i, j, a, b = t
            if not (0 <= int(i) < self.n and 0 <= int(j) < self.n and int(i) != int(j)):
                raise ValueError(f"CrossFeedback.terms[{k}]: joints ({i}, {j}) must differ and be < {self.n}")
            if not (np.isfinite(a) and np.isfinite(b)):
                raise ValueError(f"CrossFeedback.terms[{k}]: gains must be finite, got ({a!r}, {b!r})")
            terms.append((int(i), int(j), float(a), float(b)))
        object.__setattr__(self, "scales", scales)
        object.__setattr__(self, "terms", tuple(terms))

    @classmethod
    def zero(cls, n: int, frequency_hz: float, scales) -> CrossFeedback:
        """Every ordered pair (i, j), i != j, with a = b = 0 (the search's start)."""
        pairs = [(i, j, 0.0, 0.0) for i in range(n) for j in range(n) if i != j]
        return cls(n, frequency_hz, tuple(scales), tuple(pairs))

    def vector(self) -> np.ndarray:
        """The search variables: (a, b) of every term."""
        return np.array([v for t in self.terms for v in t[2:]], dtype=float)

    def with_vector(self, x) -> CrossFeedback:
        """The same terms with (a, b) from ``x`` (inverse of :meth:`vector`)."""
        x = np.asarray(x, dtype=float)
        if x.shape != (2 * len(self.terms),):
            raise ValueError(f"CrossFeedback vector must have {2 * len(self.terms)} entries, got {x.shape}")
        terms = tuple((i, j, float(x[2 * k]), float(x[2 * k + 1]))
                      for k, (i, j, _, _) in enumerate(self.terms))
        return CrossFeedback(self.n, self.frequency_hz, self.scales, terms, self.damping, self.rolloff_ratio)

    def term_matrices(self, k: int) -> tuple:
        """Continuous (A, B, C, D) of term ``k``'s C_ij(s), SISO (controllable canonical form)."""
        i, _, a, b = self.terms[k]
        w0, zeta, r = 2 * np.pi * self.frequency_hz, self.damping, self.rolloff_ratio
        # denominator (s^2 + 2 zeta w0 s + w0^2)(1 + s/(r w0)), made monic
        den = np.polymul([1.0, 2 * zeta * w0, w0 * w0], [1.0, r * w0])
        num = self.scales[i] * 2 * zeta * r * w0 * np.array([b, a * w0, 0.0])
        A = np.zeros((3, 3))
        A[0] = -den[1:]
        A[1, 0] = A[2, 1] = 1.0
        return A, np.array([[1.0], [0.0], [0.0]]), num[None, :], np.zeros((1, 1))

    def term_discrete(self, k: int, ts: float) -> tuple:
        """Tustin (A, B, C, D) of term ``k`` at sample time ``ts`` (s)."""
        ts = check_period("ts", ts)
        Ad, Bd, Cd, Dd, _ = sig.cont2discrete(self.term_matrices(k), ts, method="bilinear")
        return Ad, Bd, Cd, Dd

    def _assemble(self, blocks, dt) -> control.StateSpace:
        ns = sum(b[0].shape[0] for b in blocks)
        A, B = np.zeros((ns, ns)), np.zeros((ns, self.n))
        C, D = np.zeros((self.n, ns)), np.zeros((self.n, self.n))
        o = 0
        for (a, b, c, d), (i, j, _, _) in zip(blocks, self.terms, strict=True):
            m = a.shape[0]
            A[o:o + m, o:o + m], B[o:o + m, j], C[i, o:o + m] = a, b[:, 0], c[0]
            D[i, j] += d[0, 0]
            o += m
        return control.ss(A, B, C, D) if dt is None else control.ss(A, B, C, D, dt)

    def system(self) -> control.StateSpace:
        """The continuous n x n cross feedback (zero diagonal), e (rad) to u (rad/s^2)."""
        return self._assemble([self.term_matrices(k) for k in range(len(self.terms))], None)

    def discrete(self, ts: float) -> control.StateSpace:
        """The Tustin n x n cross feedback at ``ts`` (s)."""
        return self._assemble([self.term_discrete(k, ts) for k in range(len(self.terms))], ts)

    def to_dict(self) -> dict:
        """JSON-ready parameters."""
        return {"frequency_hz": self.frequency_hz, "damping": self.damping,
                "rolloff_ratio": self.rolloff_ratio, "scales": list(self.scales),
                "terms": [{"joint": i, "sensed_joint": j, "in_phase": a, "quadrature": b}
                          for i, j, a, b in self.terms]}
