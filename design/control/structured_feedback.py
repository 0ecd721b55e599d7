"""Fixed-structure H_fb tuned against a written spec over every identified configuration.

This is MATLAB ``systune``'s approach (structured H-infinity: Apkarian and Noll) applied to the
feedback of Section IV-A. The controller of joint j has a fixed, physically readable structure,

    H_j(s) = k (s + w_I)/s * (s + w_z)/(s + w_p) * w_f^2/(s^2 + 2 zeta_f w_f s + w_f^2)
             * prod_r (s^2 + 2 d_r,1 w_r s + w_r^2)/(s^2 + 2 d_r,2 w_r s + w_r^2),

PI (exact integrator), lead, second-order roll-off, and one biquad per resonance of the
identified model (a dip where d_r,1 < d_r,2, a peak otherwise). It is discretized by Tustin.
``k`` puts the nominal discrete loop's gain at 1 at the crossover target, so the free parameters
are the crossover and dimensionless ratios (:class:`FeedbackShape`).

Every tuning goal of :class:`~design.analysis.spec.DesignSpec` is an H-infinity or pole constraint on the
sampled loops: the balanced disk margin 1/||S - 1/2||_inf at every configuration, max|S_y| and
max|T_y|, the margins of every crossing, the decay of every MIMO closed-loop pole above
``decay_above_hz``, the step-rejection settling time, and, on the spread models of the spec's
spread item (:mod:`design.analysis.spread`), the MIMO loop's stability and its sigma_max(S),
sigma_max(T) of eqs (28)-(31)'s feedback part. :func:`tune_structured` writes each as a
signed goal, <= 0 when met with the slack of :data:`SLACK`, continuous in the parameters (the
margins at crossings as the goal at every frequency minus a penalty growing with |20 log|L||;
the crossover bound as max |L| above it; the settling as max |y(t)|/peak after the settling
time), and minimizes the largest one by SLSQP on the epigraph (min t, goals <= t), as systune
minimizes its largest normalized goal. Where SLSQP stalls at a kink, Nelder-Mead on the hinge
score (largest violation plus a tenth of their sum) restarts it. The search runs joint by joint
first (the nominal SISO loop's poles and step response stand in for the MIMO ones), then on all
joints together with the MIMO goals, and stops at the first candidate that meets every goal.
The joints' searches of the first stage are independent, and so are the evaluations of each
SLSQP Jacobian of the MIMO stages (:mod:`design.control.minimax`): a ``parallel_map``
(:mod:`design.mapping`) may run them in worker processes, with the same result and count; a
``progress`` callback sees the count.
When the MIMO stage of the diagonal H_fb misses, and the caller allows it (``cross_feedback``),
the MIMO stage runs again with the link-mode cross terms of :mod:`design.control.cross_feedback`
as further variables and the loop-at-a-time disk margins as further goals. When the search ends
with a miss that the dense verification confirms, one more MIMO stage (the polish,
:func:`relaxed_spec`) lets the goals the verification found met give up most of their slack to
the missed ones, and its design is kept only if the verification then finds the spec met.

Starting points come from the identified model and the spec only: the crossover at 1.1 times the
spec's, the lead and roll-off around it, the first biquad at the lowest antiresonance of
G~_0j and the others at the centres of the identified resonance ranges, and with spread models
one more between their link-mode antiresonances (:func:`spread_zero_hz`); the best of 12 variants
of crossover and lead ratios starts each joint (:func:`_best_start`).

The search grid (:class:`_Problem`) runs from 1e-4 Hz to Nyquist, refined at every lightly damped
plant mode and dense near Nyquist, and every controller damping is at least
:data:`DAMPING_FLOOR`: each of these closed a case where the grid reported a goal met that the
dense verification (:func:`design.analysis.verification.verify_feedback`) then missed (docs/design.md).
"""

from __future__ import annotations

import warnings
from collections import OrderedDict
from dataclasses import dataclass, replace
from functools import partial

import control
import numpy as np
import scipy.signal as sig

from design import paper
from design.analysis.margins import sampled_loop_margins
from design.analysis.spec import DesignSpec
from design.control import minimax, step_response
from design.mapping import mapper

SLACK = {
    "phase_margin_deg": 1.0, "crossover_hz": 0.5, "gain_margin_db": 0.3, "delay_margin_samples": 0.1,
    "max_sensitivity_db": 0.2, "max_complementary_db": 0.05, "disk_margin": 0.03, "min_decay_rate": 0.1,
    "settling_time_s": 0.03, "max_sensitivity_spread_db": 0.2, "max_complementary_spread_db": 0.2,
}
"""Margin by which the tuning over-satisfies each goal on its coarse grid, in the goal's unit:
the final verification runs on a 10x denser grid and must still pass. The decay and the settling
time have no grid (the search computes the same closed-loop eigenvalues and the same step
response as the verification): their slack only covers the controllers' other realization there.
Smaller ones (0.03 1/s and 0.01 s) made the search with the spread item run 1500-1800 candidates
instead of 2100-4700 on the built-in arm, but they change the default design, which the spread
item does not use (docs/design.md, "Spread item")."""

SCALE = {
    "phase_margin_deg": 10.0, "crossover_hz": 5.0, "gain_margin_db": 2.0, "delay_margin_samples": 0.3,
    "max_sensitivity_db": 1.0, "max_complementary_db": 0.5, "disk_margin": 0.1, "min_decay_rate": 1.0,
    "settling_time_s": 0.2, "max_sensitivity_spread_db": 1.0, "max_complementary_spread_db": 1.0,
}
"""Normalization of each violation (the scales of
:meth:`design.analysis.verification.Verification.violation`)."""

PAYLOAD_STEP = 0.85
"""Each step of the cross payload goal's descent (:func:`_payload_descent`) seeks
r <= max(``soft_cross_payload_ratio``, PAYLOAD_STEP x the r it starts from). Measured from the
default design of fresh sampled arm 9090/3 (r_1 = 9.41; steps searched with the hard goals' full
slack): a step of 0.5 failed at once (2671 candidates, 41 s) where 0.85 went 9.41 -> 7.40 -> 5.87
-> 4.90 -> 4.14 (1915 candidates, 32 s) before its fifth step failed. With 0.85 and
:data:`PAYLOAD_SLACK_FRACTION` the descent reached the goal on 10 of 13 fresh cross-term arms
(docs/design.md, "Payload tracking goal")."""

PAYLOAD_SLACK = 0.05
"""Slack of the cross payload goal (:mod:`design.analysis.payload_tracking`): the search seeks
r_i <= ``soft_cross_payload_ratio`` - PAYLOAD_SLACK on its coarse band grid
(:data:`~design.analysis.payload_tracking.SEARCH_POINTS`); its violation is scaled by the bound."""


@dataclass(frozen=True)
class FeedbackShape:
    """Free parameters of one joint's structured H_fb.

    Attributes
    ----------
    crossover_hz : float
        Frequency where the nominal sampled loop has gain 1, Hz.
    integral_ratio, lead_zero_ratio, lead_pole_ratio, filter_ratio : float
        w_I, w_z, w_p, w_f divided by the crossover (rad/s over rad/s).
    filter_damping : float
        zeta_f of the roll-off.
    biquads : tuple of (float, float, float)
        (w_r / 2 pi in Hz, d_r,1, d_r,2) per biquad.
    """

    crossover_hz: float
    integral_ratio: float
    lead_zero_ratio: float
    lead_pole_ratio: float
    filter_ratio: float
    filter_damping: float
    biquads: tuple = ()

    def __post_init__(self):
        for name in ("crossover_hz", "integral_ratio", "lead_zero_ratio", "lead_pole_ratio", "filter_ratio",
                     "filter_damping"):
            positive_finite(f"FeedbackShape.{name}", getattr(self, name))
        for r, b in enumerate(self.biquads):
            if len(b) != 3:
                raise ValueError(f"FeedbackShape.biquads[{r}] must be (frequency_hz, d1, d2), got {b!r}")
            for k, v in enumerate(b):
                positive_finite(f"FeedbackShape.biquads[{r}][{k}]", v)
        flat = np.array(self._flat(), dtype=float)
        low = flat <= _floors(flat.size)
        if low.any():
            raise ValueError(f"FeedbackShape: every damping must exceed DAMPING_FLOOR = {DAMPING_FLOOR}, "
                             f"got {flat[low].tolist()}")

    def vector(self) -> np.ndarray:
        """The search variables: natural logarithms of every frequency and ratio, and of every
        damping minus :data:`DAMPING_FLOOR`."""
        v = np.array(self._flat(), dtype=float)
        return np.log(v - _floors(v.size))

    def _flat(self) -> list:
        head = [self.crossover_hz, self.integral_ratio, self.lead_zero_ratio, self.lead_pole_ratio,
                self.filter_ratio, self.filter_damping]
        return head + [v for b in self.biquads for v in b]

    @classmethod
    def from_vector(cls, x) -> FeedbackShape:
        """Inverse of :meth:`vector`."""
        x = np.asarray(x, dtype=float)
        v = np.exp(x) + _floors(x.size)
        if (v.size - _HEAD) % 3 or v.size < _HEAD:
            raise ValueError(f"FeedbackShape vector must have {_HEAD} + 3 r entries, got {v.size}")
        tail = v[_HEAD:].reshape(-1, 3)
        bq = tuple(tuple(float(u) for u in row) for row in tail)
        return cls(*(float(u) for u in v[:_HEAD]), biquads=bq)

    def to_dict(self) -> dict:
        """JSON-ready parameters."""
        return {"crossover_hz": self.crossover_hz, "integral_ratio": self.integral_ratio,
                "lead_zero_ratio": self.lead_zero_ratio, "lead_pole_ratio": self.lead_pole_ratio,
                "filter_ratio": self.filter_ratio, "filter_damping": self.filter_damping,
                "biquads": [list(b) for b in self.biquads]}


_HEAD = 6
"""Number of scalar parameters of :class:`FeedbackShape` before the biquads."""

DAMPING_FLOOR = 0.05
"""Lowest damping of the roll-off and of every biquad's zeros and poles. A lighter controller
resonance or notch makes a feature of L narrower than the search grid's spacing (measured: a
biquad pole pair at 1.6 Hz with damping ~0.006 gave |T_y| 5.8 dB that the 1000-point grid did
not see; with notch zeros allowed down to 0.005 damping, |T_y| 1.10 dB on a sampled arm whose
search grid showed <= 0.5 dB)."""


