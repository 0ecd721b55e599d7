"""The feedback of the MIMO goals, K = diag(H_j) + C_x, with its derivatives in every variable.

The variables are the joints' shape vectors (``FeedbackShape.vector()``, joint after joint) and,
with link-mode cross terms (:class:`~design.control.cross_feedback.CrossFeedback`), their gains
(a_t, b_t) term after term. A cross term is linear in its gains,

    C_ij(s) = a P(s) + b Q(s),   P = g_i 2 zeta r w_0^2 s / d(s),   Q = g_i 2 zeta r w_0 s^2 / d(s),
    d(s) = (s^2 + 2 zeta w_0 s + w_0^2)(s + r w_0),

so dK/da = P e_i e_j^T and dK/db = Q e_i e_j^T, evaluated, as every Tustin response, at
s(z) = (2/Ts)(z - 1)/(z + 1). The diagonal's dK/dx = H_j (d ln H_j / dx) e_j e_j^T
(:mod:`design.control.structured.response`).
"""

from __future__ import annotations

import numpy as np
import scipy.signal as sig

from design.control.structured.response import log_gradient_filters, tustin


class MimoFeedback:
    """K = diag(H_j) + C_x (module docstring).

    Parameters
    ----------
    responses : sequence of JointResponse
        Each joint's H_j.
    realizations : sequence of tuple
        Each H_j's discrete (A, B, C, D).
    cross : CrossFeedback, optional
        The cross terms (None: a diagonal K).
    """

    def __init__(self, responses, realizations, cross=None):
        self.hs = list(responses)
        self.realizations = list(realizations)
        self.cross = cross
        self.ts = self.hs[0].ts
        self.n = len(self.hs)
        sizes = [h.size for h in self.hs]
        self.offsets = [int(o) for o in np.concatenate([[0], np.cumsum(sizes)])]
        self.size = self.offsets[-1] + (0 if cross is None else 2 * len(cross.terms))

    def _cross_pq(self, s: np.ndarray) -> list:
        """(i, j, P(s), Q(s)) of every cross term."""
        c = self.cross
        w0, zeta, r = 2 * np.pi * c.frequency_hz, c.damping, c.rolloff_ratio
        d = (s * s + 2 * zeta * w0 * s + w0 * w0) * (s + r * w0)
        out = []
        for i, j, _, _ in c.terms:
            g = c.scales[i] * 2 * zeta * r * w0
            out.append((i, j, g * w0 * s / d, g * s * s / d))
        return out

    def response(self, z, gradient: bool = True):
        """K(z) (len(z), n, n) and, with ``gradient``, dK/dx (len(z), size, n, n) at complex ``z``."""
        z = np.atleast_1d(np.asarray(z, dtype=complex))
        n = self.n
        k = np.zeros((z.size, n, n), dtype=complex)
        dk = np.zeros((z.size, self.size, n, n), dtype=complex) if gradient else None
        for j, h in enumerate(self.hs):
            hv, dl = h.at(z, gradient)
            k[:, j, j] = hv
            if gradient:
                o = self.offsets[j]
                dk[:, o:o + h.size, j, j] = hv[:, None] * dl
        if self.cross is not None:
            s = (2.0 / self.ts) * (z - 1.0) / (z + 1.0)
            base = self.offsets[-1]
            for t, ((i, j, p, q), (_, _, a, b)) in enumerate(zip(self._cross_pq(s), self.cross.terms,
                                                                strict=True)):
                k[:, i, j] += a * p + b * q
                if gradient:
                    dk[:, base + 2 * t, i, j] = p
                    dk[:, base + 2 * t + 1, i, j] = q
        return k, dk

    def realization(self) -> tuple:
        """(A, B, C, D) of K: the joints' realizations on the diagonal, the cross terms' Tustin
        realization in parallel."""
        m, n = sum(r[0].shape[0] for r in self.realizations), self.n
        Ac, Bc, Cc, Dc = np.zeros((m, m)), np.zeros((m, n)), np.zeros((n, m)), np.zeros((n, n))
        o = 0
        for j, (a, b, c, d) in enumerate(self.realizations):
            q = a.shape[0]
            Ac[o:o + q, o:o + q], Bc[o:o + q, j], Cc[j, o:o + q], Dc[j, j] = a, b[:, 0], c[0], d[0, 0]
            o += q
        if self.cross is not None:
            x = self.cross.discrete(self.ts)
            a, b, c, d = (np.asarray(getattr(x, k), dtype=float) for k in "ABCD")
            Ac = np.block([[Ac, np.zeros((m, a.shape[0]))], [np.zeros((a.shape[0], m)), a]])
            Bc, Cc, Dc = np.vstack([Bc, b]), np.hstack([Cc, c]), Dc + d
        return Ac, Bc, Cc, Dc

    def perturbation_inputs(self, uc: np.ndarray, e: np.ndarray) -> tuple[np.ndarray, list]:
        """The signals dK/dx_k e, (steps, size), and the plant input each enters, for the
        controller outputs ``uc`` (steps, n) of the diagonal, uc_m = H_m e_m, and its inputs ``e``
        (steps, n): d ln H_m / dx_k applied to uc_m (Tustin of
        :func:`~design.control.structured.response.log_gradient_filters`) for the diagonal's
        variables, P or Q applied to e_j at input i for a cross term's."""
        steps = uc.shape[0]
        v = np.zeros((steps, self.size))
        inputs = []
        for m, h in enumerate(self.hs):
            o = self.offsets[m]
            for k, per in enumerate(log_gradient_filters(h)):
                acc = h.gain_gradient[k] * uc[:, m]
                for b, a in per:
                    bd, ad = tustin(b, a, self.ts)
                    acc = acc + sig.lfilter(bd, ad, uc[:, m])
                v[:, o + k] = acc
            inputs += [m] * h.size
        if self.cross is not None:
            c = self.cross
            w0, zeta, r = 2 * np.pi * c.frequency_hz, c.damping, c.rolloff_ratio
            den = np.polymul([1.0, 2 * zeta * w0, w0 * w0], [1.0, r * w0])
            base = self.offsets[-1]
            for t, (i, j, _, _) in enumerate(c.terms):
                g = c.scales[i] * 2 * zeta * r * w0
                for col, num in ((0, [0.0, g * w0, 0.0]), (1, [g, 0.0, 0.0])):
                    bd, ad = tustin(num, den, self.ts)
                    v[:, base + 2 * t + col] = sig.lfilter(bd, ad, e[:, j])
                inputs += [i, i]
        return v, inputs

    def joint_of(self, k: int) -> int | None:
        """The joint whose shape holds variable ``k`` (None for a cross gain)."""
        for j in range(self.n):
            if self.offsets[j] <= k < self.offsets[j + 1]:
                return j
        return None


def diagonal_signal(fb: MimoFeedback, xs: np.ndarray, C: np.ndarray, npl: int) -> tuple:
    """The diagonal's controller outputs uc (steps, n) and the errors e = -y (steps, n) from the
    closed-loop states ``xs`` (steps, states): e = -C x_p, uc_m = H_m e_m through each joint's
    own realization's states (the diagonal blocks follow the plant's ``npl`` states)."""
    e = -(xs[:, :npl] @ C.T)
    uc = np.zeros_like(e)
    o = npl
    for m, (a, _, c, d) in enumerate(fb.realizations):
        q = a.shape[0]
        uc[:, m] = xs[:, o:o + q] @ c[0] + d[0, 0] * e[:, m]
        o += q
    return uc, e
