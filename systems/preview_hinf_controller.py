"""The discrete two-degree-of-freedom preview H-infinity controller of Fig. 4.

Per joint i, with the controller file's discrete SISO systems (period Ts):

    u_i[k] = H_fb,i(z) (theta_ref,i[k] - theta_i[k]) + H_ff,i(z) theta_ahead,i[k]

where theta_ahead is the motor reference Na samples ahead and theta_ref the same signal delayed by
Na samples (a Drake ``DiscreteTimeDelay(Ts, Na - 1, n)`` in the diagram, see
:mod:`diagrams.loops.preview`), so that the tracking error obeys
eq (29), e = S_y (D - G H_ff) theta_ahead with D = z^-Na. Sign convention:
e = theta_ref - theta, u = +H_fb e.

Sampling convention
-------------------
The design's linear discrete loop is a ZOH-discretized G(z) closed by H_fb(z) *with* its D term:
u[k] = C x[k] + D w[k] uses the measurement taken at the same instant k (zero computation delay).
This system reproduces that exactly: the controller state x lives in the Context's discrete state
and is advanced by a periodic discrete update at t = k Ts, x[k+1] = A x[k] + B w[k]; the output
``u`` is C x + D w evaluated from the current inputs (direct feedthrough). In the diagrams a
``ZeroOrderHold`` placed after the rigid compensator samples the chain u -> tau at t = k Ts;
Drake evaluates every event at an instant against the pre-update state, so the held torque over
[k Ts, (k+1) Ts) is computed from x[k] and from theta(k Ts), as on a real-time target.
Between samples ``u`` follows the continuous motor angle and has no physical meaning: only its
values at sample instants are applied (and logged).

Implementation
--------------
A LeafSystem (the design card's shape) whose discrete state is the stacked state of H_fb,1..n and
H_ff,1..n; the sign convention and the sum u = y_fb + y_ff are folded into constant stacked
matrices: w = [theta_ahead, theta_ref, theta] and e = theta_ref - theta. Each sample costs two
Python callbacks (the update and one evaluation of ``u``), about 2 x 10 us (docs/closed_loops.md).

With ``arms`` = N > 1 the system is N independent copies of the same law (:mod:`systems.arm_batch`):
inputs and output of N n, the N stacked states in the discrete state; one matrix product per
callback advances every arm, the single arm's products per arm
(:func:`systems.arm_batch.per_arm_product`).
"""

from __future__ import annotations

import numpy as np
import scipy.linalg
from pydrake.systems.framework import LeafSystem

from systems.arm_batch import ArmBatchSizes, arm_count, per_arm_product
from systems.discrete_lti import (
    balance,
    check_period,
    check_sample_time,
    mimo_matrices,
    siso_matrices,
    stack_siso,
)


