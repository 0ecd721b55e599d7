"""Verification of discrete feedback controllers against a :class:`~design.analysis.spec.DesignSpec`.

Every check is made on the *sampled* loop: the zero-order-hold discretization of each
identified configuration's continuous model G_i(s) (n x n, u in rad/s^2 to theta in rad) with
the discrete controllers H_fb,j(z), unity negative feedback e = theta_ref - theta, u = +H_fb e.

- per joint and configuration: the Table I margins of the SISO loop G_i,jj,d H_fb,j
  (:func:`design.analysis.margins.loop_margins`, every crossing) and its balanced disk margin from the
  frequency response of 1/(1 + L). That SISO loop leaves the other joints open: away from the
  nominal configuration their slow rigid poles (gravity evaluated at theta in eq (4)) can be
  slightly unstable, so the SISO closed loop's eigenvalue test (``Margins.stable``) is not the
  physical stability test; the MIMO loop's is;
- per configuration: the decentralized MIMO loop G_i,d diag(H_fb,j): closed-loop eigenvalues
  (stability, and the decay rate -Re(s), s = ln(z)/Ts, of every pole above ``decay_above_hz``)
  and its unstructured balanced disk margin 1/max sigma_max(S - I/2), S = (I + G diag(H))^-1;
- step rejection: each motor angle's response to a unit step at its own plant input on the
  nominal MIMO loop, simulated at Ts for ``horizon_s``; the settling time is the first sample
  after which |theta_j| stays within ``settling_band`` of its peak;
- the spread item, when the caller passes the spread models (:mod:`design.analysis.spread`): per
  model, the MIMO loop's stability and the peaks of sigma_max(S) and sigma_max(T), S = (I + G K)^-1,
  on a grid of their own (log, refined at the models' lightly damped poles and at their
  closed-loop poles); an unstable loop has infinite peaks, as in Table II;
- the cross payload goal, when the caller passes its payload model and K has cross terms
  (:mod:`design.analysis.payload_tracking`): r_i per joint on a band grid of
  :data:`~design.analysis.payload_tracking.VERIFICATION_POINTS`. It is a soft goal: reported,
  never a miss.

The nominal configuration is the first model.
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np

from design.analysis.lti import freqresp
from design.analysis.margins import TABLE_I_FIELDS, balanced_disk_margin, loop_margins, pole_frequencies
from design.analysis.spec import DesignSpec
from design.control.discretize import zoh


@dataclass(frozen=True)
class Miss:
    """One target missed: bound ``name`` on ``joint`` (1-based, 0 = the MIMO loop) at
    configuration ``configuration`` (0-based index of the models), measured ``value`` against
    ``limit``."""

    name: str
    joint: int
    configuration: int
    value: float
    limit: float
    comparison: str
    model: str = ""
    """Where, when not an identified configuration ("spread model k")."""

    @property
    def shortfall(self) -> float:
        """How far the value is on the wrong side of the limit, in the bound's unit (>= 0)."""
        return float(self.limit - self.value if self.comparison == ">=" else self.value - self.limit)

    def describe(self, configurations=None) -> str:
        """One line for a person: what, where, by how much."""
        where = "MIMO loop" if self.joint == 0 else f"joint {self.joint}"
        cfg = f"configuration {self.configuration + 1}"
        if self.model:
            cfg = self.model
        elif configurations is not None:
            q = np.asarray(configurations, dtype=float)[self.configuration]
            cfg += " (q = " + ", ".join(f"{v:+.3g}" for v in q) + " rad)"
        unit = DesignSpec.goal(self.name)[2] if self.name in DesignSpec.bound_names() else ""
        return (f"{self.name} {self.value:.4g} {unit} {'<' if self.comparison == '>=' else '>'} "
                f"{self.limit:.4g} (by {self.shortfall:.3g}) on {where} at {cfg}").replace("  ", " ")


