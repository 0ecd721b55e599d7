"""The spec's goals as peaks over frequency and closed-loop poles, with analytic gradients.

Every goal is normalized so that it is met when its value is at most 1 (a value of 0.97 meets it
with 3 % of its bound to spare), and is returned as *pieces*: the goal's value and gradient at
each of its active points (a local peak over frequency, a closed-loop pole), so that a nonsmooth
optimizer (:mod:`design.control.structured.optimize`) sees every branch that can become the
largest. The gradient of a peak max_w phi(w, x) at its peak w* is d phi / dx at w*, x (Danskin);
a peak is the maximum over the search grid refined around it by golden-section search.

With L = G_jj H_j on the unit circle and l = ln L, every SISO goal is phi(L, w) and
d phi / dx = (d phi / d ln|L|) Re(dl/dx) + (d phi / d angle L) Im(dl/dx), dl/dx = d ln H_j / dx
(:mod:`design.control.structured.response`). The goals of :class:`~design.analysis.spec.DesignSpec`:

- disk margin at every configuration, alpha >= b: alpha^-1 = max |S - 1/2|, value b max |S - 1/2|;
- max|S_y| <= b and max|T_y| <= b (dB) at the nominal configuration: value max|S| / 10^(b/20);
- phase and delay margins of every crossing: the value 2 - PM(w)/b at every frequency minus
  ((20 log10 |L|) / 0.75)^2, so that it equals 2 - PM/b at a crossing and is continuous in x
  (likewise 2 - DM(w)/b, DM the delay margin in samples);
- crossover >= b: some |L| >= 1 at or above b, value 1 - max_{f >= b} (20 log10 |L|) / 6 dB;
- MIMO sigma_max(S), sigma_max(T) <= b (dB) on spread models, S = (I + G K)^-1, K = diag(H_j),
  d sigma / dx = -Re(u^H S G dK S v) (u, v the singular vectors; the opposite sign for T = I - S);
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

from design.analysis.spec import DesignSpec
from design.control.structured.response import JointResponse

PEAKS_PER_GOAL = 4
"""Local peaks kept per goal and configuration: the largest ones within :data:`PEAK_BAND`."""

PEAK_BAND = 0.2
"""A local peak is a piece when its value is within this much of the goal's largest."""

REFINE_STEPS = 12
"""Golden-section steps around each peak of the grid (the bracket shrinks by 0.618^12 = 3e-3)."""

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
        return 2.0 - dm / bound - near, -dnear, -1.0 / (w * ts * bound)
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
              sign: float = 1.0, refine: bool = True, name: str = "") -> Pieces:
    """Pieces of one SISO goal (:func:`_siso_phi`) of one configuration: the local peaks of
    ``sign * phi`` over the grid within ``band`` (rad/s), refined; ``sign = -1`` for a goal that
    is the lowest value over the band (the crossover)."""
    mask = (loop.w >= band[0]) & (loop.w <= band[1])
    w, g = loop.w[mask], loop.g[mask]
    zg = np.exp(1j * w * h.ts)
    hv, dl = h.at(zg)
    phi, a, b = _siso_phi(kind, g * hv, w, h.ts, bound)
    values, grads, names = [], [], []
    for k in _local_peaks(phi, sign):
        wk = w[k]
        if refine and 0 < k < w.size - 1:
            def f(x):
                lx = loop.at(x) * h.at(np.exp(1j * x * h.ts), False)[0]
                return sign * _siso_phi(kind, lx, x, h.ts, bound)[0]

            wk = _golden(f, w[k - 1], w[k + 1], w[k], sign * phi[k])
        if wk == w[k]:
            v, da, db, d = phi[k], a[k], b[k], dl[k]
        else:
            hk, dk = h.at(np.exp(1j * np.array([wk]) * h.ts))
            pv, pa, pb = _siso_phi(kind, loop.at(np.array([wk])) * hk, np.array([wk]), h.ts, bound)
            v, da, db, d = pv[0], pa[0], pb[0], dk[0]
        values.append(float(v))
        grads.append(da * d.real + db * d.imag)
        names.append(f"{name} at {wk / (2 * np.pi):.4g} Hz")
    return Pieces(np.array(values), np.array(grads).reshape(len(values), h.size), tuple(names))


