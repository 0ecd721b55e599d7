"""The normalized four-block feedback design (exact integrator, hold in the plant, W2 W3 = 1)."""

import control
import numpy as np
import pytest
from numpy.testing import assert_allclose

from design.analysis.lti import hinf_norm
from design.analysis.spec import DesignSpec
from design.analysis.verification import settling_time
from design.control.discretize import zoh
from design.control.siso_model import siso_approximation
from design.control.tuned_feedback import ShapingParameters, screen, shaped_feedback, tune_feedback
from diagrams.design_inputs import model_design_inputs

TS = 0.004


@pytest.fixture(scope="module")
def inputs():
    return model_design_inputs()


@pytest.mark.parametrize("joint", [0, 1])
def test_normalized_problem_has_no_gamma_floor_and_gives_integral_action(inputs, joint):
    model = siso_approximation(inputs.G0, joint)
    wd = inputs.w_delta[joint][joint]
    d = shaped_feedback(model, wd, inputs.resonance_range_hz[0], ShapingParameters(), TS)
    # gamma of a normalized (coprime-factor-like) four-block problem: measured 1.87 / 1.76;
    # the old shifted-integrator problem was pinned at 4.29 / 15.3 by W2 H S at DC
    assert 1.0 < d.synthesis.gamma < 3.0
    # independent norm of the closed loop of the generalized plant (dense sweep)
    assert_allclose(hinf_norm(d.synthesis.closed_loop)[0], d.synthesis.gamma_verified, rtol=0.01)
    # exact integrator kept at z = 1 with a positive gain (e = r - theta, u = +H e)
    assert d.discrete.A[0, 0] == 1.0 and d.isolated.integral_gain > 0
    Gd = zoh(model.system(0.0), TS)
    assert np.abs(np.linalg.eigvals(control.feedback(Gd * d.discrete, 1).A)).max() < 1
    # a step at the plant input is rejected: 5 % settling measured 0.54 / 0.55 s (old design 2.2 / 1.6 s)
    t = np.arange(750) * TS
    y = np.squeeze(control.forced_response(control.feedback(Gd, d.discrete), t, np.ones(t.size)).outputs)
    assert settling_time(y, TS, 0.05) < 0.8
    assert abs(y[-1]) < 0.01 * np.abs(y).max()


def test_bad_parameters_are_refused():
    with pytest.raises(ValueError, match="eps_max"):
        ShapingParameters(eps_max=0.6)
    with pytest.raises(ValueError, match="crossover_hz"):
        ShapingParameters(crossover_hz=0.0)


@pytest.mark.slow
def test_tuning_keeps_a_candidate_no_worse_than_its_start_and_reports_it(inputs):
    model = siso_approximation(inputs.G0, 0)
    wd, rr = inputs.w_delta[0][0], inputs.resonance_range_hz[0]
    sampled = [zoh(g, TS) for g in inputs.models]
    spec = DesignSpec()
    f = np.logspace(-2, np.log10(0.4999 / TS), 800)
    start = screen(shaped_feedback(model, wd, rr, ShapingParameters(), TS).discrete, 0, sampled, spec, f)
    r = tune_feedback(model, wd, rr, sampled, spec, TS, n_random=3, seed=1)
    # the reported violation is the screen of the selected parameters, recomputed here
    again = screen(shaped_feedback(model, wd, rr, r.parameters, TS).discrete, 0, sampled, spec, f)
    assert_allclose(r.violation, again, atol=0.05)
    # robust selection: among the best three, the kept one has the best worst neighbour, so its own
    # violation can exceed the start's only when the start's neighbours are worse
    assert r.violation <= start + 1e-9 or r.neighbour_violation <= start + 1e-9
    assert r.candidates >= 4 + 6