@dataclass(frozen=True)
class Verification:
    """The measured values behind the spec check.

    Attributes
    ----------
    margins : tuple of tuple of Margins
        ``margins[i][j]``: configuration i, joint j.
    disk_margin : tuple of tuple of float
        ``disk_margin[i][j]``: balanced disk margin of joint j's loop at configuration i.
    mimo_stable : tuple of bool
        Decentralized MIMO loop stable, per configuration.
    mimo_disk_margin : tuple of float
        Unstructured balanced disk margin of the MIMO loop, per configuration (0 if unstable).
    min_decay_rate : tuple of float
        Smallest -Re(s) (1/s) of the MIMO closed-loop poles above ``decay_above_hz``, per
        configuration (inf if none).
    settling_time_s : tuple of float
        Step input-disturbance settling time per joint on the nominal loop, s (inf if it does not
        settle within the horizon).
    misses : tuple of Miss
    loop_disk_margin : tuple of tuple of float
        ``loop_disk_margin[i][j]``: balanced disk margin of the MIMO loop broken at plant input j,
        the other loops closed, at configuration i (0 if the MIMO loop is unstable). Reported,
        a target (``disk_margin``, miss ``loop_disk_margin``) only with a cross feedback: the
        spec's per-joint disk margin is the SISO loop's, as Table I, and a coupled K must keep it
        with the other loops closed too.
    spread_sensitivity_db, spread_complementary_db : tuple of float
        Peaks of sigma_max(S) and sigma_max(T) of the MIMO loop per spread model, dB (inf if that
        loop is unstable); empty when no spread models were passed.
    cross_payload_ratio : tuple of float
        r_i per joint of the cross payload goal (:mod:`design.analysis.payload_tracking`); empty
        without cross terms or without a payload model.
    """

    margins: tuple
    disk_margin: tuple
    mimo_stable: tuple
    mimo_disk_margin: tuple
    min_decay_rate: tuple
    settling_time_s: tuple
    misses: tuple
    loop_disk_margin: tuple = ()
    spread_sensitivity_db: tuple = ()
    spread_complementary_db: tuple = ()
    cross_payload_ratio: tuple = ()

    @property
    def met(self) -> bool:
        """Every target met."""
        return not self.misses

    def payload_goal_met(self, spec: DesignSpec) -> bool:
        """Every joint's r_i (:attr:`cross_payload_ratio`) within ``spec``'s soft cross payload
        goal (true when none was measured)."""
        return all(r <= spec.soft_cross_payload_ratio for r in self.cross_payload_ratio)

    def worst(self, joint: int) -> dict:
        """Worst value over the configurations of each Table I quantity of ``joint`` (0-based)."""
        rows = [m[joint] for m in self.margins]
        pick = {">=": min, "<=": max}  # the worst side of each bound
        out = {k: float(pick[DesignSpec.goal(k)[1]](getattr(r, k) for r in rows)) for k in TABLE_I_FIELDS}
        out["disk_margin"] = float(min(d[joint] for d in self.disk_margin))
        return out

    def violation(self, spec: DesignSpec) -> float:
        """Largest shortfall, each relative to a scale of its bound (0 when every target is met);
        used to rank candidate designs."""
        scale = {"phase_margin_deg": 10.0, "crossover_hz": 5.0, "gain_margin_db": 2.0,
                 "delay_margin_samples": 0.3, "max_sensitivity_db": 1.0, "max_complementary_db": 0.5,
                 "disk_margin": 0.1, "loop_disk_margin": 0.1, "min_decay_rate": 1.0, "settling_time_s": 0.2,
                 "stability": 0.01, "max_sensitivity_spread_db": 1.0, "max_complementary_spread_db": 1.0}
        return max((m.shortfall / scale[m.name] if np.isfinite(m.shortfall) else 1e3 for m in self.misses),
                   default=0.0)


def _decay_rates(ev: np.ndarray, ts: float, above_hz: float) -> np.ndarray:
    s = np.log(ev.astype(complex)) / ts
    fast = np.abs(s) / (2 * np.pi) > above_hz  # natural frequency, as systune's TuningGoal.Poles
    return -s.real[fast]


def settling_time(y: np.ndarray, ts: float, band: float) -> float:
    """First time (s) after which |y| stays within ``band`` times its peak; inf if never."""
    a = np.abs(np.asarray(y, dtype=float))
    peak = a.max(initial=0.0)
    if not np.isfinite(peak) or peak == 0:
        return float("inf") if not np.isfinite(peak) else 0.0
    out = np.nonzero(a > band * peak)[0]
    k = int(out[-1]) + 1
    return float("inf") if k >= a.size else float(k * ts)


