"""The excitation plan of the closed-loop identification (Section III-C-2).

Each joint is excited separately, with ``n_realizations`` random-phase realizations, so an
n-joint arm needs n_e = n_realizations x n experiments per configuration. For realization m
all joints share the phases (seeded from ``seed`` and m); the amplitudes of joint j follow
Phi_r,j = Phi_u / |S_G,j F_ident,j|^2 (eq (10) for a position reference, see
:mod:`design.identification.multisine`) with a flat target input spectrum Phi_u of RMS ``input_rms[j]``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from design import paper
from design.identification.multisine import (
    Multisine,
    TwoMassModel,
    crest_factor,
    odd_lines,
    random_phases,
    reference_spectrum,
)


def _default_models():
    return (TwoMassModel(5.2, 5.7, 0.05), TwoMassModel(17.0, 22.0, 0.05))


@dataclass(frozen=True)
class ExcitationPlan:
    """Multisine design for every (realization, excited joint) of one configuration.

    Parameters
    ----------
    n_joints : int
        n (>= 1).
    period_samples : int
        N_p (even; default 2^12).
    sample_time : float
        Ts, s (default 0.004).
    f_min, f_max : float
        Excited band, Hz (default 0.5-50).
    n_realizations : int
        Realizations per joint (>= 2 so that eq (14) exists; default 6). This default is the home
        of the full study's count: the default scenario (``diagrams.scenario.Scenario.sizes``)
        reads it, its quick sizes set their own.
    input_rms : tuple of float
        Target RMS of u_j over the band, rad/s^2, per joint (flat Phi_u).
    kp, kd : tuple of float
        PD gains of F_ident per joint, 1/s^2 and 1/s.
    g_ident : tuple of TwoMassModel
        Prior models G_ident,j(s) for the reference spectrum (Section III-C-2's form).
    seed : int
        Seed of the random phases.
    """

    n_joints: int = 2
    period_samples: int = 4096
    sample_time: float = paper.SAMPLE_TIME
    f_min: float = 0.5
    f_max: float = 50.0
    n_realizations: int = 6
    input_rms: tuple = (4.0, 4.0)
    kp: tuple = (40.0, 40.0)
    kd: tuple = (9.0, 9.0)
    g_ident: tuple = field(default_factory=_default_models)
    seed: int = 0

    def __post_init__(self):
        n = self.n_joints
        if not isinstance(n, (int, np.integer)) or n < 1:
            raise ValueError(f"n_joints must be an integer >= 1, got {n!r}")
        if not isinstance(self.n_realizations, (int, np.integer)) or self.n_realizations < 2:
            raise ValueError(f"n_realizations must be an integer >= 2 (eq (14)), got {self.n_realizations!r}")
        if not isinstance(self.seed, (int, np.integer)) or self.seed < 0:
            raise ValueError(f"seed must be a non-negative integer, got {self.seed!r}")
        for name in ("input_rms", "kp", "kd", "g_ident"):
            v = tuple(getattr(self, name))
            if len(v) != n:
                raise ValueError(f"{name} must have n_joints={n} entries, got {len(v)}")
            if name != "g_ident":
                v = tuple(float(x) for x in v)
                if not all(math.isfinite(x) and x > 0 for x in v):
                    raise ValueError(f"{name} must be > 0, got {v}")
            elif not all(callable(g) for g in v):
                raise TypeError("g_ident entries must be callables G(s)")
            object.__setattr__(self, name, v)
        odd_lines(self.period_samples, self.sample_time, self.f_min, self.f_max)  # validates the band
        try:  # the level of the input spectrum (``input_spectrum``): 1e300 failed there, an internal error
            level = max(self.input_rms) ** 2 * self.period_samples
        except OverflowError:
            level = math.inf
        if not math.isfinite(level):
            raise ValueError(f"input_rms {max(self.input_rms):g} rad/s^2 is out of range: its spectrum level "
                             f"input_rms^2 x period_samples {self.period_samples} overflows a float")

    @property
    def lines(self) -> np.ndarray:
        """Excited odd DFT lines l_k."""
        return odd_lines(self.period_samples, self.sample_time, self.f_min, self.f_max)

    @property
    def frequencies(self) -> np.ndarray:
        """Excited frequencies, Hz."""
        return self.lines / (self.period_samples * self.sample_time)

    def input_spectrum(self, joint: int) -> np.ndarray:
        """Flat target Phi_u of joint ``joint`` per line: RMS^2 N_p / (2 N_f), so that eq (8)
        gives sum_k A_k^2 / 2 = input_rms^2."""
        nf = self.lines.size
        return np.full(nf, self.input_rms[joint] ** 2 * self.period_samples / (2.0 * nf))

    def phases(self, realization: int) -> np.ndarray:
        """Random phases of realization m (the same for every excited joint)."""
        self._check(realization=realization)
        seq = np.random.SeedSequence([int(self.seed), int(realization)])
        return random_phases(self.lines.size, seq)

    def reference(self, realization: int, joint: int) -> Multisine:
        """The multisine reference r (rad) on joint ``joint`` for realization ``realization``."""
        self._check(realization=realization, joint=joint)
        f = self.frequencies
        phi_r = reference_spectrum(self.input_spectrum(joint), f, self.g_ident[joint],
                                   self.kp[joint], self.kd[joint], reference_at="position")
        amplitudes = 2.0 * np.sqrt(phi_r / self.period_samples)  # eq (8)
        return Multisine(self.period_samples, float(self.sample_time), self.lines, amplitudes,
                         self.phases(realization))

    def reference_table(self, realization: int, joint: int, n_periods: int) -> np.ndarray:
        """(n_periods N_p, n) reference offsets: the multisine on ``joint``, zero elsewhere."""
        r = np.zeros((n_periods * self.period_samples, self.n_joints))
        r[:, joint] = self.reference(realization, joint).signal(n_periods)
        return r

    def crest_factors(self) -> np.ndarray:
        """Crest factor of every reference, shape (n_realizations, n_joints)."""
        return np.array([[crest_factor(self.reference(m, j).period()) for j in range(self.n_joints)]
                         for m in range(self.n_realizations)])

    def _check(self, realization=None, joint=None):
        if realization is not None and not (0 <= int(realization) < self.n_realizations):
            raise ValueError(f"realization must be in 0..{self.n_realizations - 1}, got {realization!r}")
        if joint is not None and not (0 <= int(joint) < self.n_joints):
            raise ValueError(f"joint must be in 0..{self.n_joints - 1}, got {joint!r}")
