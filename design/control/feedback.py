"""Feedback controller H_fb of one joint: four-block H-infinity design, eqs (17)-(25).

Steps (Section IV-A-1, with the prototype's traps handled):

1. G~_0i with its integrator shifted to s + eps (``hinfsyn``/``sb10ad`` need no poles on the
   imaginary axis), scaled at the input by sigma = 1/|G~_0i(j 2 pi 25 Hz)| so that D12 = sigma W2(inf)
   is not ~1e-7 (an unscaled problem makes the X-Riccati solution numerically singular);
2. the generalized plant of Fig. 5 (:func:`design.control.synthesis.four_block_plant`) and a verified-gamma
   synthesis (:func:`design.control.synthesis.synthesize`);
3. isolation of the slow pole as an exact integrator, DC-matching balanced reduction of the rest
   (default total order 8), Tustin at Ts and a balanced discrete realization.
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np

from design.analysis.lti import FrequencyEvaluator, balanced_ss, freqresp, is_stable, minimal_balanced
from design.analysis.margins import Margins, loop_margins
from design.control.discretize import discretize_controller, zoh
from design.control.reduction import (
    IsolatedController,
    Reduction,
    isolate_integrator,
    reduce_balanced,
    split_stable,
)
from design.control.siso_model import SisoModel
from design.control.synthesis import Synthesis, four_block_plant, synthesize
from design.control.weights import FeedbackWeights, JointDesignConfig, feedback_weights

SCALING_FREQUENCY_HZ = 25.0
"""Frequency at which the input scaling sigma normalizes |sigma G~_0i| to 1 (near crossover)."""


@dataclass(frozen=True)
class FeedbackDesign:
    """One joint's feedback design.

    Attributes
    ----------
    full : control.StateSpace
        Continuous H_fb from the synthesis, before isolation and reduction (used by the
        feedforward design, Fig. 6).
    isolated : IsolatedController
        Full-order H_fb with the exact integrator.
    reduction : Reduction
        Reduction of ``isolated.rest`` (order ``feedback_order - 1``) with its bound.
    continuous : control.StateSpace
        Reduced continuous H_fb (integrator state first).
    discrete : control.StateSpace
        Tustin H_fb, dt = Ts, pole at exactly z = 1 (state 0).
    synthesis : Synthesis
        gamma, gamma_verified, closed loop of the (scaled) generalized plant.
    gamma_discrete : float
        Peak over [0, pi/Ts] of the four-block matrix (21) on the discrete loop (ZOH G~_0i,
        discrete H_fb, continuous weights at the same frequency).
    margins : Margins
        Table I on the discrete nominal loop.
    weights : FeedbackWeights
    input_scale : float
        sigma of step 1.
    """

    full: control.StateSpace
    isolated: IsolatedController
    reduction: Reduction
    continuous: control.StateSpace
    discrete: control.StateSpace
    synthesis: Synthesis
    gamma_discrete: float
    margins: Margins
    weights: FeedbackWeights
    input_scale: float


def design_feedback(
    model: SisoModel, w_delta, resonance_hz, cfg: JointDesignConfig, ts: float
) -> FeedbackDesign:
    """H_fb for one joint (see the module docstring).

    Parameters
    ----------
    model : SisoModel
        G~_0i.
    w_delta : control.LTI
        W_Delta,ii(s).
    resonance_hz : (float, float)
        Resonance range covered by W_notch, Hz.
    cfg : JointDesignConfig
        Its W_I pole lies below the integrator shift (checked when it is built).
    ts : float
        Sample time, s.
    """
    G = model.system(cfg.integrator_shift)
    sigma = 1.0 / abs(freqresp(G, [2 * np.pi * SCALING_FREQUENCY_HZ])[0, 0, 0])
    W = feedback_weights(cfg, w_delta, resonance_hz)
    P = four_block_plant(G * sigma, W.w1, W.w2 * sigma, W.w3 * (1.0 / sigma))
    try:
        syn = synthesize(P, 1, 1, tolerance=cfg.gamma_tolerance, names=("W2_fb = k2 W_Delta", "theta_ref"))
    except ValueError as err:
        raise ValueError(
            f"joint {model.joint + 1} feedback design: {err} (k1={cfg.k1}, k2={cfg.k2}, k13={cfg.k13})"
        ) from err
    H = control.ss(syn.controller.A, syn.controller.B, syn.controller.C * sigma, syn.controller.D * sigma)
    if is_stable(H):
        H = minimal_balanced(H)  # drops numerically non-minimal states (HSV < 1e-12 of the largest)
    iso = isolate_integrator(H, target=-cfg.w_i_pole)
    # an H-infinity controller may be unstable: reduce its stable part, keep the rest whole
    stable, unstable = split_stable(iso.rest)
    keep = cfg.feedback_order - 1 - unstable.nstates
    if keep < 0:
        raise ValueError(
            f"joint {model.joint + 1}: H_fb has {unstable.nstates} unstable poles, more than "
            f"feedback_order - 1 = {cfg.feedback_order - 1}; raise feedback_order or relax the weights "
            f"(k1={cfg.k1}, k2={cfg.k2})"
        )
    red = reduce_balanced(stable, keep)
    if unstable.nstates:
        red = Reduction(balanced_ss(red.system + unstable), red.bound, red.error, red.hankel_singular_values)
    Hc = IsolatedController(iso.integral_gain, 0.0, red.system).system()
    Hd = discretize_controller(Hc, ts)
    Gd = zoh(model.system(0.0), ts)
    L = Gd * Hd
    margins = loop_margins(L)
    gd = discrete_gamma(Gd, Hd, W)
    return FeedbackDesign(
        full=H,
        isolated=iso,
        reduction=red,
        continuous=Hc,
        discrete=Hd,
        synthesis=syn,
        gamma_discrete=gd,
        margins=margins,
        weights=W,
        input_scale=float(sigma),
    )


def discrete_gamma(Gd, Hd, W: FeedbackWeights, n_grid: int = 4000) -> float:
    """sup_w sigma_max of eq (21)'s matrix with S_y, T_u of the discrete loop, weights at j w."""
    ts = float(Gd.dt)
    w = np.logspace(-4, np.log10(np.pi / ts * 0.9999), n_grid)
    g = FrequencyEvaluator(Gd)(w)[0, 0]
    h = FrequencyEvaluator(Hd)(w)[0, 0]
    w1, w2, w3 = (FrequencyEvaluator(x)(w)[0, 0] for x in (W.w1, W.w2, W.w3))
    s = 1 / (1 + g * h)
    m = np.empty((w.size, 2, 2), dtype=complex)
    m[:, 0, 0] = w1 * s
    m[:, 0, 1] = -w1 * s * g * w3
    m[:, 1, 0] = w2 * h * s
    m[:, 1, 1] = -w2 * (g * h * s) * w3
    return float(np.linalg.svd(m, compute_uv=False)[:, 0].max())
