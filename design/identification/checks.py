"""Checks that an identification data folder can be what it claims, before and after the fit.

Before the fit (refusals, ``ValueError`` naming the file, exit 2 from ``elastic-hinf identify``):

* :func:`check_distinct_realizations`: no experiment's u and theta are those of another
  realization of the same configuration and joint (a copied file is no new realization: eq (14)
  would see less noise than there is);
* :func:`check_identification_loop`: every file looks like the closed loop of the manifest's PD
  F_ident (Section III-A-1): the excited joint's theta over r follows the loop of that PD around
  the rigid-compensated arm at low frequency, and each u_i is the PD of r_i - theta_i at the
  excited lines (a sign-flipped theta_i or swapped u columns fail);
* :func:`check_noise_estimate`: the variance of eq (14) is neither zero nor made small by two
  realizations that agree far better than the others do.

After the fit (:func:`fit_residual`): the fitted K, F_v, F_vm of eqs (15)-(16) must reproduce
the measured FRF within its variance; ``elastic-hinf identify`` exits 4
(:class:`FitResidualError`) when the weighted residual exceeds :data:`FIT_RESIDUAL_LIMIT`.

Every threshold below states what it was measured on: simulated campaigns of
``elastic-hinf experiment`` (default noise: 2^17 counts/rev, 1e-5 rad) of the built-in arm
(default plan, and 256 samples x 2 realizations at the nominal configuration) and of three arms
of the Section V-A sampler (reduced plan: 7 configurations x 6 realizations x 1024 samples).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from design.identification.frf import excited_lines, line_spectra

LOOP_RESIDUAL_LIMIT = 0.05
"""Largest relative residual of the PD law in a file: the RMS over the samples k >= 1 of
u_k - K_p e_k - K_d (e_k - e_(k-1)) / Ts, e_k = r_k - theta_k, less its mean (the constant
u_0 + K_p theta_0), over the RMS of u_k less its mean; K_p, K_d the manifest's. The logged u is the
PD's output of the logged r and theta, so clean files give at most 1.8e-10 (built-in and sampled
arms, every file); u_1 and u_2 swapped in one file give 0.9 and more, theta_1 negated
1.9 and more."""

LOOP_PHASE_DEG = 90.0
"""Largest phase difference, deg, between theta_j / r_j of the excited joint and the manifest's
PD loop around the double integrator (:func:`pd_loop`) at the low lines (:data:`LOW_LINES`):
clean files are within 31 deg (built-in arm, default and 256-sample plans; sampled arms); a
negated theta_j is 150 deg off or more."""

LOOP_GAIN_RATIO = 10.0
"""Largest factor between |theta_j / r_j| and the gain of that loop at the low lines: clean files
are within 3.7 (the double integrator ignores the elastic joint); theta in degrees is 57 off."""

LOW_LINES = 3
"""Lines of theta_j / r_j compared with the PD loop: the lowest excited ones up to
:data:`LOW_LINE_HZ` (at least the lowest one)."""

LOW_LINE_HZ = 2.0
"""Highest frequency of a low line, Hz: twice the default PD loop's natural frequency
sqrt(K_p) / (2 pi) = 1.0 Hz, a third of the built-in arm's first resonance (6 Hz)."""

DUPLICATE_RATIO = 0.05
"""Smallest median over lines and elements of |G^[m] - G^[m']|^2 / (2 N_e sigma^2) (the two
realizations' disagreement over the one the noise estimate of eq (14) expects; about ln 2 for
independent realizations) for any pair of realizations m, m' of one configuration with
N_e >= 3: clean campaigns give 0.33 at least (median 0.61); a copied realization gives 0."""

ZERO_NOISE_FRACTION = 1e-12
"""A sigma of eq (14) at or below this fraction of |G_hat| at some line (and element) is a zero
noise estimate: realizations that agree to the last digits. Clean campaigns give 3.5e-5 at least
(built-in arm, default noise); a noise-free simulated one 2.7e-8 (the arm's nonlinearity:
3 realizations x 1024 samples)."""

