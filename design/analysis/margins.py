"""Table I margins of a discrete SISO loop on a dense frequency grid.

``control.stability_margins`` reported wrong margins on these loops: L = G~_0,d H_fb,d crosses
0 dB three times around the antiresonance. Here every crossing of a dense log grid (1e-4 Hz to
Nyquist) is located and refined by bisection on the frequency.

Definitions (unity negative feedback, e = r - y, L(e^{j w Ts}) the open loop, Ts in s):

- gain crossovers (|L| = 1): the crossover frequency (Hz) is the *last* one. At a crossover the
  phase margin is the angular distance of L to -1, ``PM_k = 180 deg - |arg L|`` with
  ``arg L`` in (-180, 180] deg, so it is never negative and is the same for a lag or a lead of
  the same size. The delay margin at a crossover is the smallest delay tau >= 0 with
  ``L e^{-j w_k tau} = -1``: ``tau_k = ((180 deg + arg L) mod 360 deg) / w_k``, in samples
  ``tau_k / Ts``. For a lagging crossing (arg L <= 0) this is PM_k / w_k; for a leading one
  (arg L > 0) the delay must turn the phase through 180 deg + arg L > PM_k. The loop's phase
  margin and delay margin are the minima over the crossovers;
- phase crossovers (L real and negative, arg L = 180 deg), including the Nyquist frequency:
  the (upward) gain margin is the smallest ``-20 log10 |L|`` over those with |L| < 1 (the gain
  increase that reaches -1), the downward gain margin the smallest ``20 log10 |L|`` over those
  with |L| > 1 (the gain reduction that reaches -1); both in dB, positive, inf if none;
- max |S_y| and max |T_y| on the same grid (plus the Nyquist frequency), S_y = 1/(1 + L),
  T_y = L/(1 + L);
- the balanced (skew 0) disk margin ``alpha = 1 / max_w |S_y - 1/2|`` and the gain and phase
  variations it guarantees simultaneously: ``20 log10((2 + alpha)/(2 - alpha))`` dB (inf for
  alpha >= 2) and ``2 atan(alpha/2)`` deg;
- the closed loop's stability by its eigenvalues (a margin of an unstable loop is meaningless;
  its disk margin is reported as 0).

:func:`grid_margins` is the fast screen of a search: phase and gain margin from a loop response
already sampled on a grid, without refinement (its own definitions in its docstring).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import control
import numpy as np

from design import paper
from design.analysis.lti import FrequencyEvaluator
from design.analysis.spec import DesignSpec

_NAN = float("nan")


@dataclass(frozen=True)
class Margins:
    """Table I row and the detail behind it (module docstring for the definitions).

    The first eight fields are Table I's; the others default to "not computed" (nan or an empty
    tuple) so that a Table I row from the paper can be written with eight values.

    Attributes
    ----------
    phase_margin_deg : float
        Minimum over the gain crossovers of 180 deg - |arg L|, deg; inf if |L| never crosses 1.
    crossover_hz : float
        The last (highest) gain crossover frequency, Hz; nan if none.
    gain_margin_db : float
        Upward gain margin, dB (positive); inf if no phase crossover has |L| < 1.
    delay_margin_samples : float
        Minimum over the gain crossovers of the smallest delay making L e^{-j w tau} = -1, in
        samples of Ts; inf if none.
    max_sensitivity_db, max_complementary_db : float
        max_w |S_y| and max_w |T_y|, dB.
    n_gain_crossovers : int
        Number of gain crossovers found.
    stable : bool
        Closed-loop stability by the eigenvalues of the closed-loop state matrix.
    crossings_hz : tuple of float
        Every gain crossover frequency, Hz, ascending.
    crossing_phase_margins_deg : tuple of float
        180 deg - |arg L| at each of ``crossings_hz``, deg.
    phase_crossings_hz : tuple of float
        Every phase crossover frequency (L real and negative), Hz, ascending.
    gain_margin_down_db : float
        Downward gain margin, dB (positive): the smallest 20 log10 |L| over the phase crossovers
        with |L| > 1; inf if none.
    disk_margin : float
        Balanced disk margin alpha = 1 / max_w |S_y - 1/2| (dimensionless); 0 if unstable.
    disk_gain_margin_db : float
        20 log10((2 + alpha)/(2 - alpha)), dB; inf for alpha >= 2.
    disk_phase_margin_deg : float
        2 atan(alpha / 2), deg.
    """

    phase_margin_deg: float
    crossover_hz: float
    gain_margin_db: float
    delay_margin_samples: float
    max_sensitivity_db: float
    max_complementary_db: float
    n_gain_crossovers: int
    stable: bool
    crossings_hz: tuple = ()
    crossing_phase_margins_deg: tuple = ()
    phase_crossings_hz: tuple = ()
    gain_margin_down_db: float = _NAN
    disk_margin: float = _NAN
    disk_gain_margin_db: float = _NAN
    disk_phase_margin_deg: float = _NAN

    def to_dict(self) -> dict:
        """JSON-compatible dict: tuples become lists, an infinite or nan float becomes None."""

        def conv(v):
            if isinstance(v, (tuple, list)):
                return [conv(x) for x in v]
            if isinstance(v, float):
                return float(v) if np.isfinite(v) else None
            return v

        return {k: conv(v) for k, v in asdict(self).items()}


def balanced_disk_margin(s) -> float:
    """Balanced (skew 0) disk margin from a frequency response of the sensitivity S.

    Parameters
    ----------
    s : array_like
        S = (I + L)^-1 at a set of frequencies: shape (n_freq,) for a SISO loop or
        (n_freq, n, n) for a MIMO loop with n channels.

    Returns
    -------
    float
        alpha = 1 / max_w sigma_max(S - I/2) (dimensionless; inf if S = I/2 everywhere). For a
        SISO loop this is the disk margin. For a MIMO loop it is the margin against one
        unstructured complex perturbation of all channels at once, which is conservative: for a
        diagonal (loop-at-a-time, independent per channel) perturbation structure the true
        multiloop disk margin is at least this value. The function does not know whether the
        closed loop is stable; the margin of an unstable loop is 0 (:func:`loop_margins` does
        that).
    """
    s = np.asarray(s, dtype=complex)
    if s.size == 0:
        raise ValueError("balanced_disk_margin: empty frequency response")
    if s.ndim == 1:
        peak = np.abs(s - 0.5).max()
    elif s.ndim == 3 and s.shape[1] == s.shape[2]:
        eye = np.eye(s.shape[1])
        peak = np.linalg.norm(s - 0.5 * eye[None], ord=2, axis=(1, 2)).max()
    else:
        raise ValueError(f"balanced_disk_margin: shape {s.shape} is neither (n_freq,) nor (n_freq, n, n)")
    return float(1.0 / peak) if peak > 0 else float("inf")


def disk_gain_phase_margins(alpha: float) -> tuple[float, float]:
    """Gain (dB) and phase (deg) variations guaranteed by a balanced disk margin ``alpha``.

    Parameters
    ----------
    alpha : float
        Balanced disk margin, >= 0.

    Returns
    -------
    (float, float)
        20 log10((2 + alpha)/(2 - alpha)) dB (inf for alpha >= 2) and 2 atan(alpha/2) deg.
    """
    gm = float("inf") if alpha >= 2 else float(20 * np.log10((2 + alpha) / (2 - alpha)))
    return gm, float(np.degrees(2 * np.arctan(alpha / 2)))


def pole_frequencies(poles_s, w_max: float, cap: float = np.inf, damping: float = 0.2, points: int = 41,
                     min_half: float = 0.01) -> np.ndarray:
    """Frequencies (rad/s) around lightly damped poles: ``points`` of them spanning
    w_n (1 +/- max(4 zeta, min_half)), the top clipped at ``cap``, for every s-plane pole in
    ``poles_s`` with Im > 0, damping zeta below ``damping`` and w_n below ``w_max``. A pole of
    damping zeta makes a resonance peak of half-width ~zeta w_n, narrower than a log grid for
    small zeta: the one refinement of :func:`loop_margins` (closed-loop poles) and of
    :func:`design.analysis.verification.loop_grid` (plant, controller and closed-loop poles)."""
    s = np.asarray(poles_s, dtype=complex).ravel()
    s = s[(s.imag > 0) & np.isfinite(s)]
    wn = np.abs(s)
    zeta = -s.real / np.maximum(wn, 1e-300)
    out = [np.linspace(a * (1 - max(4 * z, min_half)), min(a * (1 + max(4 * z, min_half)), cap), int(points))
           for a, z in zip(wn, zeta, strict=True) if z < damping and a < w_max]
    return np.concatenate(out) if out else np.zeros(0)


def _closed_loop_poles(L: control.StateSpace) -> tuple[np.ndarray, bool]:
    """Eigenvalues of the unity-feedback closed loop A - B C / (1 + D) of the SISO ``L`` and
    whether they all lie inside the unit circle (True for a static loop)."""
    A, B, C, D = (np.asarray(m, dtype=float) for m in (L.A, L.B, L.C, L.D))
    if abs(1 + D[0, 0]) < 1e-14:
        raise ValueError("loop has 1 + D = 0: algebraic loop")
    Acl = A - B @ C / (1 + D[0, 0])
    poles = np.linalg.eigvals(Acl) if A.shape[0] else np.zeros(0)
    stable = bool(np.abs(poles).max() < 1) if A.shape[0] else True
    return poles, stable


def _margin_grid(poles: np.ndarray, ts: float, f_min_hz: float, n_grid: int) -> np.ndarray:
    """Log grid (Hz) from ``f_min_hz`` to just below Nyquist, refined around every lightly damped
    closed-loop pole (``poles`` in the z-plane)."""
    f_nyq = 0.5 / ts
    # |S| and |T| peak at a lightly damped closed-loop pole with a half-width ~zeta w_n that the
    # log grid misses for small zeta (measured on a loop with a closed-loop pole of damping 3e-4:
    # disk margin 8.2e-4 on the log grid, 5.96e-4 true)
    f = np.logspace(np.log10(f_min_hz), np.log10(f_nyq * 0.99999), n_grid)
    z = poles[np.abs(poles) > 0].astype(complex)
    f_peaks = pole_frequencies(np.log(z) / ts, np.pi / ts, min_half=1e-4) / (2 * np.pi)
    return np.unique(np.concatenate([f, f_peaks[(f_peaks > 0) & (f_peaks < f_nyq * 0.99999)]]))


def _bisect_log(fun, a: float, b: float) -> float:
    """Sign change of ``fun`` in [a, b] (Hz, 0 < a < b) by 60 bisections at the geometric mean."""
    fa = fun(a)
    for _ in range(60):
        m = np.sqrt(a * b)
        fm = fun(m)
        if np.sign(fm) == np.sign(fa):
            a, fa = m, fm
        else:
            b = m
    return np.sqrt(a * b)


def _gain_crossovers(f: np.ndarray, h: np.ndarray, resp) -> list:
    """Every frequency (Hz, ascending) where |L| crosses 1 between two grid points of ``f``,
    refined by bisection on log |L|; ``h`` is L on ``f``, ``resp(x)`` L at x Hz."""
    lg = np.log(np.abs(h))
    gc = []
    for k in np.nonzero(np.sign(lg[:-1]) != np.sign(lg[1:]))[0]:
        gc.append(float(_bisect_log(lambda x: np.log(abs(resp(x))), f[k], f[k + 1])))
    return gc


def _crossover_margins(gc: list, resp, ts: float) -> tuple[list, list]:
    """Phase margin 180 deg - |arg L| (deg) and delay margin ((180 deg + arg L) mod 360 deg) /
    (w_k Ts) (samples) at each gain crossover ``gc`` (Hz)."""
    pms = []
    dms = []
    for fc in gc:
        ph = float(np.angle(resp(fc)))  # in [-pi, pi]
        pms.append(float(np.degrees(np.pi - abs(ph))))
        lag = (np.pi + ph) % (2 * np.pi)  # phase a delay must add to reach -1, in [0, 2 pi)
        dms.append(float(lag / (2 * np.pi * fc) / ts))
    return pms, dms


def _phase_crossovers(f: np.ndarray, h: np.ndarray, resp, f_nyq: float) -> tuple[list, complex]:
    """Phase crossovers: [(Hz, |L|)] where Im L = 0 with Re L < 0, on the grid (refined by
    bisection on Im L) and at the Nyquist frequency; and L at the Nyquist frequency."""
    im = h.imag
    pc = []
    for k in np.nonzero(np.sign(im[:-1]) != np.sign(im[1:]))[0]:
        fp = float(_bisect_log(lambda x: resp(x).imag, f[k], f[k + 1]))
        v = resp(fp)
        if v.real < 0:
            pc.append((fp, abs(v)))
    h_nyq = resp(f_nyq)  # real for a real loop
    if np.isfinite(h_nyq) and h_nyq.real < 0:
        pc.append((f_nyq, abs(h_nyq.real)))
    return pc, h_nyq


def _gain_margins(pc: list) -> tuple[list, list]:
    """Upward gain margins -20 log10 |L| (dB) of the phase crossovers ``pc`` with |L| < 1 and
    downward ones 20 log10 |L| of those with |L| > 1."""
    gms = [-20 * np.log10(a) for _, a in pc if a < 1]
    gms_down = [20 * np.log10(a) for _, a in pc if a > 1]
    return gms, gms_down


def _sensitivity_peaks(h: np.ndarray, h_nyq: complex, stable: bool) -> tuple[float, float, float]:
    """max |S_y| (dB), max |T_y| (dB) and the balanced disk margin (0 if not ``stable``) on the
    grid response ``h`` plus the Nyquist frequency's ``h_nyq``."""
    hh = np.append(h, h_nyq.real) if np.isfinite(h_nyq) else h
    s = 1 / (1 + hh)
    t = hh / (1 + hh)
    alpha = balanced_disk_margin(s) if stable else 0.0
    return float(20 * np.log10(np.abs(s).max())), float(20 * np.log10(np.abs(t).max())), alpha


