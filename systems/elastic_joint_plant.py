"""The elastic-joint arm of eqs (1)-(2) as a Drake system.

State x = [q, theta, dq, dtheta] (rad, rad/s), n = number of joints:

    M_L(q) ddq + C(q, dq) dq + tau_G(q) + F_v dq + K (q - theta) = tau_dist      (1)
    J ddtheta + F_vm dtheta + K (theta - q) = tau                                (2)

tau_dist is an optional torque on the links (joint side), zero when unconnected. The physical
parameters (an :class:`~systems.arm_parameters.ArmParameters`) are a numeric parameter of the
Context, so a Monte Carlo sweep changes a Context instead of rebuilding the system.
"""

from __future__ import annotations

import numpy as np
from pydrake.autodiffutils import AutoDiffXd, ExtractValue
from pydrake.systems.framework import BasicVector_, ContinuousStateIndex, LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from systems.arm_parameters import ArmParameters
from systems.rigid_body import rigid_terms, rigid_terms_2link, tip_position


def _as_float_parameters(vector, n: int) -> ArmParameters:
    values = np.asarray(vector)
    if values.dtype == object:
        values = ExtractValue(values.reshape(-1, 1)).ravel()
    return ArmParameters.from_vector(values, n)


@TemplateSystem.define("ElasticJointPlant_", T_list=(float, AutoDiffXd))
def ElasticJointPlant_(T):
    """Scalar-type template of :class:`ElasticJointPlant` (float and AutoDiffXd)."""

    class Impl(LeafSystem_[T]):
        """Elastic-joint arm, eqs (1)-(2), with viscous friction.

        Parameters
        ----------
        params : ArmParameters
            Default physical parameters, stored in the Context (numeric parameter 0); change them
            with :meth:`set_arm_parameters`.

        Ports
        -----
        Inputs ``motor_torque`` (tau, N m, after the reduction) and ``joint_disturbance_torque``
        (N m on the links, optional). Outputs ``motor_angle`` (theta, rad: the only measurement of
        a real robot), ``motor_velocity`` (rad/s), ``link_angle`` (q, rad), ``state`` (2n + 2n)
        and ``tip_position`` (x, y in m).
        """

        def _construct(self, params: ArmParameters, converter=None):
            LeafSystem_[T].__init__(self, converter)
            if not isinstance(params, ArmParameters):
                raise TypeError(f"params must be ArmParameters, got {type(params).__name__}")
            n = params.n
            self._n = n
            self._default_params = params
            self._fast = T is float and n == 2
            self.DeclareNumericParameter(BasicVector_[T](params.to_vector()))
            self.DeclareContinuousState(2 * n, 2 * n, 0)  # positions [q, theta], velocities [dq, dtheta]
            self._tau = self.DeclareVectorInputPort("motor_torque", n)
            self._dist = self.DeclareVectorInputPort("joint_disturbance_torque", n)
            xc = {self.xc_ticket()}
            self.DeclareVectorOutputPort("motor_angle", n, self._calc_motor_angle, xc)
            self.DeclareVectorOutputPort("motor_velocity", n, self._calc_motor_velocity, xc)
            self.DeclareVectorOutputPort("link_angle", n, self._calc_link_angle, xc)
            # the full state is copied in C++ (no Python callback): diagrams that need theta and
            # dtheta at every derivative evaluation split it with a Demultiplexer
            self.DeclareStateOutputPort("state", ContinuousStateIndex(0))
            self.DeclareVectorOutputPort(
                "tip_position", 2, self._calc_tip, {self.xc_ticket(), self.all_parameters_ticket()}
            )

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other._default_params, converter=converter)

        # ----- parameters -----
        @property
        def n(self) -> int:
            """Number of joints."""
            return self._n

        def default_arm_parameters(self) -> ArmParameters:
            """Parameters a new Context starts with."""
            return self._default_params

        def get_arm_parameters(self, context) -> ArmParameters:
            """The parameters held in ``context``."""
            return _as_float_parameters(context.get_numeric_parameter(0).get_value(), self._n)

        def set_arm_parameters(self, context, params: ArmParameters) -> None:
            """Store ``params`` in ``context`` (same n as at construction)."""
            if not isinstance(params, ArmParameters):
                raise TypeError(f"params must be ArmParameters, got {type(params).__name__}")
            if params.n != self._n:
                raise ValueError(f"params has n={params.n} joints, this plant has {self._n}")
            context.get_mutable_numeric_parameter(0).SetFromVector(params.to_vector())

        def set_state(self, context, q, theta, dq=None, dtheta=None) -> None:
            """Set [q, theta, dq, dtheta] in ``context`` (velocities default to zero)."""
            n = self._n
            dq = np.zeros(n) if dq is None else dq
            dtheta = np.zeros(n) if dtheta is None else dtheta
            x = np.concatenate([np.asarray(v, dtype=float).reshape(n) for v in (q, theta, dq, dtheta)])
            context.SetContinuousState(x)

        # ----- dynamics -----
        def DoCalcTimeDerivatives(self, context, derivatives):
            n = self._n
            if self._fast:
                # hot path: scalar math, no numpy temporaries beyond the one result (docs/model.md)
                tau = self._tau.EvalBasicVector(context)
                q1, q2, t1, t2, dq1, dq2, dt1, dt2 = context.get_continuous_state_vector().value().tolist()
                v = context.get_numeric_parameter(0).get_value().tolist()
                m11, m12, m22, h1, h2, g1, g2 = rigid_terms_2link(v, q1, q2, dq1, dq2)
                e1 = v[10] * (q1 - t1)
                e2 = v[11] * (q2 - t2)
                r1 = -h1 - g1 - v[12] * dq1 - e1
                r2 = -h2 - g2 - v[13] * dq2 - e2
                if self._dist.HasValue(context):
                    dist = self._dist.EvalBasicVector(context)
                    r1 += dist.GetAtIndex(0)
                    r2 += dist.GetAtIndex(1)
                det = m11 * m22 - m12 * m12
                derivatives.SetFromVector(np.array([
                    dq1, dq2, dt1, dt2,
                    (m22 * r1 - m12 * r2) / det,
                    (m11 * r2 - m12 * r1) / det,
                    (tau.GetAtIndex(0) - v[14] * dt1 + e1) / v[8],
                    (tau.GetAtIndex(1) - v[15] * dt2 + e2) / v[9],
                ]))
                return
            tau = self._tau.Eval(context)
            dist = self._dist.Eval(context) if self._dist.HasValue(context) else None
            x = context.get_continuous_state_vector().CopyToVector()
            p = _as_float_parameters(context.get_numeric_parameter(0).get_value(), n)
            q, theta, dq, dtheta = x[:n], x[n:2 * n], x[2 * n:3 * n], x[3 * n:]
            M, h, tau_g = rigid_terms(p, q, dq)
            K = np.asarray(p.stiffness)
            spring = K * (q - theta)
            rhs = -h - tau_g - np.asarray(p.link_friction) * dq - spring
            if dist is not None:
                rhs = rhs + dist
            ddq = _solve(M, rhs)
            ddtheta = (tau - np.asarray(p.motor_friction) * dtheta + spring) / np.asarray(p.rotor_inertias)
            derivatives.get_mutable_vector().SetFromVector(np.concatenate([dq, dtheta, ddq, ddtheta]))

        # ----- outputs -----
        # Output callbacks copy element-wise: for n = 2 this is ~4x faster than a numpy slice.
        def _calc_motor_angle(self, context, output):
            x = context.get_continuous_state_vector()
            n = self._n
            for i in range(n):
                output.SetAtIndex(i, x.GetAtIndex(n + i))

        def _calc_motor_velocity(self, context, output):
            x = context.get_continuous_state_vector()
            n = self._n
            for i in range(n):
                output.SetAtIndex(i, x.GetAtIndex(3 * n + i))

        def _calc_link_angle(self, context, output):
            x = context.get_continuous_state_vector()
            for i in range(self._n):
                output.SetAtIndex(i, x.GetAtIndex(i))

        def _calc_tip(self, context, output):
            x = context.get_continuous_state_vector().CopyToVector()
            p = _as_float_parameters(context.get_numeric_parameter(0).get_value(), self._n)
            output.SetFromVector(np.array(tip_position(p, x[:self._n])))

    return Impl


def _solve(M, rhs):
    """Solve M x = rhs for float or object (AutoDiffXd) arrays."""
    if M.dtype != object:
        return np.linalg.solve(M, rhs)
    n = M.shape[0]
    A = M.copy()
    b = rhs.copy()
    for c in range(n):  # Gaussian elimination; M is symmetric positive definite (no pivoting)
        for r in range(c + 1, n):
            f = A[r, c] / A[c, c]
            A[r, c:] = A[r, c:] - f * A[c, c:]
            b[r] = b[r] - f * b[c]
    x = np.full(n, 0.0 * b[0], dtype=object)
    for r in range(n - 1, -1, -1):
        acc = b[r]
        for c in range(r + 1, n):
            acc = acc - A[r, c] * x[c]
        x[r] = acc / A[r, r]
    return x


ElasticJointPlant = ElasticJointPlant_[None]
