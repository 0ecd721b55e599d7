"""Frequency-domain comparison of the two control structures, Section V-B (eqs (28)-(31), Table II).

For a plant parameter set (the controllers and the rigid compensator keep the nominal, estimated
parameters) at the configuration q_0:

* preview H-infinity (Fig. 4): G = Sigma linearized with Drake's ``Linearize`` (plant with the
  set, compensator with the nominal arm), ZOH-discretized at Ts;
      S2 = (I + G H_fb)^-1 (D - G H_ff),  T2 = (I + G H_fb)^-1 (G H_ff + G H_fb D),  D = z^-Na I;
* inversion-based (Fig. 10): G' = the arm alone (torque to motor angle), ZOH-discretized, with the
  inverse-dynamics feedforward of the nominal model G'_0:
      S1 = (I + G' R)^-1 (I - G' G'_0^-1),  T1 = (I + G' R)^-1 (G' G'_0^-1 + G' R).
  G'_0^-1 is evaluated pointwise on the unit circle (the inversion-based controller computes
  tau_d from exact derivatives of q_d, which a causal discrete transfer function cannot do), so a
  perfect model gives S1 = 0: the paper's remark below eq (29).

sigma_max of each, swept over a dense log grid from 1e-3 Hz to Nyquist, gives |S|max and |T|max.
A closed loop that is unstable for a set has infinite norms (reported as such).
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np

from design.control.law import block_diagonal
from diagrams.loops.compensated_arm import linearize_compensated_arm
from diagrams.pid_tuning import torque_to_motor_angle
from systems.arm_parameters import ArmParameters


def comparison_grid(sample_time: float, points: int = 4000) -> np.ndarray:
    """Angular frequencies (rad/s), log-spaced from 1e-3 Hz to 0.999 x Nyquist."""
    return np.logspace(np.log10(2 * np.pi * 1e-3), np.log10(0.999 * np.pi / sample_time), points)


def mimo_response(sys_d: control.StateSpace, omega) -> np.ndarray:
    """Frequency response (n_freq, n_out, n_in) of a discrete system at z = e^{j omega Ts}.

    Vectorized through the eigen-decomposition A = V diag(lambda) V^-1 when V is well
    conditioned (C V diag(1 / (z - lambda)) V^-1 B + D, ~100x faster than one slycot call per
    frequency); python-control's evaluation otherwise. The tests compare both.
    """
    omega = np.asarray(omega, dtype=float)
    z = np.exp(1j * omega * sys_d.dt)
    sys_d = control.ss(sys_d)
    if sys_d.nstates == 0:
        return np.broadcast_to(sys_d.D, (omega.size,) + sys_d.D.shape).astype(complex)
    lam, V = np.linalg.eig(sys_d.A)
    if np.linalg.cond(V) < 1e8 and np.min(np.abs(z[:, None] - lam[None, :])) > 1e-9:
        CV = sys_d.C @ V
        ViB = np.linalg.solve(V, sys_d.B)
        inv = 1.0 / (z[:, None] - lam[None, :])
        return np.einsum("ok,fk,ki->foi", CV, inv, ViB) + sys_d.D
    return np.moveaxis(np.asarray(sys_d(z)).reshape(sys_d.noutputs, sys_d.ninputs, -1), -1, 0)


def pid_system(pid, sample_time: float) -> control.StateSpace:
    """diag(R_1(z), ..., R_n(z)) of the inversion-based controller's PID gains."""
    return block_diagonal([control.ss(*g.discrete(sample_time), sample_time) for g in pid.gains], sample_time)


def _stable(open_loop: control.StateSpace) -> bool:
    n = open_loop.noutputs
    cl = control.feedback(open_loop, np.eye(n))
    return bool(np.max(np.abs(np.linalg.eigvals(cl.A))) < 1.0)