FIT_RESIDUAL_LIMIT = 2.0
"""Largest weighted residual of the fit: the median over the lines and elements of
(log|G(omega_k; p)| - log|G_hat(omega_k)|)^2 |G_hat|^2 / sigma^2, the log-magnitude misfit of
eq (16) over the variance of log|G_hat| (0.45, the median of chi^2 with one degree of freedom,
for a model within the noise), its largest over the configurations. Clean campaigns give at most
0.66 (built-in arm: default and 256-sample plans, the 3 x 1024-sample campaign of
notebooks/02_identification.ipynb; three sampled arms, reduced plan; every configuration), a
noise-free campaign 1.13 (3 realizations x 1024 samples: the model's bias over the nonlinear
distortions alone); the fit on a declared arm whose link masses are 3 x the true ones gives 6.44
(256 samples x 2 realizations, tests/diagrams/test_bad_inputs.py). The median, not the mean: at
the resonances the linearized model misses the high-SNR lines by up to 10^4 variances on clean
data (mean 6846 on a sampled arm), so a mean would refuse every campaign."""


class FitResidualError(RuntimeError):
    """The fitted model does not reproduce the measured FRF within its variance."""


def _pd(kp, kd, sample_time: float, frequencies_hz) -> np.ndarray:
    """C(z) = K_p + K_d (1 - z^-1) / Ts at z = exp(j 2 pi f Ts), shape (n_freq, n)."""
    z = np.exp(2j * np.pi * np.asarray(frequencies_hz, dtype=float) * sample_time)[:, None]
    return np.asarray(kp, dtype=float) + np.asarray(kd, dtype=float) * (1.0 - 1.0 / z) / sample_time


def pd_loop(kp, kd, sample_time: float, frequencies_hz) -> np.ndarray:
    """theta / r of the PD loop around the ZOH double integrator P(z) = Ts^2 (z + 1) / (2 (z - 1)^2)
    (the rigid-compensated arm below its resonances, u in rad/s^2), shape (n_freq, n)."""
    z = np.exp(2j * np.pi * np.asarray(frequencies_hz, dtype=float) * sample_time)[:, None]
    P = sample_time ** 2 * (z + 1.0) / (2.0 * (z - 1.0) ** 2)
    L = _pd(kp, kd, sample_time, frequencies_hz) * P
    return L / (1.0 + L)


@dataclass(frozen=True)
class LoopStatistics:
    """How one file compares with the manifest's identification loop.

    Attributes
    ----------
    residual : ndarray, shape (n,)
        Relative residual of the PD law per joint (:data:`LOOP_RESIDUAL_LIMIT`).
    gain_ratio : float
        Largest factor between |theta_j / r_j| and the PD loop's gain at the low lines
        (excited joint j).
    phase_deg : float
        Largest |phase difference| there, deg.
    frequency_hz : float
        The low line where the worse of the two is.
    """

    residual: np.ndarray
    gain_ratio: float
    phase_deg: float
    frequency_hz: float


def pd_residual(experiment, kp, kd, sample_time: float) -> np.ndarray:
    """Relative residual of the PD law u_k = u_0 + K_p e_k + K_d (e_k - e_(k-1)) / Ts, e_k = r_k -
    theta_k (+ theta_0, a constant), per joint, over the samples k >= 1 (:data:`LOOP_RESIDUAL_LIMIT`)."""
    e = experiment.r - experiment.theta
    d = experiment.u[1:] - np.asarray(kp) * e[1:] - np.asarray(kd) * np.diff(e, axis=0) / sample_time
    miss = np.std(d, axis=0)
    size = np.std(experiment.u[1:], axis=0)
    return np.where(size > 0, miss / np.where(size > 0, size, 1.0), np.inf)


def loop_statistics(experiment, manifest) -> LoopStatistics:
    """:class:`LoopStatistics` of one :class:`design.identification.data.Experiment` against
    ``manifest.pd_gains`` (K_p in 1/s^2, K_d in 1/s per joint)."""
    n_p, ts = manifest.period_samples, manifest.sample_time
    kp, kd = manifest.pd_gains
    j, discard = experiment.info.excited_joint, experiment.info.discard_periods
    lines = excited_lines(experiment.r[:, j], n_p)
    f = lines / (n_p * ts)
    low = lines[:max(1, min(LOW_LINES, int(np.sum(f <= LOW_LINE_HZ))))]
    f_low = low / (n_p * ts)
    R, Th = (line_spectra(x[:, j], n_p, low, discard)[:, 0] for x in (experiment.r, experiment.theta))
    T = Th / R
    T0 = pd_loop(kp, kd, ts, f_low)[:, j]
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.abs(T) / np.abs(T0)
        ratio = np.maximum(ratio, 1.0 / ratio)
    ratio = np.where(np.isfinite(ratio), ratio, np.inf)
    phase = np.abs(np.degrees(np.angle(T / T0)))
    worst = int(np.argmax(np.maximum(ratio / LOOP_GAIN_RATIO, phase / LOOP_PHASE_DEG)))
    return LoopStatistics(pd_residual(experiment, kp, kd, ts), float(ratio.max()), float(phase.max()),
                          float(f_low[worst]))


