"""The controller file (issue 4; version 2 with the coupled H_ff, issue 10; version 3 with q_0;
version 6 with the digest and what the design verified, issue 34): exact round trip, strict
loading, version-1 files still load."""

import json

import control
import numpy as np
import pytest

from design.control.controller_file import (
    FORMAT,
    VERSION,
    ControllerFile,
    JointControllers,
    load_controllers,
    save_controllers,
)
from design.control.controller_file import from_design as file_from_design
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
    assert doc["format"] == FORMAT and doc["version"] == VERSION and "theta_ahead delayed" in doc["law"]
    assert doc["structure"] == "decentralized" and cf.law.structure == "decentralized"


NEWER_KEYS = ("matrices_sha256", "verified")
"""The keys of version 6 that an older file does not have."""


def _drop_newer(doc: dict) -> None:
    for key in NEWER_KEYS:
        doc.pop(key, None)


def test_version_1_file_loads_as_before(saved, tmp_path):
    doc = json.loads(saved.read_text())
    doc["version"] = 1
    del doc["structure"], doc["feedback_pole_frequencies_hz"]
    _drop_newer(doc)
    p = tmp_path / "v1.json"
    p.write_text(json.dumps(doc))
    with pytest.warns(UserWarning, match="v1.json: controller file version 1 records no"):
        old = load_controllers(p)
    new = load_controllers(saved)
    pairs = zip(old.law.feedforward + old.law.feedback, new.law.feedforward + new.law.feedback, strict=True)
    for a, b in pairs:
        for k in "ABCD":
            assert np.array_equal(np.asarray(getattr(a, k)), np.asarray(getattr(b, k)))


def _coupled_file(ts=0.004):
    fb = control.ss([[1.0]], [[0.1]], [[2.0]], [[3.0]], ts)
    ff = control.ss(np.array([[0.5, 0.1], [0.0, -0.2]]), np.array([[1.0, 0.5], [0.0, 1.0]]),
                    np.array([[1.0, 0.0], [0.3, 1.0]]), np.array([[0.0, 0.2], [0.1, 0.0]]), ts)
    joints = tuple(JointControllers(fb, None, {"phase_margin_deg": 70.0}, {}, {}) for _ in range(2))
    return ControllerFile(ts, 7, joints, ff)


def test_coupled_round_trip_is_exact(tmp_path):
    cf = _coupled_file()
    p = tmp_path / "coupled.json"
    save_controllers(p, cf)
    doc = json.loads(p.read_text())
    assert doc["structure"] == "coupled" and "feedforward" not in doc["joints"][0]
    back = load_controllers(p)
    assert back.law.structure == "coupled" and back.feedforward.dt == 0.004
    for k in "ABCD":
        assert np.array_equal(np.asarray(getattr(back.feedforward, k)),
                              np.asarray(getattr(cf.feedforward, k)))
    doc["feedforward"]["B"] = [[1.0], [0.0]]
    p.write_text(json.dumps(doc))
    with pytest.raises(ValueError, match="2 x 2 shapes"):
        load_controllers(p)
    doc["feedforward"] = {"A": [[1.5]], "B": [[1.0, 1.0]], "C": [[1.0], [1.0]],
                         "D": [[0.0, 0.0], [0.0, 0.0]]}
    p.write_text(json.dumps(doc))
    with pytest.raises(ValueError, match="feedforward is unstable"):
        load_controllers(p)
    del doc["feedforward"]
    p.write_text(json.dumps(doc))
    with pytest.raises(ValueError, match="missing keys"):
        load_controllers(p)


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
        (lambda d: d.update(version=VERSION + 1), "unsupported version"),
        (lambda d: d.pop("matrices_sha256"), r"missing keys \['matrices_sha256'\]"),
        (lambda d: d.update(matrices_sha256="0" * 63), "must be a SHA-256 digest"),
        (lambda d: d.update(verified={"met": True}), "verified must be an object with the keys"),
        (lambda d: d.update(structure="mimo"), "structure must be one of"),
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


@pytest.mark.parametrize("ts", [0.002, 0.0041])
def test_an_edited_sample_time_is_refused(saved, tmp_path, ts):
    """The file records H_fb's pole frequencies at the design's Ts (4 ms); a sample time edited to
    2 ms (every frequency x 2) or 4.1 ms (x 0.976) disagrees with them."""
    with pytest.raises(ValueError, match=r"sample_time .* disagrees with the matrices: joint 0's H_fb pole"):
        load_controllers(_mutated(saved, tmp_path, lambda d: d.update(sample_time=ts)))


