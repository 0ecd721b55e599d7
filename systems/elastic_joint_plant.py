"""The elastic-joint arm of eqs (1)-(2) as a Drake system.

State x = [q, theta, dq, dtheta] (rad, rad/s), n = number of joints:

    M_L(q) ddq + C(q, dq) dq + tau_G(q) + F_v dq + K (q - theta) = tau_dist      (1)
    J ddtheta + F_vm dtheta + K (theta - q) = tau                                (2)

tau_dist is an optional torque on the links (joint side), zero when unconnected. The physical
parameters (an :class:`~systems.arm_parameters.ArmParameters`) are a numeric parameter of the
Context, so a Monte Carlo sweep changes a Context instead of rebuilding the system.

With ``arms`` = N > 1 the system is a batch of N independent arms (:mod:`systems.arm_batch`):
x = [q, theta, dq, dtheta] with each block stacked over the arms, ports of N n (tip_position 2 N)
and the parameters of every arm in the Context. One derivative callback then evaluates eqs
(1)-(2) for all arms with numpy (n = 2, float), in the scalar path's order of operations.
"""

from __future__ import annotations

import numpy as np
from pydrake.autodiffutils import AutoDiffXd, ExtractValue
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector_, ContinuousStateIndex, LeafSystem_, ValueProducer
from pydrake.systems.scalar_conversion import TemplateSystem

from systems.arm_batch import ArmBatchSizes, arm_count, arm_selection, per_arm
from systems.arm_parameters import ArmParameters
from systems.rigid_body import (
    rigid_coefficients_2link,
    rigid_terms,
    rigid_terms_2link,
    rigid_terms_2link_batch,
    tip_position,
)


def _as_float_parameters(vector, n: int) -> ArmParameters:
    values = np.asarray(vector)
    if values.dtype == object:
        values = ExtractValue(values.reshape(-1, 1)).ravel()
    return ArmParameters.from_vector(values, n)


def stored_estimate(context, n: int) -> ArmParameters:
    """The n-joint arm a single-arm system keeps as numeric parameter 0 of its own ``context``
    (the estimate of a reference source, a feedforward or a controller)."""
    return _as_float_parameters(context.get_numeric_parameter(0).get_value(), n)


def store_estimate(context, estimate: ArmParameters, n: int) -> None:
    """Write ``estimate`` as numeric parameter 0 of a system's own ``context``; ``ValueError``
    unless it is :class:`ArmParameters` with ``n`` joints."""
    if not isinstance(estimate, ArmParameters) or estimate.n != n:
        raise ValueError(f"estimate must be ArmParameters with n={n}, got {estimate!r}")
    context.get_mutable_numeric_parameter(0).SetFromVector(estimate.to_vector())


class ArmParameterBatch(ArmBatchSizes):
    """Mixin of the systems whose numeric parameter 0 holds one :class:`ArmParameters` per arm of
    a batch (the plant, :class:`~systems.rigid_compensator.RigidCompensator`): the arms'
    :meth:`ArmParameters.to_vector` one after the other."""

    def _declare_arm_parameters(self, T, name: str, params, arms) -> None:
        """Check ``params`` (``TypeError`` naming ``name``) and ``arms``; store n and N, the float
        paths ``_fast`` (n = 2, one arm: scalar math) and ``_batch`` (n = 2, N > 1: numpy over the
        arms), and declare numeric parameter 0 with ``params`` for every arm."""
        if not isinstance(params, ArmParameters):
            raise TypeError(f"{name} must be ArmParameters, got {type(params).__name__}")
        arms = arm_count("arms", arms)
        n = params.n
        self._n = n
        self._arms = arms
        self._fast = T is float and n == 2 and arms == 1
        self._batch = T is float and n == 2 and arms > 1
        self.DeclareNumericParameter(BasicVector_[T](np.tile(params.to_vector(), arms)))

    def _arm_parameters(self, context, arm: int) -> ArmParameters:
        """The parameters of arm ``arm`` held in ``context``."""
        (a,) = arm_selection("arm", arm, self._arms)
        size = ArmParameters.vector_size(self._n)
        return _as_float_parameters(context.get_numeric_parameter(0).get_value()[a * size:(a + 1) * size],
                                    self._n)

    def _store_arm_parameters(self, context, params: ArmParameters, arm: int | None) -> None:
        """Write ``params`` (already checked: n joints) into ``context`` for arm ``arm`` (None:
        every arm)."""
        selected = arm_selection("arm", arm, self._arms)
        if len(selected) == self._arms:
            values = np.tile(params.to_vector(), self._arms)
        else:
            size = ArmParameters.vector_size(self._n)
            values = np.array(context.get_numeric_parameter(0).get_value())
            values[selected.start * size:selected.stop * size] = params.to_vector()
        context.get_mutable_numeric_parameter(0).SetFromVector(values)