class PreviewHinfController(ArmBatchSizes, LeafSystem):
    """Fig. 4 controller: u = H_fb (theta_ref - theta) + H_ff theta_ahead, discrete at Ts.

    Parameters
    ----------
    feedback : sequence
        H_fb,i per joint: discrete SISO systems (``control.StateSpace`` with dt = Ts, or
        (A, B, C, D) tuples), input rad, output rad/s^2.
    feedforward : sequence or system
        H_ff,i per joint, same form (the paper's decentralized design), or one n x n discrete
        system H_ff from theta_ahead of every joint to u of every joint (the coupling-aware
        design).
    sample_time : float
        Ts, s (> 0).
    arms : int
        Number of independent arms N the law runs for (default 1).
    cross_feedback : system, optional
        One n x n discrete system from e = theta_ref - theta of every joint to u of every joint,
        in parallel with the diagonal H_fb (the link-mode cross terms of a coupled feedback); its
        states come after the H_ff states.

    Ports
    -----
    Inputs ``theta_ahead``, ``theta_ref``, ``motor_angle`` (rad, n each); output ``u`` (rad/s^2,
    n), direct feedthrough from all three inputs (see the module's sampling convention). N n each
    for a batch.
    """

    def __init__(self, feedback, feedforward, sample_time: float, arms: int = 1, cross_feedback=None):
        super().__init__()
        arms = arm_count("arms", arms)
        ts = check_period("sample_time", sample_time)
        feedback = list(feedback)
        n = len(feedback)
        coupled = all(hasattr(feedforward, k) for k in "ABCD") or isinstance(feedforward, dict)
        if not coupled:
            feedforward = list(feedforward)
        if n < 1 or (not coupled and len(feedforward) != n):
            raise ValueError(
                f"feedback and feedforward need one system per joint; got {n} and {len(feedforward)}"
            )
        blocks = []
        for kind, systems in (("feedback", feedback), ("feedforward", [] if coupled else feedforward)):
            for i, sys in enumerate(systems):
                name = f"{kind}[{i}]"
                check_sample_time(name, sys, ts)
                blocks.append(siso_matrices(name, sys))
        A, B, C, D = stack_siso(blocks)
        orders = [b[0].shape[0] for b in blocks]
        if coupled:  # the n x n H_ff reads theta_ahead (inputs n..2n-1) and writes outputs n..2n-1
            check_sample_time("feedforward", feedforward, ts)
            a, b, c, d = mimo_matrices("feedforward", feedforward, n)
            a, b, c = balance(a, b, c)
            A = scipy.linalg.block_diag(A, a)
            B = scipy.linalg.block_diag(B, b)
            C = scipy.linalg.block_diag(C, c)
            D = scipy.linalg.block_diag(D, d)
            orders.append(a.shape[0])
        eye, zero = np.eye(n), np.zeros((n, n))
        # w = [e; theta_ahead] = W [theta_ahead; theta_ref; theta]; u = [I I] y
        W = np.block([[zero, eye, -eye], [eye, zero, zero]])
        S = np.hstack([eye, eye])
        if cross_feedback is not None:  # reads e (the first n entries of w), adds to u
            check_sample_time("cross_feedback", cross_feedback, ts)
            a, b, c, d = mimo_matrices("cross_feedback", cross_feedback, n)
            a, b, c = balance(a, b, c)
            A = scipy.linalg.block_diag(A, a)
            B = np.vstack([B, np.hstack([b, np.zeros((a.shape[0], n))])])
            C = scipy.linalg.block_diag(C, c)
            D = np.vstack([D, np.hstack([d, zero])])
            S = np.hstack([eye, eye, eye])
            orders.append(a.shape[0])
        self._n = n
        self._arms = arms
        self._ts = ts
        self._orders = tuple(orders)
        self._nx = A.shape[0]
        # constant stacked matrices (not state): x[k+1] = A x + B w, u = C x + D w
        self._A, self._B, self._C, self._D = A, B @ W, S @ C, S @ D @ W
        self._xd = self.DeclareDiscreteState(self._nx * arms)
        self._inputs = [self.DeclareVectorInputPort(name, n * arms)
                        for name in ("theta_ahead", "theta_ref", "motor_angle")]
        if arms == 1:
            self.DeclarePeriodicDiscreteUpdateEvent(ts, 0.0, self._update)
            self.DeclareVectorOutputPort("u", n, self._calc_u)
        else:
            self.DeclarePeriodicDiscreteUpdateEvent(ts, 0.0, self._batch_update)
            self.DeclareVectorOutputPort("u", n * arms, self._batch_calc_u)
        self.set_name("preview_controller")

    def _w(self, context) -> np.ndarray:
        return np.concatenate([p.EvalBasicVector(context).value() for p in self._inputs])

    def _batch_w(self, context) -> np.ndarray:
        """(N, 3n): row a = [theta_ahead, theta_ref, theta] of arm a."""
        n, arms = self._n, self._arms
        return np.hstack([p.Eval(context).reshape(arms, n) for p in self._inputs])

    def _batch_update(self, context, discrete_state):
        x = context.get_discrete_state(self._xd).value().reshape(self._arms, self._nx)
        new = per_arm_product(self._A, x) + per_arm_product(self._B, self._batch_w(context))
        discrete_state.get_mutable_vector(self._xd).SetFromVector(new.reshape(-1))

    def _batch_calc_u(self, context, output):
        x = context.get_discrete_state(self._xd).value().reshape(self._arms, self._nx)
        u = per_arm_product(self._C, x) + per_arm_product(self._D, self._batch_w(context))
        output.SetFromVector(u.reshape(-1))

    def _update(self, context, discrete_state):
        x = context.get_discrete_state(self._xd).value()
        discrete_state.get_mutable_vector(self._xd).SetFromVector(self._A @ x + self._B @ self._w(context))

    def _calc_u(self, context, output):
        x = context.get_discrete_state(self._xd).value()
        output.SetFromVector(self._C @ x + self._D @ self._w(context))

    @classmethod
    def from_law(cls, law, arms: int = 1) -> PreviewHinfController:
        """Build from a preview law (``design.control.law.PreviewLaw``: ``sample_time``,
        ``feedback`` per joint, ``feedforward`` per joint or n x n, ``cross_feedback`` n x n or
        None), for ``arms`` arms."""
        for attr in ("sample_time", "feedback", "feedforward", "cross_feedback"):
            if not hasattr(law, attr):
                raise TypeError(f"law must have a '{attr}' attribute, got {type(law).__name__}")
        return cls(law.feedback, law.feedforward, law.sample_time, arms=arms,
                   cross_feedback=law.cross_feedback)

    @property
    def state_size(self) -> int:
        """Size of one arm's stacked state."""
        return self._nx

    def stacked_matrices(self) -> tuple:
        """(A, B, C, D) of the whole law: x[k+1] = A x + B w, u = C x + D w with
        w = [theta_ahead, theta_ref, motor_angle] (3n), the state of :meth:`controller_state`."""
        return tuple(m.copy() for m in (self._A, self._B, self._C, self._D))

    @property
    def sample_time(self) -> float:
        """Ts, s."""
        return self._ts

    @property
    def orders(self) -> tuple[int, ...]:
        """State dimensions of H_fb,1..n then H_ff,1..n (one entry for an n x n H_ff)."""
        return self._orders

    def set_controller_state(self, context, x) -> None:
        """Set the stacked controller state in the root ``context`` (order: H_fb,1..n then
        H_ff,1..n or the n x n H_ff, each block balanced; for a batch, the arms one after the
        other)."""
        x = np.asarray(x, dtype=float).ravel()
        if x.size != self._nx * self._arms or not np.all(np.isfinite(x)):
            raise ValueError(f"x must be {self._nx * self._arms} finite values, got {x.size}")
        self.GetMyMutableContextFromRoot(context).SetDiscreteState(self._xd, x)

    def controller_state(self, context) -> np.ndarray:
        """The stacked controller state in the root ``context``."""
        return self.GetMyContextFromRoot(context).get_discrete_state(self._xd).CopyToVector()

    def rest_state(self, theta_ahead, theta_ref, motor_angle, u=None) -> np.ndarray:
        """Controller state at rest for constant inputs: x = A x + B w, and, when ``u`` (rad/s^2)
        is given, C x + D w = u, which fixes the integrators' states (the controller "has been
        holding the arm"). Solved in least squares; exact when every integrator is observable."""
        w = np.concatenate(
            [np.asarray(v, dtype=float).ravel() for v in (theta_ahead, theta_ref, motor_angle)])
        if w.size != 3 * self._n:
            raise ValueError(f"inputs must be {self._n} values each, got {w.size} in total")
        A, B, C, D = self._A, self._B, self._C, self._D
        lhs, rhs = np.eye(self._nx) - A, B @ w
        if u is not None:
            u = np.asarray(u, dtype=float).ravel()
            if u.size != self._n:
                raise ValueError(f"u must have {self._n} values, got {u.size}")
            lhs, rhs = np.vstack([lhs, C]), np.concatenate([rhs, u - D @ w])
        return np.linalg.lstsq(lhs, rhs, rcond=None)[0]