def loop_margins(L: control.StateSpace, f_min_hz: float = 1e-4, n_grid: int = 20000) -> Margins:
    """Margins of the unity-feedback loop with discrete open loop ``L`` (SISO, dt > 0).

    Parameters
    ----------
    L : control.StateSpace
        Discrete loop transfer G_d H_d (e = r - y, u = H e), sample time Ts = L.dt in s.
    f_min_hz : float
        Lowest grid frequency, Hz (slow unstable poles hide above 0.01 Hz).
    n_grid : int
        Log-spaced grid points up to the Nyquist frequency 1/(2 Ts), Hz.

    Returns
    -------
    Margins
        With the definitions of the module docstring. The phase margin at a gain crossover is
        180 deg - |arg L|; the delay margin there is ((180 deg + arg L) mod 360 deg) / (w_k Ts)
        samples, the smallest delay >= 0 that puts L e^{-j w_k tau} on -1.
    """
    L = control.ss(L)
    if not L.isdtime(strict=True):
        raise ValueError("loop_margins expects a discrete loop (dt > 0)")
    ts = float(L.dt)
    f_nyq = 0.5 / ts
    poles, stable = _closed_loop_poles(L)
    f = _margin_grid(poles, ts, f_min_hz, n_grid)
    ev = FrequencyEvaluator(L)
    h = ev(2 * np.pi * f)[0, 0]

    def resp(x):
        return ev(np.array([2 * np.pi * x]))[0, 0, 0]

    gc = _gain_crossovers(f, h, resp)
    pms, dms = _crossover_margins(gc, resp, ts)
    pc, h_nyq = _phase_crossovers(f, h, resp, f_nyq)
    gms, gms_down = _gain_margins(pc)
    max_s_db, max_t_db, alpha = _sensitivity_peaks(h, h_nyq, stable)
    dgm, dpm = disk_gain_phase_margins(alpha)
    return Margins(
        phase_margin_deg=float(min(pms)) if pms else float("inf"),
        crossover_hz=float(gc[-1]) if gc else float("nan"),
        gain_margin_db=float(min(gms)) if gms else float("inf"),
        delay_margin_samples=float(min(dms)) if dms else float("inf"),
        max_sensitivity_db=max_s_db,
        max_complementary_db=max_t_db,
        n_gain_crossovers=len(gc),
        stable=stable,
        crossings_hz=tuple(gc),
        crossing_phase_margins_deg=tuple(pms),
        phase_crossings_hz=tuple(fp for fp, _ in pc),
        gain_margin_down_db=float(min(gms_down)) if gms_down else float("inf"),
        disk_margin=float(alpha),
        disk_gain_margin_db=dgm,
        disk_phase_margin_deg=dpm,
    )