@TemplateSystem.define("ElasticJointPlant_", T_list=(float, AutoDiffXd))
def ElasticJointPlant_(T):
    """Scalar-type template of :class:`ElasticJointPlant` (float and AutoDiffXd).

    Why this function is long (a class body, not one long procedure): Drake's
    ``TemplateSystem.define`` makes one ``LeafSystem_[T]`` subclass per scalar type T (float,
    AutoDiffXd) by calling this function with T, and scalar conversion (``ToAutoDiffXd``) needs that
    class. Its methods close over T (``LeafSystem_[T]``, ``BasicVector_[T]``, the ``T is float``
    fast paths), so they are defined inside it; each of them is short. A module-level base class
    holding the methods would read T from an attribute in every method and mix a Python class into
    the pybind11 ``LeafSystem_[T]`` hierarchy without making any method shorter.
    """

    class Impl(ArmParameterBatch, LeafSystem_[T]):
        """Elastic-joint arm, eqs (1)-(2), with viscous friction.

        Parameters
        ----------
        params : ArmParameters
            Default physical parameters of every arm, stored in the Context (numeric parameter 0,
            the arms' :meth:`ArmParameters.to_vector` one after the other); change them with
            :meth:`set_arm_parameters`.
        arms : int
            Number of independent arms N in the batch (default 1, the ordinary plant).

        Ports
        -----
        Inputs ``motor_torque`` (tau, N m, after the reduction) and ``joint_disturbance_torque``
        (N m on the links, optional). Outputs ``motor_angle`` (theta, rad: the only measurement of
        a real robot), ``motor_velocity`` (rad/s), ``link_angle`` (q, rad), ``state`` (2n + 2n)
        and ``tip_position`` (x, y in m). Each is stacked over the arms (N n, 4 N n, 2 N).
        """

        def _construct(self, params: ArmParameters, arms: int = 1, converter=None):
            LeafSystem_[T].__init__(self, converter)
            self._declare_arm_parameters(T, "params", params, arms)
            n, arms = self._n, self._arms
            self._default_params = params
            if self._batch:
                # the parameter-only sums of eq (1) and the rows of J, K, F_v, F_vm per arm: a cache
                # entry of the Context, recomputed when a parameter changes
                self._coefficients = self.DeclareCacheEntry(
                    "batch coefficients", ValueProducer(allocate=lambda: AbstractValue.Make(()),
                                                        calc=self._calc_coefficients),
                    {self.all_parameters_ticket()})
            # positions [q, theta], velocities [dq, dtheta], each block stacked over the arms
            self.DeclareContinuousState(2 * n * arms, 2 * n * arms, 0)
            m = n * arms
            self._tau = self.DeclareVectorInputPort("motor_torque", m)
            self._dist = self.DeclareVectorInputPort("joint_disturbance_torque", m)
            xc = {self.xc_ticket()}
            self.DeclareVectorOutputPort("motor_angle", m, self._calc_motor_angle, xc)
            self.DeclareVectorOutputPort("motor_velocity", m, self._calc_motor_velocity, xc)
            self.DeclareVectorOutputPort("link_angle", m, self._calc_link_angle, xc)
            # the full state is copied in C++ (no Python callback): diagrams that need theta and
            # dtheta at every derivative evaluation split it with a Demultiplexer
            self.DeclareStateOutputPort("state", ContinuousStateIndex(0))
            self.DeclareVectorOutputPort(
                "tip_position", 2 * arms, self._calc_tip, {self.xc_ticket(), self.all_parameters_ticket()}
            )

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other._default_params, arms=other._arms, converter=converter)

        # ----- parameters -----
        def default_arm_parameters(self) -> ArmParameters:
            """Parameters a new Context starts with (every arm)."""
            return self._default_params

        def get_arm_parameters(self, context, arm: int = 0) -> ArmParameters:
            """The parameters of arm ``arm`` held in ``context``."""
            return self._arm_parameters(context, arm)

        def set_arm_parameters(self, context, params: ArmParameters, arm: int | None = None) -> None:
            """Store ``params`` in ``context`` for arm ``arm`` (None: every arm; same n as at
            construction)."""
            if not isinstance(params, ArmParameters):
                raise TypeError(f"params must be ArmParameters, got {type(params).__name__}")
            if params.n != self._n:
                raise ValueError(f"params has n={params.n} joints, this plant has {self._n}")
            self._store_arm_parameters(context, params, arm)

        def set_state(self, context, q, theta, dq=None, dtheta=None) -> None:
            """Set [q, theta, dq, dtheta] in ``context`` (velocities default to zero).

            Each argument is (n,) rad or rad/s, shared by every arm, or (arms, n), one row per arm.
            """
            n, arms = self._n, self._arms
            dq = np.zeros(n) if dq is None else dq
            dtheta = np.zeros(n) if dtheta is None else dtheta
            blocks = [per_arm(name, v, arms, (n,)).ravel()
                      for name, v in (("q", q), ("theta", theta), ("dq", dq), ("dtheta", dtheta))]
            context.SetContinuousState(np.concatenate(blocks))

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
            if self._batch:
                self._batch_derivatives(context, derivatives)
                return
            arms = self._arms
            tau = self._tau.Eval(context).reshape(arms, n)
            dist = self._dist.Eval(context).reshape(arms, n) if self._dist.HasValue(context) else None
            x = context.get_continuous_state_vector().CopyToVector().reshape(4, arms, n)
            values = context.get_numeric_parameter(0).get_value().reshape(arms, -1)
            out = np.empty_like(x)
            for a in range(arms):
                p = _as_float_parameters(values[a], n)
                q, theta, dq, dtheta = x[0, a], x[1, a], x[2, a], x[3, a]
                M, h, tau_g = rigid_terms(p, q, dq)
                K = np.asarray(p.stiffness)
                spring = K * (q - theta)
                rhs = -h - tau_g - np.asarray(p.link_friction) * dq - spring
                if dist is not None:
                    rhs = rhs + dist[a]
                out[0, a], out[1, a] = dq, dtheta
                out[2, a] = _solve(M, rhs)
                out[3, a] = ((tau[a] - np.asarray(p.motor_friction) * dtheta + spring)
                             / np.asarray(p.rotor_inertias))
            derivatives.get_mutable_vector().SetFromVector(out.reshape(-1))

        def _calc_coefficients(self, context, value):
            values = context.get_numeric_parameter(0).get_value().reshape(self._arms, -1)
            n = self._n
            # (the sums of rigid_coefficients_2link, J, K, F_v, F_vm), the last four (arms, n)
            value.set_value((rigid_coefficients_2link(values.T),)
                            + tuple(np.array(values[:, k * n:(k + 1) * n]) for k in (4, 5, 6, 7)))

        def _batch_derivatives(self, context, derivatives):
            # the fast path's expressions on arrays of one entry per arm (n = 2, float); where
            # both joints share an expression it runs on (arms, 2) arrays, element-wise the same
            arms = self._arms
            x = context.get_continuous_state_vector().CopyToVector().reshape(4, arms, 2)
            c, J, K, Fv, Fvm = self._coefficients.Eval(context)
            tau = self._tau.Eval(context).reshape(arms, 2)
            q, theta, dq, dtheta = x
            dq1, dq2 = dq[:, 0], dq[:, 1]
            m11, m12, m22, h1, h2, g1, g2 = rigid_terms_2link_batch(c, q[:, 0], q[:, 1], dq1, dq2)
            e = K * (q - theta)
            r1 = -h1 - g1 - Fv[:, 0] * dq1 - e[:, 0]
            r2 = -h2 - g2 - Fv[:, 1] * dq2 - e[:, 1]
            if self._dist.HasValue(context):
                dist = self._dist.Eval(context).reshape(arms, 2)
                r1 = r1 + dist[:, 0]
                r2 = r2 + dist[:, 1]
            det = m11 * m22 - m12 * m12
            out = np.empty_like(x)
            out[0] = dq
            out[1] = dtheta
            out[2, :, 0] = (m22 * r1 - m12 * r2) / det
            out[2, :, 1] = (m11 * r2 - m12 * r1) / det
            out[3] = (tau - Fvm * dtheta + e) / J
            derivatives.SetFromVector(out.reshape(-1))

        # ----- outputs -----
        # Output callbacks copy element-wise: for n = 2 this is ~4x faster than a numpy slice.
        def _calc_motor_angle(self, context, output):
            self._copy_block(context, output, 1)

        def _calc_motor_velocity(self, context, output):
            self._copy_block(context, output, 3)

        def _calc_link_angle(self, context, output):
            self._copy_block(context, output, 0)

        def _copy_block(self, context, output, block):
            x = context.get_continuous_state_vector()
            m = self._n * self._arms
            if self._arms > 1:
                output.SetFromVector(x.CopyToVector()[block * m:(block + 1) * m])
                return
            for i in range(m):
                output.SetAtIndex(i, x.GetAtIndex(block * m + i))

        def _calc_tip(self, context, output):
            n, arms = self._n, self._arms
            x = context.get_continuous_state_vector().CopyToVector()
            values = context.get_numeric_parameter(0).get_value().reshape(arms, -1)
            tips = [tip_position(_as_float_parameters(values[a], n), x[a * n:(a + 1) * n])
                    for a in range(arms)]
            output.SetFromVector(np.array(tips).reshape(-1))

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
