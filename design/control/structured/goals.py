"""The spec's goals as peaks over frequency and closed-loop poles, with analytic gradients.

Every goal is normalized so that it is met when its value is at most 1 (a value of 0.97 meets it
with 3 % of its bound to spare), and is returned as *pieces*: the goal's value and gradient at
each of its active points (a local peak over frequency, a closed-loop pole), so that a nonsmooth
optimizer (:mod:`design.control.structured.optimize`) sees every branch that can become the
largest. The gradient of a peak max_w phi(w, x) at its peak w* is d phi / dx at w*, x (Danskin);
a peak is the maximum over the search grid refined around it (:data:`REFINE_POINTS`).

With L = G_jj H_j on the unit circle and l = ln L, every SISO goal is phi(L, w) and
d phi / dx = (d phi / d ln|L|) Re(dl/dx) + (d phi / d angle L) Im(dl/dx), dl/dx = d ln H_j / dx
(:mod:`design.control.structured.response`). The goals of :class:`~design.analysis.spec.DesignSpec`:

- disk margin at every configuration, alpha >= b: alpha^-1 = max |S - 1/2|, value b max |S - 1/2|;
- max|S_y| <= b and max|T_y| <= b (dB) at the nominal configuration: value max|S| / 10^(b/20);
- phase and delay margins of every crossing: the value 2 - PM(w)/b at every frequency minus
  ((20 log10 |L|) / 0.75)^2, so that it equals 2 - PM/b at a crossing and is continuous in x
  (likewise 2 - DM(w)/b, DM >= 0 the delay margin in samples);
- crossover >= b: some |L| >= 1 at or above b, value 1 - max_{f >= b} (20 log10 |L|) / 6 dB;
- MIMO sigma_max(S), sigma_max(T) <= b (dB) on spread models, S = (I + G K)^-1, K = diag(H_j)
  plus the cross terms (:mod:`design.control.structured.loop`), d sigma / dx = -Re(u^H S G dK S v)
  (u, v the singular vectors; the opposite sign for T = I - S);
- with cross terms, the disk margin of each loop broken at a plant input, the others closed;
- every closed-loop pole lambda above ``decay_above_hz`` decays at sigma = -ln|lambda| / Ts
  >= b: value 2 - sigma / b; every pole stable: value 1 - sigma / (0.1 1/s), at most 1 when
  |lambda| <= 1.
  d lambda / dx = -(w_p^H B dK(lambda) C v_p) / (w^H v), v, w the closed loop's right and left
  eigenvectors, v_p, w_p their plant parts (the change of any realization of K enters only
  through its transfer function at lambda).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.signal import fftconvolve

from design.analysis.spec import DesignSpec
from design.control.structured.loop import MimoFeedback, diagonal_signal
from design.control.structured.response import JointResponse

PEAKS_PER_GOAL = 4
"""Local peaks kept per goal and configuration: the largest ones within :data:`PEAK_BAND`."""

PEAK_BAND = 0.5
"""A local peak is a piece when its value is within this much of the goal's largest."""

REFINE_POINTS = 17
"""Points of each of the two refinement passes across a grid peak's bracket [w_k-1, w_k+1]: the
second pass spans two steps of the first, so the peak is found within 1/(16 x 8) = 8e-3 of the
bracket."""

CROSSING_WIDTH_DB = 0.75
"""Width (dB) of the crossing penalty of the phase and delay margin goals."""

CROSSOVER_SCALE_DB = 6.0
"""dB of |L| above the crossover bound per unit of the crossover goal."""

STABILITY_SCALE = 0.1
"""Decay rate (1/s) per unit of the stability goal, 1 - sigma / STABILITY_SCALE: a value of 0.97
is a decay of 0.003 1/s, a pole at |lambda| = 0.999988 (Ts = 4 ms)."""


