"""Motor-velocity estimate from sampled encoder angles: a backward difference.

    dtheta_hat[k] = (theta[k] - theta[k-1]) / Ts

as on the real 4 ms controller, which measures motor angles only. It is Drake's discrete
``LinearSystem`` (C++) with state theta[k-1]: x[k+1] = theta[k], y = (theta - x) / Ts, i.e.
A = 0, B = I, C = -I / Ts, D = I / Ts, updated at t = k Ts with direct feedthrough from the current
angle. When the diagram's zero-order hold samples the torque at t = k Ts it therefore sees
theta[k] and theta[k-1] (the convention of :mod:`systems.preview_hinf_controller`). Between samples
the output has no physical meaning.

For a batch of ``arms`` = N > 1 arms (:mod:`systems.arm_batch`) the same difference runs element by
element over N n angles in C++ primitives: a ``ZeroOrderHold`` holds theta[k-1] and
y = (-1/Ts) theta[k-1] + (1/Ts) theta[k] (two ``Gain`` blocks and an ``Adder``: the LinearSystem's
products and sum, so each arm's estimate is the single arm's). A dense (N n) x (N n)
``LinearSystem`` would couple the arms: 0 x NaN is NaN, so one diverging arm would poison the rest.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import Adder, Gain, LinearSystem, ZeroOrderHold

from systems.arm_batch import arm_count
from systems.discrete_lti import check_period


class BackwardDifferenceVelocity(Diagram):
    """Input ``motor_angle`` (rad), output ``motor_velocity`` = (theta - theta_prev) / Ts (rad/s).

    Parameters
    ----------
    n : int
        Number of joints (>= 1): the width of both ports.
    sample_time : float
        Ts, s (> 0): the zero-order hold's period and the difference's denominator.
    arms : int
        Number of independent arms N (default 1); the ports then hold N n angles.
    """

    def __init__(self, n: int, sample_time: float, arms: int = 1):
        super().__init__()
        arms = arm_count("arms", arms)
        if not isinstance(n, int | np.integer) or n < 1:
            raise ValueError(f"n must be an integer >= 1, got {n!r}")
        ts = check_period("sample_time", sample_time)
        n = int(n)
        builder = DiagramBuilder()
        if arms == 1:
            eye = np.eye(n)
            self._lti = builder.AddNamedSystem(
                "backward_difference", LinearSystem(np.zeros((n, n)), eye, -eye / ts, eye / ts, ts))
            builder.ExportInput(self._lti.get_input_port(), "motor_angle")
            builder.ExportOutput(self._lti.get_output_port(), "motor_velocity")
        else:
            m = n * arms
            self._lti = builder.AddNamedSystem("previous_angle", ZeroOrderHold(ts, m))
            old = builder.AddNamedSystem("minus_previous", Gain(-1.0 / ts, m))
            new = builder.AddNamedSystem("plus_current", Gain(1.0 / ts, m))
            diff = builder.AddNamedSystem("difference", Adder(2, m))
            builder.ExportInput(self._lti.get_input_port(), "motor_angle")
            builder.ConnectInput("motor_angle", new.get_input_port())
            builder.Connect(self._lti.get_output_port(), old.get_input_port())
            builder.Connect(old.get_output_port(), diff.get_input_port(0))
            builder.Connect(new.get_output_port(), diff.get_input_port(1))
            builder.ExportOutput(diff.get_output_port(), "motor_velocity")
        builder.BuildInto(self)
        self.set_name("velocity_estimate")

    def set_previous_angle(self, context, theta) -> None:
        """Set theta[k-1] (rad) in the root ``context``; use the initial angle so the first
        estimate is zero."""
        self._lti.GetMyMutableContextFromRoot(context).SetDiscreteState(np.asarray(theta, dtype=float))
