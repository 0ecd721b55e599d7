"""MIMO FRF eq (13), its variance eq (14), line spectra and the singular-block check."""

import numpy as np
import pytest

from design.identification.frf import estimate_frf, excited_lines, line_spectra

RNG_SEED = 20261212


def _true_G(nf, rng):
    return rng.normal(size=(nf, 2, 2)) + 1j * rng.normal(size=(nf, 2, 2))


def test_noise_free_blocks_give_G_exactly():
    rng = np.random.default_rng(RNG_SEED)
    nf, ne = 50, 4
    G = _true_G(nf, rng)
    U = rng.normal(size=(ne, nf, 2, 2)) + 1j * rng.normal(size=(ne, nf, 2, 2))
    Y = G[None] @ U
    est = estimate_frf(U, Y, np.arange(1, 2 * nf, 2), np.linspace(1, 2, nf))
    np.testing.assert_allclose(est.G, G, rtol=1e-11, atol=1e-11)
    assert np.max(est.sigma) < 1e-11
    assert est.blocks.shape == (ne, nf, 2, 2)


def test_variance_eq14_is_unbiased():
    """With Y = G U + V, U = a I and complex white V of variance s^2 per entry, G^[m] has
    variance s^2 / a^2 per element and the mean's variance is s^2 / (a^2 N_e). Over
    M = 2000 lines x 4 elements the average of sigma_hat^2 / truth has standard deviation
    1 / sqrt((N_e - 1) M) = 0.005 (chi-square with 2 (N_e - 1) dof); the tolerance 0.025 is
    5 standard deviations (false-alarm probability < 1e-6)."""
    rng = np.random.default_rng(RNG_SEED + 1)
    nf, ne, a, s = 2000, 6, 2.0, 0.3
    G = _true_G(nf, rng)
    U = np.broadcast_to(a * np.eye(2), (ne, nf, 2, 2)).astype(complex)
    V = s / np.sqrt(2) * (rng.normal(size=(ne, nf, 2, 2)) + 1j * rng.normal(size=(ne, nf, 2, 2)))
    est = estimate_frf(U, G[None] @ U + V, np.arange(nf), np.linspace(1, 2, nf))
    ratio = np.mean(est.sigma**2) / (s**2 / (a**2 * ne))
    assert abs(ratio - 1.0) < 0.025
    # and the estimate scatters around G with that variance (z-scores ~ unit variance)
    z = np.abs(est.G - G) ** 2 / (s**2 / (a**2 * ne))
    assert abs(np.mean(z) - 1.0) < 0.05


def test_singular_block_raises_naming_the_line():
    rng = np.random.default_rng(RNG_SEED + 2)
    nf, ne = 5, 3
    U = rng.normal(size=(ne, nf, 2, 2)) + 0j
    U[1, 3] = np.array([[1.0, 2.0], [2.0, 4.0]])  # rank one at line index 3, realization 1
    lines = np.array([9, 11, 13, 15, 17])
    with pytest.raises(ValueError, match=r"line l = 15 \(0.915527 Hz\), realization 1"):
        estimate_frf(U, U, lines, lines / (4096 * 0.004))


def test_too_few_realizations_and_bad_shapes_raise():
    U = np.ones((1, 3, 2, 2)) + np.eye(2)
    with pytest.raises(ValueError, match="at least 2 realizations"):
        estimate_frf(U, U, np.arange(3), np.arange(1, 4))
    with pytest.raises(ValueError, match="Y must have shape"):
        estimate_frf(np.stack([U[0]] * 2), np.ones((2, 3, 2)), np.arange(3), np.arange(1, 4))


def test_line_spectra_average_periods_and_skip_transient():
    N_p, lines = 256, np.array([5, 7])
    t = np.arange(3 * N_p)
    x = 0.7 * np.cos(2 * np.pi * 5 * t / N_p + 0.3) + 0.2 * np.cos(2 * np.pi * 7 * t / N_p)
    x[:N_p] += np.linspace(5, 0, N_p)  # transient in period 0 only
    X = line_spectra(x, N_p, lines, discard_periods=1)[:, 0]
    np.testing.assert_allclose(X, [N_p / 2 * 0.7 * np.exp(0.3j), N_p / 2 * 0.2], rtol=1e-12)
    X_all = line_spectra(x, N_p, lines, discard_periods=0)[:, 0]
    assert abs(X_all[0] - X[0]) > 1.0  # the transient would bias it
    with pytest.raises(ValueError, match="whole number of periods"):
        line_spectra(x[:-1], N_p, lines)
    with pytest.raises(ValueError, match="discard_periods"):
        line_spectra(x, N_p, lines, discard_periods=3)
    np.testing.assert_array_equal(excited_lines(x[N_p:2 * N_p], N_p), lines)