def test_recorded_pole_frequencies_are_those_of_the_poles(saved):
    """|ln p| / (2 pi Ts) of each H_fb pole: recomputed here from the matrices of the file."""
    doc = json.loads(saved.read_text())
    ts = doc["sample_time"]
    for rec, j in zip(doc["feedback_pole_frequencies_hz"], doc["joints"], strict=True):
        p = np.linalg.eigvals(np.array(j["feedback"]["A"]))
        ref = np.sort(np.abs(np.log(p[np.abs(p) > 1e-9].astype(complex))) / (2 * np.pi * ts))
        np.testing.assert_allclose(rec, ref, rtol=1e-12)
        assert max(rec) > 10.0  # a pole that moves with Ts (the check is not blind)


@pytest.mark.parametrize("version", [1, 2, 3])
def test_a_file_without_pole_frequencies_warns_that_its_sample_time_is_unchecked(saved, tmp_path, version):
    """Versions 1-2 carry no feedback_pole_frequencies_hz and in version 3 they are optional: such
    a file's sample time cannot be cross-checked, so it loads (edited or not) with a warning
    naming it; a file that records them loads without one."""
    import warnings

    def older(d):
        d.update(version=version, sample_time=0.002)  # edited: nothing can tell
        del d["feedback_pole_frequencies_hz"]
        _drop_newer(d)
        if version == 1:
            del d["structure"]

    path = _mutated(saved, tmp_path, older)
    with pytest.warns(UserWarning) as shown:
        assert load_controllers(path).sample_time == 0.002
    assert [str(w.message) for w in shown] == [
        f"{path}: controller file version {version} records no feedback_pole_frequencies_hz, so its "
        "sample_time 0.002 s cannot be checked against its matrices, and no matrices_sha256, so an edit of "
        "its matrices after design cannot be detected (re-running `elastic-hinf design` writes a file that "
        "can be checked)"]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        load_controllers(saved)


def test_issue34_a_version_5_file_warns_that_its_matrices_are_unchecked(saved, tmp_path):
    def older(d):
        d.update(version=5)
        _drop_newer(d)

    path = _mutated(saved, tmp_path, older)
    with pytest.warns(UserWarning) as shown:
        load_controllers(path)
    assert [str(w.message) for w in shown] == [
        f"{path}: controller file version 5 records no matrices_sha256, so an edit of its matrices after "
        "design cannot be detected (re-running `elastic-hinf design` writes a file that can be checked)"]


def test_issue34_the_digest_is_that_of_the_matrices_written(saved, tmp_path):
    """The recorded digest is the SHA-256 of the file's matrices, serialized here independently
    (sorted keys, no spaces, repr floats); it survives a rewrite with integers for integral
    entries and changes when one entry moves by one unit in the last place."""
    import hashlib

    doc = json.loads(saved.read_text())
    mats = {"joints": [{k: j[k] for k in ("feedback", "feedforward")} for j in doc["joints"]]}
    text = json.dumps(mats, sort_keys=True, separators=(",", ":"))
    assert doc["matrices_sha256"] == hashlib.sha256(text.encode()).hexdigest()
    cf = load_controllers(saved)
    assert cf.recorded_digest == cf.digest == doc["matrices_sha256"]
    a = doc["joints"][0]["feedback"]["A"]
    integral = [(r, c) for r, row in enumerate(a) for c, v in enumerate(row) if v == int(v)]
    assert integral  # the integrator's 1.0 at least
    r, c = integral[0]
    a[r][c] = int(a[r][c])
    assert load_controllers(_mutated(saved, tmp_path, lambda d: d.update(joints=doc["joints"]))).digest \
        == cf.recorded_digest
    b = doc["joints"][1]["feedback"]["B"]
    b[0][0] = float(np.nextafter(b[0][0], np.inf))
    edited = load_controllers(_mutated(saved, tmp_path, lambda d: d.update(joints=doc["joints"])))
    assert edited.digest != edited.recorded_digest == cf.recorded_digest


def test_issue34_check_digest_refuses_an_edited_file_unless_allowed(saved, tmp_path):
    from design.control.controller_file import check_digest

    def edit(d):
        d["joints"][0]["feedback"]["C"] = [[3 * v for v in d["joints"][0]["feedback"]["C"][0]]]

    cf = load_controllers(_mutated(saved, tmp_path, edit))
    with pytest.raises(ValueError, match=r"^x\.json: its matrices were edited after design"):
        check_digest(cf, "x.json")
    with pytest.warns(UserWarning, match=r"^--allow-edited: x\.json: its matrices were edited after design"):
        check_digest(cf, "x.json", allow_edited=True)
    check_digest(load_controllers(saved), "x.json")  # unedited: nothing to say