def grid_margins(L, omega) -> tuple[float, float]:
    """(phase margin, gain margin) of a discrete SISO loop from its sampled response alone: a fast
    screen for a search over many loops on one grid (the PID tuner,
    :func:`diagrams.pid_tuning.tune_pid`). Reported margins come from :func:`loop_margins`.

    Parameters
    ----------
    L : array_like of complex
        L(e^{j w Ts}) at ``omega``.
    omega : array_like of float
        Ascending angular frequencies, rad/s (below the Nyquist frequency).

    Returns
    -------
    (float, float)
        Phase margin in deg at the *last* downward 0 dB crossing of the grid (log |L| interpolated
        linearly in log w between the two grid points, the unwrapped phase linearly in the same
        fraction), as (arg L + 180 deg) wrapped to (-180, 180] deg: 180 deg - |arg L| for a lagging
        crossing, negative for a leading one (:func:`loop_margins` counts every crossing and gives
        180 deg - |arg L| for both); and the smallest gain margin in dB over the phase crossovers
        (sin(arg L) changes sign with cos(arg L) < 0) above that crossover, each taken at the larger
        |L| of its two grid points (inf if none). ``ValueError`` if |L| never crosses 0 dB downwards
        on the grid.
    """
    mag = np.abs(L)
    cross = np.nonzero((mag[:-1] >= 1.0) & (mag[1:] < 1.0))[0]
    if cross.size == 0:
        raise ValueError("the loop never crosses 0 dB downwards on the grid; no crossover")
    k = cross[-1]
    f = (0.0 - np.log(mag[k])) / (np.log(mag[k + 1]) - np.log(mag[k]))
    wc = omega[k] * (omega[k + 1] / omega[k]) ** f
    phase = np.unwrap(np.angle(L))
    pm = math.degrees((phase[k] + f * (phase[k + 1] - phase[k]) + np.pi) % (2 * np.pi))
    pm = pm if pm <= 180.0 else pm - 360.0
    wrapped = (phase + np.pi) % (2 * np.pi) - np.pi
    above = omega > wc
    idx = np.nonzero(above[:-1] & (np.sign(np.sin(wrapped[:-1])) != np.sign(np.sin(wrapped[1:])))
                     & (np.cos(wrapped[:-1]) < 0))[0]
    gm = min((-20 * math.log10(max(mag[j], mag[j + 1])) for j in idx), default=math.inf)
    return pm, gm