def loop_grid(sampled_models, ts: float, n: int = 1500, f_min_hz: float = 1e-3, damping: float = 0.2,
              points: int = 41, extra_poles=()) -> np.ndarray:
    """Log grid (rad/s) from ``f_min_hz`` to Nyquist, refined around every lightly damped pole.

    A log grid of ``n`` points has a relative spacing of ~1.5 % at n = 1500 over five decades,
    wider than the resonance peaks of lightly damped modes (half-width ~ zeta w). Around each pole
    of the discrete ``sampled_models`` (and ``extra_poles``, s-plane rad/s) with damping below
    ``damping``, ``points`` more frequencies span w_n (1 +/- max(4 zeta, 0.01)).
    """
    w_nyq = np.pi / ts
    w = [2 * np.pi * np.logspace(np.log10(f_min_hz), np.log10(0.4999 / ts), int(n))]
    poles = [np.log(np.linalg.eigvals(np.asarray(g.A)).astype(complex)) / ts for g in sampled_models]
    poles.append(np.asarray(extra_poles, dtype=complex))
    s = np.concatenate(poles) if poles else np.zeros(0)
    w.append(pole_frequencies(s, w_nyq, 0.9999 * w_nyq, damping, points))
    out = np.unique(np.concatenate(w))
    return out[(out > 0) & (out < w_nyq)]


SETTLING_HORIZON_S = 3.0
"""Simulated time of the step-rejection test, s: a settling time is only seen within it (the
search of :mod:`design.control.structured_feedback` simulates at least as long)."""


def _check_inputs(feedback, models) -> float:
    """The common sample time Ts (s) of ``feedback``; ``ValueError`` unless every H_fb is discrete
    with it and every model is continuous n x n, n = len(feedback)."""
    n = len(feedback)
    if not models:
        raise ValueError("verify_feedback: models must hold at least the nominal configuration")
    ts = float(feedback[0].dt) if feedback[0].dt else 0.0
    if ts <= 0 or any(float(h.dt or 0) != ts for h in feedback):
        raise ValueError("verify_feedback: every H_fb must be discrete with the same sample time")
    for i, g in enumerate(models):
        if g.isdtime(strict=True) or g.ninputs != n or g.noutputs != n:
            raise ValueError(f"verify_feedback: model {i} must be continuous {n}x{n}, "
                             f"got {g.noutputs}x{g.ninputs} dt={g.dt}")
    return ts


def _joint_plant(gd: control.StateSpace, j: int, ts: float) -> control.StateSpace:
    """G_i,jj,d: input j to output j of the sampled n x n ``gd``."""
    return control.ss(gd.A, gd.B[:, [j]], gd.C[[j], :], gd.D[[j]][:, [j]], ts)


def _verification_grid(sampled, feedback, hdiag, ts: float) -> np.ndarray:
    """:func:`loop_grid` of the sampled plants and the controllers, also refined at the
    closed-loop poles of every configuration's MIMO loop and of every SISO loop."""
    # a closed-loop pole of damping zeta makes a peak of |S| of half-width ~zeta w_n, which a log
    # grid misses when zeta is small (measured: disk margin >= 1 on the plant-refined grid, 0.30
    # at a 5.1 Hz closed-loop pole)
    n = len(feedback)
    closed = []
    for gd in sampled:
        closed.append(np.linalg.eigvals(control.feedback(gd * hdiag, np.eye(n)).A))
        for j in range(n):
            gjj = _joint_plant(gd, j, ts)
            closed.append(np.linalg.eigvals(control.feedback(gjj * feedback[j], 1).A))
    ev = np.concatenate(closed).astype(complex)
    ev = ev[np.abs(ev) > 0]
    return loop_grid(sampled + feedback, ts, extra_poles=np.log(ev) / ts)


def _siso_margins(gd, feedback, ts: float, n_grid: int) -> tuple:
    """Table I margins (:func:`loop_margins`) of each joint's SISO loop G_i,jj,d H_fb,j."""
    return tuple(loop_margins(_joint_plant(gd, j, ts) * feedback[j], n_grid=n_grid)
                 for j in range(len(feedback)))


def _siso_disk_margins(row, gr: np.ndarray, hresp: np.ndarray) -> tuple:
    """Balanced disk margin of each joint's SISO loop: the smaller of the refined grid's (``gr``
    the plant's response, (n_freq, n, n); ``hresp`` the controllers', (n, n_freq)) and
    :func:`loop_margins`' own dense log grid's (``row``)."""
    # the latter is 0 where the SISO loop, the other joints open, is unstable: the MIMO loop
    # judges that
    return tuple(min(balanced_disk_margin(1.0 / (1.0 + gr[:, j, j] * hresp[j])),
                     row[j].disk_margin if row[j].stable else np.inf) for j in range(len(row)))


