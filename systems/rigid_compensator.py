"""The rigid-model linearizing feedback of eq (4), evaluated on motor-side measurements.

    tau = M_hat(theta) u + H_hat(theta, dtheta),   M = M_L + J,  H = C(q, dq) dq + tau_G(q)

with the rigid-body terms of an *estimated* arm evaluated at the motor angles and velocities (the
only measurements). With a perfect rigid model and an infinitely stiff arm, u -> theta is a set of
n decoupled double integrators; with elastic joints the result is the system Sigma of Section
II-C. Friction is not compensated (eq (4) has none).
"""

from __future__ import annotations

import numpy as np
from pydrake.autodiffutils import AutoDiffXd
from pydrake.systems.framework import BasicVector_, LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from systems.arm_parameters import ArmParameters
from systems.elastic_joint_plant import _as_float_parameters
from systems.rigid_body import rigid_terms, rigid_terms_2link


@TemplateSystem.define("RigidCompensator_", T_list=(float, AutoDiffXd))
def RigidCompensator_(T):
    """Scalar-type template of :class:`RigidCompensator` (float and AutoDiffXd)."""

    class Impl(LeafSystem_[T]):
        """Eq (4): tau = M_hat(theta) u + H_hat(theta, dtheta).

        Parameters
        ----------
        estimate : ArmParameters
            The estimated arm (numeric parameter 0 of the Context). Only its rigid-body fields and
            rotor inertias J are used.

        Ports
        -----
        Inputs ``u`` (rad/s^2), ``motor_angle`` (rad), ``motor_velocity`` (rad/s); output
        ``motor_torque`` (N m), with direct feedthrough from all three.
        """

        def _construct(self, estimate: ArmParameters, converter=None):
            LeafSystem_[T].__init__(self, converter)
            if not isinstance(estimate, ArmParameters):
                raise TypeError(f"estimate must be ArmParameters, got {type(estimate).__name__}")
            n = estimate.n
            self._n = n
            self._estimate = estimate
            self._fast = T is float and n == 2
            self.DeclareNumericParameter(BasicVector_[T](estimate.to_vector()))
            self._u = self.DeclareVectorInputPort("u", n)
            self._theta = self.DeclareVectorInputPort("motor_angle", n)
            self._dtheta = self.DeclareVectorInputPort("motor_velocity", n)
            self.DeclareVectorOutputPort("motor_torque", n, self._calc_torque)

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other._estimate, converter=converter)

        @property
        def n(self) -> int:
            """Number of joints."""
            return self._n

        def get_estimate(self, context) -> ArmParameters:
            """The estimated parameters held in ``context``."""
            return _as_float_parameters(context.get_numeric_parameter(0).get_value(), self._n)

        def set_estimate(self, context, estimate: ArmParameters) -> None:
            """Store a different estimated arm in ``context``."""
            if not isinstance(estimate, ArmParameters) or estimate.n != self._n:
                raise ValueError(f"estimate must be ArmParameters with n={self._n}, got {estimate!r}")
            context.get_mutable_numeric_parameter(0).SetFromVector(estimate.to_vector())

        def _calc_torque(self, context, output):
            if self._fast:
                u = self._u.EvalBasicVector(context)
                th = self._theta.EvalBasicVector(context)
                dth = self._dtheta.EvalBasicVector(context)
                v = context.get_numeric_parameter(0).get_value().tolist()
                m11, m12, m22, h1, h2, g1, g2 = rigid_terms_2link(
                    v, th.GetAtIndex(0), th.GetAtIndex(1), dth.GetAtIndex(0), dth.GetAtIndex(1))
                u1, u2 = u.GetAtIndex(0), u.GetAtIndex(1)
                output.SetAtIndex(0, (m11 + v[8]) * u1 + m12 * u2 + h1 + g1)
                output.SetAtIndex(1, m12 * u1 + (m22 + v[9]) * u2 + h2 + g2)
                return
            u = self._u.Eval(context)
            th = self._theta.Eval(context)
            dth = self._dtheta.Eval(context)
            p = _as_float_parameters(context.get_numeric_parameter(0).get_value(), self._n)
            M, h, tau_g = rigid_terms(p, th, dth)
            M = M + np.diag(p.rotor_inertias)
            output.SetFromVector(M @ u + h + tau_g)

    return Impl


RigidCompensator = RigidCompensator_[None]