@dataclass(frozen=True)
class Pieces:
    """Values and gradients of a goal's active points: ``values`` (m,), ``gradients`` (m, size),
    ``names`` (m,) saying goal, configuration and where (Hz or pole)."""

    values: np.ndarray
    gradients: np.ndarray
    names: tuple

    @staticmethod
    def join(parts, size: int) -> Pieces:
        """All ``parts`` in one (an empty one with ``size`` columns when there are none)."""
        parts = [p for p in parts if p.values.size]
        if not parts:
            return Pieces(np.zeros(0), np.zeros((0, size)), ())
        return Pieces(np.concatenate([p.values for p in parts]), np.vstack([p.gradients for p in parts]),
                      sum((p.names for p in parts), ()))

    @property
    def worst(self) -> float:
        """The largest value (-inf without pieces)."""
        return float(self.values.max()) if self.values.size else -np.inf


def _db(x):
    return 20.0 * np.log10(x)


DB_PER_NEPER = 20.0 / np.log(10.0)


def _siso_phi(kind: str, L: np.ndarray, w: np.ndarray, ts: float, bound: float):
    """phi(L, w) of a SISO goal and its partial derivatives in ln|L| and in angle L."""
    if kind in ("disk", "S", "T"):
        if kind == "disk":
            f, kappa = bound * np.abs(1.0 - L) / (2.0 * np.abs(1.0 + L)), -2.0 * L / (1.0 - L * L)
        elif kind == "S":
            f, kappa = np.abs(1.0 / (1.0 + L)) / bound, -L / (1.0 + L)
        else:
            f, kappa = np.abs(L / (1.0 + L)) / bound, 1.0 / (1.0 + L)
        # d phi = phi Re(kappa dl): Re(kappa) along Re(dl), -Im(kappa) along Im(dl)
        return f, f * kappa.real, -f * kappa.imag
    db = DB_PER_NEPER * np.log(np.abs(L))
    ang = np.angle(L)
    if kind == "crossover":
        return 1.0 - db / CROSSOVER_SCALE_DB, np.full(L.shape, -DB_PER_NEPER / CROSSOVER_SCALE_DB), \
            np.zeros(L.shape)
    near = (db / CROSSING_WIDTH_DB) ** 2
    dnear = 2.0 * db / CROSSING_WIDTH_DB ** 2 * DB_PER_NEPER
    if kind == "phase":
        pm = 180.0 - np.abs(np.degrees(ang))
        return 2.0 - pm / bound - near, -dnear, np.sign(ang) * np.degrees(1.0) / bound
    if kind == "delay":
        lag = np.where(ang <= 0, ang, ang - 2 * np.pi)
        dm = (np.pi + lag) / (w * ts)
        # floored at 0: a crossing past -180 deg has no delay margin, and (pi + lag) / (w Ts) would
        # grow as 1/w below it (a cliff of 20 units at 4 Hz that no step could be linearized across)
        ddm = np.where(dm > 0, -1.0 / (w * ts * bound), 0.0)
        return 2.0 - np.maximum(dm, 0.0) / bound - near, -dnear, ddm
    raise ValueError(f"unknown SISO goal kind {kind!r}")


def _local_peaks(phi: np.ndarray, sign: float = 1.0) -> np.ndarray:
    """Indices of the largest local maxima of ``sign * phi`` within :data:`PEAK_BAND` of its
    largest, at most :data:`PEAKS_PER_GOAL`, largest first."""
    v = sign * phi
    if v.size == 1:
        return np.array([0])
    left = np.concatenate([[True], v[1:] >= v[:-1]])
    right = np.concatenate([v[:-1] >= v[1:], [True]])
    idx = np.nonzero(left & right & np.isfinite(v))[0]
    if idx.size == 0:
        return np.array([int(np.nanargmax(v))])
    idx = idx[v[idx] >= v[idx].max() - PEAK_BAND]
    return idx[np.argsort(-v[idx], kind="stable")][:PEAKS_PER_GOAL]


