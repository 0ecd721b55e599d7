"""Disturbance sources and the backward-difference velocity estimate."""

import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from systems.arm_parameters import assist_arm
from systems.disturbances import StepSignal, TipLoadTorque
from systems.rigid_body import rigid_terms
from systems.velocity_estimate import BackwardDifferenceVelocity


@pytest.mark.parametrize("q", [(0.0, 0.0), (0.4, -1.1), (-1.2, 0.7)])
def test_tip_load_is_the_gravity_torque_of_a_tip_payload(q):
    """-m g (dy/dq)^T equals minus the extra tau_G of the same mass as a payload (eq (1))."""
    arm = assist_arm()
    src = TipLoadTorque(arm, mass=1.3, release_time=0.5)
    ctx = src.CreateDefaultContext()
    src.GetInputPort("link_angle").FixValue(ctx, np.array(q))
    _, _, g0 = rigid_terms(arm, np.array(q), np.zeros(2))
    _, _, g1 = rigid_terms(arm.with_payload(1.3), np.array(q), np.zeros(2))
    tau = src.GetOutputPort("joint_disturbance_torque").Eval(ctx)
    np.testing.assert_allclose(tau, -(g1 - g0), atol=1e-12)
    ctx.SetTime(0.5)
    np.testing.assert_array_equal(src.GetOutputPort("joint_disturbance_torque").Eval(ctx), np.zeros(2))


def test_step_signal():
    s = StepSignal(2, step_time=0.3, amplitude=[0.0, 0.1])
    ctx = s.CreateDefaultContext()
    ctx.SetTime(0.299)
    np.testing.assert_array_equal(s.GetOutputPort("y").Eval(ctx), [0.0, 0.0])
    ctx.SetTime(0.3)
    np.testing.assert_array_equal(s.GetOutputPort("y").Eval(ctx), [0.0, 0.1])
    s.set_step(ctx, math.inf, [1.0, 1.0])
    np.testing.assert_array_equal(s.GetOutputPort("y").Eval(ctx), [0.0, 0.0])
    with pytest.raises(ValueError, match="amplitude"):
        StepSignal(2, 0.0, [1.0])
    with pytest.raises(ValueError, match="mass"):
        TipLoadTorque(assist_arm(), mass=-1.0)


def test_backward_difference_uses_the_current_and_previous_samples():
    ts = 0.004
    v = BackwardDifferenceVelocity(2, ts)
    ctx = v.CreateDefaultContext()
    v.set_previous_angle(ctx, [0.1, 0.2])
    port = v.GetInputPort("motor_angle")
    port.FixValue(ctx, [0.1, 0.2])
    np.testing.assert_array_equal(v.GetOutputPort("motor_velocity").Eval(ctx), [0.0, 0.0])
    sim = Simulator(v, ctx)
    sim.Initialize()
    sim.AdvanceTo(ts)  # update at t = 0 stored theta[0]
    port.FixValue(ctx, [0.104, 0.19])
    np.testing.assert_allclose(v.GetOutputPort("motor_velocity").Eval(ctx), [1.0, -2.5], rtol=1e-12)
    with pytest.raises(ValueError, match="sample_time"):
        BackwardDifferenceVelocity(2, 0.0)
    with pytest.raises(TypeError, match="sample_time must be a number"):  # systems.discrete_lti.check_period
        BackwardDifferenceVelocity(2, True)
