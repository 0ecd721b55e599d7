"""The controller file (issue 4): exact round trip, strict loading."""

import json

import numpy as np
import pytest

from design.controller_file import FORMAT, load_controllers, save_controllers
from design.controller_file import from_design as file_from_design
from tests.design.hinf_common import default_design


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    path = tmp_path_factory.mktemp("cf") / "design.json"
    save_controllers(path, file_from_design(default_design()))
    return path


def test_round_trip_is_exact(saved):
    d = default_design()
    cf = load_controllers(saved)
    assert cf.sample_time == d.sample_time and cf.anticipation_samples == d.anticipation_samples
    for j, lj in zip(d.joints, cf.joints, strict=True):
        for a, b in ((j.feedback, lj.feedback), (j.feedforward, lj.feedforward)):
            for k in "ABCD":
                assert np.array_equal(np.asarray(getattr(a, k)), np.asarray(getattr(b, k)))
            assert b.dt == d.sample_time
        assert lj.margins["phase_margin_deg"] == j.margins.phase_margin_deg
    doc = json.loads(saved.read_text())
    assert doc["format"] == FORMAT and doc["version"] == 1 and "theta_ahead delayed" in doc["law"]


def _mutated(saved, tmp_path, fn):
    doc = json.loads(saved.read_text())
    fn(doc)
    p = tmp_path / "bad.json"
    p.write_text(json.dumps(doc))
    return p


@pytest.mark.parametrize(
    "fn, match",
    [
        (lambda d: d.update(format="other"), "unknown format"),
        (lambda d: d.update(version=2), "unsupported version"),
        (lambda d: d["joints"][0]["feedback"].update(B=[[1.0]]), "SISO shapes"),
        (lambda d: d["joints"][0]["feedforward"]["A"][0].__setitem__(0, "nan"), "non-finite or non-numeric"),
        (lambda d: d["joints"][1].pop("feedforward"), "missing keys"),
        (lambda d: d.update(sample_time=-1), "sample_time"),
        (lambda d: d.update(anticipation_samples=1.5), "anticipation_samples"),
        (lambda d: d.update(extra=1), "unknown keys"),
    ],
)
def test_bad_files_raise(saved, tmp_path, fn, match):
    with pytest.raises(ValueError, match=match):
        load_controllers(_mutated(saved, tmp_path, fn))


def test_unstable_feedforward_is_rejected(saved, tmp_path):
    def make_unstable(d):
        ff = d["joints"][0]["feedforward"]
        n = len(ff["A"])
        ff["A"] = (np.eye(n) * 1.5).tolist()

    with pytest.raises(ValueError, match="feedforward is unstable"):
        load_controllers(_mutated(saved, tmp_path, make_unstable))


def test_not_json(tmp_path):
    p = tmp_path / "x.json"
    p.write_text("{not json")
    with pytest.raises(ValueError, match="not valid JSON"):
        load_controllers(p)