class SisoLoop:
    """One configuration's G_jj,d on the search grid, and at any frequency (for refinement)."""

    def __init__(self, sampled, joint: int, w: np.ndarray, g_grid: np.ndarray):
        self.A = np.asarray(sampled.A, dtype=float)
        self.B = np.asarray(sampled.B, dtype=float)[:, [joint]]
        self.C = np.asarray(sampled.C, dtype=float)[[joint], :]
        self.D = np.asarray(sampled.D, dtype=float)[[joint]][:, [joint]]
        self.ts = float(sampled.dt)
        self.w, self.g = w, g_grid

    def at(self, w: np.ndarray) -> np.ndarray:
        """G_jj(e^{j w Ts}) at the frequencies ``w`` (rad/s)."""
        z = np.exp(1j * np.asarray(w) * self.ts)
        eye = np.eye(self.A.shape[0])
        m = z[:, None, None] * eye[None] - self.A[None]
        x = np.linalg.solve(m, np.broadcast_to(self.B, (z.size, *self.B.shape)))
        return (self.C[None] @ x)[:, 0, 0] + self.D[0, 0]


def siso_peak(kind: str, loop: SisoLoop, h: JointResponse, bound: float, band: tuple = (0.0, np.inf),
              sign: float = 1.0, refine: bool = True, name: str = "", on_grid=None) -> Pieces:
    """Pieces of one SISO goal (:func:`_siso_phi`) of one configuration: the local peaks of
    ``sign * phi`` over the grid within ``band`` (rad/s), refined; ``sign = -1`` for a goal that
    is the lowest value over the band (the crossover). ``on_grid``: ``h.at`` on the loop's whole
    grid, if the caller has it."""
    mask = (loop.w >= band[0]) & (loop.w <= band[1])
    w, g = loop.w[mask], loop.g[mask]
    hv, dl = h.at(np.exp(1j * w * h.ts)) if on_grid is None else (on_grid[0][mask], on_grid[1][mask])
    phi, a, b = _siso_phi(kind, g * hv, w, h.ts, bound)
    peaks = _local_peaks(phi, sign)
    inner = [k for k in peaks if refine and 0 < k < w.size - 1]
    refined = {}
    if inner:  # every inner peak refined together: two passes of REFINE_POINTS in its bracket
        lo, hi = w[[k - 1 for k in inner]], w[[k + 1 for k in inner]]
        for _ in range(2):
            t = np.linspace(0.0, 1.0, REFINE_POINTS)
            x = (lo[:, None] + (hi - lo)[:, None] * t[None]).ravel()
            hx, dx = h.at(np.exp(1j * x * h.ts))
            pv, pa, pb = _siso_phi(kind, loop.at(x) * hx, x, h.ts, bound)
            rows = (sign * pv).reshape(len(inner), REFINE_POINTS)
            best = np.argmax(rows, axis=1)
            step = (hi - lo) / (REFINE_POINTS - 1)
            centre = lo + best * step
            lo, hi = np.maximum(centre - step, lo), np.minimum(centre + step, hi)
        flat = np.arange(len(inner)) * REFINE_POINTS + best
        for n, k in enumerate(inner):
            f = flat[n]
            if sign * pv[f] > sign * phi[k]:
                refined[k] = (x[f], pv[f], pa[f], pb[f], dx[f])
    values, grads, names = [], [], []
    for k in peaks:
        wk, v, da, db, d = refined.get(k, (w[k], phi[k], a[k], b[k], dl[k]))
        values.append(float(v))
        grads.append(da * d.real + db * d.imag)
        names.append(f"{name} at {wk / (2 * np.pi):.4g} Hz")
    return Pieces(np.array(values), np.array(grads).reshape(len(values), h.size), tuple(names))


