"""Table I margins of a discrete SISO loop on a dense frequency grid.

``control.stability_margins`` reported wrong margins on these loops: L = G~_0,d H_fb,d crosses
0 dB three times around the antiresonance. Here every crossing of a dense log grid (1e-4 Hz to
Nyquist) is located and refined by bisection on the frequency:

- gain crossovers (|L| = 1): the crossover frequency is the *last* one; the phase margin and the
  delay margin are the minima over all crossovers (delay margin = PM_k / w_k, in samples);
- phase crossovers (arg L = -180 deg mod 360): the gain margin is the smallest 1/|L| above 1
  there (upward gain margin);
- max |S_y| and max |T_y| on the same grid, S_y = 1/(1 + L), T_y = L/(1 + L);
- the closed loop's stability by its eigenvalues (a margin of an unstable loop is meaningless).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import control
import numpy as np

from design.lti import FrequencyEvaluator


@dataclass(frozen=True)
class Margins:
    """Table I row: PM (deg), crossover (Hz), GM (dB), delay margin (samples), max |S_y|, |T_y| (dB)."""

    phase_margin_deg: float
    crossover_hz: float
    gain_margin_db: float
    delay_margin_samples: float
    max_sensitivity_db: float
    max_complementary_db: float
    n_gain_crossovers: int
    stable: bool

    def to_dict(self) -> dict:
        """JSON-compatible dict; an infinite margin (no crossing) is written as None."""
        out = {}
        for k, v in asdict(self).items():
            if isinstance(v, float):
                out[k] = float(v) if np.isfinite(v) else None
            else:
                out[k] = v
        return out


def loop_margins(L: control.StateSpace, f_min_hz: float = 1e-4, n_grid: int = 20000) -> Margins:
    """Margins of the unity-feedback loop with discrete open loop ``L`` (SISO, dt > 0).

    Parameters
    ----------
    L : control.StateSpace
        Discrete loop transfer G_d H_d (e = r - y, u = H e).
    f_min_hz : float
        Lowest grid frequency, Hz (slow unstable poles hide above 0.01 Hz).
    n_grid : int
        Log-spaced grid points up to the Nyquist frequency.
    """
    L = control.ss(L)
    if not L.isdtime(strict=True):
        raise ValueError("loop_margins expects a discrete loop (dt > 0)")
    ts = float(L.dt)
    f_nyq = 0.5 / ts
    f = np.logspace(np.log10(f_min_hz), np.log10(f_nyq * 0.99999), n_grid)
    ev = FrequencyEvaluator(L)
    h = ev(2 * np.pi * f)[0, 0]
    mag = np.abs(h)
    # closed-loop stability
    A, B, C, D = (np.asarray(m, dtype=float) for m in (L.A, L.B, L.C, L.D))
    if abs(1 + D[0, 0]) < 1e-14:
        raise ValueError("loop has 1 + D = 0: algebraic loop")
    Acl = A - B @ C / (1 + D[0, 0])
    stable = bool(np.abs(np.linalg.eigvals(Acl)).max() < 1) if A.shape[0] else True

    def refine(fun, a, b):
        fa = fun(a)
        for _ in range(60):
            m = np.sqrt(a * b)
            fm = fun(m)
            if np.sign(fm) == np.sign(fa):
                a, fa = m, fm
            else:
                b = m
        return np.sqrt(a * b)

    def resp(x):
        return ev(np.array([2 * np.pi * x]))[0, 0, 0]

    lg = np.log(mag)
    gc = []
    for k in np.nonzero(np.sign(lg[:-1]) != np.sign(lg[1:]))[0]:
        fc = refine(lambda x: np.log(abs(resp(x))), f[k], f[k + 1])
        gc.append(fc)
    pms = []
    dms = []
    for fc in gc:
        ph = np.angle(resp(fc))  # in (-pi, pi]; PM = 180 + arg L
        pm = np.pi + ph if ph <= 0 else ph - np.pi
        pm = (pm + np.pi) % (2 * np.pi) - np.pi
        pms.append(np.degrees(pm))
        dms.append(pm / (2 * np.pi * fc) / ts)
    # phase crossovers: Im L = 0 with Re L < 0
    im = h.imag
    gms = []
    for k in np.nonzero(np.sign(im[:-1]) != np.sign(im[1:]))[0]:
        fp = refine(lambda x: resp(x).imag, f[k], f[k + 1])
        v = resp(fp)
        if v.real < 0 and abs(v) < 1:
            gms.append(-20 * np.log10(abs(v)))
    s = 1 / (1 + h)
    t = h / (1 + h)
    return Margins(
        phase_margin_deg=float(min(pms)) if pms else float("inf"),
        crossover_hz=float(gc[-1]) if gc else float("nan"),
        gain_margin_db=float(min(gms)) if gms else float("inf"),
        delay_margin_samples=float(min(dms)) if dms else float("inf"),
        max_sensitivity_db=float(20 * np.log10(np.abs(s).max())),
        max_complementary_db=float(20 * np.log10(np.abs(t).max())),
        n_gain_crossovers=len(gc),
        stable=stable,
    )


PAPER_TABLE_I = (
    Margins(71.3, 26.7, 8.37, 1.9, 4.89, 0.0, 1, True),
    Margins(65.9, 31.7, 9.09, 1.5, 4.96, 0.20, 1, True),
)
"""Table I of the paper (discretized H_fb on the nominal model, ASSIST arm); per joint."""

TARGETS = {
    "phase_margin_deg": (">=", 65.0),
    "crossover_hz": (">=", 20.0),
    "gain_margin_db": (">=", 8.0),
    "delay_margin_samples": (">=", 1.5),
    "max_sensitivity_db": ("<=", 5.0),
    "max_complementary_db": ("<=", 0.5),
}
"""Issue 4's targets for the default arm, per joint."""


def meets_targets(m: Margins) -> dict:
    """{field: bool} against :data:`TARGETS`."""
    out = {}
    for k, (op, v) in TARGETS.items():
        x = getattr(m, k)
        out[k] = bool(x >= v) if op == ">=" else bool(x <= v)
    return out
