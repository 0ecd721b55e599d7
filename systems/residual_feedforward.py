"""The nonlinear remainder of the compensated arm's inverse: what a linear H_ff cannot supply.

Under eq (4), tau = M_hat(theta) u + H_hat(theta, dtheta), the input that makes the elastic arm of
eqs (1)-(2) follow the motor reference theta_d exactly is

    u*(t) = M_hat(theta_d)^-1 [J ddtheta_d + F_vm dtheta_d + K (theta_d - q_d) - H_hat(theta_d, dtheta_d)],

with q_d the link motion and theta_d from eq (1). The preview H_ff is linear: at best it applies
the linear inverse of G_0, the linearization of the same map at rest at the configuration q_0 of
G_0,

    u_lin(t) = u_0 + J_u [ddtheta_d, dtheta_d, theta_d - theta_0, q_lin - q_0],

where q_lin is the link motion the *linearized* link dynamics (eq (1) at q_0) give for theta_d.
This system outputs the difference u_res = u* - u_lin, which is second order in the motion (it
vanishes with its first derivative at rest), so that u = H_fb e + H_ff theta_ahead + u_res. The
linear design is untouched; the remainder removes the products of deflection and motion that no
LTI H_ff represents (docs/design.md, "Nonlinear remainder feedforward").

q_lin = q_d + dq, where dq obeys the linearized link dynamics driven by the nonlinear part of the
motor reference, n = theta_d - theta_0 - J_theta [q_d - q_0, dq_d, ddq_d]:

    ddq_dq = A_q dq + A_v d(dq)/dt + B n     (the Jacobians of eq (1)'s link acceleration at rest).

The 2n states of dq live in the Context's discrete state, advanced at Ts by the exact ZOH
discretization with n held at its mid-sample value; an initialization event starts them at the
static solution of the motion's first configuration. u_res is evaluated for the mid-sample time
t + Ts/2 (the torque it feeds is held over [t, t + Ts)), dq extrapolated to it by Ts/2 times its
rate (without that, joint 2's experiment-1 error on the built-in arm is 2.96e-5 rad instead of
the 2.44e-5 of the exact continuous computation; tests/systems/test_residual_feedforward.py).
The Jacobians are central differences of the closed-form terms (step 1e-6), recomputed in a
cache entry whenever the Context's parameters (the estimated arm) change. SI units: rad, rad/s^2
(u). Only n = 2 is implemented, as for :mod:`systems.inverse_elastic_model`.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer

from systems.arm_parameters import ArmParameters
from systems.discrete_lti import check_period
from systems.elastic_joint_plant import store_estimate, stored_estimate
from systems.inverse_elastic_model import check_two_link, link_angles_to_motor_angles, motor_reference
from systems.references import LinkMotion
from systems.rigid_body import rigid_terms_2link

STEP = 1e-6
"""Central-difference step of the rest Jacobians (rad and rad/s^k; the terms are smooth and of
order 1-100, so the truncation error ~STEP^2 is far below the remainder's 1e-3 relative size)."""


def _compensated_input(v, x) -> np.ndarray:
    """u of eq (4) that produces the torque of eq (2) for x = [ddtheta, dtheta, theta, q] (8)."""
    a1, a2, w1, w2, t1, t2, q1, q2 = (float(e) for e in x)
    m11, m12, m22, h1, h2, g1, g2 = rigid_terms_2link(v, t1, t2, w1, w2)
    b1 = v[8] * a1 + v[14] * w1 + v[10] * (t1 - q1) - h1 - g1
    b2 = v[9] * a2 + v[15] * w2 + v[11] * (t2 - q2) - h2 - g2
    a11, a22 = m11 + v[8], m22 + v[9]
    det = a11 * a22 - m12 * m12
    return np.array([(a22 * b1 - m12 * b2) / det, (a11 * b2 - m12 * b1) / det])


def _link_acceleration(v, z) -> np.ndarray:
    """ddq of eq (1) for z = [q, dq, theta] (6): M_L(q) ddq = K (theta - q) - C dq - tau_G - F_v dq."""
    q, dq, th = z[0:2], z[2:4], z[4:6]
    m11, m12, m22, h1, h2, g1, g2 = rigid_terms_2link(v, q[0], q[1], dq[0], dq[1])
    b1 = v[10] * (th[0] - q[0]) - h1 - g1 - v[12] * dq[0]
    b2 = v[11] * (th[1] - q[1]) - h2 - g2 - v[13] * dq[1]
    det = m11 * m22 - m12 * m12
    return np.array([(m22 * b1 - m12 * b2) / det, (m11 * b2 - m12 * b1) / det])


def _object_value():
    return AbstractValue.Make(object())


def _jacobian(f, x0) -> np.ndarray:
    cols = []
    for k in range(x0.size):
        e = np.zeros(x0.size)
        e[k] = STEP
        cols.append((f(x0 + e) - f(x0 - e)) / (2.0 * STEP))
    return np.column_stack(cols)


class NonlinearResidualFeedforward(LeafSystem):
    """u_res = u* - u_lin of the module docstring, from the link motion and the estimated arm.

    Parameters
    ----------
    motion : LinkMotion
        The desired link motion q_d (rad), as for the loop's reference source.
    estimate : ArmParameters
        The arm known to eq (4) and the reference (numeric parameter 0; changeable in the Context).
    sample_time : float
        Ts, s (> 0).
    configuration : sequence of float, optional
        q_0, rad: where G_0 (and so the H_ff) was designed; default the nominal (0, 0).

    Ports
    -----
    Output ``u_residual`` (rad/s^2, n); no inputs.
    """

    def __init__(self, motion: LinkMotion, estimate: ArmParameters, sample_time: float,
                 configuration=None):
        super().__init__()
        if not isinstance(motion, LinkMotion):
            raise TypeError(f"motion must be a LinkMotion, got {type(motion).__name__}")
        if not isinstance(estimate, ArmParameters):
            raise TypeError(f"estimate must be ArmParameters, got {type(estimate).__name__}")
        check_two_link(estimate)
        if motion.n != estimate.n:
            raise ValueError(f"motion has {motion.n} joints, estimate has {estimate.n}")
        self._ts = check_period("sample_time", sample_time)
        n = estimate.n
        q0 = np.zeros(n) if configuration is None else np.asarray(configuration, dtype=float).ravel()
        if q0.size != n or not np.all(np.isfinite(q0)):
            raise ValueError(f"configuration must be {n} finite angles (rad), got {configuration!r}")
        self._n, self._q0, self._motion = n, q0, motion
        self.DeclareNumericParameter(BasicVector(estimate.to_vector()))
        # derived values, recomputed by Drake when their prerequisites change (no state)
        self._derived = self.DeclareCacheEntry(
            "rest_jacobians", ValueProducer(allocate=_object_value, calc=self._derive),
            {self.all_parameters_ticket()})
        self._mid = self.DeclareCacheEntry(
            "mid_sample_terms", ValueProducer(allocate=_object_value, calc=self._mid_terms),
            {self.time_ticket(), self.all_parameters_ticket()})
        self._x = self.DeclareDiscreteState(2 * n)
        self.DeclarePeriodicDiscreteUpdateEvent(self._ts, 0.0, self._update)
        self.DeclareInitializationDiscreteUpdateEvent(self._initialize)
        self.DeclareVectorOutputPort(
            "u_residual", n, self._calc,
            {self.time_ticket(), self.all_parameters_ticket(), self.discrete_state_ticket(self._x)})
        self.set_name("residual_feedforward")

    @property
    def n(self) -> int:
        """Number of joints."""
        return self._n

    def set_estimate(self, context, estimate: ArmParameters) -> None:
        """Store a different estimated arm in ``context`` (this system's own context)."""
        store_estimate(context, estimate, self._n)

    def get_estimate(self, context) -> ArmParameters:
        return stored_estimate(context, self._n)

    def linearization(self, context) -> dict:
        """The rest point and Jacobians of the estimate in ``context`` (this system's own), as the
        output uses them: ``v`` (the estimate's parameter vector), ``theta0``, ``u0``, ``J_u``
        (n x 4n, over [ddtheta, dtheta, theta, q]), ``J_theta_rows`` (n x 3n, over [q - q_0, dq,
        ddq]), ``rest`` (the rest point of J_u), the filter's ``A``, ``B`` and their ZOH ``Ad``,
        ``Bd`` (SI units, rad and rad/s^k)."""
        return self._derived.Eval(context)

    def _derive(self, context, value) -> None:
        """Rest point and Jacobians of the estimate in ``context`` (the cache entry's value)."""
        v = context.get_numeric_parameter(0).get_value().tolist()
        n, q0, ts = self._n, self._q0, self._ts
        zero = [0.0] * n
        th0 = np.array(link_angles_to_motor_angles(v, [list(q0), zero, zero]))
        x0 = np.concatenate([np.zeros(2 * n), th0, q0])
        u0 = _compensated_input(v, x0)
        J_u = _jacobian(lambda x: _compensated_input(v, x), x0)

        def motor(d):
            return np.array(link_angles_to_motor_angles(v, [list(d[0:2]), list(d[2:4]), list(d[4:6])]))

        J_th = _jacobian(motor, np.concatenate([q0, np.zeros(2 * n)]))
        J_l = _jacobian(lambda z: _link_acceleration(v, z), np.concatenate([q0, np.zeros(n), th0]))
        A = np.block([[np.zeros((n, n)), np.eye(n)], [J_l[:, :n], J_l[:, n:2 * n]]])
        B = np.vstack([np.zeros((n, n)), J_l[:, 2 * n:]])
        # exact ZOH discretization: expm([[A, B], [0, 0]] Ts) = [[Ad, Bd], [0, I]]
        E = scipy.linalg.expm(np.block([[A, B], [np.zeros((n, 3 * n))]]) * ts)
        value.set_value({
            "v": v, "theta0": th0.tolist(), "u0": u0.tolist(), "J_u": J_u, "J_u_rows": J_u.tolist(),
            "J_theta_rows": J_th.tolist(), "rest": x0.tolist(),
            "Ad": E[:2 * n, :2 * n], "Bd": E[:2 * n, 2 * n:], "A": A, "B": B,
        })

    def _terms(self, d, t: float):
        """(r, nl): u* - u_0 - J_u [.. q_d - q_0] and the nonlinear part n of theta_d, at time t.

        Scalar code on Python floats (numpy on 2-vectors costs ~3x per sample here)."""
        jet = self._motion.derivatives(t)
        th, dth, ddth = motor_reference(d["v"], jet)
        q = jet[0]
        x = (ddth[0], ddth[1], dth[0], dth[1], th[0], th[1], q[0], q[1])
        u = _compensated_input(d["v"], x)
        rest, ju = d["rest"], d["J_u_rows"]
        dx = [a - b for a, b in zip(x, rest, strict=True)]
        r = np.array([u[i] - d["u0"][i] - sum(j * e for j, e in zip(ju[i], dx, strict=True)) for i in (0, 1)])
        q0 = self._q0
        link = (q[0] - q0[0], q[1] - q0[1], jet[1][0], jet[1][1], jet[2][0], jet[2][1])
        jt = d["J_theta_rows"]
        nl = np.array([th[i] - d["theta0"][i] - sum(j * e for j, e in zip(jt[i], link, strict=True))
                       for i in (0, 1)])
        return r, nl

    def _mid_terms(self, context, value) -> None:
        """(r, n) of :meth:`_terms` at t + Ts/2 (cached: the update and the output share it)."""
        value.set_value(self._terms(self._derived.Eval(context), context.get_time() + 0.5 * self._ts))

    def _rest_filter_state(self, context) -> np.ndarray:
        """The filter state at rest for the configuration at the context's time: static dq."""
        d = self._derived.Eval(context)
        _, nl = self._mid.Eval(context)
        return -np.linalg.solve(d["A"], d["B"] @ nl)

    def rest_output(self, context) -> np.ndarray:
        """u_residual at the context's time with the filter at rest (what the output is right
        after the initialization event), rad/s^2: the closed loop subtracts it from the input
        the controller's integrators hold, so that a motion starting away from q_0 starts at rest."""
        d = self._derived.Eval(context)
        r, _ = self._mid.Eval(context)
        return r - d["J_u"][:, 3 * self._n:] @ self._rest_filter_state(context)[: self._n]

    def _initialize(self, context, discrete_state) -> None:
        discrete_state.get_mutable_vector(self._x).SetFromVector(self._rest_filter_state(context))

    def _update(self, context, discrete_state) -> None:
        d = self._derived.Eval(context)
        _, nl = self._mid.Eval(context)
        x = context.get_discrete_state(self._x).value()
        discrete_state.get_mutable_vector(self._x).SetFromVector(d["Ad"] @ x + d["Bd"] @ nl)

    def _calc(self, context, output) -> None:
        d = self._derived.Eval(context)
        r, _ = self._mid.Eval(context)
        x = context.get_discrete_state(self._x).value()
        dq = x[: self._n] + 0.5 * self._ts * x[self._n:]  # at mid-sample, as r
        output.SetFromVector(r - d["J_u"][:, 3 * self._n:] @ dq)