PAPER_TABLE_I = tuple(Margins(**row, n_gain_crossovers=1, stable=True) for row in paper.TABLE_I)
"""Table I of the paper (:data:`design.paper.TABLE_I`) as :class:`Margins`, per joint."""

TABLE_I_FIELDS = ("phase_margin_deg", "crossover_hz", "gain_margin_db", "delay_margin_samples",
                  "max_sensitivity_db", "max_complementary_db")
"""The six Table I quantities, in the paper's column order."""

TARGETS = {k: (DesignSpec.goal(k)[1], float(getattr(DesignSpec(), k))) for k in TABLE_I_FIELDS}
"""The Table I targets per joint: {field: (comparison, bound)}, read from the default
:class:`design.analysis.spec.DesignSpec` (their one home)."""


def meets_targets(m: Margins) -> dict:
    """{field: bool} against :data:`TARGETS`."""
    out = {}
    for k, (op, v) in TARGETS.items():
        x = getattr(m, k)
        out[k] = bool(x >= v) if op == ">=" else bool(x <= v)
    return out


def sampled_loop_margins(L: np.ndarray, w: np.ndarray, ts: float) -> dict:
    """Table I and the balanced disk margin of a sampled SISO loop response on a grid: the
    structured search's screen (:mod:`design.control.structured_feedback`).

    The definitions of :func:`loop_margins`, without its refinement: every sign change of log|L|
    between grid points is a crossing, its PM 180 deg - |arg L| and its delay margin
    (pi + lag)/(w Ts) at the grid point (no interpolation); GM over the sign changes of Im L
    with Re L < 0 and |L| < 1; the crossover is the last crossing (0 if none); |S|, |T| peaks
    and 1/max|S - 1/2| on the grid. :func:`grid_margins` (the PID screen) differs: the last
    downward crossing only, interpolated, with a signed PM. ``L`` (complex) at ``w`` (rad/s,
    ascending), ``ts`` (s); returns a dict keyed as :data:`TABLE_I_FIELDS` plus
    ``disk_margin``."""
    mag = np.abs(L)
    lg = np.log(mag)
    cross = np.nonzero(np.sign(lg[:-1]) != np.sign(lg[1:]))[0]
    pm, dm = 180.0, np.inf
    for k in cross:
        phi = float(np.angle(L[k]))
        pm = min(pm, 180.0 - abs(np.degrees(phi)))
        lag = phi if phi <= 0 else phi - 2 * np.pi
        dm = min(dm, (np.pi + lag) / (w[k] * ts))
    im = L.imag
    gm = np.inf
    for k in np.nonzero(np.sign(im[:-1]) != np.sign(im[1:]))[0]:
        if L[k].real < 0 and mag[k] < 1:
            gm = min(gm, -20 * np.log10(mag[k]))
    S = 1.0 / (1.0 + L)
    return {"phase_margin_deg": pm, "crossover_hz": float(w[cross[-1]] / (2 * np.pi)) if cross.size else 0.0,
            "gain_margin_db": gm, "delay_margin_samples": dm,
            "max_sensitivity_db": float(20 * np.log10(np.abs(S).max())),
            "max_complementary_db": float(20 * np.log10(np.abs(L * S).max())),
            "disk_margin": float(1.0 / np.abs(S - 0.5).max())}
