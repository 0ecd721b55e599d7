"""Both nominal loops' |S_jj| at experiment 1's frequencies (diagrams/tracking_sensitivity.py).

Reference values (source; tolerance):

| quantity | value | source | tolerance |
|---|---|---|---|
| \\|S_jj\\| of both loops | ``evalfr`` of G and K, ``inv`` | another route, same formula | 1e-9 rel. |
| preview / PID, 0.2 Hz, joint 1 / 2 | 2.424 / 3.577 | measured (a) | 1e-3 rel. |
| same, 2 Hz | 1.382 / 1.766 | measured (a) | 1e-3 rel. |

(a) arm 9090/1's stored search end, diagonal H_fb.

The 9090/1 controllers are the search end stored in tests/design/test_polish_stage.py (no search
runs here); the PID is :func:`diagrams.pid_tuning.tune_pid` on the nominal fit of that arm.
"""

import control
import numpy as np
import pytest

from design.control import structured_feedback as sf
from design.control.discretize import zoh
from design.control.law import PreviewLaw
from diagrams.design_inputs import configuration_models
from diagrams.identification.model import with_flexible
from diagrams.pid_tuning import torque_to_motor_angle, tune_pid
from diagrams.tracking_sensitivity import tracking_sensitivity
from tests.design.test_polish_stage import CONFIGURATIONS, IDENTIFIED, SEARCH_END, SEARCH_END_CROSS
from tests.support.sampled_arms import declared_arm, draw_arm

TS = 0.004
MEASURED_RATIO_9090_1 = [[2.424, 3.577], [1.382, 1.766]]  # rows 0.2 Hz, 2 Hz; joints 1, 2


@pytest.fixture(scope="module")
def arm_9090_1():
    rigid = declared_arm(draw_arm(9090, 1))
    models = configuration_models(rigid, CONFIGURATIONS, IDENTIFIED)
    sampled = zoh(control.ss(models[0]), TS)
    feedback = [sf.discrete_controller(s, sampled, j, TS) for j, s in enumerate(SEARCH_END)]
    one = control.ss([], [], [], [[1.0]], TS)  # H_ff plays no part in S
    law = PreviewLaw(TS, 7, feedback, (one, one), CONFIGURATIONS[0])
    nominal = with_flexible(rigid, np.asarray(IDENTIFIED[0]))
    pid = tune_pid(nominal, TS, q0=CONFIGURATIONS[0])
    return law, models[0], pid, nominal


def _sensitivity_by_evalfr(g, k, f_hz) -> np.ndarray:
    """|S_jj| of (I + G K)^-1 with G and K evaluated point by point by python-control's evalfr and
    an explicit inverse. (The closed loop built by ``control.feedback`` and evaluated as one system
    agrees to 4e-7 only: its ~50-state realization loses digits near z = 1, measured.)"""
    out = []
    for f in f_hz:
        z = np.exp(2j * np.pi * f * TS)
        gz, kz = (np.asarray(control.evalfr(x, z), dtype=complex).reshape(2, 2) for x in (g, k))
        out.append(np.abs(np.diag(np.linalg.inv(np.eye(2) + gz @ kz))))
    return np.array(out)


def test_sensitivities_match_python_control_feedback(arm_9090_1):
    law, g0, pid, nominal = arm_9090_1
    f = [0.2, 2.0, 20.0]
    cross = SEARCH_END_CROSS.discrete(TS)
    coupled = PreviewLaw(TS, law.anticipation_samples, law.feedback, law.feedforward,
                         law.nominal_configuration, cross)
    out = tracking_sensitivity(coupled, g0, pid, nominal, f)
    k = control.parallel(control.append(*law.feedback), cross)
    np.testing.assert_allclose(out.preview, _sensitivity_by_evalfr(zoh(control.ss(g0), TS), k, f), rtol=1e-9)
    r = control.append(*[control.ss(*g.discrete(TS), TS) for g in pid.gains])
    g_prime = control.c2d(torque_to_motor_angle(nominal, CONFIGURATIONS[0]), TS, method="zoh")
    np.testing.assert_allclose(out.inversion, _sensitivity_by_evalfr(g_prime, r, f), rtol=1e-9)
    np.testing.assert_allclose(out.ratio, out.preview / out.inversion, rtol=0)
    assert out.frequencies_hz == (0.2, 2.0, 20.0)


def test_the_pid_has_more_loop_gain_at_the_tracking_frequencies(arm_9090_1):
    law, g0, pid, nominal = arm_9090_1
    out = tracking_sensitivity(law, g0, pid, nominal, [0.2, 2.0])
    np.testing.assert_allclose(out.ratio, MEASURED_RATIO_9090_1, rtol=1e-3)
    # the loop gain a disturbance sees falls with frequency: |S| rises from 0.2 to 2 Hz in both loops
    assert np.all(out.preview[1] > out.preview[0]) and np.all(out.inversion[1] > out.inversion[0])


@pytest.mark.parametrize("freqs, match", [([], "frequencies_hz"), ([0.0], "frequencies_hz"),
                                          ([np.nan], "frequencies_hz"), ([125.0], "Nyquist")])
def test_bad_frequencies_are_refused(arm_9090_1, freqs, match):
    law, g0, pid, nominal = arm_9090_1
    with pytest.raises(ValueError, match=match):
        tracking_sensitivity(law, g0, pid, nominal, freqs)


def test_a_discrete_model_or_another_sample_time_is_refused(arm_9090_1):
    law, g0, pid, nominal = arm_9090_1
    with pytest.raises(ValueError, match="g0 must be a continuous 2x2"):
        tracking_sensitivity(law, zoh(control.ss(g0), TS), pid, nominal, [0.2])
    from diagrams.pid_tuning import PidDesign

    with pytest.raises(ValueError, match="pid.sample_time"):
        tracking_sensitivity(law, g0, PidDesign(pid.gains, 0.002), nominal, [0.2])
