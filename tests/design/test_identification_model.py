"""Round trip of the identified-model JSON (issue 3) and its validation."""

import json

import control
import numpy as np
import pytest

from design.identification.model import LEGACY_W_DELTA_SOURCE, W_DELTA_SOURCE, IdentifiedModel


def _model(seed=0):
    rng = np.random.default_rng(seed)
    n_config, nf, n = 3, 5, 2
    frf = rng.normal(size=(n_config, nf, n, n)) + 1j * rng.normal(size=(n_config, nf, n, n))
    G0 = control.ss(rng.normal(size=(4, 4)), rng.normal(size=(4, 2)), rng.normal(size=(2, 4)),
                    np.zeros((2, 2)))
    w = [[control.tf([0.1 + i, 1.0 / 3.0], [1.0, np.pi]) for i in range(n)] for _ in range(n)]
    w_frf = [[control.tf([2.0 + i, 1.0 / 7.0], [1.0, np.e]) for i in range(n)] for _ in range(n)]
    return IdentifiedModel(
        sample_time=0.004, configurations=rng.normal(size=(n_config, n)),
        stiffness=[699.7, 645.0], link_friction=[1.79, 0.42], motor_friction=[41.44, 5.41],
        stiffness_se=[1.0 / 3, 0.2], link_friction_se=[0.1, 0.01], motor_friction_se=[0.5, 0.05],
        frequencies=np.linspace(0.5, 50, nf), frf=frf, sigma=np.abs(frf) / 7,
        delta_g_frf=rng.random((nf, n, n)), w_delta_frf=w_frf, G0=G0, w_delta=w,
        spread_frequencies=np.geomspace(0.05, 100.0, 7), delta_g_spread=rng.random((7, n, n)),
        delta_g_frf_noise_subtracted=rng.random((nf, n, n)),
        resonance_range_hz=[[5.6, 6.5], [20.0, 28.0]],
        configuration_parameters=rng.random((n_config, 3, n)),
        configuration_standard_errors=rng.random((n_config, 3, n)),
        metadata={"seed": 3, "w_delta_source": W_DELTA_SOURCE},
    )


def test_round_trip_is_exact(tmp_path):
    m = _model()
    path = tmp_path / "model.json"
    m.save(path)
    back = IdentifiedModel.load(path)
    for name in ("configurations", "stiffness", "link_friction", "motor_friction", "stiffness_se",
                 "frequencies", "frf", "sigma", "delta_g_frf", "resonance_range_hz",
                 "configuration_parameters", "configuration_standard_errors", "spread_frequencies",
                 "delta_g_spread", "delta_g_frf_noise_subtracted"):
        np.testing.assert_array_equal(getattr(back, name), getattr(m, name), err_msg=name)
    for a in "ABCD":
        np.testing.assert_array_equal(getattr(back.G0, a), getattr(m.G0, a))
    for i in range(2):
        for j in range(2):
            np.testing.assert_array_equal(back.w_delta_element(i, j).num[0][0], m.w_delta[i][j].num[0][0])
            np.testing.assert_array_equal(back.w_delta_element(i, j).den[0][0], m.w_delta[i][j].den[0][0])
            np.testing.assert_array_equal(back.w_delta_frf[i][j].num[0][0], m.w_delta_frf[i][j].num[0][0])
            np.testing.assert_array_equal(back.w_delta_frf[i][j].den[0][0], m.w_delta_frf[i][j].den[0][0])
    assert back.sample_time == m.sample_time and back.metadata == m.metadata


def _as_version_1(d: dict) -> dict:
    """What a version-1 file held: one FRF-based Delta_G ("delta_g") and its bound ("w_delta")."""
    d = dict(d, version=1, delta_g=d["delta_g_frf"], w_delta=d["w_delta_frf"],
             metadata={k: v for k, v in d["metadata"].items() if k != "w_delta_source"})
    for key in ("delta_g_frf", "w_delta_frf", "spread_frequencies_hz", "delta_g_spread",
                "delta_g_frf_noise_subtracted"):
        del d[key]
    return d


