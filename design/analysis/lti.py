"""Small LTI helpers shared by the design modules: well-scaled realizations, fast frequency
responses, an independent H-infinity norm.

Realizations are kept in modal or Gramian-balanced form: companion forms (``tf`` to ``ss``) of
high-order or widely spread dynamics break the Riccati solvers and amplify round-off.
"""

from __future__ import annotations

import warnings

import control
import numpy as np
import scipy.linalg as sla


def ss_from_zpk(zeros, poles, gain: float) -> control.StateSpace:
    """SISO state space k prod(s - z_i)/prod(s - p_i) as a cascade of first/second-order sections.

    Parameters
    ----------
    zeros, poles : sequence of complex
        Conjugate pairs must both be present; len(zeros) <= len(poles).
    gain : float
        Leading coefficient k.
    """
    zeros = _sorted_roots(zeros)
    poles = _sorted_roots(poles)
    if len(zeros) > len(poles):
        raise ValueError(f"improper zpk: {len(zeros)} zeros > {len(poles)} poles")
    zsec = sorted(_sections(zeros), key=len, reverse=True)
    psec = [[den, np.array([1.0])] for den in sorted(_sections(poles), key=len, reverse=True)]
    for num in zsec:
        deg = len(num) - 1
        slot = next((p for p in psec if (len(p[0]) - 1) - (len(p[1]) - 1) >= deg), None)
        if slot is None:  # e.g. a complex zero pair over two real poles: merge two pole sections
            free = [p for p in psec if len(p[0]) > len(p[1])]
            a, b = free[0], free[1]
            psec = [p for p in psec if p is not b]
            a[0] = np.polymul(a[0], b[0])
            a[1] = np.polymul(a[1], b[1])
            slot = a
        slot[1] = np.polymul(slot[1], num)
    sys = control.ss([], [], [], [[float(gain)]])
    for den, num in psec:
        sys = sys * balanced_ss(control.tf(num, den))
    return balanced_ss(sys)


def _sorted_roots(r):
    r = np.atleast_1d(np.asarray(r, dtype=complex))
    return r[np.argsort(np.abs(r))]


def _sections(roots):
    """Real polynomials (monic, degree 1 or 2) whose roots are ``roots``."""
    roots = list(roots)
    secs = []
    used = [False] * len(roots)
    for i, r in enumerate(roots):
        if used[i]:
            continue
        used[i] = True
        if abs(r.imag) <= 1e-12 * max(1.0, abs(r)):
            secs.append(np.array([1.0, -r.real]))
            continue
        j = min(
            (k for k in range(len(roots)) if not used[k]),
            key=lambda k: abs(roots[k] - np.conj(r)),
            default=None,
        )
        if j is None or abs(roots[j] - np.conj(r)) > 1e-6 * max(1.0, abs(r)):
            raise ValueError(f"complex root {r} has no conjugate")
        used[j] = True
        secs.append(np.array([1.0, -2 * r.real, abs(r) ** 2]))
    return secs


def balanced_ss(sys) -> control.StateSpace:
    """A well-scaled realization of ``sys`` (continuous or discrete).

    Stable minimal systems get the Gramian-balanced realization (square-root method); others a
    diagonal similarity scaling (``scipy.linalg.matrix_balance``). Both are exact similarity
    transforms: the transfer function is unchanged.
    """
    s = control.ss(sys)
    n = s.nstates
    if n == 0:
        return s
    A, B, C, D = (np.asarray(m, dtype=float) for m in (s.A, s.B, s.C, s.D))
    dt = s.dt
    discrete = s.isdtime(strict=True)
    ev = np.linalg.eigvals(A)
    stable = (
        np.all(np.abs(ev) < 1 - 1e-9) if discrete else np.all(ev.real < -1e-12 * max(1.0, np.abs(ev).max()))
    )
    if stable:
        try:
            T, Ti = _balancing_transform(A, B, C, discrete)
            return control.ss(Ti @ A @ T, Ti @ B, C @ T, D, dt)
        except (np.linalg.LinAlgError, ValueError):
            pass
    _, (sc, perm) = sla.matrix_balance(A, permute=False, separate=True)
    T = np.diag(sc)
    Ti = np.diag(1.0 / sc)
    return control.ss(Ti @ A @ T, Ti @ B, C @ T, D, dt)


