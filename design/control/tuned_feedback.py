"""A feedback design whose weights come from the identified model and Ts, tuned against a spec.

The four-block problem of eq (17) with every block normalized, so that no block pins gamma:

- the synthesis plant is G~_0i(s) with its *exact* integrator, times the first-order Pade of the
  zero-order hold's mean delay Ts/2 (the hold is in the synthesis model);
- a pre-compensator W_pre(s) = k (s + w_PI)/(s + w_c13) (s + w_z)/(s + w_p) shapes the loop:
  w_PI = w_c / pi_ratio (integral action), w_c13 = w_PI / 100 (the slow pole the controller copies
  and the design isolates as the exact integrator), a lead w_z = w_c / lead_zero_ratio,
  w_p = w_c lead_pole_ratio, and k sets |G~_0i W_pre| = 1 at the target crossover w_c;
- W1 = k1 W_notch (eq (22)), the notch (24)-(25) on the identified first-resonance range;
- W3 = 1/(W13 W1) (eq (23)) with 1/W13 = W_pre W1: the disturbance model is the
  pre-compensator, so W1 S G W3 = S G W_pre;
- W2 = 1/W_pre + k2 W_Delta (s/(s + w_r))^2, w_r = half the lowest first resonance: W2 W3 = 1
  at low frequency (the block W2 T_u W3 is T_u itself there, no DC floor), and the additive
  uncertainty weight acts from the first resonance up (below it the relative uncertainty is a few
  per cent, harmless where |L| >> 1).

With k1 = 1 and k2 = 0 this is the normalized-coprime-factor loop-shaping problem (the four blocks
S, S G W_pre, W_pre^-1 H S, T_u), whose optimum gamma is typically 1.5-3 and whose loop follows
the shaped loop G W_pre away from crossover. The free parameters (crossover target, lead and PI
ratios, notch depth, k1, k2) are chosen by :func:`tune_feedback` against a
:class:`~design.analysis.spec.DesignSpec`, every candidate verified on the sampled loop of every
configuration.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace

import control
import numpy as np

from design.analysis.lti import balanced_ss, freqresp, is_stable, minimal_balanced, ss_from_zpk
from design.analysis.margins import balanced_disk_margin, loop_margins
from design.analysis.spec import DesignSpec
from design.control.discretize import discretize_controller, zoh
from design.control.feedback import FeedbackDesign, discrete_gamma
from design.control.preview import hold_delay
from design.control.reduction import (
    IsolatedController,
    Reduction,
    isolate_integrator,
    reduce_balanced,
    split_stable,
)
from design.control.siso_model import SisoModel
from design.control.synthesis import four_block_plant, synthesize
from design.control.weights import FeedbackWeights, _inverse, _positive, biproper_bound, notch_weight

PI_TO_SLOW_POLE = 100.0
"""w_PI / w_c13: the copied slow pole sits two decades below the PI corner."""


@dataclass(frozen=True)
class ShapingParameters:
    """Free parameters of :func:`shaped_feedback` (dimensionless except ``crossover_hz``, Hz)."""

    crossover_hz: float = 20.0
    lead_zero_ratio: float = 10.0
    lead_pole_ratio: float = 5.0
    pi_ratio: float = 12.0
    eps_max: float = 0.3
    eps_bar: float = 0.5
    k1: float = 1.0
    k2: float = 0.0
    order: int = 8

    def __post_init__(self):
        for name in ("crossover_hz", "lead_zero_ratio", "lead_pole_ratio", "pi_ratio", "k1"):
            _positive(f"ShapingParameters.{name}", getattr(self, name))
        if not 0 < self.eps_max < self.eps_bar < 1:
            raise ValueError(f"ShapingParameters: need 0 < eps_max < eps_bar < 1, got {self.eps_max}, "
                             f"{self.eps_bar}")
        if not (math.isfinite(self.k2) and self.k2 >= 0):
            raise ValueError(f"ShapingParameters.k2 must be finite and >= 0, got {self.k2!r}")
        if int(self.order) < 2:
            raise ValueError(f"ShapingParameters.order must be >= 2, got {self.order!r}")


def shaped_feedback(model: SisoModel, w_delta, resonance_hz, p: ShapingParameters, ts: float,
                    margins_grid: int = 20000) -> FeedbackDesign:
    """H_fb of one joint by the normalized four-block problem (module docstring).

    Parameters
    ----------
    model : SisoModel
        G~_0i (u in rad/s^2 to theta in rad).
    w_delta : control.LTI
        W_Delta,ii(s), the additive uncertainty bound.
    resonance_hz : (float, float)
        First-resonance range over the configurations, Hz (centres W_notch).
    p : ShapingParameters
    ts : float
        Sample time, s.
    margins_grid : int
        Grid of the nominal Table I margins (a search screens with fewer points).
    """
    f_lo, f_hi = (float(v) for v in resonance_hz)
    if not 0 < f_lo < f_hi:
        raise ValueError(f"resonance range must be 0 < f_min < f_max Hz, got {resonance_hz}")
    if not 0 < p.crossover_hz < 0.5 / ts:
        raise ValueError(f"crossover_hz {p.crossover_hz} must lie below the Nyquist frequency {0.5 / ts} Hz")
    G = model.system(0.0)
    Gs = G * hold_delay(ts / 2)
    wc = 2 * np.pi * p.crossover_hz
    w_pi = wc / p.pi_ratio
    w_c13 = w_pi / PI_TO_SLOW_POLE
    shape = ss_from_zpk([-w_pi, -wc / p.lead_zero_ratio], [-w_c13, -wc * p.lead_pole_ratio], 1.0)
    k = 1.0 / abs(freqresp(Gs * shape, [wc])[0, 0, 0])
    w_pre = balanced_ss(shape * k)
    notch = notch_weight(2 * np.pi * f_lo, 2 * np.pi * f_hi, p.eps_max, p.eps_bar)
    w1 = balanced_ss(p.k1 * notch)
    w2 = _inverse(w_pre)
    wd = biproper_bound(w_delta, 2 * np.pi * 200.0)
    if p.k2 > 0:
        wr = 0.5 * 2 * np.pi * f_lo
        hp = control.ss(control.tf([1.0, 0.0, 0.0], [1.0, 2 * wr, wr * wr]))
        w2 = balanced_ss(control.parallel(w2, balanced_ss(p.k2 * wd * hp)))
    w3 = w_pre
    P = four_block_plant(Gs, w1, w2, w3)
    try:
        syn = synthesize(P, 1, 1, tolerance=0.03, names=("W2_fb = 1/W_pre + k2 W_Delta", "theta_ref"))
    except ValueError as err:
        raise ValueError(f"joint {model.joint + 1} feedback design: {err} ({p})") from err
    H = syn.controller
    if is_stable(H):
        H = minimal_balanced(H)
    iso = isolate_integrator(H, target=-w_c13)
    if iso.integral_gain <= 0:
        raise ValueError(f"joint {model.joint + 1}: the isolated pole {iso.slow_pole:.4g} rad/s has a "
                         f"non-positive residue {iso.integral_gain:.4g} (no integral action)")
    stable, unstable = split_stable(iso.rest)
    keep = int(p.order) - 1 - unstable.nstates
    if keep < 0:
        raise ValueError(f"joint {model.joint + 1}: H_fb has {unstable.nstates} unstable poles, more "
                         f"than order - 1 = {int(p.order) - 1}")
    red = reduce_balanced(stable, keep)
    if unstable.nstates:
        red = Reduction(balanced_ss(red.system + unstable), red.bound, red.error, red.hankel_singular_values)
    Hc = IsolatedController(iso.integral_gain, 0.0, red.system).system()
    Hd = discretize_controller(Hc, ts)
    Gd = zoh(G, ts)
    W = FeedbackWeights(w1=w1, w2=w2, w3=w3, notch=notch, w_delta=wd)
    return FeedbackDesign(
        full=H, isolated=iso, reduction=red, continuous=Hc, discrete=Hd, synthesis=syn,
        gamma_discrete=discrete_gamma(Gd, Hd, W), margins=loop_margins(Gd * Hd, n_grid=margins_grid),
        weights=W, input_scale=1.0,
    )


def screen(feedback_discrete, joint: int, sampled_models, spec: DesignSpec, f_hz) -> float:
    """Spec violation of one joint's SISO loops (nominal Table I, disk margin at every
    configuration); 0 when met. ``sampled_models`` are the ZOH n x n models; relative scales as in
    :meth:`design.analysis.verification.Verification.violation`."""
    w = 2 * np.pi * np.asarray(f_hz)
    h = freqresp(feedback_discrete, w)[0, 0]
    worst = 0.0
    for i, gd in enumerate(sampled_models):
        g = freqresp(gd, w)[joint, joint]
        d = balanced_disk_margin(1.0 / (1.0 + g * h))
        worst = max(worst, (spec.disk_margin - d) / 0.1)
        if i == 0:
            gjj = control.ss(gd.A, gd.B[:, [joint]], gd.C[[joint], :], gd.D[[joint]][:, [joint]], gd.dt)
            m = loop_margins(gjj * feedback_discrete, n_grid=3000)
            worst = max(worst,
                        (spec.phase_margin_deg - m.phase_margin_deg) / 10.0,
                        (spec.crossover_hz - (m.crossover_hz if np.isfinite(m.crossover_hz) else 0.0)) / 5.0,
                        (spec.gain_margin_db - m.gain_margin_db) / 2.0,
                        (spec.delay_margin_samples - m.delay_margin_samples) / 0.3,
                        (m.max_sensitivity_db - spec.max_sensitivity_db) / 1.0,
                        (m.max_complementary_db - spec.max_complementary_db) / 0.5)
    return float(max(worst, 0.0))


@dataclass(frozen=True)
class TuningResult:
    """The selected parameters of one joint, its screen violation, and the search's size."""

    parameters: ShapingParameters
    violation: float
    neighbour_violation: float
    candidates: int
    design: FeedbackDesign

    def to_dict(self) -> dict:
        return {"parameters": asdict(self.parameters), "violation": self.violation,
                "neighbour_violation": self.neighbour_violation, "candidates": self.candidates}


