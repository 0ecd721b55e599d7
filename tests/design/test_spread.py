"""The spec's spread item: its corners, the peaks of sigma_max(S) and sigma_max(T), the verification."""

from dataclasses import replace

import control
import numpy as np
import pytest
from numpy.testing import assert_allclose

from design import paper
from design.analysis.spec import DesignSpec
from design.analysis.spread import SpreadCorner, sensitivity_peaks, spread_corners
from design.analysis.verification import verify_feedback

TS = 0.004
SPREAD = DesignSpec().with_spread_item()


def test_spread_item_is_off_by_default_and_section_v_a_when_on():
    assert not DesignSpec().has_spread and spread_corners(DesignSpec()) == ()
    s = SPREAD
    assert s.has_spread
    assert s.payload_kg == paper.UNCERTAINTY["payload_kg"][1]
    assert s.parameter_spread == paper.UNCERTAINTY["flexible"]
    t2 = paper.TABLE_II["preview_hinf"]
    assert s.max_sensitivity_spread_db == t2["S_max_db"] == 7.02
    assert s.max_complementary_spread_db == t2["T_max_db"] == 8.46


def test_corners_follow_the_stiff_and_the_heavy_edge():
    c = spread_corners(SPREAD)
    # stiff edge: K x 1.3 from 0.5 kg to 3 kg; heavy edge: 3 kg, K x 0.7, 0.85, 1.0, 1.15
    assert [x.payload_kg for x in c[:6]] == pytest.approx([0.5, 1.0, 1.5, 2.0, 2.5, 3.0])
    assert all(x.stiffness_factor == pytest.approx(1.3) for x in c[:6])
    assert [x.stiffness_factor for x in c[6:]] == pytest.approx([0.7, 0.85, 1.0, 1.15])
    assert all(x.payload_kg == pytest.approx(3.0) for x in c[6:])
    assert all(x.friction_factor == pytest.approx(0.7) for x in c)
    assert c[6].label() == "3 kg, K x 0.7, F_v, F_vm x 0.7"


def test_corners_collapse_without_a_payload_or_a_spread():
    assert spread_corners(replace(SPREAD, payload_kg=0.0, parameter_spread=0.0)) == ()
    # no payload: the stiff edge collapses to one corner at 0 kg
    c = spread_corners(replace(SPREAD, payload_kg=0.0))
    assert c == (SpreadCorner(0.0, 1.3, 0.7), SpreadCorner(0.0, 0.7, 0.7), SpreadCorner(0.0, 0.85, 0.7),
                 SpreadCorner(0.0, 1.0, 0.7), SpreadCorner(0.0, 1.15, 0.7))
    # no spread: the payloads alone, the heavy edge collapses onto its stiff end
    c = spread_corners(replace(SPREAD, parameter_spread=0.0))
    assert [x.payload_kg for x in c] == pytest.approx([0.5, 1.0, 1.5, 2.0, 2.5, 3.0])


@pytest.mark.parametrize("doc, match",
                         [({"payload_kg": -1.0}, "payload_kg"), ({"parameter_spread": 1.0}, "< 1")])
def test_bad_spread_values_are_refused(doc, match):
    with pytest.raises(ValueError, match=match):
        DesignSpec.from_dict(doc)


def test_peaks_against_singular_values():
    rng = np.random.default_rng(3)
    for n in (2, 3):
        g = rng.normal(size=(4, 50, n, n)) + 1j * rng.normal(size=(4, 50, n, n))
        k = rng.normal(size=(50, n, n)) + 1j * rng.normal(size=(50, n, n))
        S = np.linalg.inv(np.eye(n) + g @ k[None])
        ref_s = 20 * np.log10(np.linalg.svd(S, compute_uv=False)[..., 0].max(axis=-1))
        ref_t = 20 * np.log10(np.linalg.svd(np.eye(n) - S, compute_uv=False)[..., 0].max(axis=-1))
        s_db, t_db = sensitivity_peaks(g, k)
        assert_allclose(s_db, ref_s, atol=1e-10)
        assert_allclose(t_db, ref_t, atol=1e-10)


def test_verification_of_spread_models_against_analytic_peaks():
    # G = diag(g/s, g/s) with u = -k y: S = (z - 1)/(z - 1 + g k Ts), largest at z = -1, so
    # sigma_max(S) = 2 / (2 - g k Ts); T = g k Ts / (z - 1 + g k Ts), largest at z = 1 (0 dB)
    k = 50.0
    G = control.ss(np.zeros((2, 2)), np.eye(2), np.eye(2), np.zeros((2, 2)))
    H = [control.ss([], [], [], [[k]], TS) for _ in range(2)]
    spec = DesignSpec(max_sensitivity_spread_db=1.5, max_complementary_spread_db=8.46)
    v = verify_feedback(H, [G], spec, spread=[G, 2.0 * G], n_grid=4000)
    ref = [20 * np.log10(2 / (2 - g * k * TS)) for g in (1.0, 2.0)]  # 0.92 dB, 1.94 dB
    assert_allclose(v.spread_sensitivity_db, ref, atol=1e-6)
    assert_allclose(v.spread_complementary_db, [0.0, 0.0], atol=1e-6)
    (miss,) = [m for m in v.misses if m.name == "max_sensitivity_spread_db"]
    assert miss.configuration == 1 and miss.model.startswith("spread model 2")
    assert "spread model 2" in miss.describe()
    # without spread models the item is not checked
    assert verify_feedback(H, [G], spec, n_grid=4000).spread_sensitivity_db == ()


def test_corners_start_from_the_arms_own_payload():
    # Section V-A's payload is the whole tip payload: an arm carrying 0.9 kg spreads from there
    c = spread_corners(SPREAD, own_payload_kg=0.9)
    assert [x.payload_kg for x in c[:6]] == pytest.approx([0.9 + 2.1 * k / 6 for k in range(1, 7)])
    assert all(x.payload_kg == pytest.approx(3.0) for x in c[6:])
    # an arm already heavier than payload_kg: the payload stays its own
    assert {x.payload_kg for x in spread_corners(SPREAD, own_payload_kg=4.0)} == {4.0}