def minimal_balanced(sys, rtol: float = 1e-12) -> control.StateSpace:
    """Gramian-balanced realization of a stable system without its numerically non-minimal part.

    States whose Hankel singular value is below ``rtol`` times the largest are removed (their
    contribution to the transfer function is below 2 n rtol of its H-infinity norm, i.e. round-off);
    needed for the sb10ad controllers, whose realizations mix poles from 1e-3 to 1e10 rad/s.
    Unstable input raises ``ValueError``.
    """
    s = control.ss(sys)
    if s.nstates == 0:
        return s
    discrete = s.isdtime(strict=True)
    A, B, C, D = (np.asarray(m, dtype=float) for m in (s.A, s.B, s.C, s.D))
    ev = np.linalg.eigvals(A)
    if (np.abs(ev).max() >= 1) if discrete else (ev.real.max() >= 0):
        raise ValueError("minimal_balanced needs a stable system")
    _, (sc, _) = sla.matrix_balance(A, permute=False, separate=True)
    A, B, C = A * (1 / sc)[:, None] * sc[None, :], B / sc[:, None], C * sc[None, :]
    Lp, Lq, U, sv, Vt = _gramian_svd(A, B, C, discrete)
    r = int(np.sum(sv > rtol * sv[0]))
    s_half = np.diag(sv[:r] ** -0.5)
    T = Lp @ Vt[:r].T @ s_half
    Ti = s_half @ U[:, :r].T @ Lq.T
    out = control.ss(Ti @ A @ T, Ti @ B, C @ T, D, s.dt)
    if is_stable(out):
        return out
    # inaccurate Gramians (widely spread poles): fall back to SLICOT's balancing-free truncation
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # SLICOT notes that r exceeds the minimal order
            out = control.balred(control.ss(A, B, C, D, s.dt), r, method="truncate")
        if is_stable(out):
            return balanced_ss(out)
    except Exception:  # noqa: BLE001 - any SLICOT failure: keep the full realization
        pass
    return balanced_ss(s)


def _gramian_svd(A, B, C, discrete):
    """Factors Lp Lp^T = P, Lq Lq^T = Q of the controllability and observability Gramians and the
    SVD U diag(sv) Vt of Lq^T Lp: sv are the Hankel singular values, descending."""
    if discrete:
        P = sla.solve_discrete_lyapunov(A, B @ B.T)
        Q = sla.solve_discrete_lyapunov(A.T, C.T @ C)
    else:
        P = sla.solve_continuous_lyapunov(A, -B @ B.T)
        Q = sla.solve_continuous_lyapunov(A.T, -C.T @ C)
    Lp = _psd_factor((P + P.T) / 2)
    Lq = _psd_factor((Q + Q.T) / 2)
    U, sv, Vt = np.linalg.svd(Lq.T @ Lp)
    return Lp, Lq, U, sv, Vt


def _balancing_transform(A, B, C, discrete):
    Lp, Lq, U, sv, Vt = _gramian_svd(A, B, C, discrete)
    if sv.min() <= 1e-13 * sv.max():
        raise ValueError("non-minimal realization")
    s_half = np.diag(sv**-0.5)
    T = Lp @ Vt.T @ s_half
    Ti = s_half @ U.T @ Lq.T
    return T, Ti