def joint_pieces(loops, h: JointResponse, spec: DesignSpec, refine: bool = True) -> Pieces:
    """Every SISO goal of one joint: the disk margin on every configuration's loop (``loops``,
    nominal first), and the phase and delay margins, the crossover, max|S| and max|T| on the
    nominal one."""
    grid = h.at(np.exp(1j * loops[0].w * h.ts))  # every configuration's loop shares the grid
    parts = []
    for i, loop in enumerate(loops):
        parts.append(siso_peak("disk", loop, h, spec.disk_margin, refine=refine,
                               name=f"disk margin, config {i}", on_grid=grid))
    nominal = loops[0]
    crossover_band = (2 * np.pi * spec.crossover_hz, np.inf)
    parts += [
        siso_peak("phase", nominal, h, spec.phase_margin_deg, refine=refine, name="phase margin",
                  on_grid=grid),
        siso_peak("delay", nominal, h, spec.delay_margin_samples, refine=refine, name="delay margin",
                  on_grid=grid),
        siso_peak("crossover", nominal, h, 0.0, band=crossover_band, sign=-1.0, refine=refine,
                  name="crossover", on_grid=grid),
        siso_peak("S", nominal, h, 10 ** (spec.max_sensitivity_db / 20), refine=refine, name="max |S|",
                  on_grid=grid),
        siso_peak("T", nominal, h, 10 ** (spec.max_complementary_db / 20), refine=refine, name="max |T|",
                  on_grid=grid),
    ]
    return _crossover_as_min(Pieces.join(parts, h.size))


def _crossover_as_min(p: Pieces) -> Pieces:
    """The crossover goal is the lowest of 1 - dB/6 over its band: of its pieces, only the
    lowest counts (a minimum's gradient is the gradient of its smallest branch)."""
    idx = [k for k, n in enumerate(p.names) if n.startswith("crossover")]
    if len(idx) <= 1:
        return p
    keep = [k for k in range(p.values.size) if k not in idx] + [min(idx, key=lambda k: p.values[k])]
    keep.sort()
    return Pieces(p.values[keep], p.gradients[keep], tuple(p.names[k] for k in keep))


def _piece_rows(values, grads, names, size) -> Pieces:
    return Pieces(np.array(values, dtype=float), np.array(grads, dtype=float).reshape(len(values), size),
                  tuple(names))


def sigma_pieces(g_grid: np.ndarray, w: np.ndarray, fb: MimoFeedback, bound_s: float, bound_t: float,
                 name: str = "") -> Pieces:
    """sigma_max(S) / bound_s and sigma_max(T) / bound_t of one MIMO model on the grid ``w``
    (its response ``g_grid`` (n_freq, n, n)) with the feedback ``fb``: the local peaks, unrefined."""
    n = g_grid.shape[-1]
    k, dk = fb.response(np.exp(1j * w * fb.ts))
    s = np.linalg.inv(np.eye(n)[None] + g_grid @ k)
    out = []
    for label, mat, bound, sgn in (("sigma(S)", s, bound_s, -1.0),
                                   ("sigma(T)", np.eye(n)[None] - s, bound_t, 1.0)):
        u, sv, vh = np.linalg.svd(mat)
        phi = sv[:, 0] / bound
        values, grads, names = [], [], []
        for f in _local_peaks(phi):
            left = u[f, :, 0].conj() @ s[f] @ g_grid[f]  # u^H S G
            right = s[f] @ vh[f, 0, :].conj()  # S v
            values.append(float(phi[f]))
            grads.append(sgn * np.real(np.einsum("i,kij,j->k", left, dk[f], right)) / bound)
            names.append(f"{label}, {name} at {w[f] / (2 * np.pi):.4g} Hz")
        out.append(_piece_rows(values, grads, names, fb.size))
    return Pieces.join(out, fb.size)