_OTHER_PD = (" (a robot whose PD is not u = K_p e + K_d (e_k - e_(k-1)) / Ts with these gains: leave "
             "pd_gains out of the manifest)")


def check_identification_loop(data) -> list[LoopStatistics]:
    """Refuse a file that is not the closed loop of the manifest's PD (:data:`LOOP_GAIN_RATIO`,
    :data:`LOOP_PHASE_DEG`, :data:`LOOP_RESIDUAL_LIMIT`); nothing is checked (and [] returned)
    when the manifest records no ``pd_gains``.

    Returns
    -------
    list of LoopStatistics
        One per experiment, in manifest order.

    Raises
    ------
    ValueError
        ``"FILE: joint J: ..."``, naming the file, the joint, the column and the statistic.
    """
    man = data.manifest
    if man.pd_gains is None:
        return []
    kp, kd = man.pd_gains
    stats = []
    for e in data.experiments:
        s = loop_statistics(e, man)
        path = data.folder / e.info.file
        j = e.info.excited_joint
        if not (s.gain_ratio <= LOOP_GAIN_RATIO and s.phase_deg <= LOOP_PHASE_DEG):
            raise ValueError(
                f"{path}: joint {j + 1}: theta_{j + 1} / r_{j + 1} of the excited joint is not the "
                f"manifest's PD loop (K_p {kp[j]:g} 1/s^2, K_d {kd[j]:g} 1/s) at {s.frequency_hz:.3g} Hz: "
                f"phase {s.phase_deg:.0f} deg off (at most {LOOP_PHASE_DEG:g}), "
                f"gain {s.gain_ratio:.3g} x off (at most {LOOP_GAIN_RATIO:g}); a sign-flipped or swapped "
                f"theta column?{_OTHER_PD}")
        bad = [i for i in range(man.n_joints) if not s.residual[i] <= LOOP_RESIDUAL_LIMIT]
        if bad:
            i = max(bad, key=lambda b: s.residual[b])
            raise ValueError(
                f"{path}: joint {i + 1}: u_{i + 1} is not the manifest's PD of r_{i + 1} - theta_{i + 1} "
                f"(K_p {kp[i]:g} 1/s^2, K_d {kd[i]:g} 1/s): relative residual {s.residual[i]:.3g} "
                f"(at most {LOOP_RESIDUAL_LIMIT:g}; joints failing: {', '.join(str(b + 1) for b in bad)}); "
                f"swapped or sign-flipped u/theta columns?{_OTHER_PD}")
        stats.append(s)
    return stats


def check_distinct_realizations(data) -> None:
    """Refuse an experiment whose u and theta equal those of another realization of the same
    configuration and excited joint (``ValueError`` naming both files)."""
    seen: dict = {}
    for e in data.experiments:
        key = (e.info.configuration, e.info.excited_joint)
        for other in seen.get(key, []):
            if np.array_equal(e.u, other.u) and np.array_equal(e.theta, other.theta):
                raise ValueError(
                    f"{data.folder / e.info.file}: u and theta identical to those of {other.info.file} "
                    f"(realization {other.info.realization}, same configuration and joint): a copy is no "
                    f"new realization, and eq (14) would estimate less noise than there is")
        seen.setdefault(key, []).append(e)


def realization_agreement(blocks, sigma) -> np.ndarray:
    """Median over lines and elements of |G^[m] - G^[m']|^2 / (2 N_e sigma^2) per pair m < m'.

    Parameters
    ----------
    blocks : complex ndarray, shape (N_e, n_freq, n, n)
        The per-realization G^[m] of eq (13).
    sigma : ndarray, shape (n_freq, n, n)
        The standard deviation of their mean, eq (14).

    Returns
    -------
    ndarray, shape (N_e, N_e)
        Symmetric, the diagonal inf.
    """
    n_e = blocks.shape[0]
    var = 2.0 * n_e * np.asarray(sigma, dtype=float) ** 2
    out = np.full((n_e, n_e), np.inf)
    for m in range(n_e):
        for k in range(m + 1, n_e):
            with np.errstate(divide="ignore", invalid="ignore"):
                r = np.abs(blocks[m] - blocks[k]) ** 2 / var
            out[m, k] = out[k, m] = float(np.median(np.where(np.isfinite(r), r, 0.0)))
    return out


