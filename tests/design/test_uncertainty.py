"""Delta_G (Section III-D), the parametric spread, the noise-subtracted FRF deviation and the
bounds W_Delta: stable, minimum phase, overbounding."""

import control
import numpy as np
import pytest

from design.identification.uncertainty import (
    additive_uncertainty,
    band_maxima,
    coverage_factor,
    fit_bound,
    fit_w_delta,
    hold_gain,
    noise_subtracted_deviation,
    overbound_ratio,
    raise_bound,
    spread_bound,
)

F = np.arange(9, 820, 2) / (4096 * 0.004)  # the default odd lines, Hz


def _two_mass(f, fr, fa, xi=0.05):
    s = 2j * np.pi * f
    wr, wa = 2 * np.pi * fr, 2 * np.pi * fa
    return wr**2 / wa**2 * (s**2 + 2 * xi * wa * s + wa**2) / (s**2 * (s**2 + 2 * xi * wr * s + wr**2))


def test_additive_uncertainty_is_the_elementwise_max():
    G0 = np.array([[[1.0, 2.0], [3.0, 4.0]]], dtype=complex)
    frfs = np.stack([G0 + 0.1, G0 - 0.3j, G0 + np.array([[0, 0], [0, 1.0]])])
    np.testing.assert_allclose(additive_uncertainty(G0, frfs)[0], [[0.3, 0.3], [0.3, 1.0]])
    with pytest.raises(ValueError, match="frfs must have shape"):
        additive_uncertainty(G0, frfs[0])


@pytest.mark.parametrize("max_order, median_excess", [(2, 50.0), (4, 5.0)])
def test_w_delta_overbounds_at_every_line_and_is_stable_minimum_phase(max_order, median_excess):
    rng = np.random.default_rng(5)
    G0 = _two_mass(F, 5.7, 5.2)
    frfs = np.stack([_two_mass(F, fr, 0.91 * fr) * (1 + 0.01 * rng.normal(size=F.size))
                     for fr in (5.5, 6.0, 6.5)])
    delta = np.max(np.abs(frfs - G0), axis=0)
    fit = fit_w_delta(F, delta, max_order=max_order)
    ratio = overbound_ratio(fit.tf, F, delta)
    assert np.all(ratio >= 1.0) and fit.min_ratio == pytest.approx(ratio.min())
    assert fit.order <= max_order
    assert np.all(fit.tf.poles().real < 0) and np.all(fit.tf.zeros().real < 0)
    assert fit.tf.isctime(strict=True)
    # not absurdly conservative: an order-2 bound cannot follow both the resonance peak and the
    # 1/w^2 roll-off (measured median excess 21.6); order 4 can (measured 2.4)
    assert np.median(ratio) < median_excess


def test_w_delta_of_a_first_order_bound_is_tight():
    w = control.tf([2.0, 20.0], [1.0, 200.0])
    delta = np.abs(w(2j * np.pi * F))
    fit = fit_w_delta(F, delta, max_order=2)
    ratio = overbound_ratio(fit.tf, F, delta)
    assert ratio.min() >= 1.0 and ratio.max() < 1.05


def test_bad_delta_raises():
    with pytest.raises(ValueError, match="delta must be finite and > 0"):
        fit_w_delta(F, np.zeros(F.size))
    with pytest.raises(ValueError, match="max_order"):
        fit_w_delta(F, np.ones(F.size), max_order=-1)


def test_elastic_modes_of_a_known_model():
    # two modes at 5 and 20 Hz, damping 0.1 each, and a rigid integrator (exact)
    from design.analysis.modal import elastic_modes_hz

    wn = 2 * np.pi * np.array([5.0, 20.0])
    den = np.polymul([1, 0.2 * wn[0], wn[0] ** 2], [1, 0.2 * wn[1], wn[1] ** 2])
    sys = control.ss(control.tf([1.0], np.polymul(den, [1, 0])))
    np.testing.assert_allclose(elastic_modes_hz(sys, 2), [5.0, 20.0], rtol=1e-9)
    with pytest.raises(ValueError, match="resonances"):
        elastic_modes_hz(sys, 3)


def test_coverage_factor_has_the_stated_false_alarm_rate():
    # c(6) = 3.07: P(F(2, 10) > c^2) = (1 + c^2 / 5)^-5 = 0.5 %
    assert coverage_factor(6) == pytest.approx(3.0703, abs=1e-4)
    assert coverage_factor(3) == pytest.approx(5.1268, abs=1e-4)
    # Monte Carlo of eqs (13)-(14) with circular complex Gaussian noise, N_e = 4: 2e5 draws, the
    # rate 0.5 % has a standard deviation of 0.016 %, the check allows 5 of them
    rng = np.random.default_rng(1)
    ne, draws = 4, 200_000
    g = rng.normal(size=(draws, ne)) + 1j * rng.normal(size=(draws, ne))
    mean = g.mean(axis=1)
    sigma = np.sqrt(np.sum(np.abs(g - mean[:, None]) ** 2, axis=1) / (ne * (ne - 1)))
    rate = np.mean(np.abs(mean) > coverage_factor(ne) * sigma)
    assert abs(rate - 5e-3) < 5 * np.sqrt(5e-3 * (1 - 5e-3) / draws)
    with pytest.raises(ValueError, match="n_realizations"):
        coverage_factor(1)
    with pytest.raises(ValueError, match="false_alarm"):
        coverage_factor(6, false_alarm=0.0)


