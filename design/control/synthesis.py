"""H-infinity synthesis with verified gamma: generalized plants, rank checks, bisection on sb10ad.

``control.hinfsyn`` calls SLICOT ``sb10ad`` with an initial gamma of 1e100 and trusts the gamma
SLICOT's own bisection returns (python-control issue #152). On the elastic-joint plants that gamma
can be far below the true closed-loop norm (controller poles near 1e10 rad/s), and SLICOT's
bisection can stop at an infeasible gamma. :func:`synthesize` therefore bisects itself: for each
trial gamma it asks ``sb10ad`` for the central suboptimal controller (``job=4``), closes the loop,
checks the closed-loop eigenvalues and evaluates the H-infinity norm independently
(:func:`design.analysis.lti.hinf_norm`, a dense sweep with refinement). A gamma counts as achieved only if
the closed loop is stable and its verified norm is <= gamma (1 + ``verify_tolerance``).
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np
from slycot import sb10ad

from design.analysis.lti import balanced_ss, hinf_norm


@dataclass(frozen=True)
class Synthesis:
    """Result of :func:`synthesize`.

    Attributes
    ----------
    controller : control.StateSpace
        Continuous controller K(s), u = K y.
    closed_loop : control.StateSpace
        Lower LFT F_l(P, K) from w to z.
    gamma : float
        Smallest gamma level achieved by the bisection.
    gamma_verified : float
        Independent H-infinity norm of ``closed_loop`` (<= gamma (1 + tol)).
    iterations : int
        Number of sb10ad calls.
    """

    controller: control.StateSpace
    closed_loop: control.StateSpace
    gamma: float
    gamma_verified: float
    iterations: int


def check_regularity(P: control.StateSpace, nmeas: int, ncon: int, names=("W2", "measurement")) -> None:
    """Raise ``ValueError`` unless D12 has full column rank and D21 full row rank (assumption A2).

    ``names`` says which weight / signal is to blame for D12 and D21 respectively (e.g. a strictly
    proper control weight W2 makes D12 zero: ``hinfsyn`` then never returns).
    """
    D = np.asarray(P.D, dtype=float)
    nz = D.shape[0] - nmeas
    nw = D.shape[1] - ncon
    if nz < ncon or nw < nmeas:
        raise ValueError(
            f"generalized plant too small: {nz} outputs z for {ncon} controls, "
            f"{nw} inputs w for {nmeas} measurements"
        )
    d12 = D[:nz, nw:]
    d21 = D[nz:, :nw]
    scale = max(1.0, np.abs(D).max())
    if np.linalg.matrix_rank(d12, tol=1e-12 * scale) < ncon:
        raise ValueError(
            f"D12 = {d12.ravel()} is rank deficient: {names[0]} must be biproper "
            "(nonzero high-frequency gain)"
        )
    if np.linalg.matrix_rank(d21, tol=1e-12 * scale) < nmeas:
        raise ValueError(
            f"D21 = {d21.ravel()} is rank deficient: {names[1]} must see the exogenous input "
            "directly (add measurement noise)"
        )


def lower_lft(P: control.StateSpace, K: control.StateSpace, nmeas: int, ncon: int) -> control.StateSpace:
    """F_l(P, K) for P with D22 = 0 (checked): z = P11 w + P12 u, y = P21 w, u = K y."""
    A, B, C, D = (np.asarray(m, dtype=float) for m in (P.A, P.B, P.C, P.D))
    nz = C.shape[0] - nmeas
    nw = B.shape[1] - ncon
    B1, B2 = B[:, :nw], B[:, nw:]
    C1, C2 = C[:nz], C[nz:]
    D11, D12, D21, D22 = D[:nz, :nw], D[:nz, nw:], D[nz:, :nw], D[nz:, nw:]
    if np.any(D22 != 0):
        raise ValueError("lower_lft requires D22 = 0")
    Ak, Bk, Ck, Dk = (np.asarray(m, dtype=float) for m in (K.A, K.B, K.C, K.D))
    nk = Ak.shape[0]
    Acl = np.block([[A + B2 @ Dk @ C2, B2 @ Ck], [Bk @ C2, Ak]]) if nk else A + B2 @ Dk @ C2
    Bcl = np.vstack([B1 + B2 @ Dk @ D21, Bk @ D21]) if nk else B1 + B2 @ Dk @ D21
    Ccl = np.hstack([C1 + D12 @ Dk @ C2, D12 @ Ck]) if nk else C1 + D12 @ Dk @ C2
    Dcl = D11 + D12 @ Dk @ D21
    return control.ss(Acl, Bcl, Ccl, Dcl)


def _attempt(P, nmeas, ncon, gamma, n_grid):
    """Central controller at ``gamma``; (controller, closed loop, verified norm) or None."""
    n = P.nstates
    m = P.ninputs
    p = P.noutputs
    try:
        out = sb10ad(n, m, p, ncon, nmeas, gamma, P.A, P.B, P.C, P.D, job=4)
    except Exception:  # slycot raises SlycotArithmeticError / ValueError for an infeasible gamma
        return None
    K = control.ss(out[1], out[2], out[3], out[4])
    if not np.all(np.isfinite(K.A)) or not np.all(np.isfinite(K.C)):
        return None
    cl = lower_lft(P, K, nmeas, ncon)
    ev = np.linalg.eigvals(cl.A)
    if ev.real.max() >= -1e-9:
        return None
    try:
        norm = float(control.linfnorm(cl)[0]) if n_grid <= 400 else hinf_norm(cl, n_grid=n_grid)[0]
    except Exception:
        norm = hinf_norm(cl, n_grid=n_grid)[0]
    return K, cl, norm


def _first_achieved(P, nmeas, ncon, gamma_start, gamma_max, growth, verify_tolerance, names):
    """Trial levels gamma_start growth^k, k = 0, 1, ..., until one is achieved (stable closed
    loop, verified norm <= gamma (1 + ``verify_tolerance``)).

    Returns ``(best, lo, iterations)``: ``best`` = (gamma, :func:`_attempt` result) of the
    achieved level, ``lo`` the last level not achieved (0.0 if ``gamma_start`` was). Raises
    ``ValueError`` above ``gamma_max``.
    """
    iters = 0
    best = None
    g = float(gamma_start)
    lo = 0.0
    while best is None:
        iters += 1
        res = _attempt(P, nmeas, ncon, g, 400)
        if res is not None and res[2] <= g * (1 + verify_tolerance):
            best = (g, res)
            break
        lo = g
        g *= growth
        if g > gamma_max:
            raise ValueError(
                f"no stabilizing H-infinity controller with gamma <= {gamma_max:g}; "
                f"the weights ({names[0]} and the performance weight) are incompatible"
            )
    return best, lo, iters


def _search_below(P, nmeas, ncon, best, growth, verify_tolerance):
    """The start was achieved: levels best_gamma / growth^k, k = 1, 2, ..., until one is not.

    Returns ``(hi, lo, best, iterations)``: the lowest achieved level, the first level not
    achieved below it, and the achieved level's (gamma, :func:`_attempt` result).
    """
    iters = 0
    hi = best[0]
    lo = max(hi / growth, 1e-12)
    while True:
        iters += 1
        res = _attempt(P, nmeas, ncon, lo, 400)
        if res is None or res[2] > lo * (1 + verify_tolerance):
            break
        hi, best = lo, (lo, res)
        lo /= growth
    return hi, lo, best, iters


def _bisect_gamma(P, nmeas, ncon, hi, lo, best, tolerance, verify_tolerance):
    """Bisection at the geometric mean of [lo, hi] until hi / lo <= 1 + ``tolerance``.

    Returns ``(best, iterations)``, ``best`` = (gamma, :func:`_attempt` result) of the lowest
    achieved level.
    """
    iters = 0
    while hi / lo > 1 + tolerance:
        mid = np.sqrt(hi * lo)
        iters += 1
        res = _attempt(P, nmeas, ncon, mid, 400)
        if res is not None and res[2] <= mid * (1 + verify_tolerance):
            hi, best = mid, (mid, res)
        else:
            lo = mid
    return best, iters


def _verify_dense(P, nmeas, ncon, best, tolerance, verify_tolerance, gamma_max):
    """Final dense verification of ``best`` = (gamma, :func:`_attempt` result); the level steps up
    by 1 + ``tolerance`` (new central controller) while the dense sweep finds a higher peak.

    Returns ``(K, closed_loop, gamma, verified_norm, iterations)``.
    """
    iters = 0
    gamma, (K, cl, _) = best
    while True:
        norm, _ = hinf_norm(cl, n_grid=3000)
        if norm <= gamma * (1 + verify_tolerance):
            break
        gamma *= 1 + tolerance
        iters += 1
        res = _attempt(P, nmeas, ncon, gamma, 3000)
        if res is not None:
            K, cl, _ = res
        if gamma > gamma_max:
            raise ValueError("gamma verification failed up to gamma_max")
    return K, cl, gamma, norm, iters


def synthesize(
    P: control.StateSpace,
    nmeas: int,
    ncon: int,
    *,
    gamma_start: float = 1.0,
    gamma_max: float = 1e8,
    tolerance: float = 0.01,
    verify_tolerance: float = 0.01,
    names=("W2", "measurement"),
    balance: bool = True,
    growth: float = 4.0,
) -> Synthesis:
    """Suboptimal H-infinity controller with the smallest verified gamma (relative ``tolerance``).

    Parameters
    ----------
    P : control.StateSpace
        Continuous generalized plant, inputs [w, u], outputs [z, y], D22 = 0.
    nmeas, ncon : int
        Numbers of measurements y and controls u.
    gamma_start : float
        First trial gamma; multiplied by 4 until feasible.
    gamma_max : float
        Give up (``ValueError``) above this.
    tolerance : float
        Stop when gamma_hi / gamma_lo < 1 + tolerance.
    verify_tolerance : float
        A level gamma is achieved if the verified closed-loop norm <= gamma (1 + verify_tolerance).
    names : (str, str)
        Weight / signal names used in error messages for D12 and D21.
    balance : bool
        Re-balance P first (Gramian or diagonal scaling, :func:`design.analysis.lti.balanced_ss`).
    growth : float
        Factor (> 1) between trial levels until one is feasible (and below a feasible start).

    Raises
    ------
    ValueError
        Ill-posed plant (rank of D12 / D21) or no stabilizing controller up to ``gamma_max``.
    """
    if P.isdtime(strict=True):
        raise ValueError("synthesize needs a continuous-time generalized plant")
    check_regularity(P, nmeas, ncon, names)
    if not growth > 1.0:
        raise ValueError(f"synthesize: growth must be > 1, got {growth!r}")
    if balance:
        P = balanced_ss(P)
    best, lo, iters = _first_achieved(P, nmeas, ncon, gamma_start, gamma_max, growth, verify_tolerance, names)
    hi = best[0]
    if lo == 0.0:
        # the start was feasible: look below it
        hi, lo, best, n_below = _search_below(P, nmeas, ncon, best, growth, verify_tolerance)
        iters += n_below
    best, n_bisect = _bisect_gamma(P, nmeas, ncon, hi, lo, best, tolerance, verify_tolerance)
    # final dense verification; step up if the dense sweep finds a higher peak
    K, cl, gamma, norm, n_dense = _verify_dense(P, nmeas, ncon, best, tolerance, verify_tolerance, gamma_max)
    return Synthesis(
        controller=K, closed_loop=cl, gamma=float(gamma), gamma_verified=float(norm),
        iterations=iters + n_bisect + n_dense,
    )


def four_block_plant(G, W1, W2, W3) -> control.StateSpace:
    """Generalized plant of Fig. 5 / eq (17): w = [theta_ref, d], u, z = [W1 e, W2 u], y = e.

    e = theta_ref - G (u + W3 d); the closed loop with u = H e is
    [[W1 S, -W1 S G W3], [W2 H S, -W2 T_u W3]] (eq (17)). All blocks SISO, continuous, G strictly
    proper. Returned balanced (diagonal scaling or Gramian balancing).
    """
    G, W1, W2, W3 = (control.ss(x) for x in (G, W1, W2, W3))
    if np.any(G.D != 0):
        raise ValueError("four_block_plant: G must be strictly proper")
    ng, n1, n2, n3 = G.nstates, W1.nstates, W2.nstates, W3.nstates
    og = 0
    o1 = og + ng
    o2 = o1 + n1
    o3 = o2 + n2
    n = o3 + n3
    A = np.zeros((n, n))
    B = np.zeros((n, 3))  # [r, d, u]
    C = np.zeros((3, n))  # [z1, z2, y]
    D = np.zeros((3, 3))
    # plant input v = u + C3 x3 + D3 d
    A[og:o1, og:o1] = G.A
    A[og:o1, o3:n] = G.B @ W3.C
    B[og:o1, [1]] = G.B @ W3.D
    B[og:o1, [2]] = G.B
    # e = r - Cg xg
    A[o1:o2, og:o1] = -W1.B @ G.C
    A[o1:o2, o1:o2] = W1.A
    B[o1:o2, [0]] = W1.B
    A[o2:o3, o2:o3] = W2.A
    B[o2:o3, [2]] = W2.B
    A[o3:n, o3:n] = W3.A
    B[o3:n, [1]] = W3.B
    C[[0], og:o1] = -W1.D @ G.C
    C[[0], o1:o2] = W1.C
    D[0, 0] = W1.D[0, 0]
    C[[1], o2:o3] = W2.C
    D[1, 2] = W2.D[0, 0]
    C[[2], og:o1] = -G.C
    D[2, 0] = 1.0
    return balanced_ss(control.ss(A, B, C, D))


def preview_plant(G, H, Dly, W1, W2) -> control.StateSpace:
    """Generalized plant of Fig. 6: w = theta_ahead, u = u_ff, z = [W1 e, W2 u_tot], y = theta_ahead.

    theta_ref = D theta_ahead, u_tot = H (theta_ref - theta) + u_ff, theta = G u_tot,
    e = theta_ref - theta = S_y (D - G H_ff) theta_ahead once u_ff = H_ff theta_ahead (eq (29)).
    Every block is n x n (n = 1 for the paper's per-joint design; the coupling-aware design passes
    the full G and block-diagonal H, D, W1, W2). Inputs are [theta_ahead (n), u_ff (n)], outputs
    [W1 e (n), W2 u_tot (n), theta_ahead (n)].
    """
    G, H, Dly, W1, W2 = (control.ss(x) for x in (G, H, Dly, W1, W2))
    m = G.ninputs
    for name, blk in (("G", G), ("H", H), ("D", Dly), ("W1", W1), ("W2", W2)):
        if blk.ninputs != m or blk.noutputs != m:
            raise ValueError(f"preview_plant: {name} must be {m} x {m}, got {blk.noutputs} x {blk.ninputs}")
    if np.any(G.D != 0):
        raise ValueError("preview_plant: G must be strictly proper")
    ng, nh, nd, n1, n2 = G.nstates, H.nstates, Dly.nstates, W1.nstates, W2.nstates
    og, oh = 0, ng
    od = oh + nh
    o1 = od + nd
    o2 = o1 + n1
    n = o2 + n2
    w_, u_ = slice(0, m), slice(m, 2 * m)
    # e = Ex x + Ew w ; u_tot = Ux x + Uw w + u
    Ex = np.zeros((m, n))
    Ex[:, og:oh] = -G.C
    Ex[:, od:o1] = Dly.C
    Ew = Dly.D.copy()
    Ux = H.D @ Ex
    Ux[:, oh:od] += H.C
    Uw = H.D @ Ew
    A = np.zeros((n, n))
    B = np.zeros((n, 2 * m))
    A[og:oh] += G.B @ Ux
    A[og:oh, og:oh] += G.A
    B[og:oh, w_] = G.B @ Uw
    B[og:oh, u_] = G.B
    A[oh:od] += H.B @ Ex
    A[oh:od, oh:od] += H.A
    B[oh:od, w_] = H.B @ Ew
    A[od:o1, od:o1] = Dly.A
    B[od:o1, w_] = Dly.B
    A[o1:o2] += W1.B @ Ex
    A[o1:o2, o1:o2] += W1.A
    B[o1:o2, w_] = W1.B @ Ew
    A[o2:n] += W2.B @ Ux
    A[o2:n, o2:n] += W2.A
    B[o2:n, w_] = W2.B @ Uw
    B[o2:n, u_] = W2.B
    C = np.zeros((3 * m, n))
    D = np.zeros((3 * m, 2 * m))
    z1, z2, y_ = slice(0, m), slice(m, 2 * m), slice(2 * m, 3 * m)
    C[z1] = W1.D @ Ex
    C[z1, o1:o2] += W1.C
    D[z1, w_] = W1.D @ Ew
    C[z2] = W2.D @ Ux
    C[z2, o2:n] += W2.C
    D[z2, w_] = W2.D @ Uw
    D[z2, u_] = W2.D
    D[y_, w_] = np.eye(m)
    return control.ss(A, B, C, D)  # blocks already balanced; re-balancing the whole hurt sb10ad