def check_noise_estimate(estimate, configuration, realizations, where) -> float:
    """Refuse a zero or degenerate noise estimate of eq (14) at one configuration.

    Parameters
    ----------
    estimate : FRFEstimate
        The configuration's FRF estimate.
    configuration : array_like
        q_0, rad (named in the message).
    realizations : sequence of int
        The realization numbers of ``estimate.blocks``, in order.
    where : str
        The data folder's manifest (named in the message).

    Returns
    -------
    float
        The smallest :func:`realization_agreement` of the configuration (inf for N_e = 2).

    Raises
    ------
    ValueError
        sigma at most :data:`ZERO_NOISE_FRACTION` |G_hat| at a line, or two realizations that
        agree below :data:`DUPLICATE_RATIO`.
    """
    q = [float(v) for v in configuration]
    mag = np.abs(estimate.G)
    zero = estimate.sigma <= ZERO_NOISE_FRACTION * mag
    if zero.any():
        k, a, b = np.argwhere(zero)[0]
        raise ValueError(
            f"{where}: configuration {q}: zero noise estimate (sigma of eq (14) "
            f"{estimate.sigma[k, a, b]:.3g}, |G_hat| {mag[k, a, b]:.3g} at "
            f"{estimate.frequencies[k]:.3g} Hz, G_{a + 1}{b + 1}): realizations {list(realizations)} agree "
            f"to the last digits (copied files?)")
    if estimate.blocks.shape[0] < 3:
        return float("inf")
    agree = realization_agreement(estimate.blocks, estimate.sigma)
    m, k = np.unravel_index(int(np.argmin(agree)), agree.shape)
    if agree[m, k] < DUPLICATE_RATIO:
        raise ValueError(
            f"{where}: configuration {q}: realizations {realizations[m]} and {realizations[k]} agree "
            f"{agree[m, k]:.3g} x as closely as independent realizations do (at least {DUPLICATE_RATIO:g}): "
            f"a degenerate noise estimate of eq (14) (a copied or repeated realization?)")
    return float(agree[m, k])


@dataclass(frozen=True)
class FitResidual:
    """The weighted residual test of the fit (:data:`FIT_RESIDUAL_LIMIT`).

    Attributes
    ----------
    per_configuration : list of float
        The weighted residual of each configuration.
    worst_configuration : int
        Index of the largest.
    worst_realization, worst_joint : int
        The realization and excited joint (column of G) whose own G^[m] is worst fitted there.
    """

    per_configuration: list
    worst_configuration: int
    worst_realization: int
    worst_joint: int

    @property
    def value(self) -> float:
        return float(self.per_configuration[self.worst_configuration])


def fit_residual(G_models, estimates) -> FitResidual:
    """The weighted residual (:data:`FIT_RESIDUAL_LIMIT`) of the fitted models at the measured FRFs.

    Parameters
    ----------
    G_models : sequence of complex ndarray, shape (n_freq, n, n)
        The fitted model's response at the lines, per configuration.
    estimates : sequence of FRFEstimate
        The measured FRF of each configuration.

    Returns
    -------
    FitResidual
        With the realization and column of G whose own G^[m] (variance N_e sigma^2) has the
        largest such median at the worst configuration.
    """
    values, worst = [], []
    for G, e in zip(G_models, estimates, strict=True):
        mag = np.abs(e.G)
        rel = np.maximum(e.sigma, ZERO_NOISE_FRACTION * mag) / mag  # std of log|G_hat|
        logG = np.log(np.abs(G))
        values.append(float(np.median(((logG - np.log(mag)) / rel) ** 2)))
        n_e = e.blocks.shape[0]
        per = (logG - np.log(np.abs(e.blocks))) ** 2 / (n_e * rel ** 2)  # (N_e, n_freq, n, n)
        per = np.median(np.moveaxis(per, 3, 1).reshape(n_e, per.shape[3], -1), axis=2)  # (N_e, n)
        m, b = np.unravel_index(int(np.argmax(per)), per.shape)
        worst.append((int(m), int(b)))
    c = int(np.argmax(values))
    return FitResidual(values, c, *worst[c])