def _sigma_max(m: np.ndarray) -> np.ndarray:
    """Largest singular value of each matrix of a (n_freq, n, n) stack (closed form for 2 x 2)."""
    if m.shape[1:] == (2, 2):
        # eigenvalues of M^H M = [[p, r], [r*, q]], with the discriminant written without cancellation
        p = np.abs(m[:, 0, 0]) ** 2 + np.abs(m[:, 1, 0]) ** 2
        q = np.abs(m[:, 0, 1]) ** 2 + np.abs(m[:, 1, 1]) ** 2
        r = np.conj(m[:, 0, 0]) * m[:, 0, 1] + np.conj(m[:, 1, 0]) * m[:, 1, 1]
        return np.sqrt(0.5 * (p + q) + np.sqrt(0.25 * (p - q) ** 2 + np.abs(r) ** 2))
    return np.linalg.svd(m, compute_uv=False)[:, 0]


@dataclass(frozen=True)
class SensitivityResult:
    """sigma_max of S1, T1 (inversion-based) and S2, T2 (preview H-inf) on ``omega`` (rad/s).

    ``*_peak_db`` is the maximum over the grid in dB (inf when that loop is unstable).
    """

    omega: np.ndarray
    sigma_s1: np.ndarray
    sigma_t1: np.ndarray
    sigma_s2: np.ndarray
    sigma_t2: np.ndarray
    inversion_stable: bool
    preview_stable: bool

    def _peak(self, sigma, stable):
        return 20 * np.log10(np.max(sigma)) if stable else np.inf

    @property
    def s1_peak_db(self) -> float:
        return self._peak(self.sigma_s1, self.inversion_stable)

    @property
    def t1_peak_db(self) -> float:
        return self._peak(self.sigma_t1, self.inversion_stable)

    @property
    def s2_peak_db(self) -> float:
        return self._peak(self.sigma_s2, self.preview_stable)

    @property
    def t2_peak_db(self) -> float:
        return self._peak(self.sigma_t2, self.preview_stable)


@dataclass(frozen=True)
class PlantSide:
    """What :meth:`SensitivityStudy.plant_side` keeps of one set for the preview loop, and the
    inversion-based loop's outcome: the grid (rad/s), G (Sigma, ZOH) as a system and on the grid,
    sigma_max of S1 and T1 and whether that loop is stable."""

    omega: np.ndarray
    G_sys: control.StateSpace
    G: np.ndarray
    sigma_s1: np.ndarray
    sigma_t1: np.ndarray
    inversion_stable: bool


def _each(fn, items) -> list:
    out = []
    for item in items:
        try:
            out.append(fn(item))
        except Exception as err:  # noqa: BLE001 - a campaign reports every failed set and goes on
            out.append(err)
    return out


