"""Disturbance sources of experiments 2 and 3 (Section IV-B2, Section V-C).

* :class:`TipLoadTorque`: the joint torques of a point load hanging at the tip, removed at a given
  time (experiment 2, the "load drop"). The load acts on the plant through its
  ``joint_disturbance_torque`` port as the generalized gravity force
  tau_dist = -m g (d y_tip / d q)^T, for t < release_time, zero after. It is exact for a load
  released from rest: before release the arm is at rest, so the load's inertia plays no role;
  after release the load is gone. (A payload change in the plant's Context could not happen in the
  middle of a simulation without an event.)
* :class:`StepSignal`: a vector step a * 1(t >= t_step). Added to the measured motor angles it is
  the output step disturbance of Section V-C (0.1 rad on joint 2): every consumer of the encoder
  reading (controller, velocity estimate, rigid compensator) sees theta + d, so the loop moves the
  motor until the *measured* angle is back on the reference; S_y is the transfer from d to it.

Parameters live in the Context (numeric parameter 0), so one diagram runs every case.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from systems.arm_parameters import ArmParameters


def _finite(name, value, low=None):
    try:
        v = float(value)
    except (TypeError, ValueError) as err:
        raise TypeError(f"{name} must be a number, got {value!r}") from err
    if not math.isfinite(v) or (low is not None and v < low):
        raise ValueError(f"{name} must be finite{'' if low is None else f' and >= {low}'}, got {value!r}")
    return v


class TipLoadTorque(LeafSystem):
    """Joint torques of a tip point load of mass m, present while t < release_time.

    Parameters
    ----------
    arm : ArmParameters
        Gives the link lengths and gravity (numeric parameter 0 holds [m, release_time, l_1..l_n,
        g]).
    mass : float
        Load, kg (>= 0).
    release_time : float
        Time the load is removed, s (may be inf: never).

    Ports
    -----
    Input ``link_angle`` (rad); output ``joint_disturbance_torque`` (N m).
    """

    def __init__(self, arm: ArmParameters, mass: float = 0.0, release_time: float = math.inf):
        super().__init__()
        if not isinstance(arm, ArmParameters):
            raise TypeError(f"arm must be ArmParameters, got {type(arm).__name__}")
        self._n = arm.n
        self.DeclareNumericParameter(BasicVector(self._vector(arm, mass, release_time)))
        self._q = self.DeclareVectorInputPort("link_angle", arm.n)
        self.DeclareVectorOutputPort(
            "joint_disturbance_torque", arm.n, self._calc,
            {self._q.ticket(), self.time_ticket(), self.all_parameters_ticket()},
        )

    @staticmethod
    def _vector(arm, mass, release_time):
        m = _finite("mass", mass, 0.0)
        try:
            t = float(release_time)
        except (TypeError, ValueError) as err:
            raise TypeError(f"release_time must be a number, got {release_time!r}") from err
        if math.isnan(t):
            raise ValueError("release_time must not be NaN")
        return np.array([m, t, *arm.link_lengths, arm.gravity])

    def set_load(self, context, arm: ArmParameters, mass: float, release_time: float) -> None:
        """Store the load, its release time and the arm geometry in ``context``."""
        if not isinstance(arm, ArmParameters) or arm.n != self._n:
            raise ValueError(f"arm must be ArmParameters with n={self._n}, got {arm!r}")
        context.get_mutable_numeric_parameter(0).SetFromVector(self._vector(arm, mass, release_time))

    def _calc(self, context, output):
        p = context.get_numeric_parameter(0).get_value().tolist()
        n = self._n
        if context.get_time() >= p[1] or p[0] == 0.0:
            output.SetFromVector(np.zeros(n))
            return
        q = self._q.Eval(context).tolist()
        w = p[0] * p[2 + n]
        phi = 0.0
        c = []
        for i in range(n):
            phi += q[i]
            c.append(p[2 + i] * math.cos(phi))
        tau = [0.0] * n
        acc = 0.0
        for i in range(n - 1, -1, -1):
            acc += c[i]
            tau[i] = -w * acc
        output.SetFromVector(np.array(tau))


class StepSignal(LeafSystem):
    """Output ``y`` = amplitude for t >= step_time, else 0 (numeric parameter [t_step, a_1..a_n]).

    Parameters
    ----------
    n : int
        Size (>= 1).
    step_time : float
        s (inf: never).
    amplitude : sequence of float
        Step per component (rad for a motor-angle output step).
    """

    def __init__(self, n: int, step_time: float = math.inf, amplitude=None):
        super().__init__()
        if not isinstance(n, int | np.integer) or n < 1:
            raise ValueError(f"n must be an integer >= 1, got {n!r}")
        self._n = int(n)
        self.DeclareNumericParameter(BasicVector(self._vector(step_time, amplitude)))
        self.DeclareVectorOutputPort(
            "y", self._n, self._calc, {self.time_ticket(), self.all_parameters_ticket()}
        )

    def _vector(self, step_time, amplitude):
        a = np.zeros(self._n) if amplitude is None else np.asarray(amplitude, dtype=float).ravel()
        if a.shape != (self._n,) or not np.all(np.isfinite(a)):
            raise ValueError(f"amplitude must be {self._n} finite numbers, got {amplitude!r}")
        t = float(step_time)
        if math.isnan(t):
            raise ValueError("step_time must not be NaN")
        return np.concatenate([[t], a])

    def set_step(self, context, step_time: float, amplitude) -> None:
        """Store the step time (s) and amplitude in ``context``."""
        context.get_mutable_numeric_parameter(0).SetFromVector(self._vector(step_time, amplitude))

    def _calc(self, context, output):
        p = context.get_numeric_parameter(0).get_value()
        if context.get_time() >= p[0]:
            output.SetFromVector(p[1:])
        else:
            output.SetFromVector(np.zeros(self._n))
