"""The inversion-based controller of Fig. 10 (Section V-A), discrete at Ts.

    tau[k] = tau_d[k] + R(z) (theta_d[k] - theta[k])

with theta_d from eq (1) and the nominal torque tau_d from eq (2) computed from the desired link
motion q_d and its derivatives up to the 4th (:mod:`systems.inverse_elastic_model`) with the
*nominal* (estimated) arm parameters, a numeric parameter of the Context. It drives the arm
directly (the paper's Sigma': no rigid compensator). R is the PID of :mod:`systems.pid`.

The sampling convention is the preview controller's (:mod:`systems.preview_hinf_controller`):
the PID state advances at t = k Ts; the torque output has direct feedthrough from the current
inputs and a ``ZeroOrderHold`` after this system holds tau[k] over [k Ts, (k+1) Ts).

Implementation: one LeafSystem (the design card's shape). The PID bank's state is the Context's
discrete state, advanced at t = k Ts with e = theta_d - theta folded into constant stacked
matrices; [theta_d, tau_d] is the cached ``feedforward`` output port, which both the update and
the torque output read, so eqs (1)-(2) are evaluated once per sample.

With ``arms`` = N > 1 the PID bank runs for N independent arms (:mod:`systems.arm_batch`: input
``motor_angle`` and output ``motor_torque`` of N n, the N PID states stacked) that share the
nominal arm and the reference: [theta_d, tau_d] (2 n) is evaluated once per sample for all of them
(a Monte Carlo batch varies the true arm, not what the controller knows).
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from systems.arm_batch import ArmBatchSizes, arm_count, per_arm_product
from systems.arm_parameters import ArmParameters
from systems.discrete_lti import check_period, stack_siso
from systems.elastic_joint_plant import store_estimate, stored_estimate
from systems.inverse_elastic_model import check_two_link, nominal_torque
from systems.pid import PidGains
from systems.references import ORDERS


class InversionBasedController(ArmBatchSizes, LeafSystem):
    """Fig. 10: tau = tau_d(q_d, ..., d^4 q_d) + R(z) (theta_d - theta).

    Parameters
    ----------
    estimate : ArmParameters
        Nominal arm used for theta_d and tau_d (n = 2).
    gains : sequence of PidGains
        R_i per joint.
    sample_time : float
        Ts, s (> 0).
    arms : int
        Number of independent arms N sharing the estimate and the reference (default 1).

    Ports
    -----
    Inputs ``link_reference`` (5 n) and ``motor_angle`` (rad, N n). Outputs ``motor_torque`` (N m,
    feedthrough, N n) and ``feedforward`` (2 n: theta_d in rad, then tau_d in N m).
    """

    def __init__(self, estimate: ArmParameters, gains, sample_time: float, arms: int = 1):
        super().__init__()
        arms = arm_count("arms", arms)
        if not isinstance(estimate, ArmParameters):
            raise TypeError(f"estimate must be ArmParameters, got {type(estimate).__name__}")
        check_two_link(estimate)
        gains = list(gains)
        n = estimate.n
        if len(gains) != n or not all(isinstance(g, PidGains) for g in gains):
            raise ValueError(f"gains must be {n} PidGains (one per joint), got {gains!r}")
        ts = check_period("sample_time", sample_time)
        self._n = n
        self._ts = ts
        self._gains = tuple(gains)
        A, B, C, D = stack_siso([g.discrete(ts) for g in gains])
        self._A, self._B, self._C, self._D = A, B, C, D
        eye = np.eye(n)
        W = np.hstack([eye, -eye])  # e = [I -I] [theta_d; theta]
        self._BW, self._DW = B @ W, D @ W
        self._arms = arms
        self._nx = A.shape[0]
        self.DeclareNumericParameter(BasicVector(estimate.to_vector()))
        self._xd = self.DeclareDiscreteState(self._nx * arms)
        self._ref = self.DeclareVectorInputPort("link_reference", ORDERS * n)
        self._theta = self.DeclareVectorInputPort("motor_angle", n * arms)
        self._ff = self.DeclareVectorOutputPort(
            "feedforward", 2 * n, self._calc_feedforward, {self._ref.ticket(), self.all_parameters_ticket()})
        if arms == 1:
            self.DeclareVectorOutputPort("motor_torque", n, self._calc_torque)
            self.DeclarePeriodicDiscreteUpdateEvent(ts, 0.0, self._update)
        else:
            self.DeclareVectorOutputPort("motor_torque", n * arms, self._batch_calc_torque)
            self.DeclarePeriodicDiscreteUpdateEvent(ts, 0.0, self._batch_update)
        self.set_name("inversion_controller")

    def _calc_feedforward(self, context, output):
        """[theta_d, tau_d] of eqs (1)-(2) with the nominal arm."""
        r = self._ref.Eval(context).tolist()
        d = (r[0:2], r[2:4], r[4:6], r[6:8], r[8:10])
        v = context.get_numeric_parameter(0).get_value().tolist()
        theta, tau = nominal_torque(v, d)
        output.SetAtIndex(0, theta[0])
        output.SetAtIndex(1, theta[1])
        output.SetAtIndex(2, tau[0])
        output.SetAtIndex(3, tau[1])

    def _w(self, context):
        ff = self._ff.Eval(context)
        return ff, np.concatenate([ff[:self._n], self._theta.EvalBasicVector(context).value()])

    def _update(self, context, discrete_state):
        x = context.get_discrete_state(self._xd).value()
        _, w = self._w(context)
        discrete_state.get_mutable_vector(self._xd).SetFromVector(self._A @ x + self._BW @ w)

    def _calc_torque(self, context, output):
        x = context.get_discrete_state(self._xd).value()
        ff, w = self._w(context)
        output.SetFromVector(ff[self._n:] + self._C @ x + self._DW @ w)

    def _batch_w(self, context):
        """The shared [theta_d, tau_d] and (N, 2n) rows [theta_d, theta] of each arm."""
        n, arms = self._n, self._arms
        ff = self._ff.Eval(context)
        theta = self._theta.Eval(context).reshape(arms, n)
        return ff, np.hstack([np.broadcast_to(ff[:n], (arms, n)), theta])

    def _batch_update(self, context, discrete_state):
        x = context.get_discrete_state(self._xd).value().reshape(self._arms, self._nx)
        _, w = self._batch_w(context)
        new = per_arm_product(self._A, x) + per_arm_product(self._BW, w)
        discrete_state.get_mutable_vector(self._xd).SetFromVector(new.reshape(-1))

    def _batch_calc_torque(self, context, output):
        x = context.get_discrete_state(self._xd).value().reshape(self._arms, self._nx)
        ff, w = self._batch_w(context)
        tau = ff[self._n:] + per_arm_product(self._C, x) + per_arm_product(self._DW, w)
        output.SetFromVector(tau.reshape(-1))

    @property
    def state_size(self) -> int:
        """Size of one arm's PID state."""
        return self._nx

    @property
    def sample_time(self) -> float:
        """Ts, s."""
        return self._ts

    @property
    def gains(self) -> tuple[PidGains, ...]:
        """R_i per joint."""
        return self._gains

    def get_estimate(self, context) -> ArmParameters:
        """The nominal parameters held in the root ``context``."""
        return stored_estimate(self.GetMyContextFromRoot(context), self._n)

    def set_estimate(self, context, estimate: ArmParameters) -> None:
        """Store a different nominal arm in the root ``context``."""
        store_estimate(self.GetMyMutableContextFromRoot(context), estimate, self._n)

    def rest_state(self, error, output=None) -> np.ndarray:
        """PID state at rest for a constant error (rad): x = A x + B e and, when ``output`` (the
        PID torque, N m) is given, C x + D e = output, which fixes the integrators' states.
        Least squares; exact when every integral gain is non-zero."""
        e = np.asarray(error, dtype=float).ravel()
        if e.size != self._n:
            raise ValueError(f"error must have {self._n} values, got {e.size}")
        lhs, rhs = np.eye(self._A.shape[0]) - self._A, self._B @ e
        if output is not None:
            y = np.asarray(output, dtype=float).ravel()
            if y.size != self._n:
                raise ValueError(f"output must have {self._n} values, got {y.size}")
            lhs, rhs = np.vstack([lhs, self._C]), np.concatenate([rhs, y - self._D @ e])
        return np.linalg.lstsq(lhs, rhs, rcond=None)[0]

    def set_controller_state(self, context, x) -> None:
        """Set the PID states (balanced Tustin realization, joint by joint; for a batch the arms one
        after the other) in the root ``context``."""
        x = np.asarray(x, dtype=float).ravel()
        if x.size != self._nx * self._arms or not np.all(np.isfinite(x)):
            raise ValueError(f"x must be {self._nx * self._arms} finite values, got {x.size}")
        self.GetMyMutableContextFromRoot(context).SetDiscreteState(self._xd, x)