class SensitivityStudy:
    """Eqs (28)-(31) for many parameter sets with fixed controllers, nominal model and grid.

    The controllers' and the nominal model's frequency responses are computed once here; each
    :meth:`evaluate` linearizes (Drake ``Linearize``) and discretizes only the set's plant. The
    object is picklable, so a campaign can map :meth:`evaluate` over sets in worker processes.

    Parameters
    ----------
    design : design.control.pipeline.ControllerDesign
        Preview H-infinity controllers (discrete, Ts) and Na.
    pid : diagrams.pid_tuning.PidDesign
        The inversion-based controller's R(z).
    nominal : ArmParameters
        The estimated arm of the compensator and the inverse model.
    q0 : sequence of float
        Linearization configuration, rad.
    omega : array_like, optional
        Angular frequencies, rad/s (default :func:`comparison_grid`).
    """

    def __init__(self, design, pid, nominal: ArmParameters, q0=(0.0, 0.0), omega=None):
        # PreviewLaw pickles (StateSpace does not), for the worker processes; without a design,
        # only the plant side (:meth:`plant_side`) can be evaluated
        law = None if design is None else design.law
        self._args = (law, pid, nominal, tuple(np.asarray(q0, dtype=float)),
                      None if omega is None else np.asarray(omega, dtype=float))
        ts = float(pid.sample_time if law is None else law.sample_time)
        if abs(pid.sample_time - ts) > 1e-15:
            raise ValueError(f"PID sample time {pid.sample_time} s differs from the design's {ts} s")
        self.sample_time = ts
        self.nominal = nominal
        self.q0 = np.asarray(q0, dtype=float)
        self.omega = comparison_grid(ts) if omega is None else np.asarray(omega, dtype=float)
        self.R = pid_system(pid, ts)
        self._r = mimo_response(self.R, self.omega)
        gp0 = control.c2d(torque_to_motor_angle(nominal, self.q0), ts, method="zoh")
        self._gp0_inv = np.linalg.inv(mimo_response(gp0, self.omega))
        self.has_design = law is not None
        if self.has_design:
            self.anticipation = int(law.anticipation_samples)
            self.H_fb = law.feedback_system()
            self.H_ff = law.feedforward_system()
            self._hfb = mimo_response(self.H_fb, self.omega)
            self._hff = mimo_response(self.H_ff, self.omega)

    def __reduce__(self):
        # rebuilt from picklable arguments in worker processes (StateSpace does not pickle)
        return (SensitivityStudy, self._args)

    def plants(self, plant_params: ArmParameters):
        """(G, G') of the set: ZOH-discretized Sigma and Sigma' about q_0."""
        ts = self.sample_time
        G = control.c2d(linearize_compensated_arm(plant_params, self.q0, estimate=self.nominal), ts,
                        method="zoh")
        Gp = control.c2d(torque_to_motor_angle(plant_params, self.q0), ts, method="zoh")
        return G, Gp

    def batch(self, sets) -> list:
        """:meth:`evaluate` for each of ``sets``, for :func:`diagrams.campaign.run_batched_campaign`
        (one unpickling of the study per batch): per set its result, or the exception (not raised)
        that :meth:`evaluate` raised."""
        return _each(self.evaluate, sets)

    def plant_batch(self, sets) -> list:
        """:meth:`plant_side` for each of ``sets``, exceptions returned as in :meth:`batch`."""
        return _each(self.plant_side, sets)

    def combine_batch(self, sides) -> list:
        """:meth:`combine` for each of ``sides`` (:meth:`plant_batch`'s outcomes); an exception
        there is passed on."""
        return _each(lambda p: p if isinstance(p, Exception) else self.combine(p), sides)

    def evaluate(self, plant_params: ArmParameters) -> SensitivityResult:
        """sigma_max of S1, T1, S2, T2 for one parameter set: :meth:`combine` of its :meth:`plant_side`."""
        return self.combine(self.plant_side(plant_params))

    def plant_side(self, plant_params: ArmParameters) -> PlantSide:
        """The part of :meth:`evaluate` that no preview controller enters (a study without a
        design evaluates it): the set's G, G' and the inversion-based loop's S1, T1."""
        G_sys, Gp_sys = self.plants(plant_params)
        omega = self.omega
        eye = np.eye(G_sys.noutputs)
        G, Gp = mimo_response(G_sys, omega), mimo_response(Gp_sys, omega)
        R = self._r
        S_r = np.linalg.inv(eye + Gp @ R)
        ff = Gp @ self._gp0_inv
        S1 = S_r @ (eye - ff)
        T1 = S_r @ (ff + Gp @ R)
        return PlantSide(omega, G_sys, G, _sigma_max(S1), _sigma_max(T1), _stable(Gp_sys * self.R))

    def combine(self, side: PlantSide) -> SensitivityResult:
        """The preview loop's S2, T2 on a set's :meth:`plant_side` (of a study on the same grid,
        e.g. one without the design, in another process), with its S1, T1."""
        if not self.has_design:
            raise ValueError("this SensitivityStudy has no preview design")
        if not np.array_equal(side.omega, self.omega):
            raise ValueError("the plant side was evaluated on another frequency grid")
        omega, ts = self.omega, self.sample_time
        G = side.G
        eye = np.eye(G.shape[1])
        Hfb, Hff = self._hfb, self._hff
        D = np.exp(-1j * omega * ts * self.anticipation)[:, None, None] * eye
        S_fb = np.linalg.inv(eye + G @ Hfb)
        S2 = S_fb @ (D - G @ Hff)
        T2 = S_fb @ (G @ Hff + G @ Hfb @ D)
        return SensitivityResult(
            omega, side.sigma_s1, side.sigma_t1, _sigma_max(S2), _sigma_max(T2),
            inversion_stable=side.inversion_stable, preview_stable=_stable(side.G_sys * self.H_fb),
        )