def _mimo_checks(gd, hdiag, gr: np.ndarray, hresp: np.ndarray, ts: float,
                 decay_above_hz: float, cresp=None) -> tuple[bool, float, float]:
    """MIMO loop G_i,d K, K = diag(H_fb,j) (+ the cross feedback, response ``cresp`` (n_freq, n,
    n), when given; ``hdiag`` is then the whole K): stability, slowest decay rate (1/s) of the
    closed-loop poles above ``decay_above_hz`` (inf if none) and unstructured balanced disk margin
    of S = (I + G K)^-1 on the grid (0 if unstable)."""
    n = hresp.shape[0]
    cl = control.feedback(gd * hdiag, np.eye(n))
    ev = np.linalg.eigvals(cl.A)
    st = bool(np.abs(ev).max() < 1.0)
    rates = _decay_rates(ev, ts, decay_above_hz)
    decay = float(rates.min()) if rates.size else float("inf")
    if cresp is None:
        s = np.linalg.inv(np.eye(n)[None] + gr * hresp.T[:, None, :])
    else:
        s = np.linalg.inv(np.eye(n)[None] + gr @ _controller_response(hresp, cresp))
    return st, decay, balanced_disk_margin(s) if st else 0.0


def _controller_response(hresp: np.ndarray, cresp) -> np.ndarray:
    """K(e^{jwTs}) on the grid, (n_freq, n, n): diag(H_fb,j) plus the cross feedback's ``cresp``."""
    k = np.zeros((hresp.shape[1], hresp.shape[0], hresp.shape[0]), dtype=complex)
    idx = np.arange(hresp.shape[0])
    k[:, idx, idx] = hresp.T
    return k if cresp is None else k + cresp


def loop_at_a_time_disk_margins(gr: np.ndarray, kresp: np.ndarray) -> tuple:
    """Balanced disk margin of the loop broken at each plant input j, every other loop closed:
    L_j = L_jj - L_j,o (I + L_oo)^-1 L_o,j with L = K G on the grid (``gr`` G's and ``kresp`` K's
    responses, (n_freq, n, n))."""
    L = kresp @ gr
    n = L.shape[1]
    out = []
    for j in range(n):
        o = [k for k in range(n) if k != j]
        Loo = L[:, o][:, :, o]
        inner = np.linalg.solve(np.eye(n - 1)[None] + Loo, L[:, o, j][:, :, None])[:, :, 0]
        lj = L[:, j, j] - np.einsum("fk,fk->f", L[:, j, o], inner)
        out.append(balanced_disk_margin(1.0 / (1.0 + lj)))
    return tuple(out)


def _step_settling(gd, hdiag, n: int, ts: float, horizon_s: float, band: float) -> tuple:
    """Each joint's settling time (s) after a unit step at its own plant input on the MIMO loop
    with ``n`` joints (``hdiag`` the whole feedback K)."""
    # theta = G (d - H theta): every input's step at once, outputs[j, j] is joint j's own
    t = np.arange(int(round(horizon_s / ts))) * ts
    y = np.asarray(control.step_response(control.feedback(gd, hdiag), t, squeeze=False).outputs)
    return tuple(settling_time(y[j, j], ts, band) for j in range(n))


def _configuration_misses(i: int, stable: bool, decay: float, disks, spec: DesignSpec) -> list:
    """Misses of configuration ``i``: MIMO stability and decay, every joint's disk margin."""
    misses = []
    if not stable:
        misses.append(Miss("stability", 0, i, 0.0, 1.0, ">="))
    if decay < spec.min_decay_rate:
        misses.append(Miss("min_decay_rate", 0, i, decay, spec.min_decay_rate, ">="))
    for j in range(len(disks)):
        if not disks[j] >= spec.disk_margin:
            misses.append(Miss("disk_margin", j + 1, i, float(disks[j]), spec.disk_margin, ">="))
    return misses


def _nominal_misses(nominal, settle, spec: DesignSpec) -> list:
    """Misses of the nominal configuration's Table I margins and settling times, per joint."""
    misses = []
    for j in range(len(nominal)):
        for name in TABLE_I_FIELDS:
            v = float(getattr(nominal[j], name))
            lim = float(getattr(spec, name))
            op = DesignSpec.goal(name)[1]
            ok = (v >= lim) if op == ">=" else (v <= lim)
            if not ok:
                misses.append(Miss(name, j + 1, 0, v, lim, op))
        if not settle[j] <= spec.settling_time_s:
            misses.append(Miss("settling_time_s", j + 1, 0, settle[j], spec.settling_time_s, "<="))
    return misses


