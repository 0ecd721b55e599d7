"""Drake sources of the desired motion (Figs 4 and 10): q_d and its derivatives, and theta_d.

* :class:`LinkReferenceSource` outputs ``link_reference`` = [q_d, dq_d, ddq_d, d3q_d, d4q_d]
  (5 n) at time t + lookahead, the input of the inversion-based controller.
* :class:`MotorReferenceSource` outputs ``theta_d`` (n) at time t + lookahead, theta_d from
  eq (1) with the *nominal* arm (Context numeric parameter 0). With lookahead = Na Ts it is the
  preview loop's theta_ahead.

The motion (:class:`~systems.references.LinkMotion`) is an immutable constructor argument; the
outputs are pure functions of time (no state).
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from systems.arm_parameters import ArmParameters
from systems.elastic_joint_plant import store_estimate, stored_estimate
from systems.inverse_elastic_model import check_two_link, link_angles_to_motor_angles
from systems.references import ORDERS, LinkMotion


def _check_motion(motion, lookahead):
    if not isinstance(motion, LinkMotion):
        raise TypeError(f"motion must be a LinkMotion, got {type(motion).__name__}")
    try:
        la = float(lookahead)
    except (TypeError, ValueError) as err:
        raise TypeError(f"lookahead must be a number, got {lookahead!r}") from err
    if not math.isfinite(la) or la < 0.0:
        raise ValueError(f"lookahead must be finite and >= 0 s, got {lookahead!r}")
    return la


class LinkReferenceSource(LeafSystem):
    """q_d(t + lookahead) and its derivatives up to the 4th: output ``link_reference`` (5 n).

    Parameters
    ----------
    motion : LinkMotion
        The desired link motion.
    lookahead : float
        Time shift, s (>= 0).
    """

    def __init__(self, motion: LinkMotion, lookahead: float = 0.0):
        super().__init__()
        self._lookahead = _check_motion(motion, lookahead)
        self._motion = motion
        self.DeclareVectorOutputPort(
            "link_reference", ORDERS * motion.n, self._calc, {self.time_ticket()}
        )

    @property
    def motion(self) -> LinkMotion:
        return self._motion

    def _calc(self, context, output):
        for i, value in enumerate(self._motion.flat(context.get_time() + self._lookahead)):
            output.SetAtIndex(i, value)


class MotorReferenceSource(LeafSystem):
    """theta_d(t + lookahead) from eq (1) with the nominal arm: output ``theta_d`` (n, rad).

    Parameters
    ----------
    motion : LinkMotion
        The desired link motion.
    estimate : ArmParameters
        Nominal arm (numeric parameter 0; n = 2).
    lookahead : float
        Time shift, s (>= 0); Na Ts for the preview loop's theta_ahead.
    """

    def __init__(self, motion: LinkMotion, estimate: ArmParameters, lookahead: float = 0.0):
        super().__init__()
        self._lookahead = _check_motion(motion, lookahead)
        if not isinstance(estimate, ArmParameters):
            raise TypeError(f"estimate must be ArmParameters, got {type(estimate).__name__}")
        check_two_link(estimate)
        if estimate.n != motion.n:
            raise ValueError(f"motion has {motion.n} joints, estimate has {estimate.n}")
        self._motion = motion
        self._n = motion.n
        self.DeclareNumericParameter(BasicVector(estimate.to_vector()))
        self.DeclareVectorOutputPort(
            "theta_d", motion.n, self._calc, {self.time_ticket(), self.all_parameters_ticket()}
        )

    @property
    def motion(self) -> LinkMotion:
        return self._motion

    def theta_d(self, context, t: float) -> np.ndarray:
        """theta_d at absolute time ``t`` (no lookahead) with the parameters in ``context``, rad."""
        v = context.get_numeric_parameter(0).get_value().tolist()
        return np.array(link_angles_to_motor_angles(v, self._motion.derivatives(t)))

    def set_estimate(self, context, estimate: ArmParameters) -> None:
        """Store a different nominal arm in ``context``."""
        store_estimate(context, estimate, self._n)

    def get_estimate(self, context) -> ArmParameters:
        return stored_estimate(context, self._n)

    def _calc(self, context, output):
        v = context.get_numeric_parameter(0).get_value().tolist()
        d = self._motion.derivatives(context.get_time() + self._lookahead)
        theta = link_angles_to_motor_angles(v, d)
        output.SetAtIndex(0, theta[0])
        output.SetAtIndex(1, theta[1])