def test_noise_subtracted_deviation_is_the_max_of_the_positive_excess():
    G0 = np.ones((2, 1, 1), dtype=complex)
    frfs = np.array([[[[1.5]], [[1.1]]], [[[1.0 + 0.2j]], [[3.0]]]])
    sigma = np.full(frfs.shape, 0.1)
    got = noise_subtracted_deviation(G0, frfs, sigma, [3.0, 1.0])
    np.testing.assert_allclose(got[:, 0, 0], [max(0.5 - 0.3, 0.2 - 0.1), 2.0 - 0.1])
    assert noise_subtracted_deviation(G0, frfs, sigma, 30.0).max() == 0.0
    with pytest.raises(ValueError, match="shape"):
        noise_subtracted_deviation(G0, frfs, sigma[:1], 3.0)


def test_hold_gain():
    ts = 0.004
    np.testing.assert_allclose(hold_gain([50.0], ts), np.sin(np.pi * 50 * ts) / (np.pi * 50 * ts), rtol=1e-12)
    assert hold_gain([1e-3], ts)[0] == pytest.approx(1.0, abs=1e-9)


def test_spread_bound_overbounds_the_floored_spread_on_its_grid():
    f = np.geomspace(0.05, 100.0, 400)
    G0 = _two_mass(f, 5.7, 5.2)[:, None, None]
    resp = np.stack([_two_mass(f, fr, 0.91 * fr)[:, None, None] for fr in (5.7, 5.4, 6.1)])
    delta, w = spread_bound(f, G0, resp)
    np.testing.assert_allclose(delta, np.max(np.abs(resp - G0[None]), axis=0), rtol=1e-12)
    ratio = overbound_ratio(w[0][0], f, np.maximum(delta[:, 0, 0], 1e-3 * np.abs(G0[:, 0, 0])))
    assert ratio.min() >= 1.0
    assert np.all(w[0][0].poles().real < 0) and np.all(w[0][0].zeros().real < 0)
    # fit_bound is the same fit
    env = np.maximum(delta[:, 0, 0], 1e-3 * np.abs(G0[:, 0, 0]))
    np.testing.assert_array_equal(fit_bound(f, env).num[0][0], w[0][0].num[0][0])


def test_raise_bound_leaves_a_sufficient_bound_alone_and_covers_an_excess_locally():
    w = control.tf([2.0, 20.0], [1.0, 200.0])
    grid = np.geomspace(0.05, 100.0, 300)
    mag = np.abs(w(2j * np.pi * F))
    same, excess = raise_bound(w, grid, F, 0.9 * mag)
    assert same is w and excess == pytest.approx(0.9)
    # 1.5x too small around 1-2 Hz
    need = mag * np.where((F > 1.0) & (F < 2.0), 1.5, 0.5)
    raised, excess = raise_bound(w, grid, F, need)
    assert excess == pytest.approx(1.5)
    assert overbound_ratio(raised, F, need).min() >= 1.0
    assert overbound_ratio(raised, grid, np.abs(w(2j * np.pi * grid))).min() >= 1.0
    assert np.all(raised.poles().real < 0) and np.all(raised.zeros().real < 0)
    # local: far from the excess the bound is raised by much less than 1.5 (measured 1.04-1.05)
    s_far = 2j * np.pi * np.array([0.05, 30.0, 100.0])
    far = np.abs(raised(s_far)) / np.abs(w(s_far))
    assert np.all(far < 1.25)


def test_band_maxima():
    f = np.array([1.0, 5.0, 12.0, 40.0, 45.0])
    bands, m = band_maxima(f, np.array([1.0, 3.0, 2.0, 7.0, 5.0]))
    assert bands == [(1.0, 5.0), (12.0, 12.0), (40.0, 45.0)]
    np.testing.assert_array_equal(m, [3.0, 2.0, 7.0])


def test_issue12_an_order_0_bound_is_a_continuous_static_gain():
    # identify --max-order 0 (allowed by its help) once ended in "w_delta_frf entries must be
    # continuous SISO TransferFunctions": python-control leaves dt unset for a static gain
    from design.identification.model import _tfs_from

    f = np.linspace(0.5, 50.0, 40)
    fit = fit_w_delta(f, 1e-3 * (1 + 0.1 * np.sin(f)), max_order=0)
    assert fit.order == 0 and fit.tf.isctime(strict=True)
    assert np.all(np.abs(fit.tf(2j * np.pi * f)) >= 1e-3 * (1 + 0.1 * np.sin(f)))
    (static,), = _tfs_from([[{"num": [2.0], "den": [1.0]}]])
    assert static.isctime(strict=True) and complex(static(1j)) == 2.0
