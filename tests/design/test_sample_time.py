"""design/sample_time.check_period, design/'s one sample-time validator, and every place in
design/ that takes a sample time through it: each refuses a bool, 0, a negative, NaN, an infinity
and a string with the argument's name (and the caller's file) in the message."""

import json
import math
import re
from dataclasses import replace

import control
import pytest

from design.control.controller_file import FORMAT, load_controllers
from design.control.cross_feedback import CrossFeedback
from design.control.discretize import delay_allpass, discrete_delay, discretize_controller, tustin, zoh
from design.control.law import PreviewLaw
from design.control.weights import DesignConfig
from design.identification.data import DATA_FORMAT, DATA_VERSION, MANIFEST, read_manifest
from design.sample_time import check_period
from tests.design.test_identification_model import _model

BAD = [True, 0, -1, math.nan, math.inf, "0.004"]
"""Values that are not a sample time: True (JSON true equals 1), zero, negative, NaN, an
infinity, a number written as a string."""

SYS = control.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]])
CROSS = CrossFeedback(2, 3.4, (4000.0, 3000.0), ((0, 1, -0.7, -0.2), (1, 0, 0.1, 0.36)))


def _controller_file(tmp_path, ts):
    path = tmp_path / "c.json"
    path.write_text(json.dumps({"format": FORMAT, "version": 1, "sample_time": ts,
                                "anticipation_samples": 0, "law": "", "joints": [{}]}))
    load_controllers(path)


def _manifest(tmp_path, ts):
    (tmp_path / MANIFEST).write_text(json.dumps({
        "format": DATA_FORMAT, "version": DATA_VERSION, "sample_time": ts, "period_samples": 8,
        "n_joints": 2, "experiments": []}))
    read_manifest(tmp_path)


CALL_SITES = {
    # name in the message (``{tmp}``: the test's folder), the call with the value
    "check_period": ("Ts", lambda tmp, ts: check_period("Ts", ts)),
    "controller file": ("{tmp}/c.json: sample_time", _controller_file),
    "data manifest": (f"{{tmp}}/{MANIFEST}: 'sample_time'", _manifest),
    "IdentifiedModel": ("IdentifiedModel.sample_time", lambda tmp, ts: replace(_model(), sample_time=ts)),
    "PreviewLaw": ("PreviewLaw.sample_time",
                   lambda tmp, ts: PreviewLaw(sample_time=ts, anticipation_samples=0, feedback=(SYS,),
                                              feedforward=(SYS,))),
    "DesignConfig": ("DesignConfig.sample_time", lambda tmp, ts: DesignConfig(sample_time=ts)),
    "DesignConfig.from_dict": ("DesignConfig.sample_time",
                               lambda tmp, ts: DesignConfig.from_dict({"sample_time": ts})),
    "tustin": ("ts", lambda tmp, ts: tustin(SYS, ts)),
    "zoh": ("ts", lambda tmp, ts: zoh(SYS, ts)),
    "delay_allpass": ("ts", lambda tmp, ts: delay_allpass(2, ts)),
    "discrete_delay": ("ts", lambda tmp, ts: discrete_delay(2, ts)),
    "discretize_controller": ("ts", lambda tmp, ts: discretize_controller(SYS, ts)),
    "CrossFeedback.term_discrete": ("ts", lambda tmp, ts: CROSS.term_discrete(0, ts)),
}


@pytest.mark.parametrize("value", BAD, ids=repr)
@pytest.mark.parametrize("site", CALL_SITES)
def test_every_call_site_refuses_what_is_not_a_sample_time_by_name(tmp_path, site, value):
    name, call = CALL_SITES[site]
    message = f"{name.format(tmp=tmp_path)} must be a finite number > 0 s, got {value!r}"
    with pytest.raises(ValueError, match=f"^{re.escape(message)}$"):
        call(tmp_path, value)


@pytest.mark.parametrize("value", [0.004, 4, 1e-3])
def test_a_finite_positive_number_is_its_float(value):
    ts = check_period("Ts", value)
    assert type(ts) is float and ts == value
