"""Grey-box estimation of the elastic parameters, eqs (15)-(16) (Section III-B).

    p_flex^opt = argmin_p  sum_k sum_ab | log|G_ab(omega_k; p)| - log|G_hat_ab(omega_k)| |^2 W_k,ab

with p_flex = [K (n), F_v (n), F_vm (n)] (the rigid parameters stay fixed inside the model) and
the paper's weight W_k = 1 / sigma_hat(omega_k) (eq (14)). The model is any callable
``model(p_flex, q0) -> complex (n_freq, n, n)`` (in this package the ZOH-discretized
linearization of the compensated arm, :mod:`diagrams.identification.model`); the optimizer is
``scipy.optimize.least_squares`` on log(p_flex), which keeps the parameters positive and scales
them alike. Standard errors come from the Jacobian at the optimum,
cov(log p) = s^2 (J^T J)^-1 with s^2 = 2 cost / (m - 3n), mapped to p by the delta method.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

WEIGHTINGS = ("inverse-sigma", "inverse-log-variance")


@dataclass(frozen=True)
class GreyBoxResult:
    """Outcome of one fit.

    Attributes
    ----------
    parameters : ndarray, shape (3n,)
        [K (N m/rad), F_v, F_vm (N m s/rad)].
    standard_errors : ndarray, shape (3n,)
        Their standard errors (same units).
    cost : float
        V_cost of eq (16) at the optimum.
    n_residuals : int
        Number of weighted log-magnitude residuals m.
    success : bool
        ``least_squares`` convergence flag.
    message : str
        Its message.
    nfev : int
        Model evaluations.
    configuration : ndarray
        q_0 of the fitted data, rad.
    """

    parameters: np.ndarray
    standard_errors: np.ndarray
    cost: float
    n_residuals: int
    success: bool
    message: str
    nfev: int
    configuration: np.ndarray

    def split(self):
        """(K, F_v, F_vm) as three n-vectors."""
        n = self.parameters.size // 3
        p = self.parameters
        return p[:n], p[n:2 * n], p[2 * n:]

    def split_errors(self):
        """Standard errors of (K, F_v, F_vm)."""
        n = self.parameters.size // 3
        s = self.standard_errors
        return s[:n], s[n:2 * n], s[2 * n:]


def log_magnitude_weights(G_hat, sigma, weighting: str = "inverse-sigma",
                          sigma_floor: float = 1e-9) -> np.ndarray:
    """W_k per element: ``"inverse-sigma"`` W = 1/sigma (eq (16) as in the paper) or
    ``"inverse-log-variance"`` W = |G_hat|^2 / sigma^2 (the inverse variance of log|G_hat|).

    sigma is floored at ``sigma_floor`` x |G_hat| so that noise-free data keep finite weights.
    """
    if weighting not in WEIGHTINGS:
        raise ValueError(f"weighting must be one of {WEIGHTINGS}, got {weighting!r}")
    mag = np.abs(G_hat)
    s = np.maximum(np.asarray(sigma, dtype=float), sigma_floor * mag)
    if np.any(s <= 0):
        raise ValueError("sigma and |G_hat| are zero at some line: no weight can be formed")
    return 1.0 / s if weighting == "inverse-sigma" else (mag / s) ** 2


def fit_flexible(model, G_hat, sigma, q0, p0, *, weighting: str = "inverse-sigma",
                 bound_factor: float = 100.0, elements=None) -> GreyBoxResult:
    """Weighted log-LS fit of eqs (15)-(16).

    Parameters
    ----------
    model : callable
        ``model(p_flex, q0) -> complex ndarray (n_freq, n, n)`` at the excited lines.
    G_hat, sigma : ndarray, shape (n_freq, n, n)
        FRF estimate (eq (13)) and its standard deviation (eq (14)).
    q0 : array_like, shape (n,)
        Configuration, rad (passed to ``model``).
    p0 : array_like, shape (3n,)
        Starting point [K, F_v, F_vm], all > 0.
    weighting : str
        See :func:`log_magnitude_weights`.
    bound_factor : float
        Each parameter is kept within [p0 / bound_factor, p0 * bound_factor].
    elements : array_like of bool, shape (n, n), optional
        Elements of G entering the cost (default all).
    """
    G_hat = np.asarray(G_hat, dtype=complex)
    if G_hat.ndim != 3 or G_hat.shape[1] != G_hat.shape[2]:
        raise ValueError(f"G_hat must have shape (n_freq, n, n), got {G_hat.shape}")
    nf, n, _ = G_hat.shape
    sigma = np.asarray(sigma, dtype=float)
    if sigma.shape != G_hat.shape:
        raise ValueError(f"sigma must have shape {G_hat.shape}, got {sigma.shape}")
    p0 = np.asarray(p0, dtype=float).reshape(-1)
    if p0.shape != (3 * n,) or not np.all(np.isfinite(p0)) or np.any(p0 <= 0):
        raise ValueError(f"p0 must be 3n = {3 * n} positive values [K, F_v, F_vm], got {p0}")
    if not bound_factor > 1:
        raise ValueError(f"bound_factor must be > 1, got {bound_factor!r}")
    mask = np.ones((n, n), dtype=bool) if elements is None else np.asarray(elements, dtype=bool)
    if mask.shape != (n, n) or not mask.any():
        raise ValueError(f"elements must be an (n, n) boolean mask with one True at least, got {mask!r}")
    if np.any(np.abs(G_hat[:, mask]) == 0):
        raise ValueError("G_hat has zero magnitude at some line: log|G_hat| is undefined")
    sqrt_w = np.sqrt(log_magnitude_weights(G_hat, sigma, weighting))[:, mask]
    log_hat = np.log(np.abs(G_hat[:, mask]))
    q0 = np.asarray(q0, dtype=float)

    def residuals(x):
        G = np.asarray(model(np.exp(x), q0))
        if G.shape != G_hat.shape:
            raise ValueError(f"model returned shape {G.shape}, expected {G_hat.shape}")
        return ((np.log(np.abs(G[:, mask])) - log_hat) * sqrt_w).ravel()

    x0 = np.log(p0)
    span = np.log(bound_factor)
    sol = least_squares(residuals, x0, bounds=(x0 - span, x0 + span), method="trf", x_scale=1.0,
                        xtol=1e-10, ftol=1e-10, gtol=1e-10, max_nfev=200 * (3 * n + 1))
    m = sol.fun.size
    dof = max(m - 3 * n, 1)
    s2 = 2.0 * sol.cost / dof
    J = sol.jac
    try:
        cov = s2 * np.linalg.inv(J.T @ J)
        se_x = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    except np.linalg.LinAlgError:
        se_x = np.full(3 * n, np.inf)
    p = np.exp(sol.x)
    return GreyBoxResult(p, p * se_x, float(sol.cost), int(m), bool(sol.success), str(sol.message),
                         int(sol.nfev), q0.copy())


def fit_configurations(model, estimates, configurations, p0, **kwargs) -> list[GreyBoxResult]:
    """:func:`fit_flexible` for every configuration.

    Parameters
    ----------
    estimates : sequence of (G_hat, sigma)
        One FRF estimate per configuration.
    configurations : array_like, shape (n_config, n)
        q_0 per configuration, rad.
    p0 : array_like, shape (3n,)
        Common starting point.
    """
    configurations = np.atleast_2d(np.asarray(configurations, dtype=float))
    if len(estimates) != configurations.shape[0]:
        raise ValueError(f"{len(estimates)} estimates for {configurations.shape[0]} configurations")
    return [fit_flexible(model, G, s, q, p0, **kwargs) for (G, s), q in zip(estimates, configurations,
                                                                             strict=True)]
