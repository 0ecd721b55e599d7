"""PreviewHinfController: the discrete law u = H_fb (theta_ref - theta) + H_ff theta_ahead, its
sampling convention (u[k] uses the inputs at k through D) and its input checks."""

import control
import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from systems.preview_hinf_controller import PreviewHinfController

TS = 0.004


def _blocks():
    rng = np.random.default_rng(3)
    fb = [control.drss(3, 1, 1) for _ in range(2)]
    ff = [control.drss(4, 1, 1) for _ in range(2)]
    # drss returns dt=True; give them the sample time and a non-zero D
    fb = [control.ss(s.A, s.B, s.C, rng.normal(size=(1, 1)), TS) for s in fb]
    ff = [control.ss(s.A, s.B, s.C, rng.normal(size=(1, 1)), TS) for s in ff]
    return fb, ff


def test_samples_match_a_direct_recursion_with_feedthrough():
    fb, ff = _blocks()
    ctrl = PreviewHinfController(fb, ff, TS)
    ctx = ctrl.CreateDefaultContext()
    ahead, ref, theta = np.array([0.3, -0.2]), np.array([0.1, 0.4]), np.array([-0.05, 0.25])
    ctrl.GetInputPort("theta_ahead").FixValue(ctx, ahead)
    ctrl.GetInputPort("theta_ref").FixValue(ctx, ref)
    ctrl.GetInputPort("motor_angle").FixValue(ctx, theta)
    sim = Simulator(ctrl, ctx)
    sim.Initialize()
    e = ref - theta
    xs = [np.zeros(s.nstates) for s in fb + ff]
    for k in range(6):
        # the output at sample k: C x[k] + D w[k] (x[k] after the updates at 0 .. k-1; note that
        # AdvanceTo(0) would already perform the update at t = 0)
        if k > 0:
            sim.AdvanceTo(k * TS)
        u = ctrl.GetOutputPort("u").Eval(ctx)
        expected = np.zeros(2)
        for i in range(2):
            for j, (sys, w) in enumerate(((fb[i], e[i]), (ff[i], ahead[i]))):
                idx = i + 2 * j
                expected[i] += (sys.C @ xs[idx] + sys.D[0, 0] * w)[0]
        # the LeafSystem's update and this recursion sum in other orders: 1.9e-10 relative on a
        # u of -177 under OPENBLAS_CORETYPE=Prescott (below 1e-10 under Haswell)
        np.testing.assert_allclose(u, expected, rtol=1e-9, atol=1e-12)
        for i in range(2):
            for j, (sys, w) in enumerate(((fb[i], e[i]), (ff[i], ahead[i]))):
                idx = i + 2 * j
                xs[idx] = sys.A @ xs[idx] + sys.B[:, 0] * w


def test_sign_convention_u_is_plus_hfb_times_error():
    gain = control.ss([], [], [], [[2.0]], TS)
    zero = control.ss([], [], [], [[0.0]], TS)
    ctrl = PreviewHinfController([gain], [zero], TS)
    ctx = ctrl.CreateDefaultContext()
    ctrl.GetInputPort("theta_ahead").FixValue(ctx, [5.0])
    ctrl.GetInputPort("theta_ref").FixValue(ctx, [1.0])
    ctrl.GetInputPort("motor_angle").FixValue(ctx, [0.25])
    assert ctrl.GetOutputPort("u").Eval(ctx)[0] == pytest.approx(2.0 * (1.0 - 0.25), abs=1e-15)


def test_rest_state_holds_a_requested_output():
    fb = [control.ss([[1.0]], [[TS]], [[3.0]], [[0.5]], TS)]  # an integrator-based H_fb
    ff = [control.ss([[0.5]], [[1.0]], [[0.2]], [[0.1]], TS)]
    ctrl = PreviewHinfController(fb, ff, TS)
    x = ctrl.rest_state([0.7], [0.7], [0.7], u=[1.5])
    ctx = ctrl.CreateDefaultContext()
    ctrl.set_controller_state(ctx, x)
    for name in ("theta_ahead", "theta_ref", "motor_angle"):
        ctrl.GetInputPort(name).FixValue(ctx, [0.7])
    sim = Simulator(ctrl, ctx)
    sim.AdvanceTo(10 * TS)
    assert ctrl.GetOutputPort("u").Eval(ctx)[0] == pytest.approx(1.5, abs=1e-12)
    np.testing.assert_allclose(ctrl.controller_state(ctx), x, atol=1e-12)


def test_bad_designs_raise():
    fb, ff = _blocks()
    with pytest.raises(ValueError, match="dt = 0.004"):
        PreviewHinfController([control.ss(s.A, s.B, s.C, s.D, 0.01) for s in fb], ff, TS)
    with pytest.raises(ValueError, match="one system per joint"):
        PreviewHinfController(fb, ff[:1], TS)
    with pytest.raises(ValueError, match="SISO"):
        PreviewHinfController([(np.eye(2), np.ones((2, 2)), np.ones((1, 2)), np.ones((1, 2)))] * 2, ff, TS)
    with pytest.raises(ValueError, match="non-finite"):
        PreviewHinfController([(np.eye(1) * np.nan, np.ones((1, 1)), np.ones((1, 1)), np.ones((1, 1)))] * 2,
                              ff, TS)
    with pytest.raises(ValueError, match="sample_time"):
        PreviewHinfController(fb, ff, -1.0)
    with pytest.raises(TypeError, match="sample_time"):
        PreviewHinfController.from_law(object())