def loop_disk_pieces(g_grid: np.ndarray, w: np.ndarray, fb: MimoFeedback, bound: float,
                     name: str = "") -> Pieces:
    """The balanced disk margin of the loop broken at each plant input i, the others closed:
    1 / max |[S_u]_ii - 1/2|, S_u = (I + K G)^-1 the input sensitivity; value bound max |[S_u]_ii
    - 1/2|, d[S_u]_ii / dx = -(S_u dK G S_u)_ii."""
    n = g_grid.shape[-1]
    k, dk = fb.response(np.exp(1j * w * fb.ts))
    su = np.linalg.inv(np.eye(n)[None] + k @ g_grid)
    out = []
    for i in range(n):
        f_i = su[:, i, i] - 0.5
        phi = bound * np.abs(f_i)
        values, grads, names = [], [], []
        for f in _local_peaks(phi):
            left, right = su[f, i, :], g_grid[f] @ su[f, :, i]
            d = -np.einsum("a,kab,b->k", left, dk[f], right)
            values.append(float(phi[f]))
            grads.append(bound * np.real(np.conj(f_i[f]) * d) / abs(f_i[f]))
            names.append(f"loop-at-a-time disk margin, input {i + 1}, {name} at {w[f] / (2 * np.pi):.4g} Hz")
        out.append(_piece_rows(values, grads, names, fb.size))
    return Pieces.join(out, fb.size)


def _closed_loop(sampled, fb: MimoFeedback):
    """(Acl, B of a plant-input disturbance, C of the plant outputs) of u = K e + d, e = -y."""
    A, B, C = (np.asarray(getattr(sampled, k), dtype=float) for k in "ABC")
    Ac, Bc, Cc, Dc = fb.realization()
    m = Ac.shape[0]
    Acl = np.block([[A - B @ Dc @ C, B @ Cc], [-Bc @ C, Ac]])
    Bd = np.vstack([B, np.zeros((m, B.shape[1]))])
    return Acl, Bd, C


def pole_pieces(sampled, fb: MimoFeedback, spec: DesignSpec, name: str = "", decay: bool = True) -> Pieces:
    """The decay goal (every pole above ``spec.decay_above_hz``: 2 - sigma / ``min_decay_rate``)
    and the stability goal (every pole: 1 - sigma / :data:`STABILITY_SCALE`) of the closed loop of
    the discrete ``sampled`` plant with u = -K y, K the feedback ``fb``; pieces within
    :data:`PEAK_BAND` of each goal's largest. Without ``decay``, the stability goal only."""
    Acl, Bd, C = _closed_loop(sampled, fb)
    npl = C.shape[1]
    lam, vr = np.linalg.eig(Acl)
    vl = np.linalg.inv(vr).conj().T  # left eigenvectors, w_i^H v_i = 1
    ts = fb.ts
    s = np.log(lam.astype(complex)) / ts
    fast = (np.abs(s) / (2 * np.pi) > spec.decay_above_hz) & decay
    decay_v = 2.0 - (-s.real) / spec.min_decay_rate
    stab_v = 1.0 - (-s.real) / STABILITY_SCALE
    out = []
    for label, v, mask in (("decay", decay_v, fast), ("stability", stab_v, np.ones(lam.size, bool))):
        if not mask.any():
            continue
        cand = np.nonzero(mask)[0]
        cand = cand[v[cand] >= v[cand].max() - PEAK_BAND]
        cand = _one_of_each_pair(cand[np.argsort(-v[cand], kind="stable")], lam)[:PEAKS_PER_GOAL]
        scale = spec.min_decay_rate if label == "decay" else STABILITY_SCALE
        values, grads, names = [], [], []
        for i in cand:
            _, dk = fb.response(np.array([lam[i]]))
            wp = vl[:npl, i].conj() @ Bd[:npl]  # w_p^H B
            dlam = -np.einsum("a,kab,b->k", wp, dk[0], C @ vr[:npl, i])
            values.append(float(v[i]))
            grads.append(np.real(dlam / lam[i]) / (ts * scale))  # d(-sigma)/dx / scale
            names.append(f"{label}, {name}, pole {abs(s[i]) / (2 * np.pi):.4g} Hz")
        out.append(_piece_rows(values, grads, names, fb.size))
    return Pieces.join(out, fb.size)


