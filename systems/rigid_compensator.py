"""The rigid-model linearizing feedback of eq (4), evaluated on motor-side measurements.

    tau = M_hat(theta) u + H_hat(theta, dtheta),   M = M_L + J,  H = C(q, dq) dq + tau_G(q)

with the rigid-body terms of an *estimated* arm evaluated at the motor angles and velocities (the
only measurements). With a perfect rigid model and an infinitely stiff arm, u -> theta is a set of
n decoupled double integrators; with elastic joints the result is the system Sigma of Section
II-C. Friction is not compensated (eq (4) has none).

With ``arms`` = N > 1 it is a batch of N independent compensators (:mod:`systems.arm_batch`):
ports of N n, one estimate per arm in the Context, one numpy evaluation for all arms (n = 2).
"""

from __future__ import annotations

import numpy as np
from pydrake.autodiffutils import AutoDiffXd
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem_, ValueProducer
from pydrake.systems.scalar_conversion import TemplateSystem

from systems.arm_parameters import ArmParameters
from systems.elastic_joint_plant import ArmParameterBatch, _as_float_parameters
from systems.rigid_body import (
    rigid_coefficients_2link,
    rigid_terms,
    rigid_terms_2link,
    rigid_terms_2link_batch,
)


@TemplateSystem.define("RigidCompensator_", T_list=(float, AutoDiffXd))
def RigidCompensator_(T):
    """Scalar-type template of :class:`RigidCompensator` (float and AutoDiffXd).

    A class body, hence its length: :func:`systems.elastic_joint_plant.ElasticJointPlant_` says
    why a Drake ``TemplateSystem`` defines its ``LeafSystem_[T]`` class inside the function.
    """

    class Impl(ArmParameterBatch, LeafSystem_[T]):
        """Eq (4): tau = M_hat(theta) u + H_hat(theta, dtheta).

        Parameters
        ----------
        estimate : ArmParameters
            The estimated arm of every arm of the batch (numeric parameter 0 of the Context, one
            :meth:`ArmParameters.to_vector` per arm). Only its rigid-body fields and rotor
            inertias J are used.
        arms : int
            Number of independent arms N (default 1).

        Ports
        -----
        Inputs ``u`` (rad/s^2), ``motor_angle`` (rad), ``motor_velocity`` (rad/s); output
        ``motor_torque`` (N m), with direct feedthrough from all three; N n each.
        """

        def _construct(self, estimate: ArmParameters, arms: int = 1, converter=None):
            LeafSystem_[T].__init__(self, converter)
            self._declare_arm_parameters(T, "estimate", estimate, arms)
            n, arms = self._n, self._arms
            self._estimate = estimate
            if self._batch:
                # the parameter-only sums of eq (4) and J per arm, recomputed when a parameter changes
                self._coefficients = self.DeclareCacheEntry(
                    "batch coefficients",
                    ValueProducer(allocate=lambda: AbstractValue.Make(np.zeros((8, arms))),
                                  calc=self._calc_coefficients),
                    {self.all_parameters_ticket()})
            m = n * arms
            self._u = self.DeclareVectorInputPort("u", m)
            self._theta = self.DeclareVectorInputPort("motor_angle", m)
            self._dtheta = self.DeclareVectorInputPort("motor_velocity", m)
            self.DeclareVectorOutputPort("motor_torque", m, self._calc_torque)

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other._estimate, arms=other._arms, converter=converter)

        def get_estimate(self, context, arm: int = 0) -> ArmParameters:
            """The estimated parameters of arm ``arm`` held in ``context``."""
            return self._arm_parameters(context, arm)

        def set_estimate(self, context, estimate: ArmParameters, arm: int | None = None) -> None:
            """Store a different estimated arm in ``context`` for arm ``arm`` (None: every arm)."""
            if not isinstance(estimate, ArmParameters) or estimate.n != self._n:
                raise ValueError(f"estimate must be ArmParameters with n={self._n}, got {estimate!r}")
            self._store_arm_parameters(context, estimate, arm)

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
            n, arms = self._n, self._arms
            u = self._u.Eval(context).reshape(arms, n)
            th = self._theta.Eval(context).reshape(arms, n)
            dth = self._dtheta.Eval(context).reshape(arms, n)
            if self._batch:
                # the fast path's expressions on arrays of one entry per arm
                c = self._coefficients.Eval(context)  # rows 6, 7: J1, J2
                m11, m12, m22, h1, h2, g1, g2 = rigid_terms_2link_batch(
                    c, th[:, 0], th[:, 1], dth[:, 0], dth[:, 1])
                u1, u2 = u[:, 0], u[:, 1]
                tau = np.empty((arms, 2))
                tau[:, 0] = (m11 + c[6]) * u1 + m12 * u2 + h1 + g1
                tau[:, 1] = m12 * u1 + (m22 + c[7]) * u2 + h2 + g2
                output.SetFromVector(tau.reshape(-1))
                return
            values = context.get_numeric_parameter(0).get_value().reshape(arms, -1)
            tau = []
            for a in range(arms):
                p = _as_float_parameters(values[a], n)
                M, h, tau_g = rigid_terms(p, th[a], dth[a])
                M = M + np.diag(p.rotor_inertias)
                tau.append(M @ u[a] + h + tau_g)
            output.SetFromVector(np.concatenate(tau))

        def _calc_coefficients(self, context, value):
            v = context.get_numeric_parameter(0).get_value().reshape(self._arms, -1).T
            value.set_value(np.vstack([rigid_coefficients_2link(v), v[8:10]]))

    return Impl


RigidCompensator = RigidCompensator_[None]
