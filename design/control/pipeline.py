"""The whole Section IV-A design for every joint: ``design_controllers`` -> ``ControllerDesign``.

This is the interface the closed-loop experiments consume (stable, documented):

- ``ControllerDesign.sample_time`` (s) and ``.anticipation_samples`` (Na);
- ``ControllerDesign.joints[i].feedback`` and ``.feedforward``: discrete SISO
  ``control.StateSpace`` with dt = Ts, u in rad/s^2 (the compensator's input);
- the law u_i = H_fb,i (theta_ref,i - theta_i) + H_ff,i theta_ahead,i with
  theta_ref = theta_ahead delayed by Na samples (sign convention e = theta_ref - theta, u = +H_fb e);
- ``.joints[i].margins`` (Table I row), ``.gamma`` (dict), ``.weights`` (dict of parameters),
  ``.tracking`` (nominal linear errors), plus the intermediate designs for analysis and plots.
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np

from design import paper
from design.analysis.margins import Margins
from design.analysis.tracking import TrackingErrors, tracking_errors
from design.blas import single_threaded_blas
from design.control.coupled_preview import CoupledFeedforwardDesign, design_coupled_feedforward
from design.control.cross_feedback import CrossFeedback
from design.control.discretize import zoh
from design.control.feedback import FeedbackDesign, design_feedback
from design.control.law import STRUCTURES, PreviewLaw, check_anticipation
from design.control.preview import FeedforwardDesign, design_feedforward
from design.control.siso_model import SisoModel, siso_approximation
from design.control.weights import DesignConfig, JointDesignConfig, default_config
from design.mapping import mapper


@dataclass(frozen=True)
class JointDesign:
    """Discrete controllers and figures of merit of one joint."""

    feedback: control.StateSpace
    feedforward: control.StateSpace
    margins: Margins
    gamma: dict
    weights: dict
    tracking: TrackingErrors
    model: SisoModel
    feedback_design: FeedbackDesign
    feedforward_design: FeedforwardDesign
    config: JointDesignConfig
    resonance_hz: tuple


@dataclass(frozen=True)
class ControllerDesign:
    """Per-joint preview H-infinity controllers, sample time Ts (s) and anticipation Na.

    ``coupled`` holds the n x n preview H_ff of :mod:`design.control.coupled_preview` when the design's
    structure is ``"coupled"``; it then replaces the per-joint H_ff in :attr:`law`. ``cross`` holds
    the link-mode cross feedback (:mod:`design.control.cross_feedback`) of a coupled H_fb, in
    parallel with the per-joint H_fb, or None.
    """

    sample_time: float
    anticipation_samples: int
    joints: tuple
    config: DesignConfig
    coupled: CoupledFeedforwardDesign | None = None
    cross: CrossFeedback | None = None

    @property
    def structure(self) -> str:
        """``"decentralized"`` (the paper's per-joint H_ff) or ``"coupled"``."""
        return "decentralized" if self.coupled is None else "coupled"

    @property
    def law(self) -> PreviewLaw:
        """The discrete Fig. 4 law the closed loops run."""
        coupled = None if self.coupled is None else self.coupled.discrete
        cross = None if self.cross is None else self.cross.discrete(self.sample_time)
        return PreviewLaw.from_parts(self.sample_time, self.anticipation_samples, self.joints, coupled,
                                     cross_feedback=cross)


def _resonance_for(resonance_ranges, cfg: JointDesignConfig, joint: int) -> tuple:
    rr = np.asarray(resonance_ranges, dtype=float)
    if rr.ndim != 2 or rr.shape[1] != 2:
        raise ValueError(f"resonance ranges must be (modes, 2) in Hz, got shape {rr.shape}")
    if not (0 <= cfg.notch_resonance < rr.shape[0]):
        raise ValueError(
            f"joint {joint}: notch_resonance={cfg.notch_resonance} but only {rr.shape[0]} ranges"
        )
    return (float(rr[cfg.notch_resonance, 0]), float(rr[cfg.notch_resonance, 1]))


def design_joint(
    G0, w_delta_ii, resonance_hz, cfg: JointDesignConfig, joint: int, ts: float,
    anticipation: int = paper.ANTICIPATION, feedback=None,
) -> JointDesign:
    """Feedback and feedforward design of one joint (see the module docstring); ``feedback`` (a
    callable ``(model, w_delta_ii, resonance_hz, cfg, ts) -> FeedbackDesign``) replaces the
    four-block synthesis of :func:`design.control.feedback.design_feedback`."""
    model = siso_approximation(G0, joint)
    fb = (design_feedback if feedback is None else feedback)(model, w_delta_ii, resonance_hz, cfg, ts)
    ff = design_feedforward(model, fb.full, w_delta_ii, fb.weights.notch, cfg, ts, anticipation)
    Gd = zoh(model.system(0.0), ts)
    tr = tracking_errors(Gd, fb.discrete, ff.discrete, anticipation, model.system(0.0))
    # a structured H_fb has no synthesis: its gamma is eq (21) on the sampled loop only
    synthesized = {} if fb.synthesis is None else {
        "feedback_continuous": fb.synthesis.gamma_verified, "feedback_level": fb.synthesis.gamma}
    gamma = {
        **synthesized,
        "feedback_discrete": fb.gamma_discrete,
        "feedforward_continuous": ff.synthesis.gamma_verified,
        "feedforward_level": ff.synthesis.gamma,
    }
    weights = {k: getattr(cfg, k) for k in cfg.__dataclass_fields__}
    weights["resonance_hz"] = list(resonance_hz)
    return JointDesign(
        feedback=fb.discrete,
        feedforward=ff.discrete,
        margins=fb.margins,
        gamma=gamma,
        weights=weights,
        tracking=tr,
        model=model,
        feedback_design=fb,
        feedforward_design=ff,
        config=cfg,
        resonance_hz=tuple(resonance_hz),
    )


def _design_joint_task(args) -> JointDesign:
    """:func:`design_joint` of the argument tuple ``args`` (module-level, so that a parallel map
    can send it to a worker process)."""
    return design_joint(*args)


def design_controllers(
    G0, w_delta, resonance_ranges, config: DesignConfig | None = None, anticipation: int = paper.ANTICIPATION,
    feedback=None, structure: str = "decentralized", cross: CrossFeedback | None = None, parallel_map=None,
) -> ControllerDesign:
    """Design H_fb and H_ff for every joint of the continuous n x n nominal model ``G0``.

    Parameters
    ----------
    G0 : control.StateSpace
        Nominal continuous G_0(s), u (rad/s^2) to theta (rad).
    w_delta : n x n nested list of control.LTI
        Uncertainty bounds W_Delta,ab(s); the diagonal is used.
    resonance_ranges : array_like, shape (modes, 2)
        (min, max) of each resonance over the configurations, Hz (``IdentifiedModel.resonance_range_hz``).
    config : DesignConfig, optional
        Weights per joint (default :func:`design.control.weights.default_config`).
    anticipation : int
        Preview horizon Na, samples.
    feedback : sequence of callables, optional
        Per joint, a replacement of the four-block feedback synthesis (see :func:`design_joint`),
        e.g. the structured design of :mod:`design.control.structured_feedback`.
    structure : {"decentralized", "coupled"}
        The paper's per-joint H_ff, or one n x n H_ff on the full ``G0``
        (:mod:`design.control.coupled_preview`), designed after the per-joint ones.
    cross : CrossFeedback, optional
        The link-mode cross feedback in parallel with the per-joint H_fb (only with the coupled
        structure: the n x n H_ff is designed on the loop it closes).
    parallel_map : callable, optional
        ``parallel_map(fn, items) -> [fn(item) for item in items]``, in item order, possibly in
        worker processes (``fn``, the items and ``feedback`` then pickle): the joints' designs are
        independent and go through it, and so do the coupled H_ff's order candidates
        (:func:`design.control.coupled_preview.choose_order`). Default: one after the other,
        here. The result is the same either way.
    """
    G0 = control.ss(G0)
    n = G0.ninputs
    if G0.noutputs != n:
        raise ValueError(f"G0 must be square, got {G0.noutputs}x{n}")
    config = default_config(n) if config is None else config
    if len(config.joints) != n:
        raise ValueError(f"config has {len(config.joints)} joints, G0 has {n}")
    if len(w_delta) != n or any(len(r) != n for r in w_delta):
        raise ValueError(f"w_delta must be an {n}x{n} nested list")
    check_anticipation(anticipation)
    if structure not in STRUCTURES:
        raise ValueError(f"structure must be one of {STRUCTURES}, got {structure!r}")
    if cross is not None and structure != "coupled":
        raise ValueError("a cross feedback needs structure 'coupled' (the per-joint H_ff cannot see it)")
    tasks = [(G0, w_delta[i][i], _resonance_for(resonance_ranges, config.joints[i], i), config.joints[i], i,
              config.sample_time, int(anticipation), None if feedback is None else feedback[i])
             for i in range(n)]
    with single_threaded_blas():
        joints = tuple(mapper(parallel_map)(_design_joint_task, tasks))
        coupled = None if structure == "decentralized" else design_coupled_feedforward(
            G0, joints, config.sample_time, int(anticipation), cross=cross, parallel_map=parallel_map)
    return ControllerDesign(
        sample_time=config.sample_time, anticipation_samples=int(anticipation), joints=joints, config=config,
        coupled=coupled, cross=cross,
    )


@dataclass(frozen=True)
class AnticipationPoint:
    """One Na of the sweep: error amplitudes (rad) of the reduced and full-order H_ff."""

    anticipation_samples: int
    feedforward_order: int
    full_order: int
    errors_reduced: tuple
    errors_full: tuple
    gamma: float


def anticipation_sweep(
    joint: JointDesign, ts: float, anticipations=range(16), order: int | None = None
) -> list:
    """The paper's Na trade-off: redesign H_ff of one joint for each Na (same H_fb and weights).

    Parameters
    ----------
    joint : JointDesign
        A designed joint (its feedback design and weights are reused).
    ts : float
        Sample time, s.
    anticipations : iterable of int
        Na values (default 0..15).
    order : int, optional
        Reduced H_ff order (default: the joint's ``feedforward_order``).

    Returns
    -------
    list of AnticipationPoint
        Nominal linear tracking errors of the experiment-1 components (design.analysis.tracking.EXPERIMENT_1).
    """
    from design.analysis.lti import minimal_balanced
    from design.control.discretize import discretize_controller

    model = joint.model
    fb = joint.feedback_design
    Gd = zoh(model.system(0.0), ts)
    out = []
    with single_threaded_blas():
        for na in anticipations:
            ff = design_feedforward(
                model, fb.full, fb.weights.w_delta, fb.weights.notch, joint.config, ts, int(na), order
            )
            full_d = discretize_controller(minimal_balanced(ff.full), ts)
            red = tracking_errors(Gd, fb.discrete, ff.discrete, int(na), model.system(0.0))
            full = tracking_errors(Gd, fb.discrete, full_d, int(na), model.system(0.0))
            out.append(
                AnticipationPoint(
                    int(na),
                    ff.discrete.nstates,
                    full_d.nstates,
                    red.preview,
                    full.preview,
                    ff.synthesis.gamma_verified,
                )
            )
    return out


def loop_shapes(joint: JointDesign, f_hz=None) -> dict:
    """Frequency-domain data for plots (weights against S_y, T_y, H S_y), continuous reduced loop.

    Returns a dict of arrays over ``f_hz`` (Hz, default 1e-2..125 Hz): ``S``, ``T``, ``KS`` (|H_fb S_y|)
    of the discrete nominal loop, and the design bounds ``gamma/|W1_fb|`` (for S_y) and
    ``gamma/|W2_fb|`` (for H S_y), plus ``G`` (|G~_0i|) and ``W_delta``.
    """
    from design.analysis.lti import freqresp

    f = np.logspace(-2, np.log10(0.499 / joint.feedback.dt), 600) if f_hz is None else np.asarray(f_hz)
    w = 2 * np.pi * f
    Gd = zoh(joint.model.system(0.0), joint.feedback.dt)
    g = freqresp(Gd, w)[0, 0]
    h = freqresp(joint.feedback, w)[0, 0]
    s = 1 / (1 + g * h)
    W = joint.feedback_design.weights
    gam = joint.gamma.get("feedback_continuous", joint.gamma["feedback_discrete"])
    return {
        "f_hz": f,
        "S": np.abs(s),
        "T": np.abs(g * h * s),
        "KS": np.abs(h * s),
        "S_bound": gam / np.abs(freqresp(W.w1, w)[0, 0]),
        "KS_bound": gam / np.abs(freqresp(W.w2, w)[0, 0]),
        "G": np.abs(freqresp(joint.model.system(0.0), w)[0, 0]),
        "W_delta": np.abs(freqresp(W.w_delta, w)[0, 0]),
    }
