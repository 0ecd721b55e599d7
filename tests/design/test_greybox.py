"""Grey-box fit eqs (15)-(16) with a pure-numpy model callable (no Drake)."""

import numpy as np
import pytest

from design.identification.greybox import fit_configurations, fit_flexible, log_magnitude_weights

M_LINK, J_MOTOR = 0.65, 4.0
TRUTH = np.array([699.7, 1.79, 41.44])  # K, F_v, F_vm of a one-joint arm
F = np.geomspace(0.5, 50, 300)


def one_joint_model(p, q0):
    """u -> theta of a one-joint elastic arm under tau = (m + J) u (continuous, eqs (1), (2), (4));
    q0 scales the link inertia to mimic a configuration dependence."""
    K, Fv, Fvm = p
    m = M_LINK * (1.0 + 0.2 * q0[0])
    s = 2j * np.pi * F
    link = m * s**2 + Fv * s + K
    G = (m + J_MOTOR) * link / ((J_MOTOR * s**2 + Fvm * s + K) * link - K**2)
    return G.reshape(-1, 1, 1)


def test_noise_free_data_recover_the_parameters():
    G = one_joint_model(TRUTH, [0.0])
    res = fit_flexible(one_joint_model, G, 1e-3 * np.abs(G), [0.0], TRUTH * [1.4, 0.6, 1.8])
    assert res.success
    np.testing.assert_allclose(res.parameters, TRUTH, rtol=1e-6)
    assert res.cost < 1e-12
    K, Fv, Fvm = res.split()
    assert K[0] == res.parameters[0] and Fvm[0] == res.parameters[2]


def test_noisy_data_errors_are_consistent_with_standard_errors():
    """Log-normal magnitude noise of 2 %: every error is below 4 standard errors, and the
    standard errors are small (K better than 0.5 %)."""
    rng = np.random.default_rng(99)
    G = one_joint_model(TRUTH, [0.0])
    noisy = G * np.exp(0.02 * rng.normal(size=G.shape))
    sigma = 0.02 * np.abs(G)
    res = fit_flexible(one_joint_model, noisy, sigma, [0.0], TRUTH * [0.8, 1.5, 0.7],
                       weighting="inverse-log-variance")
    err = np.abs(res.parameters - TRUTH)
    assert np.all(err < 4 * res.standard_errors), (err, res.standard_errors)
    assert res.standard_errors[0] / TRUTH[0] < 5e-3
    assert res.n_residuals == F.size


def test_per_configuration_fits():
    qs = np.array([[0.0], [1.0]])
    ests = []
    for q in qs:
        G = one_joint_model(TRUTH, q)
        ests.append((G, 1e-3 * np.abs(G)))
    results = fit_configurations(one_joint_model, ests, qs, TRUTH * 1.2)
    assert len(results) == 2
    for r, q in zip(results, qs, strict=True):
        np.testing.assert_allclose(r.parameters, TRUTH, rtol=1e-6)
        np.testing.assert_array_equal(r.configuration, q)


def test_weights():
    G = np.full((3, 1, 1), 2.0 + 0j)
    s = np.full((3, 1, 1), 0.5)
    np.testing.assert_allclose(log_magnitude_weights(G, s), 2.0)
    np.testing.assert_allclose(log_magnitude_weights(G, s, "inverse-log-variance"), 16.0)
    np.testing.assert_allclose(log_magnitude_weights(G, np.zeros_like(s)), 1.0 / (2.0 * 1e-9))
    with pytest.raises(ValueError, match="weighting"):
        log_magnitude_weights(G, s, "uniform")


def test_bad_inputs_raise():
    G = one_joint_model(TRUTH, [0.0])
    with pytest.raises(ValueError, match="p0 must be 3n = 3 positive"):
        fit_flexible(one_joint_model, G, np.abs(G), [0.0], [1.0, -1.0, 1.0])
    with pytest.raises(ValueError, match="sigma must have shape"):
        fit_flexible(one_joint_model, G, np.abs(G)[:-1], [0.0], TRUTH)
    with pytest.raises(ValueError, match="model returned shape"):
        fit_flexible(lambda p, q: one_joint_model(p, q)[:-1], G, np.abs(G), [0.0], TRUTH)
