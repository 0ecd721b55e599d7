"""Preview feedforward H_ff of one joint: the model-matching problem of Fig. 6, eqs (26)-(29).

The generalized plant is the closed loop of G~_0i (integrator shifted, as in the feedback
synthesis) with the *full-order, non-isolated* H_fb (with an exact integrator P12 would have an
invariant zero at s = 0), the delay D(s) = ((1 - s Ts/2)/(1 + s Ts/2))^Na, and the weights W1_ff
on the tracking error e = S_y (D - G H_ff) theta_ahead and W2_ff on the control effort u. The
measurement is theta_ahead itself (D21 = 1), so the synthesis is a pure model-matching problem.
H_ff is then reduced (balanced, DC matching) and discretized by Tustin; Tustin(D) = z^-Na exactly,
so the discrete law is u = H_fb,d (z^-Na theta_ahead - theta) + H_ff,d theta_ahead.
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np

from design.control.discretize import delay_allpass, discretize_controller
from design.control.reduction import Reduction, reduce_balanced
from design.control.siso_model import SisoModel
from design.control.synthesis import Synthesis, preview_plant, synthesize
from design.control.weights import FeedforwardWeights, JointDesignConfig, feedforward_weights


def hold_delay(tau: float) -> control.StateSpace:
    """First-order Pade (1 - s tau/2)/(1 + s tau/2) of the delay e^{-s tau}; tau = 0 gives 1.

    The zero-order hold of the sampled loop delays the plant input by Ts/2 on average; with
    tau = Ts/2 in the feedforward plant, H_ff uses its preview to compensate it (without it the
    continuous model-matching leaves a mismatch ~ w Ts/2, 2.5 % at 2 Hz).
    """
    if tau < 0:
        raise ValueError(f"feedforward delay must be >= 0 s, got {tau}")
    if tau == 0:
        return control.ss([], [], [], [[1.0]])
    a = 2.0 / tau
    return control.ss([[-a]], [[np.sqrt(2 * a)]], [[np.sqrt(2 * a)]], [[-1.0]])


@dataclass(frozen=True)
class FeedforwardDesign:
    """One joint's preview feedforward: full continuous H_ff, its reduction, the discrete H_ff."""

    full: control.StateSpace
    reduction: Reduction
    discrete: control.StateSpace
    synthesis: Synthesis
    weights: FeedforwardWeights
    anticipation_samples: int


def design_feedforward(
    model: SisoModel,
    h_fb_full: control.StateSpace,
    w_delta,
    notch: control.StateSpace,
    cfg: JointDesignConfig,
    ts: float,
    anticipation: int,
    order: int | None = None,
) -> FeedforwardDesign:
    """H_ff for one joint (module docstring).

    Parameters
    ----------
    model : SisoModel
    h_fb_full : control.StateSpace
        Continuous H_fb before isolation and reduction.
    w_delta : control.LTI
        W_Delta,ii.
    notch : control.StateSpace
        W_notch of the joint (shared with the feedback weights).
    cfg : JointDesignConfig
    ts : float
        Sample time, s.
    anticipation : int
        Na >= 0, samples.
    order : int, optional
        Reduced order of H_ff (default ``cfg.feedforward_order``).
    """
    order = cfg.feedforward_order if order is None else int(order)
    G = model.system(cfg.feedforward_shift) * hold_delay(cfg.feedforward_delay_samples * ts)
    Dly = delay_allpass(anticipation, ts)
    W = feedforward_weights(cfg, w_delta, notch)
    P = preview_plant(G, h_fb_full, Dly, W.w1, W.w2)
    # scale u_ff like the feedback input: |G| ~ 1e-4 near crossover
    sigma = 1.0 / abs(complex(control.evalfr(G, 2j * np.pi * 25.0)))
    P = control.ss(
        P.A, np.hstack([P.B[:, :1], P.B[:, 1:] * sigma]), P.C, np.hstack([P.D[:, :1], P.D[:, 1:] * sigma])
    )
    try:
        syn = synthesize(
            P, 1, 1, tolerance=cfg.gamma_tolerance, names=("W2_ff = k2_ff W_Delta", "theta_ahead")
        )
    except ValueError as err:
        raise ValueError(
            f"joint {model.joint + 1} feedforward design (Na={anticipation}): {err} "
            f"(k1_ff={cfg.k1_ff}, k2_ff={cfg.k2_ff})"
        ) from err
    K = syn.controller
    H = control.ss(K.A, K.B, K.C * sigma, K.D * sigma)
    ev = np.linalg.eigvals(H.A) if H.nstates else np.array([])
    if ev.size and ev.real.max() >= 0:
        raise ValueError(f"joint {model.joint + 1}: H_ff is unstable (pole {ev[ev.real.argmax()]:.4g})")
    red = reduce_balanced(H, order)
    Hd = discretize_controller(red.system, ts)
    return FeedforwardDesign(
        full=H, reduction=red, discrete=Hd, synthesis=syn, weights=W, anticipation_samples=int(anticipation)
    )