def test_version_1_file_loads_with_its_frf_bound_and_says_so(tmp_path):
    m = _model()
    path = tmp_path / "old.json"
    path.write_text(json.dumps(_as_version_1(m.to_dict())))
    with pytest.warns(UserWarning, match="old.json.*version 1.*re-run `elastic-hinf identify"):
        back = IdentifiedModel.load(path)
    assert back.metadata["w_delta_source"] == LEGACY_W_DELTA_SOURCE and back.metadata["seed"] == 3
    np.testing.assert_array_equal(back.delta_g_frf, m.delta_g_frf)
    for i in range(2):
        for j in range(2):
            for w in (back.w_delta[i][j], back.w_delta_frf[i][j]):  # both are the old FRF-based bound
                np.testing.assert_array_equal(w.num[0][0], m.w_delta_frf[i][j].num[0][0])
    assert back.spread_frequencies is None and back.delta_g_spread is None
    assert back.delta_g_frf_noise_subtracted is None
    # saved again it is a version-2 file that still says where its W_Delta came from, without warning
    back.save(tmp_path / "again.json")
    assert json.loads((tmp_path / "again.json").read_text())["version"] == 2
    assert IdentifiedModel.load(tmp_path / "again.json").metadata["w_delta_source"] == LEGACY_W_DELTA_SOURCE


def test_spread_grid_and_values_go_together():
    d = _model().to_dict()
    d["delta_g_spread"] = None
    with pytest.raises(ValueError, match="spread_frequencies and delta_g_spread"):
        IdentifiedModel.from_dict(d)
    d = _model().to_dict()
    d["delta_g_spread"] = d["delta_g_spread"][:-1]
    with pytest.raises(ValueError, match="delta_g_spread"):
        IdentifiedModel.from_dict(d)
    d = _model().to_dict()
    del d["w_delta_frf"]
    with pytest.raises(ValueError, match="missing field 'w_delta_frf'"):
        IdentifiedModel.from_dict(d)


def test_unknown_version_and_bad_shapes_raise(tmp_path):
    d = _model().to_dict()
    d["version"] = 99
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(d))
    with pytest.raises(ValueError, match="bad.json.*version"):
        IdentifiedModel.load(path)
    d = _model().to_dict()
    d["stiffness"] = [1.0, 2.0, 3.0]
    with pytest.raises(ValueError, match="stiffness"):
        IdentifiedModel.from_dict(d)
    with pytest.raises(ValueError, match="element"):
        _model().w_delta_element(2, 0)


def test_no_design_module_imports_pydrake_or_systems():
    """Every module of design/ (found by walking the package, not listed by hand) imports without
    pydrake and without systems/: the maths layer stands alone."""
    import pkgutil
    import subprocess
    import sys

    import design

    names = sorted(m.name for m in pkgutil.walk_packages(design.__path__, "design."))
    assert len(names) >= 25
    code = (f"import sys, importlib; [importlib.import_module(n) for n in {names!r}]; "
            "print('pydrake' in sys.modules, "
            "any(m == 'systems' or m.startswith('systems.') for m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.split() == ["False", "False"]


def test_poorly_determined_parameters_are_named():
    # standard errors / estimates of _model: K 0.05 % / 0.03 %, F_v 5.6 % / 2.4 %, F_vm 1.2 % / 0.9 %
    import dataclasses

    from design.identification.model import SE_WARNING_FRACTION

    m = _model()
    assert m.poorly_determined() == []
    bad = dataclasses.replace(m, link_friction_se=np.array([1.79 * 0.6, 0.01]))
    (name, joint, ratio), = bad.poorly_determined()
    assert (name, joint) == ("link_friction", 0) and ratio == pytest.approx(0.6, rel=1e-12)
    assert SE_WARNING_FRACTION == 0.5 and bad.poorly_determined(fraction=0.7) == []