def spread_peaks(spread_sampled, hdiag, ts: float) -> tuple[tuple, tuple]:
    """Peaks (dB) of sigma_max(S) and sigma_max(T) of the MIMO loop G_d K per sampled spread model
    (``hdiag`` the whole discrete K), inf for an unstable loop, on :func:`loop_grid` of the models
    and K refined at every loop's closed-loop poles."""
    from design.analysis.spread import sensitivity_peaks

    n = hdiag.ninputs
    closed = [np.linalg.eigvals(control.feedback(gd * hdiag, np.eye(n)).A) for gd in spread_sampled]
    stable = [bool(np.abs(ev).max() < 1.0) for ev in closed]
    ev = np.concatenate(closed).astype(complex)
    w = loop_grid(list(spread_sampled) + [hdiag], ts, extra_poles=np.log(ev[np.abs(ev) > 0]) / ts)
    gresp = np.array([np.moveaxis(freqresp(gd, w), 2, 0) for gd in spread_sampled])
    s_db, t_db = sensitivity_peaks(gresp, np.moveaxis(freqresp(hdiag, w), 2, 0))
    return (tuple(float(v) if st else np.inf for v, st in zip(s_db, stable, strict=True)),
            tuple(float(v) if st else np.inf for v, st in zip(t_db, stable, strict=True)))


def _check_models(models, n: int, name: str) -> list:
    """``models`` as control.StateSpace; ``ValueError`` unless each is continuous n x n (``name``
    labels them in the message, e.g. "spread model")."""
    out = [control.ss(g) for g in models]
    for i, g in enumerate(out):
        if g.isdtime(strict=True) or g.ninputs != n or g.noutputs != n:
            raise ValueError(f"verify_feedback: {name} {i} must be continuous {n}x{n}, "
                             f"got {g.noutputs}x{g.ninputs} dt={g.dt}")
    return out


def _spread_misses(s_db, t_db, spec: DesignSpec) -> list:
    """Misses of the spread item: sigma_max(S) or sigma_max(T) above its bound on spread model k
    (``configuration`` k, numbered from 1 in the text as the corners of
    :func:`design.analysis.spread.spread_corners`)."""
    misses = []
    for k, (sv, tv) in enumerate(zip(s_db, t_db, strict=True)):
        for name, v in (("max_sensitivity_spread_db", sv), ("max_complementary_spread_db", tv)):
            lim = float(getattr(spec, name))
            if not v <= lim:
                misses.append(Miss(name, 0, k, float(v), lim, "<=", model=f"spread model {k + 1}"))
    return misses


def cross_payload_ratios(payload_sampled, nominal_sampled, feedback, k) -> tuple:
    """r_i per joint of :mod:`design.analysis.payload_tracking` on its verification band grid: the
    sampled payload and nominal models, the discrete per-joint ``feedback`` and the whole K."""
    from design.analysis.payload_tracking import (
        VERIFICATION_POINTS,
        band_frequencies,
        cross_payload_ratio,
        relative_model_error,
    )

    w = band_frequencies(VERIFICATION_POINTS)
    gp, g0 = (np.moveaxis(freqresp(g, w), 2, 0) for g in (payload_sampled, nominal_sampled))
    kresp, kdiag = (np.moveaxis(freqresp(h, w), 2, 0) for h in (k, control.append(*feedback)))
    return tuple(float(r) for r in cross_payload_ratio(gp, relative_model_error(gp, g0), kresp, kdiag))