def _golden(f, lo: float, hi: float, best_x: float, best_f: float) -> float:
    """The point of the largest of ``f`` (scalar function of a 1-element array) found by
    golden-section search on [lo, hi], never worse than (best_x, best_f)."""
    r = (np.sqrt(5.0) - 1.0) / 2.0
    a, b = lo, hi
    c, d = b - r * (b - a), a + r * (b - a)
    fc, fd = float(f(np.array([c]))[0]), float(f(np.array([d]))[0])
    for _ in range(REFINE_STEPS):
        if fc > fd:
            b, d, fd = d, c, fc
            c = b - r * (b - a)
            fc = float(f(np.array([c]))[0])
        else:
            a, c, fc = c, d, fd
            d = a + r * (b - a)
            fd = float(f(np.array([d]))[0])
    x, fx = (c, fc) if fc > fd else (d, fd)
    return x if fx > best_f else best_x


def joint_pieces(loops, h: JointResponse, spec: DesignSpec, refine: bool = True) -> Pieces:
    """Every SISO goal of one joint: the disk margin on every configuration's loop (``loops``,
    nominal first), and the phase and delay margins, the crossover, max|S| and max|T| on the
    nominal one."""
    parts = []
    for i, loop in enumerate(loops):
        parts.append(siso_peak("disk", loop, h, spec.disk_margin, refine=refine,
                               name=f"disk margin, config {i}"))
    nominal = loops[0]
    parts += [
        siso_peak("phase", nominal, h, spec.phase_margin_deg, refine=refine, name="phase margin"),
        siso_peak("delay", nominal, h, spec.delay_margin_samples, refine=refine, name="delay margin"),
        siso_peak("crossover", nominal, h, 0.0, band=(2 * np.pi * spec.crossover_hz, np.inf), sign=-1.0,
                  refine=refine, name="crossover"),
        siso_peak("S", nominal, h, 10 ** (spec.max_sensitivity_db / 20), refine=refine, name="max |S|"),
        siso_peak("T", nominal, h, 10 ** (spec.max_complementary_db / 20), refine=refine, name="max |T|"),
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


def sigma_pieces(g_grid: np.ndarray, w: np.ndarray, hs, offsets, size: int, bound_s: float, bound_t: float,
                 name: str = "") -> Pieces:
    """sigma_max(S) / bound_s and sigma_max(T) / bound_t of one MIMO model on the grid ``w``
    (its response ``g_grid`` (n_freq, n, n)) with K = diag(H_j) (``hs``, each joint's
    :class:`JointResponse`, its parameters from ``offsets[j]`` of the ``size`` variables): the
    local peaks, unrefined."""
    n, nf = g_grid.shape[-1], w.size
    zg = np.exp(1j * w * hs[0].ts)
    hk = [h.at(zg) for h in hs]
    k = np.zeros((nf, n, n), dtype=complex)
    for j, (hv, _) in enumerate(hk):
        k[:, j, j] = hv
    s = np.linalg.inv(np.eye(n)[None] + g_grid @ k)
    out = []
    for label, mat, bound, sgn in (("sigma(S)", s, bound_s, -1.0),
                                   ("sigma(T)", np.eye(n)[None] - s, bound_t, 1.0)):
        u, sv, vh = np.linalg.svd(mat)
        phi = sv[:, 0] / bound
        values, grads, names = [], [], []
        for f in _local_peaks(phi):
            uu, vv = u[f, :, 0], vh[f, 0, :].conj()
            left = uu.conj() @ s[f] @ g_grid[f]  # u^H S G
            right = s[f] @ vv  # S v
            grad = np.zeros(size)
            for j, (hv, dl) in enumerate(hk):
                c = left[j] * hv[f] * right[j]
                o = offsets[j]
                grad[o:o + hs[j].size] = sgn * np.real(c * dl[f]) / bound
            values.append(float(phi[f]))
            grads.append(grad)
            names.append(f"{label}, {name} at {w[f] / (2 * np.pi):.4g} Hz")
        out.append(Pieces(np.array(values), np.array(grads).reshape(len(values), size), tuple(names)))
    return Pieces.join(out, size)


def pole_pieces(sampled, hs, realizations, offsets, size: int, spec: DesignSpec, name: str = "",
                decay: bool = True) -> Pieces:
    """The decay goal (every pole above ``spec.decay_above_hz``: 2 - sigma / ``min_decay_rate``)
    and the stability goal (every pole: 1 - sigma / :data:`STABILITY_SCALE`) of the closed loop of the
    discrete ``sampled`` plant (its inputs and outputs those of ``hs``) with u = -diag(H_j) y,
    ``realizations`` each H_j's discrete (A, B, C, D); pieces within :data:`PEAK_BAND` of each
    goal's largest. Without ``decay``, the stability goal only."""
    A, B, C = (np.asarray(getattr(sampled, k), dtype=float) for k in "ABC")
    ts = hs[0].ts
    blocks = _diagonal(realizations)
    Ac, Bc, Cc, Dc = blocks
    Acl = np.block([[A - B @ Dc @ C, B @ Cc], [-Bc @ C, Ac]])
    lam, vr = np.linalg.eig(Acl)
    vl = np.linalg.inv(vr).conj().T  # left eigenvectors, w_i^H v_i = 1
    npl = A.shape[0]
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
        cand = cand[np.argsort(-v[cand], kind="stable")]
        cand = _one_of_each_pair(cand, lam)[:PEAKS_PER_GOAL]
        values, grads, names = [], [], []
        for i in cand:
            li = lam[i]
            wp = (vl[:npl, i].conj() @ B)  # w_p^H B
            vp = C @ vr[:npl, i]  # C v_p
            dlam = np.zeros(size, dtype=complex)
            for j, h in enumerate(hs):
                hv, dl = h.at(np.array([li]))
                o = offsets[j]
                dlam[o:o + h.size] = -wp[j] * hv[0] * dl[0] * vp[j]
            scale = spec.min_decay_rate if label == "decay" else STABILITY_SCALE
            grad = np.real(dlam / li) / (ts * scale)  # d(-sigma)/dx / scale, sigma = -ln|lambda| / Ts
            values.append(float(v[i]))
            grads.append(grad)
            names.append(f"{label}, {name}, pole {abs(s[i]) / (2 * np.pi):.4g} Hz")
        out.append(Pieces(np.array(values), np.array(grads).reshape(len(values), size), tuple(names)))
    return Pieces.join(out, size)


def _one_of_each_pair(idx: np.ndarray, lam: np.ndarray) -> np.ndarray:
    """``idx`` without the pole of negative imaginary part of each complex-conjugate pair in it
    (the pair has one value and one gradient)."""
    def paired(i):
        tol = 1e-9 * max(1.0, abs(lam[i]))
        return any(lam[k].imag > 0 and abs(lam[k] - np.conj(lam[i])) < tol for k in idx)

    return np.array([i for i in idx if not (lam[i].imag < 0 and paired(i))], dtype=int)


def _diagonal(realizations) -> tuple:
    """(A, B, C, D) of diag(H_1, ..., H_n) from each H_j's (A, B, C, D)."""
    m, n = sum(r[0].shape[0] for r in realizations), len(realizations)
    Ac, Bc, Cc, Dc = np.zeros((m, m)), np.zeros((m, n)), np.zeros((n, m)), np.zeros((n, n))
    o = 0
    for j, (a, b, c, d) in enumerate(realizations):
        k = a.shape[0]
        Ac[o:o + k, o:o + k], Bc[o:o + k, j], Cc[j, o:o + k], Dc[j, j] = a, b[:, 0], c[0], d[0, 0]
        o += k
    return Ac, Bc, Cc, Dc


def _closed_loop(sampled, realizations):
    """(Acl, B of a plant-input disturbance, C of the plant outputs, C of the controller outputs
    u_c = K e, e = -y) of u = K e + d."""
    A, B, C = (np.asarray(getattr(sampled, k), dtype=float) for k in "ABC")
    Ac, Bc, Cc, Dc = _diagonal(realizations)
    m = Ac.shape[0]
    Acl = np.block([[A - B @ Dc @ C, B @ Cc], [-Bc @ C, Ac]])
    Bd = np.vstack([B, np.zeros((m, B.shape[1]))])
    Cy = np.hstack([C, np.zeros((C.shape[0], m))])
    Cu = np.hstack([-Dc @ C, Cc])
    return Acl, Bd, Cy, Cu


def _simulate(Acl: np.ndarray, Bin: np.ndarray, inputs: np.ndarray) -> np.ndarray:
    """States (steps, states, k) of x_{k+1} = Acl x_k + Bin_k inputs_k, x_0 = 0, for ``inputs``
    (steps, k) each entering through its own column of ``Bin`` (states, k)."""
    steps = inputs.shape[0]
    xs = np.zeros((steps, Acl.shape[0], inputs.shape[1]))
    for k in range(steps - 1):
        xs[k + 1] = Acl @ xs[k] + Bin * inputs[k][None]
    return xs


def step_pieces(sampled, hs, realizations, offsets, size: int, spec: DesignSpec, steps: int,
                name: str = "") -> Pieces:
    """The step-rejection goal of each joint j on the closed loop of the discrete ``sampled``
    plant: a unit step at plant input j, the response y_j sampled for ``steps`` samples, value
    max_{k >= K} |y_j,k| / (max_k |y_j,k| ``settling_band``), K = settling_time_s / Ts (at most
    1 when y_j settles within the band of its peak by then).

    d y / dx_i is the closed loop's response to dK/dx_i e injected at the plant input, with
    dH_m/dx_i e_m = (d ln H_m / dx_i) applied to H_m's output
    (:func:`~design.control.structured.response.log_gradient_filters`, Tustin-discretized)."""
    import scipy.signal as sig

    from design.control.structured.response import log_gradient_filters, tustin

    ts = hs[0].ts
    Acl, Bd, Cy, Cu = _closed_loop(sampled, realizations)
    n = len(hs)
    k0 = int(round(spec.settling_time_s / ts))
    cols = [(m, i) for m, h in enumerate(hs) for i in range(h.size)]
    filters = [log_gradient_filters(h) for h in hs]
    discrete = [[[tustin(b, a, ts) for b, a in per] for per in f] for f in filters]
    out = []
    for j in range(n):
        xs = _simulate(Acl, Bd[:, [j]], np.ones((steps, 1)))[:, :, 0]
        y = xs @ Cy[j]
        uc = xs @ Cu.T  # (steps, n)
        v = np.zeros((steps, len(cols)))
        for c, (m, i) in enumerate(cols):
            acc = hs[m].gain_gradient[i] * uc[:, m]
            for b, a in discrete[m][i]:
                acc = acc + sig.lfilter(b, a, uc[:, m])
            v[:, c] = acc
        dy = np.einsum("ksc,s->kc", _simulate(Acl, Bd[:, [m for m, _ in cols]], v), Cy[j])
        a = np.abs(y)
        p = int(np.argmax(a))
        tail = a[k0:] / (a[p] * spec.settling_band)
        values, grads, names = [], [], []
        for t in _local_peaks(tail):
            k = k0 + int(t)
            dv = np.sign(y[k]) * dy[k] / a[p] - a[k] * np.sign(y[p]) * dy[p] / a[p] ** 2
            dv = dv / spec.settling_band
            grad = np.zeros(size)
            for c, (m, i) in enumerate(cols):
                grad[offsets[m] + i] = dv[c]
            values.append(float(tail[t]))
            grads.append(grad)
            names.append(f"settling, joint {j + 1}, {name} at {k * ts:.3g} s")
        out.append(Pieces(np.array(values), np.array(grads).reshape(len(values), size), tuple(names)))
    return Pieces.join(out, size)
