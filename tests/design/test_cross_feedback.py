"""The link-mode cross feedback: its transfer function, its place in the law, the controller file
and the verification.

Reference values (exact, from the formula of design.control.cross_feedback):

| quantity | value | tolerance |
|---|---|---|
| C_ij(j w_0) | g_i (a + j b) / (1 + j / r) | 1e-12 relative |
| C_ij(0) | 0 (no DC gain) | 1e-15 |
| loop-at-a-time disk margin of a decoupled plant | the SISO loop's disk margin | 1e-12 relative |
"""

import control
import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from design.analysis.margins import balanced_disk_margin
from design.analysis.verification import loop_at_a_time_disk_margins
from design.control.controller_file import (
    ControllerFile,
    JointControllers,
    load_controllers,
    save_controllers,
)
from design.control.cross_feedback import CrossFeedback, link_mode_frequency_hz
from design.control.law import PreviewLaw
from systems.preview_hinf_controller import PreviewHinfController

TS = 0.004
CROSS = CrossFeedback(2, 3.4, (4000.0, 3000.0), ((0, 1, -0.7, -0.2), (1, 0, 0.1, 0.36)))


def _response(system, s):
    return np.asarray(control.evalfr(system, s), dtype=complex)


def test_response_at_the_band_centre_is_the_gains():
    w0, r = 2 * np.pi * CROSS.frequency_hz, CROSS.rolloff_ratio
    c = _response(CROSS.system(), 1j * w0)
    expected = np.array([[0.0, 4000.0 * (-0.7 - 0.2j)], [3000.0 * (0.1 + 0.36j), 0.0]]) / (1 + 1j / r)
    np.testing.assert_allclose(c, expected, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(_response(CROSS.system(), 0.0), np.zeros((2, 2)), atol=1e-15)


def test_tustin_form_matches_the_continuous_one_below_the_band():
    for f in (0.2, 1.0, 3.4):
        cd = _response(CROSS.discrete(TS), np.exp(1j * 2 * np.pi * f * TS))
        cc = _response(CROSS.system(), 1j * 2 * np.pi * f)
        # Tustin's frequency warping: w_c = (2/Ts) tan(w Ts / 2), 0.5 % at 3.4 Hz
        np.testing.assert_allclose(cd, cc, rtol=6e-3 * (f / 3.4) ** 2 + 1e-9, atol=1e-9)


def test_vector_round_trip_and_bad_values():
    x = CROSS.vector()
    np.testing.assert_array_equal(x, [-0.7, -0.2, 0.1, 0.36])
    assert CROSS.with_vector(x) == CROSS
    with pytest.raises(ValueError, match="must differ"):
        CrossFeedback(2, 3.4, (1.0, 1.0), ((0, 0, 1.0, 0.0),))
    with pytest.raises(ValueError, match="scales needs 2"):
        CrossFeedback(2, 3.4, (1.0,), ())
    with pytest.raises(ValueError, match="frequency_hz must be finite"):
        CrossFeedback(2, float("nan"), (1.0, 1.0), ())


def test_link_mode_frequency_is_the_lightest_zero_in_the_band():
    # a lightly damped zero pair at 4 Hz and a heavy one at 8 Hz, on the diagonal
    wz = 2 * np.pi * 4.0
    g = control.tf([1, 2 * 0.02 * wz, wz * wz], [1, 30, 400, 0, 0])
    w8 = 2 * np.pi * 8.0
    h = control.tf([1, 2 * 0.5 * w8, w8 * w8], [1, 30, 400, 0, 0])
    G = control.ss(control.append(control.ss(g), control.ss(h)))
    assert link_mode_frequency_hz(G) == pytest.approx(4.0, rel=1e-9)
    with pytest.raises(ValueError, match="no complex transmission zero"):
        link_mode_frequency_hz(control.ss(control.tf([1], [1, 2, 1])))


def _diag_law(cross):
    fb = [control.ss([[0.5]], [[1.0]], [[2.0]], [[3.0]], TS),
          control.ss([[0.2]], [[1.0]], [[1.0]], [[1.5]], TS)]
    ff = [control.ss([[0.1]], [[1.0]], [[0.0]], [[0.0]], TS)] * 2  # H_ff = 0 (one state, stable)
    return PreviewLaw(TS, 0, tuple(fb), tuple(ff), None, cross)


def test_leaf_system_adds_the_cross_terms_to_u():
    cross = CROSS.discrete(TS)
    law = _diag_law(cross)
    ctrl = PreviewHinfController.from_law(law)
    ctx = ctrl.CreateDefaultContext()
    theta = np.array([0.01, -0.02])
    ctrl.GetInputPort("theta_ahead").FixValue(ctx, np.zeros(2))
    ctrl.GetInputPort("theta_ref").FixValue(ctx, np.zeros(2))
    ctrl.GetInputPort("motor_angle").FixValue(ctx, theta)
    sim = Simulator(ctrl, ctx)
    sim.Initialize()
    # the law's whole feedback, simulated independently: u = K e with e = -theta held constant
    K = law.feedback_system()
    steps = 8
    ref = control.forced_response(K, np.arange(steps) * TS, np.tile(-theta[:, None], steps)).outputs
    for k in range(steps):
        if k > 0:
            sim.AdvanceTo(k * TS)
        np.testing.assert_allclose(ctrl.GetOutputPort("u").Eval(ctx), ref[:, k], rtol=1e-10, atol=1e-12)


def test_controller_file_keeps_the_cross_feedback_exactly(tmp_path):
    law = _diag_law(CROSS.discrete(TS))
    joints = tuple(JointControllers(h, f) for h, f in zip(law.feedback, law.feedforward, strict=True))
    path = tmp_path / "c.json"
    save_controllers(path, ControllerFile(TS, 0, joints, cross_feedback=law.cross_feedback))
    back = load_controllers(path).law.cross_feedback
    for k in "ABCD":
        ours = np.asarray(getattr(law.cross_feedback, k))
        np.testing.assert_array_equal(np.asarray(getattr(back, k)), ours)


def test_loop_at_a_time_margin_of_a_decoupled_loop_is_the_siso_one():
    w = 2 * np.pi * np.logspace(-1, 2, 400)
    rng = np.random.default_rng(11)
    g = np.zeros((w.size, 2, 2), dtype=complex)
    k = np.zeros_like(g)
    for j in range(2):
        g[:, j, j] = 1.0 / (1j * w * (1j * w / (20 + 5 * j) + 1))
        k[:, j, j] = 30.0 * (1 + rng.uniform()) * (1 + 1j * w / 50) / (1 + 1j * w / 400)
    got = loop_at_a_time_disk_margins(g, k)
    for j in range(2):
        assert got[j] == pytest.approx(balanced_disk_margin(1 / (1 + g[:, j, j] * k[:, j, j])), rel=1e-12)