def tune_feedback(model: SisoModel, w_delta, resonance_hz, sampled_models, spec: DesignSpec, ts: float, *,
                  n_random: int = 24, seed: int = 0, base: ShapingParameters | None = None) -> TuningResult:
    """Choose :class:`ShapingParameters` of one joint against ``spec``.

    Coarse-to-fine: ``n_random`` log-uniform draws around ``base`` (crossover 1-1.6x the spec's,
    lead ratios 3-30 and 2-10, PI ratio 6-30, eps_max 0.1-0.45, k1 0.5-3, k2 in {0, 0.03, 0.1}),
    then a robust selection: the three best are re-screened with each ratio moved by +/-15 % and
    the one whose worst neighbour is best is kept, so that the result is not on a knife edge.
    Every candidate is screened on every configuration (:func:`screen`).
    """
    base = ShapingParameters(crossover_hz=spec.crossover_hz) if base is None else base
    rng = np.random.default_rng(seed)
    f = np.logspace(-2, np.log10(0.4999 / ts), 800)
    evaluated = []

    def evaluate(p):
        try:
            d = shaped_feedback(model, w_delta, resonance_hz, p, ts, margins_grid=3000)
        except (ValueError, np.linalg.LinAlgError):
            evaluated.append((np.inf, p, None))
            return np.inf, None
        v = screen(d.discrete, model.joint, sampled_models, spec, f)
        evaluated.append((v, p, d))
        return v, d

    def lu(lo, hi):
        return float(np.exp(rng.uniform(np.log(lo), np.log(hi))))

    evaluate(base)
    for _ in range(n_random):
        evaluate(replace(base, crossover_hz=spec.crossover_hz * lu(1.0, 1.6), lead_zero_ratio=lu(3, 30),
                         lead_pole_ratio=lu(2, 10), pi_ratio=lu(6, 30), eps_max=float(rng.uniform(0.1, 0.45)),
                         k1=lu(0.5, 3.0), k2=float(rng.choice([0.0, 0.03, 0.1]))))
    ranked = sorted((e for e in evaluated if e[2] is not None), key=lambda e: e[0])[:3]
    if not ranked:
        raise ValueError(f"joint {model.joint + 1}: no candidate feedback design could be synthesized")
    best = None
    for v, p, d in ranked:
        neighbours = []
        for name in ("crossover_hz", "lead_zero_ratio", "pi_ratio"):
            for s in (0.85, 1.15):
                neighbours.append(evaluate(replace(p, **{name: getattr(p, name) * s}))[0])
        nv = max(neighbours)
        key = (max(v, nv), v)
        if best is None or key < best[0]:
            best = (key, v, nv, p, d)
    _, v, nv, p, d = best
    # the selected design was screened with a coarse margins grid: only its Table I is recomputed
    final = replace(d, margins=loop_margins(zoh(model.system(0.0), ts) * d.discrete))
    return TuningResult(parameters=p, violation=float(v), neighbour_violation=float(nv),
                        candidates=len(evaluated), design=final)