def _one_of_each_pair(idx: np.ndarray, lam: np.ndarray) -> np.ndarray:
    """``idx`` without the pole of negative imaginary part of each complex-conjugate pair in it
    (the pair has one value and one gradient)."""
    def paired(i):
        tol = 1e-9 * max(1.0, abs(lam[i]))
        return any(lam[k].imag > 0 and abs(lam[k] - np.conj(lam[i])) < tol for k in idx)

    return np.array([i for i in idx if not (lam[i].imag < 0 and paired(i))], dtype=int)


def _simulate(Acl: np.ndarray, Bin: np.ndarray, inputs: np.ndarray) -> np.ndarray:
    """States (steps, states, k) of x_{k+1} = Acl x_k + Bin_k inputs_k, x_0 = 0, for ``inputs``
    (steps, k) each entering through its own column of ``Bin`` (states, k)."""
    steps = inputs.shape[0]
    xs = np.zeros((steps, Acl.shape[0], inputs.shape[1]))
    for k in range(steps - 1):
        xs[k + 1] = Acl @ xs[k] + Bin * inputs[k][None]
    return xs


def step_pieces(sampled, fb: MimoFeedback, spec: DesignSpec, steps: int, name: str = "") -> Pieces:
    """The step-rejection goal of each joint j on the closed loop of the discrete ``sampled``
    plant with the feedback ``fb``: a unit step at plant input j, the response y_j sampled for
    ``steps`` samples, value max_{k >= K} |y_j,k| / (max_k |y_j,k| ``settling_band``),
    K = settling_time_s / Ts (at most 1 when y_j settles within the band of its peak by then).

    d y / dx_k is the closed loop's response to dK/dx_k e injected at the plant input
    (:meth:`~design.control.structured.loop.MimoFeedback.perturbation_inputs`): with h_ji the
    impulse response from plant input i to y_j (the first difference of the step response from
    input i), dy_k = sum_{t < k} h_ji[k - 1 - t] v_t, a convolution. One simulation of the steps
    at every input gives every h_ji and joint j's own step."""
    Acl, Bd, C = _closed_loop(sampled, fb)
    npl = C.shape[1]
    ts = fb.ts
    k0 = int(round(spec.settling_time_s / ts))
    steps_all = _simulate(Acl, Bd, np.ones((steps, fb.n)))  # (steps, states, input)
    y_all = np.einsum("ksi,js->kji", steps_all[:, :npl], C)  # y_j for a step at input i
    impulse = np.diff(y_all, axis=0)  # h_ji[m] = y_j,m+1 - y_j,m
    out = []
    for j in range(fb.n):
        xs = steps_all[:, :, j]
        y = y_all[:, j, j]
        uc, e = diagonal_signal(fb, xs, C, npl)
        v, inputs = fb.perturbation_inputs(uc, e)
        dy = np.zeros_like(v)
        dy[1:] = fftconvolve(impulse[:, j, inputs], v, axes=0)[:steps - 1]
        a = np.abs(y)
        p = int(np.argmax(a))
        tail = a[k0:] / (a[p] * spec.settling_band)
        values, grads, names = [], [], []
        for t in _local_peaks(tail):
            k = k0 + int(t)
            dv = np.sign(y[k]) * dy[k] / a[p] - a[k] * np.sign(y[p]) * dy[p] / a[p] ** 2
            values.append(float(tail[t]))
            grads.append(dv / spec.settling_band)
            names.append(f"settling, joint {j + 1}, {name} at {k * ts:.3g} s")
        out.append(_piece_rows(values, grads, names, fb.size))
    return Pieces.join(out, fb.size)
