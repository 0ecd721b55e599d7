"""The structured H_fb's discrete response and its analytic gradient in the shape parameters.

Tustin without prewarping maps H(s) onto H(z) response for response: H_d(z) = H_c(s(z)) with
s(z) = (2/Ts)(z - 1)/(z + 1). The structured H_fb of joint j is H_c(s) = k R(s, x), R the product
of the factors of :func:`design.control.structured_feedback.continuous_zpk`,

    R(s) = (s + r_I w_c)(s + r_z w_c) / (s (s + r_p w_c) q(s; r_f w_c, zeta_f))
           * prod_r q(s; w_r, d_r,1) / q(s; w_r, d_r,2),     q(s; w, d) = s^2 + 2 d w s + w^2,

and k = 1 / |G_jj,d(z_c) R(s(z_c))|, z_c = exp(j w_c Ts), which puts the nominal sampled loop's
gain at 1 at the crossover f_c = w_c / 2 pi. With x = ``FeedbackShape.vector()`` (logarithms of
every frequency and ratio, of every damping minus the damping floor), each factor's logarithmic
derivative is closed form:

    d ln(s + a) / d ln a = a / (s + a),
    d ln q / d ln w = (2 d w s + 2 w^2) / q,     d ln q / d ln(d - floor) = 2 (d - floor) w s / q,

w_c enters every ratio's frequency, and ln k's derivative adds the move of z_c along the unit
circle, d z_c / d ln w_c = j w_c Ts z_c, through d G_jj,d / dz = -C (zI - A)^-2 B.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from design.control.structured_feedback import DAMPING_FLOOR, FeedbackShape

HEAD = 6
"""Parameters of :class:`FeedbackShape` before the biquads: f_c, r_I, r_z, r_p, r_f, zeta_f."""


@dataclass(frozen=True)
class _Factors:
    """The factors of R(s): first order (s + a)^sign and second order q(s; w, d)^sign, with the
    indices of the parameters that move them."""

    first: tuple  # (a, sign, (indices of ln a's parameters))
    second: tuple  # (w, d, sign, (indices of ln w's parameters), index of the damping, d - floor)
    size: int


def _factors(shape: FeedbackShape) -> _Factors:
    wc = 2 * np.pi * shape.crossover_hz
    first = ((shape.integral_ratio * wc, 1, (0, 1)), (shape.lead_zero_ratio * wc, 1, (0, 2)),
             (shape.lead_pole_ratio * wc, -1, (0, 3)))
    second = [(shape.filter_ratio * wc, shape.filter_damping, -1, (0, 4), 5)]
    for r, (f, d1, d2) in enumerate(shape.biquads):
        w, base = 2 * np.pi * f, HEAD + 3 * r
        second += [(w, d1, 1, (base,), base + 1), (w, d2, -1, (base,), base + 2)]
    return _Factors(first, tuple(second), HEAD + 3 * len(shape.biquads))


def _rational(f: _Factors, s: np.ndarray, gradient: bool):
    """R(s), d ln R / ds and, with ``gradient``, d ln R / dx (len(s), size) at complex ``s``."""
    r = 1.0 / s
    dlog_ds = -1.0 / s
    grad = np.zeros((s.size, f.size), dtype=complex) if gradient else None
    for a, sign, idx in f.first:
        fac = s + a
        r = r * fac if sign > 0 else r / fac
        dlog_ds = dlog_ds + sign / fac
        if gradient:
            term = sign * a / fac
            for i in idx:
                grad[:, i] += term
    for w, d, sign, idx, k in f.second:
        q = s * s + 2 * d * w * s + w * w
        r = r * q if sign > 0 else r / q
        dlog_ds = dlog_ds + sign * (2 * s + 2 * d * w) / q
        if gradient:
            term = sign * (2 * d * w * s + 2 * w * w) / q
            for i in idx:
                grad[:, i] += term
            grad[:, k] += sign * 2 * (d - DAMPING_FLOOR) * w * s / q
    return r, dlog_ds, grad


def _tustin_s(z: np.ndarray, ts: float) -> np.ndarray:
    return (2.0 / ts) * (z - 1.0) / (z + 1.0)


def _tustin_ds_dz(z: np.ndarray, ts: float) -> np.ndarray:
    return 4.0 / (ts * (z + 1.0) ** 2)


def plant_point(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray, z: complex) -> tuple:
    """G(z) = C (zI - A)^-1 B + D and dG/dz = -C (zI - A)^-2 B of a discrete plant at one ``z``."""
    m = z * np.eye(A.shape[0]) - A
    x = np.linalg.solve(m, B)
    return C @ x + D, -C @ np.linalg.solve(m, x)


@dataclass(frozen=True)
class JointResponse:
    """One joint's structured H_fb: H(z) = k R(s(z)) (module docstring), its gain normalized on
    the nominal sampled G_jj.

    Attributes
    ----------
    shape : FeedbackShape
    ts : float
        Sample time, s.
    gain : float
        k, the controller's gain (rad/s^2 per rad).
    gain_gradient : numpy.ndarray
        d ln k / dx, (size,).
    """

    shape: FeedbackShape
    ts: float
    gain: float
    gain_gradient: np.ndarray
    _factors: _Factors

    @property
    def size(self) -> int:
        """Number of shape parameters."""
        return self._factors.size

    def at(self, z, gradient: bool = True):
        """H(z) and, with ``gradient``, d ln H / dx (len(z), size) at complex ``z`` (1-D)."""
        z = np.atleast_1d(np.asarray(z, dtype=complex))
        r, _, g = _rational(self._factors, _tustin_s(z, self.ts), gradient)
        h = self.gain * r
        return (h, g + self.gain_gradient[None]) if gradient else (h, None)

    def dlog_dz(self, z) -> np.ndarray:
        """d ln H / dz at complex ``z`` (1-D)."""
        z = np.atleast_1d(np.asarray(z, dtype=complex))
        _, dlog_ds, _ = _rational(self._factors, _tustin_s(z, self.ts), False)
        return dlog_ds * _tustin_ds_dz(z, self.ts)


def joint_response(shape: FeedbackShape, nominal_sampled, joint: int, ts: float) -> JointResponse:
    """:class:`JointResponse` of ``shape`` for joint ``joint``, its gain set so that
    |G_jj,d(z_c) H(z_c)| = 1 at z_c = exp(j 2 pi f_c Ts), G_d the discrete ``nominal_sampled``
    (a StateSpace with A, B, C, D)."""
    f = _factors(shape)
    A, B, C, D = (np.asarray(getattr(nominal_sampled, k), dtype=float) for k in "ABCD")
    wc = 2 * np.pi * shape.crossover_hz
    zc = np.exp(1j * wc * ts)
    g, dg = plant_point(A, B[:, [joint]], C[[joint], :], D[[joint]][:, [joint]], zc)
    g, dg = complex(g[0, 0]), complex(dg[0, 0])
    sc = _tustin_s(np.array([zc]), ts)
    r, dlog_ds, grad = _rational(f, sc, True)
    gain = 1.0 / abs(g * r[0])
    gain_gradient = -grad[0].real
    dzc = 1j * wc * ts * zc  # d z_c / d ln w_c, and ln w_c = x_0 + ln 2 pi
    gain_gradient[0] -= float(np.real((dg / g + dlog_ds[0] * _tustin_ds_dz(zc, ts)) * dzc))
    return JointResponse(shape, float(ts), float(gain), gain_gradient, f)


def realization(h: JointResponse) -> tuple:
    """H(z)'s discrete (A, B, C, D): the Tustin discretization of k (s + r_I w_c) / s (one state,
    its pole exactly 1) in series with a Gramian-balanced realization of the rest of R(s),
    (s + r_z w_c) / (s + r_p w_c), the roll-off w_f^2 / q(s; w_f, zeta_f) and each biquad
    q(s; w_r, d_r,1) / q(s; w_r, d_r,2), built as the cascade of their Tustin discretizations
    (Tustin is a substitution of s, so the cascade of the discretized factors is H(z)). The
    balancing keeps the closed loop's eigenvalues well conditioned; a non-minimal rest (a biquad
    with d_r,1 = d_r,2) stays the cascade."""
    from design.analysis.lti import _balancing_transform

    f = h._factors
    (a_i, _, _), (a_z, _, _), (a_p, _, _) = f.first
    (w_f, d_f, _, _, _), biquads = f.second[0], f.second[1:]
    k = h.gain / (w_f * w_f)  # the roll-off as w_f^2 / q(s), of unit DC gain
    sections = [(np.array([1.0, a_z]), np.array([1.0, a_p])),
                (np.array([w_f * w_f]), np.array([1.0, 2 * d_f * w_f, w_f * w_f]))]
    for (w, d1, _, _, _), (_, d2, _, _, _) in zip(biquads[::2], biquads[1::2], strict=True):
        sections.append((np.array([1.0, 2 * d1 * w, w * w]), np.array([1.0, 2 * d2 * w, w * w])))
    rest = _section(*tustin(*sections[0], h.ts))
    for num, den in sections[1:]:
        rest = _series(rest, _section(*tustin(num, den, h.ts)))
    try:
        t, ti = _balancing_transform(rest[0], rest[1], rest[2], True)
        rest = (ti @ rest[0] @ t, ti @ rest[1], rest[2] @ t, rest[3])
    except (np.linalg.LinAlgError, ValueError):
        pass
    return _series(_section(*tustin([k, k * a_i], [1.0, 0.0], h.ts)), rest)


def _series(first: tuple, second: tuple) -> tuple:
    """(A, B, C, D) of ``second`` after ``first`` (SISO)."""
    a1, b1, c1, d1 = first
    a2, b2, c2, d2 = second
    a = np.block([[a1, np.zeros((a1.shape[0], a2.shape[0]))], [b2 @ c1, a2]])
    return a, np.vstack([b1, b2 @ d1]), np.hstack([d2 @ c1, c2]), d2 @ d1


def _section(b: np.ndarray, a: np.ndarray) -> tuple:
    """(A, B, C, D) of b(z^-1) / a(z^-1), a[0] = 1, equal orders >= 1 (the controllable form)."""
    n = a.size - 1
    A = np.zeros((n, n))
    A[0] = -a[1:]
    A[np.arange(1, n), np.arange(n - 1)] = 1.0
    B = np.zeros((n, 1))
    B[0, 0] = 1.0
    C = (b[1:] - b[0] * a[1:])[None]
    return A, B, C, np.array([[b[0]]])


def log_gradient_filters(h: JointResponse) -> list:
    """d ln H / dx_i as continuous transfer functions, per parameter i: a list of (num, den)
    polynomials in s whose sum plus ``h.gain_gradient[i]`` is d ln H / dx_i (module docstring's
    factor terms). Applied to H's output, their Tustin discretizations give dH / dx_i applied to
    H's input."""
    f = h._factors
    out = [[] for _ in range(f.size)]
    for a, sign, idx in f.first:
        for i in idx:
            out[i].append((np.array([sign * a]), np.array([1.0, a])))
    for w, d, sign, idx, k in f.second:
        den = np.array([1.0, 2 * d * w, w * w])
        for i in idx:
            out[i].append((np.array([sign * 2 * d * w, sign * 2 * w * w]), den))
        out[k].append((np.array([sign * 2 * (d - DAMPING_FLOOR) * w, 0.0]), den))
    return out


def tustin(num, den, ts: float) -> tuple[np.ndarray, np.ndarray]:
    """The Tustin discretization (b, a) in z^-1 of num(s)/den(s), deg num <= deg den: s = K (z - 1)
    / (z + 1), K = 2 / Ts, both polynomials multiplied by (z + 1)^n, n = deg den; a[0] = 1."""
    num, den = np.asarray(num, dtype=float), np.asarray(den, dtype=float)
    n = den.size - 1
    basis = _tustin_basis(n) * (2.0 / ts) ** np.arange(n, -1, -1)[:, None]  # row i: K^p (z-1)^p (z+1)^(n-p)
    b = np.concatenate([np.zeros(n + 1 - num.size), num]) @ basis
    a = den @ basis
    return b / a[0], a / a[0]


@lru_cache(maxsize=8)
def _tustin_basis(n: int) -> np.ndarray:
    """(n + 1, n + 1): row i the coefficients of (z - 1)^p (z + 1)^(n - p), p = n - i."""
    return np.array([np.polymul(np.poly(np.ones(n - i)), np.poly(-np.ones(i))) for i in range(n + 1)])