def verify_feedback(feedback, models, spec: DesignSpec | None = None, *, n_grid: int = 20000,
                    horizon_s: float = SETTLING_HORIZON_S, cross=None, spread=None,
                    payload=None) -> Verification:
    """Check discrete per-joint feedback controllers on every configuration's sampled loop.

    Parameters
    ----------
    feedback : sequence of control.StateSpace
        Discrete SISO H_fb,j, all with the same dt = Ts (s).
    models : sequence of control.StateSpace
        Continuous n x n G_i(s) per configuration, the nominal first.
    spec : DesignSpec, optional
        Default :class:`DesignSpec()`.
    n_grid : int
        Frequency grid of the margins (a search screens with a coarser one).
    horizon_s : float
        Simulated time of the step-rejection test, s.
    cross : control.StateSpace, optional
        The discrete n x n cross feedback (zero diagonal, :mod:`design.control.cross_feedback`)
        in parallel with diag(H_fb,j): the MIMO checks (stability, decay, MIMO disk margin, step
        settling) and the loop-at-a-time disk margins run on the whole K. The SISO loops of
        Table I and the per-joint disk margins are the diagonal's, as in the paper.
    spread : sequence of control.StateSpace, optional
        Continuous n x n models of the spec's spread item, in the order of
        :func:`design.analysis.spread.spread_corners` (:func:`diagrams.design_inputs.spread_models`
        builds them): the MIMO loop with the whole K on each must keep sigma_max(S) and
        sigma_max(T) under ``spec.max_sensitivity_spread_db`` and ``max_complementary_spread_db``
        (misses of those names, at "spread model k"). None: the item is not checked.
    payload : control.StateSpace, optional
        Continuous n x n model of the cross payload goal
        (:func:`diagrams.design_inputs.tracking_payload_model`): with ``cross``, its r_i per joint
        are reported (``cross_payload_ratio``), never a miss.
    """
    spec = DesignSpec() if spec is None else spec
    feedback = [control.ss(h) for h in feedback]
    models = [control.ss(g) for g in models]
    ts = _check_inputs(feedback, models)
    # refined at the plant's lightly damped modes, at the controllers' own poles and at the
    # closed-loop poles of every SISO and MIMO loop
    sampled = [zoh(g, ts) for g in models]
    hdiag = control.append(*feedback)
    if cross is not None:
        from design.control.law import check_discrete

        cross = check_discrete(control.ss(cross), "verify_feedback: cross", ts, len(feedback))
        hdiag = control.parallel(hdiag, cross)
    w = _verification_grid(sampled, feedback, hdiag, ts)
    hresp = np.array([freqresp(h, w)[0, 0] for h in feedback])
    cresp = None if cross is None else np.moveaxis(freqresp(cross, w), 2, 0)
    kresp = _controller_response(hresp, cresp)
    margins, disks, stable, disk, decay, lat = [], [], [], [], [], []
    misses: list[Miss] = []
    settle = ()
    for i, gd in enumerate(sampled):
        row = _siso_margins(gd, feedback, ts, n_grid)
        margins.append(row)
        gr = np.moveaxis(freqresp(gd, w), 2, 0)
        disks.append(_siso_disk_margins(row, gr, hresp))
        st, dec, dsk = _mimo_checks(gd, hdiag, gr, hresp, ts, spec.decay_above_hz, cresp)
        lat.append(loop_at_a_time_disk_margins(gr, kresp) if st else (0.0,) * len(feedback))
        stable.append(st)
        decay.append(dec)
        disk.append(dsk)
        if i == 0:
            settle = _step_settling(gd, hdiag, len(feedback), ts, horizon_s, spec.settling_band)
        misses += _configuration_misses(i, st, dec, disks[-1], spec)
        if cross is not None:  # a coupled K: each input's loop with the others closed as well
            misses += [Miss("loop_disk_margin", j + 1, i, float(d), spec.disk_margin, ">=")
                       for j, d in enumerate(lat[-1]) if not d >= spec.disk_margin]
    misses += _nominal_misses(margins[0], settle, spec)
    s_db = t_db = ()
    if spread is not None and len(spread):
        sampled_spread = [zoh(g, ts) for g in _check_models(spread, len(feedback), "spread model")]
        s_db, t_db = spread_peaks(sampled_spread, hdiag, ts)
        misses += _spread_misses(s_db, t_db, spec)
    ratio = ()
    if payload is not None and cross is not None:
        (payload_model,) = _check_models([payload], len(feedback), "payload model")
        ratio = cross_payload_ratios(zoh(payload_model, ts), sampled[0], feedback, hdiag)
    return Verification(
        margins=tuple(margins),
        disk_margin=tuple(disks),
        mimo_stable=tuple(stable),
        mimo_disk_margin=tuple(disk),
        min_decay_rate=tuple(decay),
        settling_time_s=settle,
        misses=tuple(misses),
        loop_disk_margin=tuple(lat),
        spread_sensitivity_db=s_db,
        spread_complementary_db=t_db,
        cross_payload_ratio=ratio,
    )

