"""Inverse of the elastic-joint model, eqs (1)-(2): theta_d and tau_d from q_d and its derivatives.

From eq (1) with tau_fa = F_v dq,

    theta_d = q_d + K^-1 f,   f = M_L(q_d) ddq_d + C(q_d, dq_d) dq_d + tau_G(q_d) + F_v dq_d,

and from eq (2) with tau_fm = F_vm dtheta,

    tau_d = J ddtheta_d + F_vm dtheta_d + K (theta_d - q_d).

ddtheta_d needs d^2 f / dt^2, hence q_d up to its 4th derivative and the first two time derivatives
of M_L, C dq and tau_G along the trajectory. They are propagated exactly by truncated Taylor
arithmetic ("jets": value, first and second time derivative) through the closed-form two-link
terms of :func:`systems.rigid_body.rigid_terms_2link`, in scalar ``math`` code (evaluated once per
4 ms sample). Only n = 2 is implemented; other n raise ``ValueError``.

Parameters come as the flat list of :meth:`ArmParameters.to_vector` (what a Context holds).
"""

from __future__ import annotations

import math

from systems.arm_parameters import ArmParameters
from systems.rigid_body import rigid_terms_2link


def _mul(a, b):
    return (a[0] * b[0], a[1] * b[0] + a[0] * b[1], a[2] * b[0] + 2.0 * a[1] * b[1] + a[0] * b[2])


def _add(*terms):
    a0 = a1 = a2 = 0.0
    for t in terms:
        a0 += t[0]
        a1 += t[1]
        a2 += t[2]
    return (a0, a1, a2)


def _scale(k, a):
    return (k * a[0], k * a[1], k * a[2])


def _cos(a):
    c, s = math.cos(a[0]), math.sin(a[0])
    return (c, -s * a[1], -c * a[1] * a[1] - s * a[2])


def _sin(a):
    c, s = math.cos(a[0]), math.sin(a[0])
    return (s, c * a[1], -s * a[1] * a[1] + c * a[2])


def check_two_link(params: ArmParameters) -> None:
    """Raise ``ValueError`` unless ``params`` is a two-link arm (the implemented case)."""
    if params.n != 2:
        raise ValueError(f"the inverse elastic model is implemented for n = 2 joints, got n = {params.n}")


def link_force_jets(v, d):
    """Jets (f_i, df_i/dt, d^2 f_i/dt^2) of f = M_L ddq + C dq + tau_G + F_v dq, i = 1, 2.

    Parameters
    ----------
    v : sequence of float
        Flat parameter vector (:meth:`ArmParameters.to_vector`), n = 2.
    d : sequence
        ``[q, dq, ddq, d3q, d4q]`` (rad, rad/s^k), each of length 2.
    """
    l1, m1, m2, c1, c2, i1, i2 = v[0], v[2], v[3], v[4], v[5], v[6], v[7]
    l2 = v[1]
    mp, g = v[16], v[17]
    a2 = m2 * c2 * c2 + mp * l2 * l2 + i2
    b = m2 * l1 * c2 + mp * l1 * l2
    a1 = m1 * c1 * c1 + i1 + (m2 + mp) * l1 * l1
    q1 = (d[0][0], d[1][0], d[2][0])
    q2 = (d[0][1], d[1][1], d[2][1])
    dq1 = (d[1][0], d[2][0], d[3][0])
    dq2 = (d[1][1], d[2][1], d[3][1])
    ddq1 = (d[2][0], d[3][0], d[4][0])
    ddq2 = (d[2][1], d[3][1], d[4][1])
    c2j = _cos(q2)
    s2j = _sin(q2)
    m11 = _add((a1 + a2, 0.0, 0.0), _scale(2.0 * b, c2j))
    m12 = _add((a2, 0.0, 0.0), _scale(b, c2j))
    hs = _scale(b, s2j)
    h1 = _scale(-1.0, _mul(hs, _add(_scale(2.0, _mul(dq1, dq2)), _mul(dq2, dq2))))
    h2 = _mul(hs, _mul(dq1, dq1))
    g2 = _scale((m2 * c2 + mp * l2) * g, _cos(_add(q1, q2)))
    g1 = _add(_scale((m1 * c1 + (m2 + mp) * l1) * g, _cos(q1)), g2)
    f1 = _add(_mul(m11, ddq1), _mul(m12, ddq2), h1, g1, _scale(v[12], dq1))
    f2 = _add(_mul(m12, ddq1), _scale(a2, ddq2), h2, g2, _scale(v[13], dq2))
    return f1, f2


def motor_reference(v, d):
    """theta_d, dtheta_d, ddtheta_d (each a 2-tuple; rad, rad/s, rad/s^2) from eq (1)."""
    f1, f2 = link_force_jets(v, d)
    k1, k2 = v[10], v[11]
    theta = (d[0][0] + f1[0] / k1, d[0][1] + f2[0] / k2)
    dtheta = (d[1][0] + f1[1] / k1, d[1][1] + f2[1] / k2)
    ddtheta = (d[2][0] + f1[2] / k1, d[2][1] + f2[2] / k2)
    return theta, dtheta, ddtheta


def nominal_torque(v, d):
    """theta_d (rad) and the nominal torque tau_d (N m) of eq (2), each a 2-tuple."""
    theta, dtheta, ddtheta = motor_reference(v, d)
    j1, j2, fm1, fm2, k1, k2 = v[8], v[9], v[14], v[15], v[10], v[11]
    tau = (
        j1 * ddtheta[0] + fm1 * dtheta[0] + k1 * (theta[0] - d[0][0]),
        j2 * ddtheta[1] + fm2 * dtheta[1] + k2 * (theta[1] - d[0][1]),
    )
    return theta, tau


def link_angles_to_motor_angles(v, d):
    """theta_d only (2-tuple, rad) from eq (1), without derivative jets (cheaper than
    :func:`motor_reference`)."""
    (q1, q2), (dq1, dq2), (a1, a2) = d[0], d[1], d[2]
    m11, m12, m22, h1, h2, g1, g2 = rigid_terms_2link(v, q1, q2, dq1, dq2)
    f1 = m11 * a1 + m12 * a2 + h1 + g1 + v[12] * dq1
    f2 = m12 * a1 + m22 * a2 + h2 + g2 + v[13] * dq2
    return (q1 + f1 / v[10], q2 + f2 / v[11])
