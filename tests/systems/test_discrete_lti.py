"""systems/discrete_lti.check_period, systems/' one sample-time validator, and every system of
systems/ that takes a sample time through it: each refuses a bool, 0, a negative, NaN, an infinity
and a string, naming ``sample_time`` and the value (``TypeError`` for what is not a number,
``ValueError`` for a number that is not finite and > 0)."""

import math
import re

import control
import pytest

from systems.arm_parameters import assist_arm
from systems.discrete_lti import check_period
from systems.identification_controller import IdentificationController
from systems.inversion_based_controller import InversionBasedController
from systems.pid import PidGains
from systems.preview_hinf_controller import PreviewHinfController
from systems.references import hold
from systems.residual_feedforward import NonlinearResidualFeedforward
from systems.velocity_estimate import BackwardDifferenceVelocity

NOT_A_NUMBER = [True, "0.004"]
"""True (JSON true equals 1 in Python) and a number written as a string: ``TypeError``."""
NOT_POSITIVE_FINITE = [0, -1, math.nan, math.inf]
"""Numbers that are not a sample time: ``ValueError``."""

GAINS = PidGains(kp=2000.0, ki=8000.0, kd=60.0, tf=0.002)
GAIN = control.ss([], [], [], [[2.0]], 0.004)

CALL_SITES = {
    "check_period": lambda ts: check_period("sample_time", ts),
    "PidGains.discrete": lambda ts: GAINS.discrete(ts),
    "IdentificationController": lambda ts: IdentificationController(2, ts, 3),
    "BackwardDifferenceVelocity": lambda ts: BackwardDifferenceVelocity(2, ts),
    "InversionBasedController": lambda ts: InversionBasedController(assist_arm(), (GAINS, GAINS), ts),
    "PreviewHinfController": lambda ts: PreviewHinfController([GAIN], [GAIN], ts),
    "NonlinearResidualFeedforward": lambda ts: NonlinearResidualFeedforward(hold((0.0, 0.0)), assist_arm(),
                                                                            ts),
}


@pytest.mark.parametrize("value", NOT_A_NUMBER + NOT_POSITIVE_FINITE, ids=repr)
@pytest.mark.parametrize("site", CALL_SITES)
def test_every_call_site_refuses_what_is_not_a_sample_time_by_name(site, value):
    if isinstance(value, bool | str):
        error, message = TypeError, f"sample_time must be a number, got {value!r}"
    else:
        error, message = ValueError, f"sample_time must be finite and > 0 s, got {value!r}"
    with pytest.raises(error, match=f"^{re.escape(message)}$"):
        CALL_SITES[site](value)


@pytest.mark.parametrize("value", [0.004, 4, 1e-3])
def test_a_finite_positive_number_is_its_float(value):
    ts = check_period("sample_time", value)
    assert type(ts) is float and ts == value
