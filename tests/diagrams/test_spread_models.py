"""The spread item's corner models, built from an arm with Drake's linearization."""

import numpy as np
import pytest

from design.analysis.spec import DesignSpec
from design.analysis.spread import SpreadCorner, spread_corners
from diagrams.design_inputs import spread_arm, spread_models
from diagrams.loops.compensated_arm import linearize_compensated_arm
from systems.arm_parameters import assist_arm


def test_spread_arm_carries_the_corner():
    arm = assist_arm().with_payload(0.5)
    a = spread_arm(arm, SpreadCorner(3.0, 0.7, 0.7))
    assert a.payload == 3.0
    np.testing.assert_allclose(a.stiffness, 0.7 * np.asarray(arm.stiffness))
    np.testing.assert_allclose(a.link_friction, 0.7 * np.asarray(arm.link_friction))
    np.testing.assert_allclose(a.motor_friction, 0.7 * np.asarray(arm.motor_friction))
    assert a.masses == arm.masses and a.rotor_inertias == arm.rotor_inertias


def test_spread_models_are_the_corners_linearized_under_the_arms_compensator():
    arm = assist_arm()
    spec = DesignSpec().with_spread_item()
    models = spread_models(arm, spec)
    corners = spread_corners(spec)
    assert len(models) == len(corners) == 10
    assert all(g.isctime() and (g.ninputs, g.noutputs) == (2, 2) for g in models)
    # the heavy, soft corner: its plant with 3 kg and K 0.7x, the compensator with the nominal arm
    ref = linearize_compensated_arm(spread_arm(arm, corners[6]), (0.0, 0.0), estimate=arm)
    w = 2 * np.pi * np.array([0.5, 2.0, 5.0])
    np.testing.assert_allclose(models[6](1j * w), ref(1j * w), rtol=1e-12)
    assert spread_models(arm, DesignSpec()) == []


def test_an_arm_with_a_payload_spreads_from_it():
    arm = assist_arm().with_payload(0.9)
    models = spread_models(arm, DesignSpec().with_spread_item())
    assert len(models) == len(spread_corners(DesignSpec().with_spread_item(), 0.9))
    # the first stiff-edge corner is 0.35 kg above the arm's own payload, K 1.3x
    c = spread_corners(DesignSpec().with_spread_item(), 0.9)[0]
    assert c.payload_kg == pytest.approx(0.9 + 2.1 / 6)
