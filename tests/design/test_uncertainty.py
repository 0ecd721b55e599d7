"""Delta_G (Section III-D) and the fitted bound W_Delta: stable, minimum phase, overbounding."""

import control
import numpy as np
import pytest

from design.uncertainty import additive_uncertainty, fit_w_delta, overbound_ratio, resonance_frequencies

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


def test_resonance_frequencies():
    wn = 2 * np.pi * np.array([5.0, 20.0])
    den = np.polymul([1, 0.2 * wn[0], wn[0] ** 2], [1, 0.2 * wn[1], wn[1] ** 2])
    sys = control.ss(control.tf([1.0], np.polymul(den, [1, 0])))
    np.testing.assert_allclose(resonance_frequencies(sys, 2), [5.0, 20.0], rtol=1e-9)
    with pytest.raises(ValueError, match="resonances"):
        resonance_frequencies(sys, 3)
