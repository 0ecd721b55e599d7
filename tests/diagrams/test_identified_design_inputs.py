"""Design inputs from an identified model's per-configuration grey-box fits."""

import numpy as np

from design.analysis.lti import freqresp
from diagrams.design_inputs import identified_design_inputs, model_design_inputs
from diagrams.scenario import Scenario
from systems.arm_parameters import assist_arm


class FakeIdentified:
    """The attributes identified_design_inputs reads, with exactly known fits."""

    def __init__(self, configurations, params):
        self.configurations = configurations
        self.stiffness, self.link_friction, self.motor_friction = params[0]
        self.configuration_parameters = np.asarray(params)


def test_exact_fits_give_the_model_based_inputs():
    arm = assist_arm()
    cfgs = Scenario().configuration_array[[0, 3, 4]]
    exact = [(arm.stiffness, arm.link_friction, arm.motor_friction)] * 3
    got = identified_design_inputs(FakeIdentified(cfgs, exact), arm)
    ref = model_design_inputs(arm, cfgs)
    w = 2 * np.pi * np.array([1.0, 6.0, 20.0, 60.0])
    for i in range(2):
        np.testing.assert_allclose(freqresp(got.w_delta[i][i], w), freqresp(ref.w_delta[i][i], w), rtol=1e-9)
    np.testing.assert_allclose(got.resonance_range_hz, ref.resonance_range_hz, rtol=1e-12)


def test_per_configuration_fits_enter_the_spread():
    arm = assist_arm()
    cfgs = Scenario().configuration_array[[0, 3]]
    exact = [(arm.stiffness, arm.link_friction, arm.motor_friction)] * 2
    soft = [exact[0], (tuple(0.8 * k for k in arm.stiffness), arm.link_friction, arm.motor_friction)]
    a = identified_design_inputs(FakeIdentified(cfgs, exact), arm)
    b = identified_design_inputs(FakeIdentified(cfgs, soft), arm)
    # a 20 % softer arm at the second configuration moves its resonances: more uncertainty there
    assert b.resonance_range_hz[0, 1] < a.resonance_range_hz[0, 1] - 0.3
    f = a.frequencies_hz
    assert np.max(b.delta_g[:, 0, 0] / np.maximum(a.delta_g[:, 0, 0], 1e-300)) > 2.0
    assert np.all(np.abs(freqresp(b.w_delta[0][0], 2 * np.pi * f))[0, 0] >= 0.999 * b.delta_g[:, 0, 0])
