"""ArmParameters validation, copies and serialization."""

import math

import numpy as np
import pytest

from diagrams.scenario import Scenario
from systems.arm_parameters import ArmParameters, assist_arm


def test_default_arm_uses_the_papers_identified_elastic_parameters():
    from design import paper  # the one home of the paper's numbers (Section III-C)

    p = assist_arm()
    assert p.n == 2
    for field, values in paper.ELASTIC.items():
        assert getattr(p, field) == values, field
    # +/-1 rad on j1 moves the extended arm's tip 1.35 m vertically (Section IV-B2)
    assert 2 * sum(p.link_lengths) * math.sin(1.0) == pytest.approx(1.35, abs=0.01)


@pytest.mark.parametrize(
    "field, value, match",
    [
        ("stiffness", (699.7, -1.0), r"stiffness\[1\] must be > 0, got -1.0"),
        ("masses", (0.0, 1.0), r"masses\[0\] must be > 0"),
        ("inertias", (0.1, float("nan")), r"inertias\[1\] must be finite"),
        ("link_friction", (-0.1, 0.4), r"link_friction\[0\] must be >= 0"),
        ("motor_friction", (1.0,), r"motor_friction has 1 entries, expected 2"),
        ("rotor_inertias", (1.0, 2.0, 3.0), r"rotor_inertias has 3 entries"),
        ("payload", -1.0, r"payload must be finite and >= 0"),
        ("gravity", float("inf"), r"gravity must be finite"),
        ("link_lengths", ((0.4, 0.3), (0.1, 0.2)), r"link_lengths must be one-dimensional"),
        # coercions float() would accept: refused, not converted (a JSON true or "1" is an error)
        ("masses", (True, 1.4), r"masses\[0\] must be a number, got True"),
        ("masses", ("2.2", 1.4), r"masses\[0\] must be a number, got '2.2'"),
        ("payload", "1", r"payload must be a number, got '1'"),
        ("payload", True, r"payload must be a number, got True"),
        ("centers_of_mass", (0.5, 0.14), r"centers_of_mass\[0\] = 0.5 m lies outside its link"),
    ],
)
def test_bad_fields_raise_naming_field_and_value(field, value, match):
    with pytest.raises(ValueError, match=match):
        assist_arm().replace(**{field: value})


def test_with_payload_returns_a_copy():
    p = assist_arm()
    q = p.with_payload(1.0)
    assert q.payload == 1.0 and p.payload == 0.0
    assert q.stiffness == p.stiffness


def test_vector_and_json_round_trips_are_exact(tmp_path):
    p = assist_arm().with_payload(0.7)
    assert ArmParameters.from_vector(p.to_vector(), 2) == p
    path = tmp_path / "arm.json"
    p.save(path)
    assert ArmParameters.load(path) == p


def test_loading_a_bad_arm_file_names_the_file(tmp_path):
    d = assist_arm().to_dict()
    d["stiffness"] = [1.0, -2.0]
    path = tmp_path / "bad.json"
    import json

    path.write_text(json.dumps(d))
    with pytest.raises(ValueError, match=r"bad.json: ArmParameters.stiffness\[1\]"):
        ArmParameters.load(path)
    d = assist_arm().to_dict()
    d["version"] = 99
    path.write_text(json.dumps(d))
    with pytest.raises(ValueError, match="unknown format/version"):
        ArmParameters.load(path)


def test_default_configurations_are_extremal_and_middle_positions():
    c = Scenario().configuration_array
    assert c.shape == (7, 2)
    np.testing.assert_array_equal(c[0], [0.0, 0.0])
    assert set(np.round(c.ravel() / (math.pi / 2)).astype(int)) == {-1, 0, 1}
    assert len({tuple(r) for r in c}) == 7
