"""Odd random-phase multisines, eqs (7)-(8), and the reference spectrum, eqs (9)-(10)."""

import math

import numpy as np
import pytest

from design.identification.excitation import ExcitationPlan
from design.identification.multisine import (
    TwoMassModel,
    crest_factor,
    odd_lines,
    odd_random_phase_multisine,
    pd_response,
    reference_spectrum,
)

NP, TS = 4096, 0.004


def _spectrum(f):
    return 1.0 + 1.0 / f  # an arbitrary non-flat target


def test_only_odd_lines_in_band_carry_energy():
    ms = odd_random_phase_multisine(NP, TS, 0.5, 50.0, _spectrum, seed=1)
    X = np.fft.fft(ms.period())
    f = np.arange(NP) / (NP * TS)
    mag = np.abs(X[: NP // 2])
    excited = mag > 1e-8 * mag.max()
    lines = np.flatnonzero(excited)
    np.testing.assert_array_equal(lines, ms.lines)
    assert np.all(lines % 2 == 1)
    assert f[lines].min() >= 0.5 and f[lines].max() <= 50.0
    # every odd line in the band is excited (none skipped), nothing else above round-off
    band_odd = [k for k in range(NP // 2) if k % 2 == 1 and 0.5 <= f[k] <= 50.0]
    np.testing.assert_array_equal(lines, band_odd)
    assert mag[~excited].max() < 1e-10 * mag.max()


def test_amplitude_spectrum_equals_design():
    ms = odd_random_phase_multisine(NP, TS, 0.5, 50.0, _spectrum, seed=2)
    X = np.fft.fft(ms.period())[ms.lines]
    A_design = 2.0 * np.sqrt(_spectrum(ms.frequencies) / NP)  # eq (8)
    np.testing.assert_allclose(2.0 * np.abs(X) / NP, A_design, rtol=1e-10, atol=0)
    np.testing.assert_allclose(np.angle(X * np.exp(-1j * ms.phases)), 0.0, atol=1e-10)
    # eq (7) by direct summation at a few samples
    t = np.array([0, 17, 1234]) * TS
    direct = [np.sum(ms.amplitudes * np.cos(2 * np.pi * ms.frequencies * tk + ms.phases)) for tk in t]
    np.testing.assert_allclose(ms.period()[[0, 17, 1234]], direct, rtol=0, atol=1e-10)


def test_same_seed_same_signal_other_seed_other_signal():
    a = odd_random_phase_multisine(NP, TS, 0.5, 50.0, 1.0, seed=7).signal(2)
    b = odd_random_phase_multisine(NP, TS, 0.5, 50.0, 1.0, seed=7).signal(2)
    c = odd_random_phase_multisine(NP, TS, 0.5, 50.0, 1.0, seed=8).signal(2)
    np.testing.assert_array_equal(a, b)
    assert np.max(np.abs(a - c)) > 0.1
    np.testing.assert_array_equal(a[:NP], a[NP:])  # periodic


def test_crest_factor_of_a_cosine_is_sqrt2():
    t = np.arange(1000)
    assert crest_factor(np.cos(2 * np.pi * 10 * t / 1000)) == pytest.approx(math.sqrt(2), rel=1e-9)
    with pytest.raises(ValueError, match="zero signal"):
        crest_factor(np.zeros(10))


def test_reference_spectrum_gives_the_input_spectrum():
    g = TwoMassModel(5.2, 5.7, 0.05)
    f = np.linspace(0.5, 50, 200)
    phi_u = np.full(f.size, 3.0)
    s = 2j * np.pi * f
    F = pd_response(40.0, 9.0, s)
    S = 1 / (1 + F * g(s))
    phi_r = reference_spectrum(phi_u, f, g, 40.0, 9.0, reference_at="position")
    np.testing.assert_allclose(phi_r * np.abs(S * F) ** 2, phi_u, rtol=1e-12)
    phi_r_in = reference_spectrum(phi_u, f, g, 40.0, 9.0, reference_at="input")  # eq (10)
    np.testing.assert_allclose(phi_r_in * np.abs(S) ** 2, phi_u, rtol=1e-12)
    with pytest.raises(ValueError, match="reference_at"):
        reference_spectrum(phi_u, f, g, 40.0, 9.0, reference_at="torque")


def test_excitation_plan_defaults_follow_section_iii_c():
    plan = ExcitationPlan()
    assert plan.period_samples == 2**12 and plan.sample_time == 0.004 and plan.n_realizations == 6
    f = plan.frequencies
    assert f.min() >= 0.5 and f.max() <= 50.0 and np.all(plan.lines % 2 == 1)
    r = plan.reference_table(3, 1, 2)
    assert r.shape == (2 * 4096, 2) and np.all(r[:, 0] == 0) and np.std(r[:, 1]) > 0
    # realizations share phases across joints and differ from each other
    np.testing.assert_array_equal(plan.reference(2, 0).phases, plan.reference(2, 1).phases)
    assert not np.array_equal(plan.phases(0), plan.phases(1))
    cf = plan.crest_factors()
    assert cf.shape == (6, 2) and np.all((cf > 1.5) & (cf < 6.0))


@pytest.mark.parametrize(
    "kwargs, match",
    [({"period_samples": 4095}, "even"), ({"f_min": 60.0, "f_max": 50.0}, "f_min"),
     ({"f_max": 200.0}, "Nyquist"), ({"sample_time": -1.0}, "sample_time")],
)
def test_bad_band_raises(kwargs, match):
    args = {"period_samples": NP, "sample_time": TS, "f_min": 0.5, "f_max": 50.0} | kwargs
    with pytest.raises(ValueError, match=match):
        odd_lines(**args)


def test_bad_plan_raises():
    with pytest.raises(ValueError, match="n_realizations"):
        ExcitationPlan(n_realizations=1)
    with pytest.raises(ValueError, match="kp"):
        ExcitationPlan(kp=(40.0,))
    with pytest.raises(ValueError, match="f_a < f_r"):
        TwoMassModel(6.0, 5.0)
