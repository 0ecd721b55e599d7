"""InversionBasedController (Fig. 10) and its PID R(z)."""

import numpy as np
import pytest
import scipy.signal
from pydrake.systems.analysis import Simulator

from systems.arm_parameters import assist_arm
from systems.inverse_elastic_model import nominal_torque
from systems.inversion_based_controller import InversionBasedController
from systems.pid import PidGains
from systems.references import ORDERS, LinkMotion, SinusoidSegment

TS = 0.004
GAINS = (PidGains(kp=2000.0, ki=8000.0, kd=60.0, tf=0.002), PidGains(kp=300.0, ki=900.0, kd=5.0, tf=0.002))


def test_pid_tustin_response_equals_its_state_space():
    g = GAINS[0]
    A, B, C, D = g.discrete(TS)
    w = np.array([1.0, 30.0, 300.0])
    _, h = scipy.signal.dfreqresp(scipy.signal.dlti(A, B, C, D, dt=TS), w * TS)
    np.testing.assert_allclose(g.frequency_response(w, TS), h.ravel(), rtol=1e-9)
    # low frequencies: R(z) ~ R(s)
    s = 1j * 0.5
    r_s = g.kp + g.ki / s + g.kd * s / (g.tf * s + 1)
    np.testing.assert_allclose(g.frequency_response([0.5], TS)[0], r_s, rtol=1e-5)


def test_torque_is_tau_d_plus_pid_with_feedthrough():
    p = assist_arm()
    ctrl = InversionBasedController(p, GAINS, TS)
    ctx = ctrl.CreateDefaultContext()
    motion = LinkMotion((0.1, 0.2), (SinusoidSegment((0.3, 0.2), 1.0, 0.0, 2.0, 0.5),))
    d = motion.derivatives(0.7)
    ctrl.GetInputPort("link_reference").FixValue(ctx, np.array(motion.flat(0.7)))
    theta = np.array([0.11, 0.19])
    ctrl.GetInputPort("motor_angle").FixValue(ctx, theta)
    theta_d, tau_d = (np.array(x) for x in nominal_torque(p.to_vector().tolist(), d))
    np.testing.assert_allclose(ctrl.GetOutputPort("feedforward").Eval(ctx), np.concatenate([theta_d, tau_d]))
    e = theta_d - theta
    A = [g.discrete(TS) for g in GAINS]
    tau = ctrl.GetOutputPort("motor_torque").Eval(ctx)
    np.testing.assert_allclose(tau, tau_d + np.array([A[i][3][0, 0] * e[i] for i in range(2)]), rtol=1e-12)
    # after one sample: D e + C x[1], x[1] = B e
    sim = Simulator(ctrl, ctx)
    sim.Initialize()
    sim.AdvanceTo(TS)
    tau1 = ctrl.GetOutputPort("motor_torque").Eval(ctx)
    expect = [(A[i][2] @ (A[i][1][:, 0] * e[i]) + A[i][3][0, 0] * e[i])[0] for i in range(2)]
    np.testing.assert_allclose(tau1 - tau_d, expect, rtol=1e-9)
    assert ctrl.GetInputPort("link_reference").size() == ORDERS * 2


def test_rest_state_gives_requested_torque():
    ctrl = InversionBasedController(assist_arm(), GAINS, TS)
    x = ctrl.rest_state([0.0, 0.0], output=[12.0, -3.0])
    A, C = ctrl._A, ctrl._C
    np.testing.assert_allclose(C @ x, [12.0, -3.0], atol=1e-10)
    np.testing.assert_allclose(A @ x, x, atol=1e-12)


def test_bad_arguments_raise():
    with pytest.raises(ValueError, match="PidGains.kp"):
        PidGains(kp=-1.0, ki=0.0, kd=0.0, tf=0.01)
    with pytest.raises(ValueError, match="PidGains.tf"):
        PidGains(kp=1.0, ki=0.0, kd=0.0, tf=0.0)
    with pytest.raises(ValueError, match="gains must be 2"):
        InversionBasedController(assist_arm(), GAINS[:1], TS)
    with pytest.raises(ValueError, match="n = 2"):
        InversionBasedController(assist_arm().replace(
            link_lengths=(1.0,), masses=(1.0,), centers_of_mass=(0.5,), inertias=(0.1,),
            rotor_inertias=(0.1,), stiffness=(100.0,), link_friction=(0.0,), motor_friction=(0.0,)),
            GAINS[:1], TS)
    with pytest.raises(TypeError, match="estimate"):
        InversionBasedController("arm", GAINS, TS)
    with pytest.raises(ValueError, match="sample_time must be finite and > 0 s"):
        InversionBasedController(assist_arm(), GAINS, float("nan"))
    with pytest.raises(TypeError, match="sample_time must be a number"):
        InversionBasedController(assist_arm(), GAINS, "4 ms")
