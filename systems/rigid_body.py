"""Rigid-body terms of a planar serial arm: M_L(q), C(q, dq) dq and tau_G(q) of eq (1).

Two implementations of the same formulas:

* :func:`rigid_terms` is generic in the scalar type (float, ``AutoDiffXd``) and in n. It treats the
  arm as a list of bodies (each link's centre of mass with its inertia, plus the tip payload as a
  point mass on the last link) and builds M_L from the planar Jacobians, C dq from the
  Christoffel symbols (analytic dM/dq) and tau_G from the potential energy.
* :func:`rigid_terms_2link` is the float fast path for n = 2 in scalar ``math`` code (numpy on
  2-vectors costs about 10x per call). :func:`rigid_coefficients_2link` and
  :func:`rigid_terms_2link_batch` are the same expressions, in the same order of operations, on
  arrays with one entry per arm (a batch of arms, :mod:`systems.arm_batch`), split into the
  parameter-only coefficients (evaluated when the parameters change) and the state terms.

Joint 1 is measured from the horizontal, joint i > 1 relative to link i - 1; absolute link angle
phi_k = q_1 + ... + q_k. Gravity acts along -y. SI units.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.math import cos, sin

from systems.arm_parameters import ArmParameters


def _bodies(p: ArmParameters):
    """(link index, mass, distance from the link's joint, inertia about the body's centre)."""
    bodies = [(k, p.masses[k], p.centers_of_mass[k], p.inertias[k]) for k in range(p.n)]
    if p.payload > 0.0:
        bodies.append((p.n - 1, p.payload, p.link_lengths[-1], 0.0))
    return bodies


def _radius(p: ArmParameters, a: int, k: int, c: float) -> float:
    """Lever of link a in the position of a body on link k at distance c along it."""
    return c if a == k else p.link_lengths[a]


def rigid_terms(p: ArmParameters, q, dq):
    """Generic M_L(q) (n x n object/float array), C(q, dq) dq and tau_G(q) (length n).

    Works for float and AutoDiffXd entries in ``q`` and ``dq``; parameters are floats taken from
    ``p`` (a plant whose parameters are AutoDiff would call this with float parameters).
    """
    n = p.n
    phi = [q[0]]
    for i in range(1, n):
        phi.append(phi[-1] + q[i])
    zero = 0.0 * q[0]
    M = np.full((n, n), zero, dtype=object)
    dM = np.full((n, n, n), zero, dtype=object)  # dM[i, j, k] = dM_ij / dq_k
    tau_g = np.full(n, zero, dtype=object)
    g = p.gravity
    for k, m, c, inertia in _bodies(p):
        r = [_radius(p, a, k, c) for a in range(k + 1)]
        for a in range(k + 1):
            for b in range(k + 1):
                cab = cos(phi[a] - phi[b])
                sab = sin(phi[a] - phi[b])
                w = m * r[a] * r[b]
                # body velocity Jacobian column i contains link a iff i <= a
                for i in range(a + 1):
                    for j in range(b + 1):
                        M[i, j] = M[i, j] + w * cab
                        for kk in range(n):
                            s = (1.0 if kk <= a else 0.0) - (1.0 if kk <= b else 0.0)
                            if s != 0.0:
                                dM[i, j, kk] = dM[i, j, kk] - w * sab * s
        for i in range(k + 1):
            for j in range(k + 1):
                M[i, j] = M[i, j] + inertia
        for a in range(k + 1):
            ca = m * g * r[a] * cos(phi[a])
            for i in range(a + 1):
                tau_g[i] = tau_g[i] + ca
    h = np.full(n, zero, dtype=object)
    for i in range(n):
        acc = zero
        for j in range(n):
            for kk in range(n):
                acc = acc + (dM[i, j, kk] - 0.5 * dM[j, kk, i]) * dq[j] * dq[kk]
        h[i] = acc
    if isinstance(q[0], float) or isinstance(q[0], np.floating):
        return M.astype(float), h.astype(float), tau_g.astype(float)
    return M, h, tau_g


def rigid_terms_2link(v, q1, q2, dq1, dq2):
    """Float fast path of :func:`rigid_terms` for n = 2.

    ``v`` is the flat parameter list of :meth:`ArmParameters.to_vector` (Python floats), read
    straight from a Drake Context without building a dataclass. Returns
    ``(m11, m12, m22, h1, h2, g1, g2)``: the entries of M_L, C dq and tau_G.
    """
    a1, a2, b, gravity1, gravity2 = _parameter_sums_2link(v)
    cq2 = math.cos(q2)
    sq2 = math.sin(q2)
    m11 = a1 + a2 + 2.0 * b * cq2
    m12 = a2 + b * cq2
    m22 = a2
    hs = b * sq2
    h1 = -hs * (2.0 * dq1 * dq2 + dq2 * dq2)
    h2 = hs * dq1 * dq1
    c12 = math.cos(q1 + q2)
    g2 = gravity2 * c12
    g1 = gravity1 * math.cos(q1) + g2
    return m11, m12, m22, h1, h2, g1, g2


def _parameter_sums_2link(v):
    """The parameter-only sums of the 2-link M_L and tau_G: a1, a2, b (kg m^2) with
    M_L = [[a1 + a2 + 2 b cos q2, a2 + b cos q2], [., a2]], and the gravity coefficients of joints 1
    and 2 (N m), tau_G = [gravity1 cos q1 + gravity2 cos(q1 + q2), gravity2 cos(q1 + q2)].

    ``v`` holds the entries of :meth:`ArmParameters.to_vector`: Python floats, or rows of one entry
    per arm (numpy arrays).
    """
    l1, l2, m1, m2, c1, c2, i1, i2 = v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7]
    mp = v[16]
    g = v[17]
    a2 = m2 * c2 * c2 + mp * l2 * l2 + i2
    b = m2 * l1 * c2 + mp * l1 * l2
    a1 = m1 * c1 * c1 + i1 + (m2 + mp) * l1 * l1
    return a1, a2, b, (m1 * c1 + (m2 + mp) * l1) * g, (m2 * c2 + mp * l2) * g


def rigid_coefficients_2link(v) -> np.ndarray:
    """Parameter-only sums of :func:`rigid_terms_2link` for a batch of 2-link arms.

    ``v`` is (18, N): row i is entry i of :meth:`ArmParameters.to_vector` for the N arms. Returns
    (6, N) rows [a1 + a2, 2 b, a2, b, gravity coefficient of joint 1, of joint 2] (kg m^2, N m),
    each computed exactly as :func:`rigid_terms_2link` computes it.
    """
    a1, a2, b, gravity1, gravity2 = _parameter_sums_2link(v)
    return np.stack([a1 + a2, 2.0 * b, a2, b, gravity1, gravity2])


def rigid_terms_2link_batch(c, q1, q2, dq1, dq2):
    """:func:`rigid_terms_2link` for a batch of arms, element-wise (arrays of one entry per arm).

    ``c`` holds the rows of :func:`rigid_coefficients_2link` (at least its six); the angles (rad)
    and velocities (rad/s) are arrays of N. Returns ``(m11, m12, m22, h1, h2, g1, g2)`` as arrays,
    bit for bit those of the scalar function per arm where numpy's cos and sin equal ``math``'s
    (checked by tests/systems/test_batched_arms.py).
    """
    cq2 = np.cos(q2)
    sq2 = np.sin(q2)
    m11 = c[0] + c[1] * cq2
    m12 = c[2] + c[3] * cq2
    m22 = c[2]
    hs = c[3] * sq2
    h1 = -hs * (2.0 * dq1 * dq2 + dq2 * dq2)
    h2 = hs * dq1 * dq1
    g2 = c[5] * np.cos(q1 + q2)
    g1 = c[4] * np.cos(q1) + g2
    return m11, m12, m22, h1, h2, g1, g2


def potential_energy(p: ArmParameters, q) -> float:
    """Gravitational potential energy of the links and payload (zero at y = 0), J."""
    phi = np.cumsum(np.asarray(q, dtype=float))
    v = 0.0
    for k, m, c, _ in _bodies(p):
        y = sum(_radius(p, a, k, c) * math.sin(phi[a]) for a in range(k + 1))
        v += m * p.gravity * y
    return v


def tip_position(p: ArmParameters, q):
    """Tip (end of the last link) position (x, y), m. Generic in the scalar type."""
    x = 0.0 * q[0]
    y = 0.0 * q[0]
    phi = 0.0 * q[0]
    for i in range(p.n):
        phi = phi + q[i]
        x = x + p.link_lengths[i] * cos(phi)
        y = y + p.link_lengths[i] * sin(phi)
    return x, y
