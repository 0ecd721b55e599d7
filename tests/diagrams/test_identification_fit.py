"""Grey-box fit on simulated data with the default noise (issue 3's accuracy requirement)."""

import numpy as np
import pytest

from design.identification.excitation import ExcitationPlan
from diagrams.identification.experiments import Campaign, MeasurementNoise, record_campaign
from diagrams.identification.model import elastic_vector
from diagrams.identification.pipeline import identify_from_folder
from systems.arm_parameters import assist_arm

# Tuning (input RMS, PD gains, noise level, weighting) used seeds 5 and 2026; this test uses 31.
SEED = 31


@pytest.mark.slow
def test_default_noise_fit_recovers_k_within_2_percent_and_friction_within_15(tmp_path):
    """Default campaign at q = (0, 0): N_p = 2^12, 6 realizations x 2 joints, 2 periods (1
    discarded), 2^17 counts/rev encoder plus 1e-5 rad white noise, paper weighting W = 1/sigma.
    The start is far from the truth (K +30 %/-25 %, F_v x2/x0.5, F_vm x0.6/x1.6)."""
    arm = assist_arm()
    plan = ExcitationPlan(seed=SEED)
    record_campaign(Campaign(arm, [[0.0, 0.0]], plan, noise=MeasurementNoise(), seed=SEED), tmp_path,
                 max_workers=2)
    truth = elastic_vector(arm)
    start = truth * np.array([1.3, 0.75, 2.0, 0.5, 0.6, 1.6])
    model = identify_from_folder(tmp_path, arm, initial_guess=start)
    n = arm.n
    K, Fv, Fvm = (model.nominal_parameters[i * n:(i + 1) * n] for i in range(3))
    np.testing.assert_allclose(K, arm.stiffness, rtol=0.02)
    np.testing.assert_allclose(Fv, arm.link_friction, rtol=0.15)
    np.testing.assert_allclose(Fvm, arm.motor_friction, rtol=0.15)
    assert np.all(np.isfinite(model.stiffness_se)) and np.all(model.stiffness_se > 0)
    assert all(model.metadata["fit_success"])
    # the fit started far away: a fit that did not move would fail the tolerances above
    assert np.all(np.abs(start / truth - 1) > 0.2)
