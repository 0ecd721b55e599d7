"""The controller file records q_0, the configuration of G_0, and the coupled loop linearizes its
remainder feedforward there (systems/residual_feedforward.py, docs/design.md).

| case (hold at q = (0.6, -0.4) rad, fixture coupled law) | remainder at rest (rad/s^2) | tolerance | source |
|---|---|---|---|
| file records q_0 = (0.6, -0.4) | 0, 0 | 1e-12 | exact: linearized where the arm rests |
| version 2 file (no q_0: (0, 0)) | -5.0e-3, -8.9e-4 | 2 % | gravity's static part, docs/design.md |
"""

import json

import numpy as np
import pytest

from design.control.controller_file import (
    VERSION,
    ControllerFile,
    JointControllers,
    load_controllers,
    save_controllers,
)
from design.control.law import PreviewLaw
from diagrams.loops.preview import build_preview_loop
from systems.arm_parameters import assist_arm
from systems.references import hold
from tests.support.fixture_design import coupled_law

Q = (0.6, -0.4)


def _file(law: PreviewLaw, q0) -> ControllerFile:
    joints = tuple(JointControllers(h, None) for h in law.feedback)
    return ControllerFile(law.sample_time, law.anticipation_samples, joints, law.feedforward, q0)


def _remainder_at_rest(law) -> np.ndarray:
    arm = assist_arm()
    res = build_preview_loop(law, hold(Q), arm).parts["residual_feedforward"]
    return np.asarray(res.rest_output(res.CreateDefaultContext()))


def test_recorded_configuration_round_trips_and_reaches_the_remainder(tmp_path):
    path = tmp_path / "design.json"
    save_controllers(path, _file(coupled_law(), Q))
    doc = json.loads(path.read_text())
    assert doc["version"] == VERSION and doc["nominal_configuration"] == list(Q)
    cf = load_controllers(path)
    assert cf.nominal_configuration == Q and cf.law.nominal_configuration == Q
    np.testing.assert_allclose(_remainder_at_rest(cf), 0.0, atol=1e-12)


def test_a_version_2_file_means_the_zero_configuration(tmp_path):
    path = tmp_path / "design.json"
    save_controllers(path, _file(coupled_law(), None))
    doc = json.loads(path.read_text())
    assert "nominal_configuration" not in doc
    doc["version"] = 2
    del doc["feedback_pole_frequencies_hz"], doc["matrices_sha256"]  # keys of later versions
    path.write_text(json.dumps(doc))
    cf = load_controllers(path)
    assert cf.nominal_configuration is None
    np.testing.assert_allclose(_remainder_at_rest(cf), [-5.0e-3, -8.9e-4], rtol=0.02)


def test_a_version_2_file_with_a_configuration_is_refused(tmp_path):
    path = tmp_path / "design.json"
    save_controllers(path, _file(coupled_law(), Q))
    doc = json.loads(path.read_text())
    doc["version"] = 2
    del doc["feedback_pole_frequencies_hz"], doc["matrices_sha256"]  # keys of later versions
    path.write_text(json.dumps(doc))
    with pytest.raises(ValueError, match="unknown keys.*nominal_configuration"):
        load_controllers(path)


@pytest.mark.parametrize("q0", [(0.1,), (0.0, float("nan")), ("a", "b")])
def test_bad_configurations_name_the_field(tmp_path, q0):
    with pytest.raises(ValueError, match="nominal_configuration must be 2 finite angles"):
        _file(coupled_law(), q0)
    path = tmp_path / "design.json"
    save_controllers(path, _file(coupled_law(), Q))
    doc = json.loads(path.read_text())
    doc["nominal_configuration"] = list(q0)
    path.write_text(json.dumps(doc).replace("NaN", "1e999"))
    with pytest.raises(ValueError, match="nominal_configuration must be 2 finite angles"):
        load_controllers(path)