def _psd_factor(P):
    """L with L L^T = P for a symmetric positive semidefinite P (eigen-decomposition)."""
    w, V = np.linalg.eigh(P)
    if w.max() <= 0:
        raise ValueError("zero Gramian")
    if w.min() < -1e-8 * w.max():
        raise ValueError("Gramian not positive semidefinite")
    return V * np.sqrt(np.clip(w, 0, None))


HESSENBERG_CHUNK = 2**16
"""Entries of the (frequencies, n, n) complex matrices :class:`FrequencyEvaluator`'s Hessenberg
path builds and solves at a time (1 MiB; at most 512 frequencies). Every frequency is its own
solve, so the responses do not depend on it; a working set that stays in cache made the dense
sweeps of the synthesis' verification 1.5-2x faster than 512 frequencies at a time (n = 70: 0.34
-> 0.22 s; the 132-state coupled preview loop: 2.2 -> 1.05 s)."""


class FrequencyEvaluator:
    """Fast repeated evaluation of C (p I - A)^-1 B + D, p = j w or e^{j w dt}.

    If A is diagonalizable with a well-conditioned eigenvector matrix (cond < 1e6) the response is
    the modal sum sum_k (C v_k)(w_k^T B)/(p - lambda_k) (relative round-off ~ cond * 1e-16);
    otherwise A is reduced once to Hessenberg form and frequencies are solved in batches.
    """

    def __init__(self, sys):
        s = control.ss(sys)
        self.discrete = s.isdtime(strict=True)
        self.dt = s.dt
        A, B, C, D = (np.asarray(m, dtype=float) for m in (s.A, s.B, s.C, s.D))
        self.D = D
        self.n = A.shape[0]
        self.modal = False
        if self.n:
            lam, V = np.linalg.eig(A)
            if np.linalg.cond(V) < 1e6:
                # diagonalizable and well conditioned: O(n) per frequency
                self.modal = True
                self.lam = lam
                self.Cv = C @ V
                self.Bv = np.linalg.solve(V, B.astype(complex))
            else:
                H, Q = sla.hessenberg(A, calc_q=True)
                self.H, self.B, self.C = H, Q.T @ B, C @ Q

    def __call__(self, w) -> np.ndarray:
        w = np.atleast_1d(np.asarray(w, dtype=float))
        pts = np.exp(1j * w * self.dt) if self.discrete else 1j * w
        out = np.empty((self.D.shape[0], self.D.shape[1], w.size), dtype=complex)
        if self.n == 0:
            out[:] = self.D[:, :, None]
            return out
        if self.modal:
            inv = 1.0 / (pts[:, None] - self.lam[None, :])  # (N, n)
            r = np.einsum("in,kn,nj->ijk", self.Cv, inv, self.Bv)
            return r + self.D[:, :, None]
        eye = np.eye(self.n)
        step = int(np.clip(HESSENBERG_CHUNK // self.n**2, 1, 512))
        for start in range(0, w.size, step):
            p = pts[start : start + step]
            M = p[:, None, None] * eye[None] - self.H[None]
            X = np.linalg.solve(M, np.broadcast_to(self.B, (p.size,) + self.B.shape))
            out[:, :, start : start + step] = np.moveaxis(self.C[None] @ X, 0, 2) + self.D[:, :, None]
        return out

    def sigma_max(self, w) -> np.ndarray:
        r = self(w)
        if r.shape[0] == 1 or r.shape[1] == 1:
            return np.sqrt(np.sum(np.abs(r) ** 2, axis=(0, 1)))
        return np.linalg.svd(np.moveaxis(r, 2, 0), compute_uv=False)[:, 0]


def freqresp(sys, w) -> np.ndarray:
    """Frequency response H(j w) (continuous) or H(e^{j w dt}) (discrete), shape (ny, nu, len(w))."""
    return FrequencyEvaluator(sys)(w)


def sigma_max(sys, w) -> np.ndarray:
    """Largest singular value of the frequency response at each w."""
    return FrequencyEvaluator(sys).sigma_max(w)


def hinf_norm(
    sys, w_min: float = 1e-5, w_max: float | None = None, n_grid: int = 1500
) -> tuple[float, float]:
    """H-infinity norm of a stable system by a dense log sweep refined around the peaks.

    Independent of the synthesis: a grid of ``n_grid`` frequencies from ``w_min`` (rad/s) to
    ``w_max`` (default 1e6 rad/s or Nyquist for a discrete system), the poles' natural
    frequencies added to the grid, then a golden-section refinement around the three largest
    local maxima. Returns (norm, frequency in rad/s).

    Raises
    ------
    ValueError
        If ``sys`` is unstable (its H-infinity norm is then infinite).
    """
    s = control.ss(sys)
    ev = np.linalg.eigvals(s.A) if s.nstates else np.array([])
    discrete = s.isdtime(strict=True)
    if discrete:
        if ev.size and np.abs(ev).max() >= 1:
            raise ValueError(f"hinf_norm: unstable discrete system (|pole| = {np.abs(ev).max():.6g})")
        w_top = np.pi / s.dt
    else:
        if ev.size and ev.real.max() >= 0:
            raise ValueError(f"hinf_norm: unstable system (max Re pole = {ev.real.max():.6g})")
        w_top = 1e6
    w_top = w_top if w_max is None else min(w_max, w_top)
    grid = np.logspace(np.log10(w_min), np.log10(w_top), n_grid)
    if ev.size:
        wn = np.abs(np.log(ev[ev != 0]) / s.dt) if discrete else np.abs(ev)
        wn = wn[(wn > w_min) & (wn < w_top)]
        grid = np.unique(np.concatenate([grid, wn, wn * 0.999, wn * 1.001, [w_top]]))
    ev_f = FrequencyEvaluator(s)
    if not ev_f.modal:
        try:  # a balanced realization usually has well-conditioned eigenvectors (fast modal path)
            ev_b = FrequencyEvaluator(minimal_balanced(s, rtol=1e-14))
            if ev_b.modal:
                ev_f = ev_b
        except (ValueError, np.linalg.LinAlgError):
            pass
    vals = ev_f.sigma_max(grid)
    best = float(vals.max())
    wbest = float(grid[vals.argmax()])
    peaks = [
        k
        for k in range(len(vals))
        if (k == 0 or vals[k] >= vals[k - 1]) and (k == len(vals) - 1 or vals[k] >= vals[k + 1])
    ]
    peaks = sorted(peaks, key=lambda k: -vals[k])[:3]
    for k in peaks:
        lo = grid[max(k - 1, 0)]
        hi = grid[min(k + 1, len(grid) - 1)]
        wk, vk = _golden_max(lambda x: float(ev_f.sigma_max([x])[0]), lo, hi)
        if vk > best:
            best, wbest = vk, wk
    return best, wbest


def _golden_max(f, lo, hi, iters: int = 30):
    g = (np.sqrt(5) - 1) / 2
    a, b = np.log(lo), np.log(hi)
    c = b - g * (b - a)
    d = a + g * (b - a)
    fc, fd = f(np.exp(c)), f(np.exp(d))
    for _ in range(iters):
        if fc > fd:
            b, d, fd = d, c, fc
            c = b - g * (b - a)
            fc = f(np.exp(c))
        else:
            a, c, fc = c, d, fd
            d = a + g * (b - a)
            fd = f(np.exp(d))
        if b - a < 1e-10:
            break
    x = np.exp((a + b) / 2)
    return x, max(f(x), fc, fd)


def is_stable(sys, margin: float = 0.0) -> bool:
    """All poles strictly in the open left half plane (continuous) or unit disc (discrete)."""
    s = control.ss(sys)
    if s.nstates == 0:
        return True
    ev = np.linalg.eigvals(s.A)
    if s.isdtime(strict=True):
        return bool(np.abs(ev).max() < 1 - margin)
    return bool(ev.real.max() < -margin)