NYQUIST_BAND = 0.8
"""The search grid is dense (:data:`NYQUIST_POINTS` more points) from this fraction of the Nyquist
frequency up: lead and roll-off poles beyond the Nyquist frequency map next to z = -1 under
Tustin and make a resonance there narrower than the log grid (measured: disk margin 1.03 on the
log grid, 0.937 at 121 Hz on a dense one)."""

NYQUIST_POINTS = 400

SPREAD_GRID_LOW_HZ = 0.01
SPREAD_GRID_POINTS = 1000
"""The spread goals' grid: this many log-spaced points from SPREAD_GRID_LOW_HZ (Hz) to Nyquist."""


def _floors(size: int) -> np.ndarray:
    """Lower bound of each entry of the flat parameter list: 0, or the damping floor."""
    f = np.zeros(size)
    f[5] = DAMPING_FLOOR
    for r in range((size - _HEAD) // 3):
        f[_HEAD + 3 * r + 1: _HEAD + 3 * r + 3] = DAMPING_FLOOR
    return f


def positive_finite(name: str, value) -> float:
    """``value`` as a float, or ValueError naming ``name`` unless it is finite and > 0."""
    v = float(value)
    if not (np.isfinite(v) and v > 0):
        raise ValueError(f"{name} must be finite and > 0, got {value!r}")
    return v


def _quadratic_roots(pairs) -> list:
    """The roots of s^2 + 2 d w s + w^2 for each (w, d) of ``pairs``, as ``np.roots([1, 2 d w,
    w^2])`` finds them (the eigenvalues of its companion matrix), bit for bit: one LAPACK call for
    all of them."""
    coef = np.array([[1.0, 2.0 * d * w, w * w] for w, d in pairs])
    if not np.all(coef[:, 1:] > 0):  # np.roots strips zero coefficients (and rejects NaN)
        return [np.roots(c) for c in coef]
    companion = np.zeros((len(pairs), 2, 2))
    companion[:, 0] = -coef[:, 1:] / coef[:, :1]
    companion[:, 1, 0] = 1.0
    return list(np.linalg.eigvals(companion).astype(complex))


def _poly(roots: np.ndarray) -> np.ndarray:
    """The monic polynomial of ``roots`` (1-D complex) as ``scipy.signal``'s ``poly`` computes it
    (the same ``np.convolve`` of each factor [1, -r], real when the roots are conjugate pairs)."""
    if roots.shape[0] == 0:
        return np.asarray(1.0)
    one = np.ones_like(roots[0])
    a = np.ones((1,), dtype=roots.dtype)
    for r in roots:
        a = np.convolve(a, np.array([one, -r]), mode="full")
    if np.iscomplexobj(a) and np.all(np.sort(roots.imag) == np.sort(np.conj(roots).imag)):
        a = a.real.copy()
    return a


def _zpk2ss(z: np.ndarray, p: np.ndarray, k: float) -> tuple:
    """``scipy.signal.zpk2ss(z, p, k)`` (the controllable canonical form of ``tf2ss``) for a
    proper discrete controller with complex ``z``, ``p`` of conjugate pairs or real, computed by
    the same operations without scipy's array-API layers: bit for bit its matrices
    (tests/design/test_structured_feedback.py), 0.4 against 1.5 ms a call. Any other case
    (a leading numerator coefficient within 1e-14 of zero, complex coefficients, a constant
    denominator) goes to scipy."""
    b = np.multiply(np.asarray([k], dtype=float), _poly(z))
    a = np.atleast_1d(_poly(p))
    if (np.iscomplexobj(b) or np.iscomplexobj(a) or b.ndim != 1 or a.shape[0] < 2 or b.shape[0] > a.shape[0]
            or a[0] == 0 or not abs(b[0] / a[0]) > 1e-14):
        with warnings.catch_warnings():
            # scipy strips a leading numerator coefficient within 1e-14 of zero and warns that the
            # result "may be meaningless": here that is a candidate of the search, scored by its
            # loops like any other, and the kept design is verified on its own (the warning
            # reached users after "every target met" on 2 of 16 fresh sampled arms)
            warnings.simplefilter("ignore", sig.BadCoefficients)
            return sig.zpk2ss(z, p, k)
    num, den = b / a[0], a / a[0]
    K = den.shape[0]
    num = np.concatenate([np.zeros(K - num.shape[0]), num])
    A = np.zeros((K - 1, K - 1))
    A[0] = -den[1:]
    A[np.arange(1, K - 1), np.arange(K - 2)] = 1.0
    B = np.zeros((K - 1, 1))
    B[0, 0] = 1.0
    C = (num[1:] - num[0] * den[1:])[np.newaxis]
    return A, B, C, np.array([[num[0]]])


def continuous_zpk(shape: FeedbackShape) -> tuple[np.ndarray, np.ndarray]:
    """Zeros and poles (rad/s) of H_j(s) without its gain; the pole at 0 is the integrator."""
    wc = 2 * np.pi * shape.crossover_hz
    pairs = [(shape.filter_ratio * wc, shape.filter_damping)]
    for f, d1, d2 in shape.biquads:
        pairs += [(2 * np.pi * f, d1), (2 * np.pi * f, d2)]
    roots = _quadratic_roots(pairs)
    z = [-shape.integral_ratio * wc, -shape.lead_zero_ratio * wc, *np.concatenate(roots[1::2] or [[]])]
    p = [0.0, -shape.lead_pole_ratio * wc, *roots[0], *np.concatenate(roots[2::2] or [[]])]
    return np.array(z, dtype=complex), np.array(p, dtype=complex)


def _discrete_zpk(shape: FeedbackShape, ts: float):
    z, p = continuous_zpk(shape)
    zd, pd, kd = sig.bilinear_zpk(z, p, 1.0, 1.0 / ts)
    return np.asarray(zd), np.asarray(pd), float(np.real(kd))


def _zpk_response(zd, pd, kd, zgrid) -> np.ndarray:
    return kd * np.prod(zgrid[:, None] - zd[None], axis=1) / np.prod(zgrid[:, None] - pd[None], axis=1)


def _point_response(gd: control.StateSpace, i: int, j: int, z: complex) -> complex:
    A = np.asarray(gd.A)
    x = np.linalg.solve(z * np.eye(A.shape[0]) - A, np.asarray(gd.B)[:, j])
    return complex(np.asarray(gd.C)[i] @ x + np.asarray(gd.D)[i, j])


def isolated_controller(shape: FeedbackShape, gain: float, slow_pole: float = 0.0):
    """The continuous H_j(s) = gain R(s)/s as k_I/s + rest(s) (:class:`IsolatedController`), R(s)
    the zpk of :func:`continuous_zpk` without the integrator. ``slow_pole`` (rad/s, <= 0) is
    recorded only: the preview plant's H_fb replaces 1/s by 1/(s - slow_pole)."""
    from design.analysis.lti import balanced_ss, ss_from_zpk
    from design.control.reduction import IsolatedController

    z, p = continuous_zpk(shape)
    R = balanced_ss(ss_from_zpk(z, p[1:], gain))  # sections cascade: a companion form is ill-conditioned
    # R(s)/s = R(0)/s + (R(s) - R(0))/s, the second term realized as (A, A^-1 B, C, 0)
    a_inv_b = np.linalg.solve(R.A, R.B)
    r0 = float(np.real(np.asarray(R.D)[0, 0] - (np.asarray(R.C) @ a_inv_b)[0, 0]))
    return IsolatedController(r0, float(slow_pole), control.ss(R.A, a_inv_b, R.C, np.zeros((1, 1))))


def discrete_controller(shape: FeedbackShape, nominal_sampled: control.StateSpace, joint: int,
                        ts: float) -> control.StateSpace:
    """Tustin H_j(z) with its gain set so that |G_jj,d H_j| = 1 at the crossover target.

    The realization keeps the exact integrator as state 0 (pole exactly 1, decoupled), as the
    closed loops and the controller file expect: H = k_I/s + rest(s) before Tustin. Tustin maps
    H(s) onto H(z) response for response, so the continuous and discrete gains are equal.
    """
    from design.control.discretize import discretize_controller

    gain = _loop_gain(shape, nominal_sampled, joint, ts)
    return discretize_controller(isolated_controller(shape, gain).system(), ts)


def _loop_gain(shape: FeedbackShape, nominal_sampled, joint: int, ts: float, zpk=None) -> float:
    """1 / |G_jj,d H_j| at the crossover target with H_j's unit-gain Tustin zpk (``zpk`` if the
    caller has it already)."""
    zd, pd, kd = _discrete_zpk(shape, ts) if zpk is None else zpk
    z1 = np.exp(1j * 2 * np.pi * shape.crossover_hz * ts)
    h = _zpk_response(zd, pd, kd, np.array([z1]))[0]
    g = _point_response(nominal_sampled, joint, joint, z1)
    return 1.0 / abs(g * h)


def _controller_matrices(ctrls, cross=None) -> tuple:
    """(A, B, C, D) of diag(H_1, ..., H_n) from per-joint discrete (A, B, C, D), plus the discrete
    n x n ``cross`` feedback's (A, B, C, D) in parallel when given."""
    m, nin = sum(c[0].shape[0] for c in ctrls), len(ctrls)
    Ac, Bc, Cc, Dc = np.zeros((m, m)), np.zeros((m, nin)), np.zeros((nin, m)), np.zeros((nin, nin))
    o = 0
    for j, (a, b, c, d) in enumerate(ctrls):
        k = a.shape[0]
        Ac[o:o + k, o:o + k], Bc[o:o + k, j], Cc[j, o:o + k], Dc[j, j] = a, b[:, 0], c[0], d[0, 0]
        o += k
    if cross is not None:
        a, b, c, d = (np.asarray(v, dtype=float) for v in cross)
        Ac = np.block([[Ac, np.zeros((m, a.shape[0]))], [np.zeros((a.shape[0], m)), a]])
        Bc, Cc, Dc = np.vstack([Bc, b]), np.hstack([Cc, c]), Dc + d
    return Ac, Bc, Cc, Dc


def _blocks(a, b, c, d) -> np.ndarray:
    """``np.block([[a, b], [c, d]])`` for 2-D float blocks, without its checks (the search builds
    one closed loop per configuration and candidate)."""
    out = np.empty((a.shape[0] + c.shape[0], a.shape[1] + b.shape[1]))
    r, k = a.shape
    out[:r, :k], out[:r, k:], out[r:, :k], out[r:, k:] = a, b, c, d
    return out


def _closed_loop(gd: control.StateSpace, ctrls, ts: float, decay_above_hz: float, settle_steps: int,
                 band: float, responses: bool = False, cross=None):
    """Spectral radius, slowest decay above ``decay_above_hz`` (1/s) and, if ``settle_steps``,
    each joint's step-rejection settling time (s) of u = -(diag(H) + C_x) theta + d, ``cross``
    the discrete cross feedback C_x's (A, B, C, D) or None (with ``responses``, the responses
    y (settle_steps, joints) instead of the settling times)."""
    return step_response.run_one(_closed_loop_steps(gd, ctrls, ts, decay_above_hz, settle_steps, band,
                                                    responses, cross))


def _closed_loop_steps(gd: control.StateSpace, ctrls, ts: float, decay_above_hz: float, settle_steps: int,
                       band: float, responses: bool = False, cross=None):
    """:func:`_closed_loop` as a goal generator of :mod:`design.control.step_response` (it yields
    its step request, so that many candidates' responses can be simulated together)."""
    A, B, C = (np.asarray(m, dtype=float) for m in (gd.A, gd.B, gd.C))
    nin = len(ctrls)
    Ac, Bc, Cc, Dc = _controller_matrices(ctrls, cross)
    m = Ac.shape[0]
    Acl = _blocks(A - B @ Dc @ C, B @ Cc, -Bc @ C, Ac)
    ev = np.linalg.eigvals(Acl)
    s = np.log(ev.astype(complex)) / ts
    fast = np.abs(s) / (2 * np.pi) > decay_above_hz
    rho = float(np.abs(ev).max())
    decay = float((-s.real[fast]).min()) if fast.any() else np.inf
    if not settle_steps:
        return rho, decay, None
    Bcl = np.vstack([B, np.zeros((m, B.shape[1]))])
    Ccl = np.hstack([C, np.zeros((C.shape[0], m))])
    # the states sample by sample, the outputs in one product afterwards: bit for bit the
    # sample-by-sample einsum (checked on 300 random loops), 2.6x faster. A blocked recursion
    # (x_{s+i} = A^i x_s + S_i B) agreeing to 3e-15 was faster still but moved the built-in arm's
    # search path from 3977 candidates to 12028 (the path is rounding-sensitive, docs/design.md)
    states = yield step_response.StepRequest(Acl, Bcl[:, :nin], settle_steps)
    Y = np.einsum("ij,kji->ki", Ccl[:nin], states)
    if responses:
        return rho, decay, Y
    settle = []
    for j in range(nin):
        a = np.abs(Y[:, j])
        peak = a.max()
        if not np.isfinite(peak) or peak == 0:
            settle.append(np.inf)
            continue
        out = np.nonzero(a > band * peak)[0]
        k = int(out[-1]) + 1
        settle.append(np.inf if k >= settle_steps else k * ts)
    return rho, decay, settle


class _Problem:
    """Precomputed sampled-loop data of every configuration for the search."""

    def __init__(self, sampled_models, spec: DesignSpec, ts: float, n_freq: int, spread=(), payload=None):
        self.models = [control.ss(g) for g in sampled_models]
        self.spread = [control.ss(g) for g in spread]
        self.spec, self.ts = spec, ts
        # from 1e-4 Hz as loop_margins: the SISO loop with the other joint open has a |T_y| peak
        # near the slow rigid poles (~1e-3 Hz); refined at every lightly damped mode
        from design.analysis.verification import SETTLING_HORIZON_S, loop_grid

        w_nyq = np.pi / ts
        near_nyquist = np.linspace(NYQUIST_BAND * w_nyq, 0.9999 * w_nyq, NYQUIST_POINTS)
        self.w = np.unique(np.concatenate([loop_grid(self.models, ts, n_freq, f_min_hz=1e-4), near_nyquist]))
        self.zgrid = np.exp(1j * self.w * ts)
        from design.analysis.lti import freqresp
        self.g = [np.moveaxis(freqresp(g, self.w), 2, 0) for g in self.models]
        # the spread goals on a log grid of their own (no refinement): 0.04 dB below the dense
        # verification's peaks on the built-in arm's spread models, against 0.08 dB on the
        # search grid refined at their poles, at a third of the points
        f_lo, f_hi = np.log10(SPREAD_GRID_LOW_HZ), np.log10(0.4999 / ts)
        self.spread_w = 2 * np.pi * np.logspace(f_lo, f_hi, SPREAD_GRID_POINTS)
        self.spread_z = np.exp(1j * self.spread_w * ts)
        self.spread_g = np.array([np.moveaxis(freqresp(g, self.spread_w), 2, 0) for g in self.spread])
        self.n = self.models[0].ninputs
        # as long as the verification's test: a tail beyond a shorter horizon went unseen (a
        # design settled in the search's 2 s and at 2.34 s in the verification's 3 s)
        self.settle_steps = int(round(max(SETTLING_HORIZON_S, 4 * spec.settling_time_s) / ts))
        self.stage, self.progress = "joint 1", None
        self._evaluations = 0
        # the latest controllers and per-joint goals, by (shape, joint, ...): a finite-difference
        # Jacobian of the MIMO stage moves one joint's variables at a time, so the other joints'
        # values are those of the base point (computed again, they are the same bits)
        self._memo = _Memo(8 * self.n)
        # the cross payload goal: the sampled payload model and the nominal one on the band grid;
        # the goal counts for a candidate with cross terms when a payload model is given
        self._payload = None
        if payload is not None and spec.has_cross_payload_goal:
            from design.analysis.payload_tracking import SEARCH_POINTS, band_frequencies, relative_model_error

            wb = band_frequencies(SEARCH_POINTS)
            gp = np.moveaxis(freqresp(control.ss(payload), wb), 2, 0)
            g0 = np.moveaxis(freqresp(self.models[0], wb), 2, 0)
            self._payload = (np.exp(1j * wb * ts), gp, relative_model_error(gp, g0))
        g0 = self.models[0]  # the plant of each joint's SISO loop, the nominal sampled G_jj
        self._joint_plants = [control.ss(g0.A, g0.B[:, [j]], g0.C[[j], :], g0.D[[j]][:, [j]], g0.dt)
                              for j in range(self.n)]

    @property
    def evaluations(self) -> int:
        """Candidates evaluated so far; each count goes to :attr:`progress` (``progress(stage,
        evaluations)``, or None) with :attr:`stage`."""
        return self._evaluations

    @evaluations.setter
    def evaluations(self, value: int) -> None:
        self._evaluations = value
        if self.progress is not None:
            self.progress(self.stage, value)

    def __getstate__(self) -> dict:
        # a worker process gets the problem without this process's progress report
        return {**self.__dict__, "progress": None}

    def joint_plant(self, joint: int) -> control.StateSpace:
        """The nominal sampled G_jj, the plant of joint ``joint``'s SISO loop (built once)."""
        return self._joint_plants[joint]

    def controller(self, shape: FeedbackShape, joint: int):
        """Joint ``joint``'s discrete (zeros, poles, gain) of ``shape``, remembered for the few
        latest shapes: one candidate asks for it from every goal function (0.5 ms a call)."""
        return self._memo.get(("zpk", shape, joint), lambda: self._controller(shape, joint))

    def _controller(self, shape: FeedbackShape, joint: int):
        zd, pd, kd = _discrete_zpk(shape, self.ts)
        return zd, pd, kd * _loop_gain(shape, self.models[0], joint, self.ts, (zd, pd, kd))

    def controller_ss(self, shape: FeedbackShape, joint: int):
        """:meth:`controller` as ``scipy.signal.zpk2ss``'s (A, B, C, D), remembered likewise (1.4
        ms a call, most of it in ``zpk2tf``)."""
        return self._memo.get(("ss", shape, joint), lambda: _zpk2ss(*self.controller(shape, joint)))

    def joint_violations(self, shape: FeedbackShape, joint: int, with_poles: bool) -> tuple[list, dict]:
        """Joint ``joint``'s violations (:func:`_shortfall`) on every configuration's SISO loop and
        its report, remembered for the latest shapes (a copy is returned)."""
        v, report = self._memo.get(("violations", shape, joint, with_poles),
                                   lambda: self._joint_violations(shape, joint, with_poles))
        return list(v), dict(report)

    def _joint_violations(self, shape: FeedbackShape, joint: int, with_poles: bool) -> tuple[list, dict]:
        spec = self.spec
        zd, pd, kd = self.controller(shape, joint)
        h = _zpk_response(zd, pd, kd, self.zgrid)
        v, report = [], {}
        for i, g in enumerate(self.g):
            m = sampled_loop_margins(g[:, joint, joint] * h, self.w, self.ts)
            v.append(_shortfall("disk_margin", m["disk_margin"], spec))
            if i == 0:
                report.update(m)
                for name in ("phase_margin_deg", "crossover_hz", "gain_margin_db", "delay_margin_samples",
                             "max_sensitivity_db", "max_complementary_db"):
                    v.append(_shortfall(name, m[name], spec))
            else:
                report["disk_margin"] = min(report["disk_margin"], m["disk_margin"])
        if with_poles:
            gjj = self.joint_plant(joint)
            rho, decay, settle = _closed_loop(gjj, [self.controller_ss(shape, joint)], self.ts,
                                              spec.decay_above_hz, self.settle_steps, spec.settling_band)
            v += [_instability(rho), _shortfall("min_decay_rate", decay, spec),
                  _shortfall("settling_time_s", settle[0], spec)]
            report.update(min_decay_rate=decay, settling_time_s=settle[0])
        return v, report

    def cross_matrices(self, cross) -> tuple | None:
        """Discrete (A, B, C, D) of a :class:`~design.control.cross_feedback.CrossFeedback`, or None."""
        if cross is None:
            return None
        c = cross.discrete(self.ts)
        return tuple(np.asarray(getattr(c, k), dtype=float) for k in "ABCD")

    def loop_disk_margins(self, shapes, cross_matrices) -> np.ndarray:
        """(configurations, n) balanced disk margins of the loop broken at each plant input, the
        others closed, with K = diag(H_j) + the cross feedback (its discrete (A, B, C, D),
        :meth:`cross_matrices`), on the search grid."""
        from design.analysis.verification import loop_at_a_time_disk_margins

        k = self.feedback_response(shapes, cross_matrices)
        return np.array([loop_at_a_time_disk_margins(g, k) for g in self.g])

    def feedback_response(self, shapes, cross_matrices=None, zgrid=None) -> np.ndarray:
        """K(z) on ``zgrid`` (default the search grid's e^{j w Ts}), (n_freq, n, n): diag(H_j) plus
        the cross feedback (its discrete (A, B, C, D), :meth:`cross_matrices`) when given."""
        zgrid = self.zgrid if zgrid is None else zgrid
        n, nf = self.n, zgrid.size
        k = np.zeros((nf, n, n), dtype=complex)
        for j, s in enumerate(shapes):
            k[:, j, j] = _zpk_response(*self.controller(s, j), zgrid)
        if cross_matrices is not None:
            k += _cross_response(cross_matrices, zgrid)
        return k

    def spread_values(self, shapes, ctrls, cross_matrices) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per spread model (the spec's spread item, :mod:`design.analysis.spread`): the MIMO
        loop's spectral radius and the peaks (dB) of sigma_max(S) and sigma_max(T) on the spread
        goals' grid (:data:`SPREAD_GRID_POINTS`), for the per-joint discrete controllers ``ctrls``
        of ``shapes`` and the cross feedback's ``cross_matrices`` (or None)."""
        from design.analysis.spread import sensitivity_peaks

        k = self.feedback_response(shapes, cross_matrices, self.spread_z)
        s_db, t_db = sensitivity_peaks(self.spread_g, k)
        Ac, Bc, Cc, Dc = _controller_matrices(ctrls, cross_matrices)
        acl = [_blocks(g.A - g.B @ Dc @ g.C, g.B @ Cc, -Bc @ g.C, Ac) for g in self.spread]
        rho = np.abs(np.linalg.eigvals(np.array(acl))).max(axis=1)
        return rho, s_db, t_db

    def _spread_terms(self, values, signed: bool) -> list:
        """The spread item's goals from :meth:`spread_values` (``signed``: :func:`_signed`, else the
        violations of :func:`_shortfall`): stability, sigma_max(S) and sigma_max(T) on every spread
        model."""
        rho, s_db, t_db = values
        out = []
        for r, sv, tv in zip(rho, s_db, t_db, strict=True):
            if signed:
                out += [(r - 0.999) * 100.0, _signed("max_sensitivity_spread_db", sv, self.spec),
                        _signed("max_complementary_spread_db", tv, self.spec)]
            else:
                out += [_instability(r), _shortfall("max_sensitivity_spread_db", sv, self.spec),
                        _shortfall("max_complementary_spread_db", tv, self.spec)]
        return out

    def payload_ratio(self, shapes, cross_matrices) -> np.ndarray:
        """r_i per joint of :mod:`design.analysis.payload_tracking` on the search's band grid, for
        ``shapes`` with the cross feedback's ``cross_matrices`` (:meth:`cross_matrices`)."""
        from design.analysis.payload_tracking import cross_payload_ratio

        z, gp, delta = self._payload
        kdiag = self.feedback_response(shapes, None, z)
        return cross_payload_ratio(gp, delta, kdiag + _cross_response(cross_matrices, z), kdiag)

    def _payload_counts(self, cross_matrices) -> bool:
        """The cross payload goal counts for a candidate whose cross feedback has the discrete
        ``cross_matrices`` (None, a diagonal H_fb: it never counts)."""
        return self._payload is not None and cross_matrices is not None

    def _payload_goals(self, ratio: np.ndarray) -> np.ndarray:
        """The cross payload goal's signed values per joint from r_i (<= 0 when met with
        :data:`PAYLOAD_SLACK`)."""
        bound = float(self.spec.soft_cross_payload_ratio)
        return (ratio - bound + PAYLOAD_SLACK) / bound

    def mimo_violations(self, shapes, cross=None) -> tuple[list, dict]:
        spec = self.spec
        ctrls = [self.controller_ss(s, j) for j, s in enumerate(shapes)]
        cx = self.cross_matrices(cross)
        v, decays, settle = [], [], None
        if cross is not None:
            v += [_shortfall("disk_margin", d, spec) for d in self.loop_disk_margins(shapes, cx).ravel()]
        for i, gd in enumerate(self.models):
            rho, decay, st = _closed_loop(gd, ctrls, self.ts, spec.decay_above_hz,
                                          self.settle_steps if i == 0 else 0, spec.settling_band, cross=cx)
            v += [_instability(rho), _shortfall("min_decay_rate", decay, spec)]
            decays.append(decay)
            if i == 0:
                settle = st
                v += [_shortfall("settling_time_s", t, spec) for t in st]
        report = {"min_decay_rate": min(decays), "settling_time_s": settle}
        if self.spread:
            values = self.spread_values(shapes, ctrls, cx)
            v += self._spread_terms(values, False)
            report.update(spread_sensitivity_db=float(values[1].max()),
                          spread_complementary_db=float(values[2].max()))
        if self._payload_counts(cx):
            ratio = self.payload_ratio(shapes, cx)
            v += [float(max(0.0, x)) for x in self._payload_goals(ratio)]
            report["cross_payload_ratio"] = [float(r) for r in ratio]
        return v, report


    # ---- signed, continuous goal functions (<= 0 when met with slack) for SLSQP ----
    def joint_goals(self, shape: FeedbackShape, joint: int, with_poles: bool) -> np.ndarray:
        """Joint ``joint``'s signed goals (:func:`_signed`), remembered for the latest shapes (a
        copy is returned)."""
        def compute():
            return step_response.run_one(self._joint_goals(shape, joint, with_poles))

        return self._memo.get(("goals", shape, joint, with_poles), compute).copy()

    def joint_goals_many(self, shapes, joint: int, with_poles: bool) -> list:
        """:meth:`joint_goals` of every shape (a ValueError or LinAlgError in place of the goals it
        raised), the step responses of those not remembered simulated together
        (:func:`~design.control.step_response.run_many`): the same bits as one by one."""
        keys = [("goals", s, joint, with_poles) for s in shapes]
        values = {i: v for i, k in enumerate(keys) if (v := self._memo.lookup(k)) is not None}
        todo = [i for i in range(len(keys)) if i not in values]
        computed = step_response.run_many([self._joint_goals(shapes[i], joint, with_poles) for i in todo])
        for i, v in zip(todo, computed, strict=True):
            values[i] = v
            if not isinstance(v, Exception):
                self._memo.put(keys[i], v)
        return [v if isinstance(v, Exception) else v.copy() for _, v in sorted(values.items())]

    def _joint_goals(self, shape: FeedbackShape, joint: int, with_poles: bool):
        """:meth:`joint_goals` as a goal generator (:mod:`design.control.step_response`)."""
        spec, w, ts = self.spec, self.w, self.ts
        zd, pd, kd = self.controller(shape, joint)
        h = _zpk_response(zd, pd, kd, self.zgrid)
        g = []
        for i, gr in enumerate(self.g):
            L = gr[:, joint, joint] * h
            S = 1.0 / (1.0 + L)
            g.append(_signed("disk_margin", 1.0 / np.abs(S - 0.5).max(), spec))
            if i:
                continue
            db = 20 * np.log10(np.abs(L))
            near = (db / 0.75) ** 2
            phi = 180.0 - np.abs(np.degrees(np.angle(L)))
            ang = np.angle(L)
            lag = np.where(ang <= 0, ang, ang - 2 * np.pi)
            dm = (np.pi + lag) / (w * ts)
            above = w >= 2 * np.pi * (spec.crossover_hz + SLACK["crossover_hz"])
            # the margins of the crossings, where |L| = 1: the goal at every frequency, minus a
            # penalty that grows with the distance of |L| from 0 dB (continuous in the parameters)
            g += [
                np.max(_signed("phase_margin_deg", phi, spec) - near),
                np.max(_signed("delay_margin_samples", dm, spec) - near),
                -db[above].max() / 3.0,  # some |L| >= 1 at or above the crossover bound
                _signed("max_sensitivity_db", 20 * np.log10(np.abs(S).max()), spec),
                _signed("max_complementary_db", 20 * np.log10(np.abs(L * S).max()), spec),
            ]
        if with_poles:
            gjj = self.joint_plant(joint)
            g += yield from self._pole_goals_steps(gjj, [self.controller_ss(shape, joint)], True)
        return np.asarray(g, dtype=float)

    def _pole_goals_steps(self, gd, ctrls, settle: bool, cross=None):
        """The signed goals of the closed loop's poles and, if ``settle``, of its step responses, as a
        goal generator (:mod:`design.control.step_response`)."""
        spec = self.spec
        rho, decay, y = yield from _closed_loop_steps(gd, ctrls, self.ts, spec.decay_above_hz,
                                                      self.settle_steps if settle else 0, spec.settling_band,
                                                      responses=True, cross=cross)
        g = [(rho - 0.999) * 100.0, _signed("min_decay_rate", decay, spec)]
        if settle:
            # from sample 1 at least: a bound within the slack would give k <= 0, and a[k:] would
            # then be the response's tail, a goal met by any loop that settles at all
            k = max(1, int(round((spec.settling_time_s - SLACK["settling_time_s"]) / self.ts)))
            for j in range(y.shape[1]):
                a = np.abs(y[:, j])
                peak = a.max()
                g.append((a[k:].max() / peak - spec.settling_band) / spec.settling_band if peak > 0 else 1e3)
        return g

    def _mimo_goals(self, shapes, cross=None):
        """The MIMO loop's signed goals, as a goal generator (:mod:`design.control.step_response`):
        the loop-at-a-time disk margins with cross terms, the poles at every configuration, the
        nominal step responses, the spread item's goals."""
        ctrls = [self.controller_ss(s, j) for j, s in enumerate(shapes)]
        cx = self.cross_matrices(cross)
        g = []
        if cross is not None:  # the cross terms must not buy decay with the loop-at-a-time margins
            g += [_signed("disk_margin", d, self.spec) for d in self.loop_disk_margins(shapes, cx).ravel()]
        for i, gd in enumerate(self.models):
            g += yield from self._pole_goals_steps(gd, ctrls, i == 0, cx)
        if self.spread:
            g += self._spread_terms(self.spread_values(shapes, ctrls, cx), True)
        if self._payload_counts(cx):
            g += self._payload_goals(self.payload_ratio(shapes, cx)).tolist()
        return np.asarray(g, dtype=float)


def _cross_response(cross_matrices, zgrid: np.ndarray) -> np.ndarray:
    """The discrete cross feedback's (A, B, C, D) response on ``zgrid``, (n_freq, n, n)."""
    A, B, C, D = cross_matrices
    x = np.linalg.solve(zgrid[:, None, None] * np.eye(A.shape[0])[None] - A[None], B[None])
    return C[None] @ x + D[None]


class _Memo:
    """The values of the ``size`` latest keys asked for (least recently used dropped first)."""

    def __init__(self, size: int):
        self.size, self._values = int(size), OrderedDict()

    def get(self, key, compute):
        """The value of ``key``, ``compute()`` if it is not remembered."""
        value = self.lookup(key)
        if value is None:
            value = compute()
            self.put(key, value)
        return value

    def lookup(self, key):
        """The value of ``key``, or None if it is not remembered."""
        values = self._values
        if key not in values:
            return None
        values.move_to_end(key)
        return values[key]

    def put(self, key, value) -> None:
        """Remember ``value`` (not None) for ``key``."""
        values = self._values
        values[key] = value
        values.move_to_end(key)
        if len(values) > self.size:
            values.popitem(last=False)


def _signed(name: str, value, spec: DesignSpec):
    """(bound with slack - value) / scale for a lower bound, the opposite for an upper bound:
    <= 0 when the goal is met with :data:`SLACK`."""
    limit = float(getattr(spec, name))
    if DesignSpec.goal(name)[1] == ">=":
        return (limit + SLACK[name] - value) / SCALE[name]
    return (value - limit + SLACK[name]) / SCALE[name]


def _shortfall(name: str, value: float, spec: DesignSpec) -> float:
    limit = float(getattr(spec, name))
    if DesignSpec.goal(name)[1] == ">=":
        short = limit + SLACK[name] - value
    else:
        short = value - (limit - SLACK[name])
    if not np.isfinite(short):
        return 0.0 if short < 0 else 1e3
    return max(0.0, short / SCALE[name])


def _instability(rho: float) -> float:
    return 0.0 if rho < 1.0 else 10.0 + 100.0 * (rho - 1.0)




START_CROSSOVER_FACTORS = (0.8, 1.0, 1.3)
START_LEAD_ZERO_RATIOS = (0.1, 0.33)
START_LEAD_POLE_RATIOS = (3.0, 10.0)


def _best_start(goals, shape: FeedbackShape) -> np.ndarray:
    """The starting point of the least largest goal among ``shape`` with its crossover scaled by
    :data:`START_CROSSOVER_FACTORS` and its lead ratios from :data:`START_LEAD_ZERO_RATIOS` and
    :data:`START_LEAD_POLE_RATIOS` (12 evaluations): a second resonance at the crossover makes
    some of them nearly unstable."""
    best = (np.inf, shape.vector())
    for c in START_CROSSOVER_FACTORS:
        for rz in START_LEAD_ZERO_RATIOS:
            for rp in START_LEAD_POLE_RATIOS:
                x = replace(shape, crossover_hz=shape.crossover_hz * c, lead_zero_ratio=rz,
                            lead_pole_ratio=rp).vector()
                try:
                    v = float(np.max(goals(x)))
                except (ValueError, np.linalg.LinAlgError):
                    continue
                if np.isfinite(v) and v < best[0]:
                    best = (v, x)
    return best[1]


SLSQP_ITERATIONS = {"joint": 200, "mimo": 200, "soft": 80}
"""Iteration budget of each SLSQP run of the joint and the MIMO stage (each iteration costs one
finite-difference Jacobian: 13 evaluations per joint, 25 for two joints together), and of the
soft decay stage: where it met its goal it took 503-1266 candidates, about 20-50 iterations
(`reproduce`'s model, the Drake linearizations, sampled arms 2016/5 and 2016/7); with the MIMO
stage's 200 a stage that misses runs up to ~5000 candidates for nothing (docs/design.md, "Soft
decay goal")."""


def initial_shape(model, resonance_ranges, spec: DesignSpec,
                  spread_zero_hz: float | None = None) -> FeedbackShape:
    """The search's starting point from the identified model and the spec only (module docstring).

    ``model`` is the joint's :class:`~design.control.siso_model.SisoModel`; ``resonance_ranges`` the
    (modes, 2) ranges in Hz over the configurations; ``spread_zero_hz`` (Hz), when given, adds a
    neutral biquad there (:func:`spread_zero_hz`).
    """
    zeros = np.asarray(model.zeros, dtype=complex)
    light = zeros[(np.abs(zeros.imag) > 0) & (-zeros.real < 0.5 * np.abs(zeros))]
    rr = np.asarray(resonance_ranges, dtype=float)
    f_anti = float(np.abs(light).min() / (2 * np.pi)) if light.size else float(0.8 * rr[0, 0])
    biquads = [(f_anti, 0.5, 0.5)]
    biquads += [(float(np.sqrt(lo * hi)), 0.5, 0.5) for lo, hi in rr[1:]]
    if spread_zero_hz is not None:
        biquads.append((float(spread_zero_hz), 0.5, 0.5))
    return FeedbackShape(crossover_hz=1.1 * spec.crossover_hz, integral_ratio=0.1, lead_zero_ratio=0.33,
                         lead_pole_ratio=3.0, filter_ratio=5.0, filter_damping=0.7, biquads=tuple(biquads))


SPREAD_ZERO_BAND_HZ = (0.5, 15.0)
"""Band searched for the spread models' link-mode antiresonance, Hz."""


def spread_zero_hz(spread_models, joint: int) -> float | None:
    """Where the spread item's biquad of ``joint`` starts: the geometric mean of the lowest and
    the highest link-mode antiresonance of G_jj over the continuous ``spread_models`` (the
    lowest-frequency complex zero of each in :data:`SPREAD_ZERO_BAND_HZ`, Hz); None without
    spread models.

    With a heavy payload the antiresonance falls well below the nominal one (2.4-4.7 Hz over the
    built-in arm's corners against 5.7 Hz), where the nominal biquads leave the loop gain low and
    sigma_max(S) peaks; a biquad of its own lets the search raise it there (docs/design.md)."""
    zs = []
    for g in spread_models:
        g = control.ss(g)
        gjj = control.ss(g.A, g.B[:, [joint]], g.C[[joint], :], g.D[[joint]][:, [joint]])
        z = np.asarray(control.zeros(gjj), dtype=complex)
        f = np.abs(z) / (2 * np.pi)
        pick = z[(f > SPREAD_ZERO_BAND_HZ[0]) & (f < SPREAD_ZERO_BAND_HZ[1]) & (z.imag > 0)]
        if pick.size:
            zs.append(float(np.abs(pick).min() / (2 * np.pi)))
    return float(np.sqrt(min(zs) * max(zs))) if zs else None


@dataclass(frozen=True)
class StructuredTuning:
    """Result of :func:`tune_structured`: the shapes, the discrete controllers, the score left
    (0 when every goal is met with :data:`SLACK` on the search grid), the evaluations, the
    cross feedback (:class:`~design.control.cross_feedback.CrossFeedback`, None for a diagonal
    H_fb) and the decay bound (1/s) the kept search ran with (the spec's ``soft_decay_rate`` or
    ``min_decay_rate``; None from the hard-only search of :func:`_tune_at`). ``payload_bound`` is
    the bound on r_i (:mod:`design.analysis.payload_tracking`) the cross terms were last tuned to
    by the descent of the spec's cross payload goal (:func:`_payload_descent`), the goal's own
    ``soft_cross_payload_ratio`` when it was reached; None when no step of it was kept."""

    shapes: tuple
    controllers: tuple
    score: float
    evaluations: int
    report: dict
    cross: object = None
    decay_bound: float | None = None
    payload_bound: float | None = None

    @property
    def payload_goal(self) -> bool:
        """The cross terms were tuned with the cross payload goal (:attr:`payload_bound`)."""
        return self.payload_bound is not None

    def to_dict(self) -> dict:
        out = {"shapes": [s.to_dict() for s in self.shapes], "score": self.score,
               "evaluations": self.evaluations}
        if "engine" in self.report:  # the minimax engine's account (design.control.structured.tune)
            out.update({k: self.report[k] for k in ("engine", "worst_goal", "active_goals", "stages")})
        if self.decay_bound is not None:
            out["decay_bound_per_s"] = self.decay_bound
        if self.cross is not None:
            out["cross_feedback"] = self.cross.to_dict()
            out["cross_payload_goal"] = self.payload_goal
            if self.payload_goal:
                out["cross_payload_bound"] = self.payload_bound
        return out


def _tune_joint(prob: _Problem, j: int, start: FeedbackShape, evaluations: int, restarts: int) -> np.ndarray:
    """The joint stage of :func:`tune_structured` for joint ``j``:
    :func:`~design.control.minimax.search` from the best of the variants of ``start``
    (:func:`_best_start`) on joint j's goals alone, its nominal SISO loop's poles and step
    response standing in for the MIMO ones. Returns the search vector."""

    def joint_cost(xv):
        prob.evaluations += 1
        try:
            return minimax.score(prob.joint_violations(FeedbackShape.from_vector(xv), j, True)[0])
        except (ValueError, np.linalg.LinAlgError):
            return 1e3

    def count():
        prob.evaluations += 1

    # each Jacobian's points evaluated together, here (their step responses in one simulation)
    goals = minimax.PrefetchedGoals(partial(_joint_goal_values, prob, j), _joint_goal_chunk, (prob, j), None,
                                    count, chunks=1)
    x = _best_start(goals, start)
    return minimax.search(goals, joint_cost, x, evaluations, restarts, SLSQP_ITERATIONS["joint"])


def _joint_goal_values(prob: _Problem, j: int, xv) -> np.ndarray:
    """Joint ``j``'s signed goals (with its SISO loop's poles and step response) at the vector ``xv``."""
    return prob.joint_goals(FeedbackShape.from_vector(xv), j, True)


def _joint_goal_chunk(task) -> list:
    """:func:`_joint_goal_values` at every vector of ``task`` = ((problem, joint), vectors), a
    ValueError or LinAlgError in place of the value it raised, the step responses simulated
    together (:meth:`_Problem.joint_goals_many`), for :class:`~design.control.minimax.PrefetchedGoals`."""
    (prob, j), xs = task
    shapes = []
    for x in xs:
        try:
            shapes.append(FeedbackShape.from_vector(x))
        except ValueError as e:
            shapes.append(e)
    with np.errstate(over="ignore", invalid="ignore"):
        values = iter(prob.joint_goals_many([s for s in shapes if not isinstance(s, Exception)], j, True))
    return [s if isinstance(s, Exception) else next(values) for s in shapes]


def _joint_search(task) -> tuple[np.ndarray, int]:
    """:func:`_tune_joint` of ``task`` = (problem, joint, start, evaluations, restarts). Returns
    the search vector and the candidates it evaluated. Module-level, so that a parallel map can
    send it to a worker process."""
    prob, j, start, evaluations, restarts = task
    before = prob.evaluations
    prob.stage = f"joint {j + 1}"
    x = _tune_joint(prob, j, start, evaluations, restarts)
    return x, prob.evaluations - before


def _joint_stage(prob: _Problem, joint_models, resonance_ranges, evaluations: int, restarts: int,
                 parallel_map=None, spread=()) -> list:
    """The joint stage of :func:`tune_structured`: :func:`_tune_joint` of every joint from its
    :func:`initial_shape` (with the spread item's biquad at :func:`spread_zero_hz` of the
    continuous ``spread`` models, when given), through ``parallel_map`` (default: one after the
    other, here); the searches are independent. Returns the search vectors; ``prob.evaluations`` counts every
    joint's candidates, and the stage is ``"MIMO"`` afterwards."""
    # every task holds ``prob``: a worker gets a copy. A map that runs one task here while the
    # others are being sent changes only the counter and the stage (values of fixed attributes,
    # which a worker's search and count do not depend on)
    tasks = [(prob, j, initial_shape(m, resonance_ranges, prob.spec, spread_zero_hz(spread, j)),
              evaluations, restarts)
             for j, m in enumerate(joint_models)]
    start = prob.evaluations
    done = mapper(parallel_map)(_joint_search, tasks)
    prob.stage = "MIMO"
    prob.evaluations = start + sum(count for _, count in done)
    return [x for x, _ in done]


def _tune_mimo(prob: _Problem, joint_vectors, evaluations: int, cross=None,
               restarts: int = 1, iterations: int = SLSQP_ITERATIONS["mimo"],
               parallel_map=None) -> tuple[list, object, float]:
    """The MIMO stage of :func:`tune_structured`: :func:`~design.control.minimax.search` (one
    restart) on every joint's goals and the MIMO goals together, from the joint stage's vectors
    ``joint_vectors`` and, when ``cross`` (a :class:`~design.control.cross_feedback.CrossFeedback`)
    is given, with its gains as further variables. Returns the shapes, the cross feedback (or None)
    and the largest goal left (0 when every goal is met with :data:`SLACK`). With a
    ``parallel_map``, the evaluations of each SLSQP Jacobian run through it
    (:class:`~design.control.minimax.PrefetchedGoals`), the result and the count unchanged."""
    cuts = tuple(int(c) for c in np.cumsum([0] + [len(x) for x in joint_vectors]))

    def full_cost(xall):
        prob.evaluations += 1
        try:
            sh, cx = _split_mimo(prob.n, cuts, cross, xall)
            v = []
            for j, s in enumerate(sh):
                v += prob.joint_violations(s, j, False)[0]
            v += prob.mimo_violations(sh, cx)[0]
            return minimax.score(v)
        except (ValueError, np.linalg.LinAlgError):
            return 1e3

    def count():
        prob.evaluations += 1

    def all_goals(xv):
        count()
        return _mimo_goal_values(prob, cuts, cross, xv)

    # each Jacobian's points evaluated ahead, in chunks on the workers of ``parallel_map`` or here
    # in one, each chunk's step responses in one simulation
    goals = minimax.PrefetchedGoals(partial(_mimo_goal_values, prob, cuts, cross), _mimo_goal_chunk,
                                    (prob, cuts, cross), parallel_map, count,
                                    chunks=1 if parallel_map is None else minimax.JACOBIAN_CHUNKS)
    x0 = np.concatenate(list(joint_vectors) + ([] if cross is None else [cross.vector()]))
    xall = minimax.search(goals, full_cost, x0, evaluations, restarts, iterations)
    score = max(0.0, float(np.max(all_goals(xall))))
    shapes, cx = _split_mimo(prob.n, cuts, cross, xall)
    return shapes, cx, score


def _split_mimo(n: int, cuts, cross, xall) -> tuple[list, object]:
    """The n joints' shapes and the cross feedback (or None) of the MIMO stage's vector."""
    shapes = [FeedbackShape.from_vector(xall[cuts[j]:cuts[j + 1]]) for j in range(n)]
    return shapes, (None if cross is None else cross.with_vector(xall[cuts[-1]:]))


def _mimo_goal_values(prob: _Problem, cuts, cross, xall) -> np.ndarray:
    """Every joint's signed goals and the MIMO goals at the MIMO stage's vector ``xall``."""
    return step_response.run_one(_mimo_goal_steps(prob, cuts, cross, xall))


def _mimo_goal_steps(prob: _Problem, cuts, cross, xall):
    """:func:`_mimo_goal_values` as a goal generator (:mod:`design.control.step_response`)."""
    shapes, cx = _split_mimo(prob.n, cuts, cross, xall)
    per_joint = [prob.joint_goals(s, j, False) for j, s in enumerate(shapes)]
    mimo = yield from prob._mimo_goals(shapes, cx)
    return np.concatenate(per_joint + [mimo])


def _mimo_goal_chunk(task) -> list:
    """:func:`_mimo_goal_values` at every vector of ``task`` = ((problem, cuts, cross), vectors), a
    ValueError or LinAlgError in place of the value it raised, the step responses simulated
    together, for :class:`~design.control.minimax.PrefetchedGoals` (module-level: it may run in a
    worker)."""
    (prob, cuts, cross), xs = task
    with np.errstate(over="ignore", invalid="ignore"):
        return step_response.run_many([_mimo_goal_steps(prob, cuts, cross, x) for x in xs])


def _verification(tuning: StructuredTuning, models, spec: DesignSpec, ts: float, spread=(), payload=None):
    """The dense verification (:func:`_verify`) of ``tuning``'s H_fb, its cross terms included."""
    cross = None if tuning.cross is None else tuning.cross.discrete(ts)
    return _verify(list(tuning.controllers), models, spec, spread, cross, payload)


def _verified_diagonal(shapes, sampled, models, spec: DesignSpec, ts: float, spread=()) -> bool:
    """The diagonal H_fb of ``shapes`` meets ``spec`` in the dense verification (:func:`_verify`; a
    search score above 0 is measured with :data:`SLACK` on the coarser grid)."""
    return _verify([discrete_controller(s, sampled[0], j, ts) for j, s in enumerate(shapes)], models, spec,
                   spread).met


def _verify(controllers, models, spec: DesignSpec, spread, cross=None, payload=None):
    """:func:`design.analysis.verification.verify_feedback` of the discrete ``controllers`` (and
    the discrete ``cross`` feedback, if any) on the continuous ``models``, ``spread`` models and
    ``payload`` model (or None)."""
    from design.analysis.verification import verify_feedback

    spread = [control.ss(g) for g in spread]
    return verify_feedback(controllers, models, spec, cross=cross, spread=spread or None, payload=payload)



def _cross_start(prob: _Problem, models, joint_vectors):
    """The cross feedback's start: every pair at zero gain, w_0 the nominal link-mode zero, g_i
    joint i's |H_i| there after the joint stage."""
    from design.control.cross_feedback import CrossFeedback, link_mode_frequency_hz

    f0 = link_mode_frequency_hz(models[0])
    z1 = np.array([np.exp(1j * 2 * np.pi * f0 * prob.ts)])
    scales = [abs(_zpk_response(*prob.controller(FeedbackShape.from_vector(x), j), z1)[0])
              for j, x in enumerate(joint_vectors)]
    return CrossFeedback.zero(prob.n, f0, scales)


def tune_structured(models, joint_models, resonance_ranges, spec: DesignSpec | None = None,
                    ts: float = paper.SAMPLE_TIME, *, n_freq: int = 1000, joint_evaluations: int = 1500,
                    mimo_evaluations: int = 2000, restarts: int = 1,
                    cross_feedback: bool = False, spread=(), payload=None, parallel_map=None,
                    progress=None) -> StructuredTuning:
    """Tune every joint's :class:`FeedbackShape` against ``spec`` (module docstring).

    A design whose search ends above 0 and that the dense verification finds to miss a target (its
    loops stable) goes through one more MIMO stage, the polish (:func:`_refine` against
    :func:`relaxed_spec`): the
    goals the verification found met keep :data:`POLISH_SLACK_FRACTION` of their slack, the
    missed ones all of it; the polished design replaces it when its search meets every goal and
    the verification confirms the hard spec. With the spec's soft decay goal (``soft_decay_rate``
    above ``min_decay_rate``), a design that meets every hard goal in the dense verification goes
    through one more MIMO stage with the poles' decay bound raised to ``soft_decay_rate``
    (:func:`_refine`); the refined design replaces it when that stage meets every goal at the
    raised bound. The hard search and its result are those of the spec without the soft goal.
    The result's ``decay_bound`` says which bound the kept design was tuned to; the evaluations
    count every stage.

    Parameters
    ----------
    models : sequence of control.StateSpace
        Continuous n x n G_i(s) per identified configuration (u in rad/s^2 to theta in rad), the
        nominal first.
    joint_models : sequence of SisoModel
        G~_0j per joint (starting points).
    resonance_ranges : array_like, shape (modes, 2)
        Resonance ranges over the configurations, Hz.
    spec : DesignSpec, optional
    ts : float
        Sample time, s.
    n_freq : int
        Search grid (log-spaced from 0.01 Hz to Nyquist).
    joint_evaluations, mimo_evaluations, restarts : int
        Budgets: per joint and restart, and for the joint MIMO stage.
    cross_feedback : bool
        When the diagonal H_fb misses a goal after the MIMO stage (and the dense verification of
        :func:`design.analysis.verification.verify_feedback` confirms a miss), run that stage
        again from the joint stage's shapes with the link-mode cross terms of
        :mod:`design.control.cross_feedback` as further variables (a coupled H_fb), and keep it
        if its largest goal is smaller. The
        cross terms are a last resort: they couple the joints' disturbance responses below the
        link mode, which the spec does not see (docs/design.md, 'Link-mode cross feedback').
        False keeps H_fb diagonal (the paper's structure).
    spread : sequence of control.StateSpace
        Continuous n x n models of the spec's spread item at the nominal configuration
        (:mod:`design.analysis.spread`; :func:`diagrams.design_inputs.spread_models` builds them):
        their stability and sigma_max(S), sigma_max(T) bounds join the MIMO goals, and each joint
        gets one more biquad, starting neutral at :func:`spread_zero_hz`. Empty: no spread goals.
    payload : control.StateSpace, optional
        Continuous n x n model of the spec's cross payload goal
        (:func:`diagrams.design_inputs.tracking_payload_model`). With it (and the goal on in
        ``spec``), a coupled design that meets the hard spec goes through the goal's descent
        (:func:`_payload_descent`) before the soft decay stage, which then keeps the bound the
        descent reached (its result is kept only if that bound still holds). The hard search is
        the same with or without it, so the goal never costs a hard target. None: the goal is off.
    parallel_map : callable, optional
        ``parallel_map(fn, items) -> [fn(item) for item in items]``, in item order, possibly in
        worker processes (``fn`` and the items pickle): the joint stage's searches, one per joint,
        and the evaluations of each Jacobian of the MIMO stages are independent and go through it.
        Default: one after the other, here. The result is the same either way.
    progress : callable, optional
        ``progress(stage, evaluations)``, called in this process at every candidate evaluated here
        with the count so far and the stage (``"joint 1"``, ..., ``"MIMO"``; a joint searched in a
        worker is counted when it returns). It changes no result.
    """
    spec = DesignSpec() if spec is None else spec
    hard = replace(spec, soft_decay_rate=spec.min_decay_rate)  # the soft goal off
    payload = payload if spec.has_cross_payload_goal else None
    tuning = _tune_at(models, joint_models, resonance_ranges, hard, ts=ts, n_freq=n_freq,
                      joint_evaluations=joint_evaluations, mimo_evaluations=mimo_evaluations,
                      restarts=restarts, cross_feedback=cross_feedback, spread=spread,
                      parallel_map=parallel_map, progress=progress)
    tuning = replace(tuning, decay_bound=hard.min_decay_rate)
    # a search score of 0 is every goal met with the slack; above 0 the dense verification decides
    if tuning.score > 0.0:
        check = _verification(tuning, models, hard, ts, spread)
        if not check.met:
            relaxed = relaxed_spec(hard, check.misses)
            if relaxed == hard:  # an unstable loop: no slack to trade
                return tuning
            polished, evaluated, _ = _refine(tuning, models, relaxed, hard, "polish", ts, n_freq,
                                          mimo_evaluations, spread, progress, parallel_map)
            if polished is None:
                return replace(tuning, evaluations=evaluated)
            tuning = polished
    if payload is not None and tuning.cross is not None:
        tuning = _payload_descent(tuning, models, hard, ts, n_freq, mimo_evaluations, spread, progress,
                                  parallel_map, payload)
    if not spec.has_soft_decay:
        return tuning
    soft = replace(hard, min_decay_rate=spec.soft_decay_rate)
    refined, evaluated, _ = _refine(tuning, models, soft, soft, "soft decay goal", ts, n_freq,
                                    mimo_evaluations, spread, progress, parallel_map, payload)
    return replace(tuning, evaluations=evaluated) if refined is None else refined


PAYLOAD_SLACK_FRACTION = 0.0
"""The fraction of :data:`SLACK` the hard goals keep in each step of the cross payload goal's
descent (:func:`relaxed_spec`; every step starts from a design the dense verification passed, and
its result is verified again). Measured on fresh sampled arm 31337/6, whose default design passed
the verification with a search score of 0.179: its first step (r_1 8.06 -> 6.85) failed with
0.25 (2686 candidates; 3822 with 200 SLSQP iterations instead of 80), and with 0 the descent
reached r = 1.47 / 1.01 in 6 steps (4200 candidates, 66 s)."""


def _payload_descent(tuning: StructuredTuning, models, spec: DesignSpec, ts: float, n_freq: int,
                     evaluations: int, spread, progress, parallel_map, payload) -> StructuredTuning:
    """The cross payload goal, sought from a coupled design ``tuning`` that meets the hard
    ``spec``: steps of :func:`_refine` (stage ``"cross payload goal"``), each seeking
    r_i <= max(goal, :data:`PAYLOAD_STEP` x the worst r_i of the dense verification) with every
    hard goal kept (searched with :data:`PAYLOAD_SLACK_FRACTION` of its slack; accepted on the hard
    spec), until the goal's ``soft_cross_payload_ratio`` is reached or a step fails. Returns the
    last design kept (``tuning`` itself, with the evaluations counted, when the first step fails
    or the dense verification finds a miss); its ``payload_bound`` is the bound of its step, or
    the goal's once the verification finds the goal met.

    Every step starts from a design the dense verification passed, so the goal never costs a
    hard target, and a step that fails costs its stage's budget only (not a search from the joint
    stage)."""
    check = _verification(tuning, models, spec, ts, spread, payload)
    if not check.met or not check.cross_payload_ratio:
        return tuning
    goal, ratio = float(spec.soft_cross_payload_ratio), max(check.cross_payload_ratio)
    evaluated = tuning.evaluations
    while ratio > goal:
        bound = max(goal, PAYLOAD_STEP * ratio)
        accept = replace(spec, soft_cross_payload_ratio=bound)
        search = relaxed_spec(accept, (), PAYLOAD_SLACK_FRACTION)
        step, evaluated, check = _refine(replace(tuning, evaluations=evaluated, payload_bound=bound),
                                         models, search, accept, "cross payload goal", ts, n_freq,
                                         evaluations, spread, progress, parallel_map, payload)
        if step is None:
            break
        tuning, ratio = step, max(check.cross_payload_ratio)
        if ratio <= goal:  # the soft decay stage keeps the goal itself
            tuning = replace(tuning, payload_bound=goal)
    return replace(tuning, evaluations=evaluated)


POLISH_SLACK_FRACTION = 0.25
"""The polish stage's slack of every goal the dense verification found met, as a fraction of its
:data:`SLACK` (the missed goals keep theirs). Measured on the one near miss of the sampled arms
9090/0-7 (docs/design.md, "Polish stage"): from its search's end, single-threaded BLAS, the
polish met every goal with 0, 0.1, 0.2 and 0.25 (405-778 candidates) and stopped short with 0.5
(SLSQP converged at a score above 0 after 1982)."""


def relaxed_spec(spec: DesignSpec, misses, fraction: float = POLISH_SLACK_FRACTION) -> DesignSpec:
    """``spec`` with every bound that none of ``misses`` (the dense verification's
    :class:`~design.analysis.verification.Miss` list) names moved toward its goal's met side by
    ``1 - fraction`` of its :data:`SLACK`: searched against, its goals keep that fraction of their
    slack (:data:`POLISH_SLACK_FRACTION` for the polish, :data:`PAYLOAD_SLACK_FRACTION` for the
    cross payload goal's descent), the missed ones all of theirs. A loop-at-a-time disk margin miss
    names ``disk_margin``'s bound; an instability keeps every bound."""
    missed = {"disk_margin" if m.name == "loop_disk_margin" else m.name for m in misses}
    if "stability" in missed:
        return spec
    moved = {}
    for name, slack in SLACK.items():
        if name in missed:
            continue
        shift = (1.0 - fraction) * slack
        moved[name] = getattr(spec, name) + (-shift if DesignSpec.goal(name)[1] == ">=" else shift)
    relaxed = replace(spec, **moved)
    # the decay goal's soft bound follows its hard one (the soft goal stays off)
    return replace(relaxed, soft_decay_rate=min(relaxed.min_decay_rate, spec.soft_decay_rate))


def _refine(tuning: StructuredTuning, models, search: DesignSpec, accept: DesignSpec, stage: str, ts: float,
            n_freq: int, evaluations: int, spread, progress,
            parallel_map=None, payload=None) -> tuple[StructuredTuning | None, int, object]:
    """One more MIMO stage of :func:`tune_structured` (SLSQP, no Nelder-Mead restart) against the
    spec ``search``, from the design ``tuning``, its cross terms (if any) kept as variables.
    Returns the refined design if its search met every goal and the dense verification confirms
    it against ``accept``, else None; the candidates evaluated by both stages; and that
    verification (:class:`~design.analysis.verification.Verification`; None when the search
    missed).

    Two stages use it:

    - the soft decay goal (``search`` = ``accept``: the spec with the decay bound raised to its
      soft goal), from a design that met the hard goals. Measured (docs/design.md, "Soft decay
      goal"): from the hard design, this stage reached 2.5 1/s on `reproduce`'s identified model
      in 664 candidates (3.8 s) where a whole search with the bound 2.5 from the joint stage took
      4337; on sampled arms 2016/5 and 2016/7 such a whole search missed after 25000-28000
      candidates (about 240 s);
    - the polish (``search`` = :func:`relaxed_spec` of the hard spec, ``accept`` the hard spec),
      from a design the dense verification found to miss: the goals it found met give up three
      quarters of their slack to the missed ones (docs/design.md, "Polish stage").

    - the steps of the cross payload goal's descent (:func:`_payload_descent`).

    A design tuned with the cross payload goal (``tuning.payload_goal``) keeps its bound
    (``tuning.payload_bound`` replaces the specs' ``soft_cross_payload_ratio``): the stage
    searches with it, on the continuous ``payload`` model, and its result is kept only if the
    verification finds it met as well."""
    from design.control.discretize import zoh

    sampled = [zoh(control.ss(g), ts) for g in models]
    spread = [control.ss(g) for g in spread]
    keep_payload = tuning.payload_goal and payload is not None
    if keep_payload:
        search = replace(search, soft_cross_payload_ratio=tuning.payload_bound)
        accept = replace(accept, soft_cross_payload_ratio=tuning.payload_bound)
    prob = _Problem(sampled, search, ts, n_freq, [zoh(g, ts) for g in spread],
                    zoh(control.ss(payload), ts) if keep_payload else None)
    prob.stage = stage
    if progress is not None:
        prob.progress = lambda stage, k: progress(stage, tuning.evaluations + k)
    vectors = [s.vector() for s in tuning.shapes]
    shapes, cross, score = _tune_mimo(prob, vectors, evaluations, cross=tuning.cross, restarts=0,
                                      iterations=SLSQP_ITERATIONS["soft"], parallel_map=parallel_map)
    evaluated = tuning.evaluations + prob.evaluations
    controllers = tuple(discrete_controller(s, sampled[0], j, ts) for j, s in enumerate(shapes))
    refined = StructuredTuning(
        shapes=tuple(shapes), controllers=controllers, score=float(score), evaluations=evaluated,
        report={"joints": [prob.joint_violations(s, j, False)[1] for j, s in enumerate(shapes)],
                "mimo": prob.mimo_violations(shapes, cross)[1]},
        cross=cross, decay_bound=accept.min_decay_rate,
        payload_bound=tuning.payload_bound if keep_payload else None)
    if score > 0.0:
        return None, evaluated, None
    check = _verification(refined, models, accept, ts, spread, payload if keep_payload else None)
    if not check.met or (keep_payload and not check.payload_goal_met(accept)):
        return None, evaluated, check
    return refined, evaluated, check


def _tune_at(models, joint_models, resonance_ranges, spec: DesignSpec, *, ts: float, n_freq: int,
             joint_evaluations: int, mimo_evaluations: int, restarts: int, cross_feedback: bool,
             spread, parallel_map, progress) -> StructuredTuning:
    """:func:`tune_structured` against ``spec``'s hard goals alone (its soft decay goal ignored)."""
    from design.control.discretize import zoh

    sampled = [zoh(control.ss(g), ts) for g in models]
    spread = [control.ss(g) for g in spread]
    prob = _Problem(sampled, spec, ts, n_freq, [zoh(g, ts) for g in spread])
    n = prob.n
    if len(joint_models) != n:
        raise ValueError(f"tune_structured: {len(joint_models)} joint models for a {n}-joint plant")
    prob.progress = progress
    shapes = _joint_stage(prob, joint_models, resonance_ranges, joint_evaluations, restarts, parallel_map,
                          spread)
    # with the cross terms to fall back on, the diagonal stage gets SLSQP only, no Nelder-Mead
    # restart (on sampled arm 2016/0 the diagonal stage with its restart took 75 s and missed)
    final, cross, score = _tune_mimo(prob, shapes, mimo_evaluations, restarts=0 if cross_feedback else 1,
                                     parallel_map=parallel_map)
    if cross_feedback and score > 0.0 and not _verified_diagonal(final, sampled, models, spec, ts, spread):
        # the decentralized H_fb misses the spec: the link-mode cross terms, from the joint stage
        coupled = _tune_mimo(prob, shapes, mimo_evaluations, _cross_start(prob, models, shapes),
                             parallel_map=parallel_map)
        if coupled[2] < score:
            final, cross, score = coupled
    report = {"joints": [prob.joint_violations(s, j, False)[1] for j, s in enumerate(final)],
              "mimo": prob.mimo_violations(final, cross)[1]}
    controllers = tuple(discrete_controller(s, sampled[0], j, ts) for j, s in enumerate(final))
    return StructuredTuning(shapes=tuple(final), controllers=controllers, score=float(score),
                            evaluations=prob.evaluations, report=report, cross=cross)


SLOW_POLE_RATIO = 100.0
"""The preview plant (Fig. 6) gets H_fb with its integrator moved to -w_I / SLOW_POLE_RATIO: with
an exact integrator the preview problem's P12 has an invariant zero at s = 0."""


def feedback_design(shape: FeedbackShape, model, w_delta, resonance_hz, cfg, ts: float,
                    nominal_sampled: control.StateSpace):
    """One joint's structured H_fb as a :class:`design.control.feedback.FeedbackDesign`.

    ``synthesis`` is None (no H-infinity synthesis); ``gamma_discrete`` is eq (21)'s norm of the
    sampled loop with the paper's weights of ``cfg`` (:func:`design.control.weights.feedback_weights`),
    for comparison with the synthesized design.
    """
    from design.analysis.lti import balanced_ss, ss_from_zpk
    from design.analysis.margins import loop_margins
    from design.control.discretize import discretize_controller, zoh
    from design.control.feedback import FeedbackDesign, discrete_gamma
    from design.control.reduction import Reduction
    from design.control.weights import feedback_weights

    gain = _loop_gain(shape, nominal_sampled, model.joint, ts)
    z, p = continuous_zpk(shape)
    w_slow = shape.integral_ratio * 2 * np.pi * shape.crossover_hz / SLOW_POLE_RATIO
    full = balanced_ss(ss_from_zpk(z, np.concatenate([[-w_slow], p[1:]]), gain))
    iso = isolated_controller(shape, gain, -w_slow)
    Hd = discretize_controller(iso.system(), ts)  # as discrete_controller, without a second gain
    W = feedback_weights(cfg, w_delta, resonance_hz)
    Gd = zoh(model.system(0.0), ts)
    return FeedbackDesign(
        full=full, isolated=iso, reduction=Reduction(iso.rest, 0.0, 0.0, np.zeros(0)),
        continuous=iso.system(),
        discrete=Hd, synthesis=None, gamma_discrete=discrete_gamma(Gd, Hd, W), margins=loop_margins(Gd * Hd),
        weights=W, input_scale=1.0,
    )


def _structured_feedback(shape: FeedbackShape, nominal_sampled, model, w_delta, resonance_hz, cfg, ts: float):
    """:func:`feedback_design` with the arguments of ``design_joint``'s ``feedback`` after the
    first two (bound by :func:`functools.partial`: a picklable callable)."""
    return feedback_design(shape, model, w_delta, resonance_hz, cfg, ts, nominal_sampled)


def design_structured_controllers(G0, w_delta, resonance_ranges, models, spec: DesignSpec | None = None,
                                  config=None, anticipation: int = paper.ANTICIPATION,
                                  structure: str = "decentralized", spread=(), *, payload=None,
                                  parallel_map=None, progress=None, tuning=None, **budgets):
    """Structured H_fb of every joint tuned against ``spec`` on ``models`` (:func:`tune_structured`),
    then the paper's preview H_ff (Fig. 6) on each, as :func:`design.control.pipeline.design_controllers`.

    Returns ``(ControllerDesign, StructuredTuning)``. ``models`` are the continuous n x n models of
    the identified configurations (nominal first); ``structure`` selects the paper's decentralized
    law (diagonal H_fb, per-joint H_ff) or the coupled one (the link-mode cross feedback of
    :mod:`design.control.cross_feedback` tuned with the diagonal, and the n x n preview H_ff of
    :func:`design.control.pipeline.design_controllers` on that loop); ``spread`` (the spec's spread
    models), ``payload`` (the cross payload goal's model, or None) and ``budgets`` go to
    :func:`tune_structured`. ``parallel_map`` (``map(fn, items) ->
    list``, possibly in worker processes) runs the independent pieces of both (the joint stage's
    searches, the per-joint H_ff, the coupled H_ff's order candidates); ``progress`` is
    :func:`tune_structured`'s, called once more with the stage ``"preview H_ff"`` before the H_ff.
    Neither changes a result. A ``tuning`` given (a :class:`StructuredTuning` of another engine,
    :func:`design.control.structured.tune.structured_tuning`) replaces the search.
    """
    from design.blas import single_threaded_blas
    from design.control.discretize import zoh
    from design.control.law import check_anticipation
    from design.control.pipeline import design_controllers

    check_anticipation(anticipation)  # before the search
    from design.control.siso_model import siso_approximation
    from design.control.weights import default_config

    G0 = control.ss(G0)
    n = G0.ninputs
    config = default_config(n) if config is None else config
    ts = config.sample_time
    with single_threaded_blas():
        joint_models = [siso_approximation(G0, j) for j in range(n)]
        if tuning is None:
            tuning = tune_structured(models, joint_models, resonance_ranges, spec, ts,
                                     cross_feedback=structure == "coupled", spread=spread, payload=payload,
                                     parallel_map=parallel_map, progress=progress, **budgets)
    if progress is not None:
        progress("preview H_ff", tuning.evaluations)
    nominal = zoh(control.ss(models[0]), ts)
    feedback = [partial(_structured_feedback, tuning.shapes[j], nominal) for j in range(n)]
    try:
        design = design_controllers(G0, w_delta, resonance_ranges, config, anticipation, feedback=feedback,
                                    structure=structure, cross=tuning.cross, parallel_map=parallel_map)
    except ValueError as err:  # the H_ff synthesis on the tuned H_fb (Fig. 6): not the user's input
        met = ("it met every goal" if tuning.score == 0.0
               else f"it missed the spec, search score {tuning.score:.3g}")
        raise PreviewSynthesisError(
            f"the preview H_ff synthesis failed on the structured H_fb the search found ({met}, "
            f"{tuning.evaluations} candidates): {err}; no controller was written") from err
    return design, tuning


class PreviewSynthesisError(RuntimeError):
    """The preview H_ff (Fig. 6, eqs (26)-(27)) could not be synthesized on the tuned H_fb: the
    design failed on valid input (measured: a spec whose search ends with unstable loops, such as
    the default spec at Ts = 20 ms with the spread item, leaves no stabilizing H_ff)."""
