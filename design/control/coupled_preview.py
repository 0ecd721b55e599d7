"""Coupling-aware preview feedforward: Fig. 6's model-matching problem on the full n x n G_0.

The paper designs H_ff per joint on G~_0i and so ignores the off-diagonal terms of G. Below ~2 Hz
they come from the viscous friction that eq (4) does not compensate, seen through M^-1; joint 1's
motion then drives joint 2 (docs/closed_loops.md). Here the generalized plant of Fig. 6 is built
on the whole G_0 (every block of :func:`design.control.synthesis.preview_plant` n x n):

- G = G_0(s) Pade_{Ts/2}(s) I (the hold's half-sample lag, as in the per-joint design),
- H = diag(H_fb,i) (the continuous H_fb of each joint with its integrator at -w_I/100),
- D = D(s) I with D(s) = ((1 - s Ts/2)/(1 + s Ts/2))^Na,
- W1 = diag(W1_ff,i / gamma_i), W2 = diag(W2_ff,i / gamma_i): the per-joint weights of eqs
  (26)-(27), each joint's divided by the level gamma_i its own per-joint problem reaches
  (``normalize_joints``; below).

Joint j's rows of W1 and W2 are divided by gamma_j so that the n x n problem measures every
joint in units of what that joint alone can reach. The weights come from the identified
W_Delta, whose size differs between joints and arms: on sampled arm 2016/0 (0.91 kg mounted)
joint 2's W_Delta is 33x the built-in arm's at 0.2 Hz, its per-joint gamma 31 against joint 1's
1.23. Undivided, the coupled gamma (33) is set by joint 2's effort near the link mode, and the
central controller leaves joint 1's weighted error far below that level but far above its own
reach: joint 1's experiment-1 error (linear, low part) was 1.13e-4 rad, 3.5e-6 with the division
(docs/design.md, "Coupled preview H_ff").

One n x n H_ff, theta_ahead of every joint -> u of every joint, is synthesized by the same
gamma bisection (the off-diagonal terms of H_ff are what cancels the coupling). It is reduced
(balanced, DC matching) to the smallest adequate order from the sum of the per-joint H_ff
orders up (:func:`choose_order`; the sum, the decentralized design's real-time cost, where it
suffices), and discretized by Tustin (Tustin(D) = z^-Na exactly). The feedback
stays the decentralized H_fb of Section IV-A.
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np

from design.analysis.tracking import coupled_errors
from design.control.discretize import delay_allpass, discretize_controller, zoh
from design.control.law import PreviewLaw
from design.control.preview import hold_delay
from design.control.reduction import Reduction, reduce_balanced
from design.control.synthesis import Synthesis, preview_plant, synthesize
from design.mapping import mapper

SCALING_FREQUENCY_HZ = 25.0
"""Each u_ff,i is scaled by 1 / |G_ii(j 2 pi f)| at this frequency (near crossover, |G| ~ 1e-4)
before the synthesis, as in the per-joint design."""


START_FRACTION, GAMMA_GROWTH, GAMMA_TOLERANCE = 0.9, 1.25, 0.05
"""The gamma bisection of the n x n problem: first level START_FRACTION x the largest normalized
per-joint level (1), steps of GAMMA_GROWTH until feasible, then bisection to GAMMA_TOLERANCE
(relative)."""



ORDER_STEP, ORDER_HEADROOM, ORDER_TOLERANCE = 5, 20, 1.5
"""Automatic reduced order of the n x n H_ff (:func:`choose_order`): candidates from the sum of
the per-joint orders in steps of ORDER_STEP; the reference is that sum + ORDER_HEADROOM (the
errors stop changing well before: on the built-in arm they agree to 1e-8 rad from 45 to 55); a
candidate is kept when every experiment-1 error component is at most ORDER_TOLERANCE times the
reference's. The full-order H_ff is not a usable reference: discretized by Tustin without
reduction its fast poles ruin the sampled response (errors of 1e4 rad measured on a sampled arm).
On the built-in arm this keeps 40 (the errors at 40 are within 1.16x of the reference); on sampled
arm 2016/0 order 40 left joint 2 at 6.0e-5 rad (0.2 Hz) against 3.9e-6 from order 50."""


@dataclass(frozen=True)
class CoupledFeedforwardDesign:
    """The n x n preview H_ff: full continuous, its reduction, the discrete one (dt = Ts)."""

    full: control.StateSpace
    reduction: Reduction
    discrete: control.StateSpace
    synthesis: Synthesis
    anticipation_samples: int
    joint_levels: tuple
    """gamma_j of each joint's per-joint H_ff: joint j's W1 and W2 rows were divided by it
    (all 1 with ``normalize_joints=False``)."""


def _append(systems) -> control.StateSpace:
    systems = [control.ss(s) for s in systems]
    return control.append(*systems) if len(systems) > 1 else systems[0]


def design_coupled_feedforward(G0, joints, ts: float, anticipation: int, order: int | None = None,
                               normalize_joints: bool = True, cross=None,
                               parallel_map=None) -> CoupledFeedforwardDesign:
    """The n x n H_ff of the module docstring.

    Parameters
    ----------
    G0 : control.StateSpace
        Nominal continuous n x n G_0(s), u (rad/s^2) to theta (rad), strictly proper.
    joints : sequence of design.control.pipeline.JointDesign
        The per-joint designs: their continuous H_fb (``feedback_design.full``), feedforward
        weights and hold delay are reused.
    ts : float
        Sample time, s.
    anticipation : int
        Na, samples.
    order : int, optional
        Reduced order. Default: :func:`choose_order`, the smallest of the per-joint orders' sum,
        +5, +10, ... whose experiment-1 errors on the sampled G_0 are all within ORDER_TOLERANCE
        of those of the reference order (sum + ORDER_HEADROOM).
    normalize_joints : bool
        Divide joint j's W1 and W2 by its per-joint gamma_j (module docstring); False keeps the
        per-joint weights as they are.
    cross : design.control.cross_feedback.CrossFeedback, optional
        A cross feedback in parallel with the per-joint H_fb: Fig. 6's H_fb is then the whole
        coupled feedback (its continuous form), and the order choice runs its discrete form.
    parallel_map : callable, optional
        Runs the order candidates of :func:`choose_order` (:mod:`design.mapping`; default: here).
    """
    G0 = control.ss(G0)
    n = G0.ninputs
    if G0.noutputs != n or len(joints) != n:
        raise ValueError(f"design_coupled_feedforward: G0 is {G0.noutputs}x{n}, {len(joints)} joint designs")
    base = sum(j.feedforward.nstates for j in joints)
    if order is not None and int(order) < 1:
        raise ValueError(f"coupled feedforward order must be >= 1, got {order}")
    hold = _append([hold_delay(j.config.feedforward_delay_samples * ts) for j in joints])
    G = G0 * hold
    H = _append([j.feedback_design.full for j in joints])
    if cross is not None:
        H = control.parallel(H, cross.system())
    Dly = _append([delay_allpass(anticipation, ts)] * n)
    levels = tuple(float(j.feedforward_design.synthesis.gamma) if normalize_joints else 1.0
                   for j in joints)
    W1 = _append([j.feedforward_design.weights.w1 * (1.0 / g) for j, g in zip(joints, levels, strict=True)])
    W2 = _append([j.feedforward_design.weights.w2 * (1.0 / g) for j, g in zip(joints, levels, strict=True)])
    P = preview_plant(G, H, Dly, W1, W2)
    w = 2j * np.pi * SCALING_FREQUENCY_HZ
    sigma = np.array([1.0 / abs(complex(control.evalfr(G[i, i], w))) for i in range(n)])
    B, D = np.array(P.B), np.array(P.D)
    B[:, n:] *= sigma
    D[:, n:] *= sigma
    P = control.ss(P.A, B, P.C, D)
    # the coupled level is close to the worst normalized per-joint level (1.16 against 1 on the
    # built-in arm): start just below it with small steps; gamma is no target here, 5 % is enough
    start = START_FRACTION * max(j.feedforward_design.synthesis.gamma / g
                                 for j, g in zip(joints, levels, strict=True))
    syn = synthesize(P, n, n, gamma_start=start, tolerance=GAMMA_TOLERANCE, growth=GAMMA_GROWTH,
                     names=("W2_ff = k2_ff W_Delta", "theta_ahead"))
    K = syn.controller
    Hff = control.ss(K.A, K.B, np.diag(sigma) @ K.C, np.diag(sigma) @ K.D)
    ev = np.linalg.eigvals(Hff.A) if Hff.nstates else np.array([])
    if ev.size and ev.real.max() >= 0:
        raise ValueError(f"coupled H_ff is unstable (pole {ev[ev.real.argmax()]:.4g})")
    if order is None:
        red, Hd = choose_order(Hff, G0, joints, ts, anticipation, base,
                               None if cross is None else cross.discrete(ts), parallel_map)
    else:
        red = reduce_balanced(Hff, int(order))
        Hd = discretize_controller(red.system, ts)
    return CoupledFeedforwardDesign(full=Hff, reduction=red, discrete=Hd, synthesis=syn,
                                    anticipation_samples=int(anticipation), joint_levels=levels)


def _order_candidate(task) -> tuple:
    """(reduction, discrete H_ff, experiment-1 errors) of ``task`` = (Hff, order, sampled G0, the
    joints' discrete H_fb, Ts, Na, discrete cross feedback or None): :func:`choose_order`'s
    candidate (module-level, so that a parallel map can send it to a worker process)."""
    Hff, k, Gd, fb, ts, anticipation, cross_feedback = task
    red = reduce_balanced(Hff, k)
    Hd = discretize_controller(red.system, ts)
    errors = np.array(coupled_errors(Gd, PreviewLaw(ts, int(anticipation), fb, Hd,
                                                    cross_feedback=cross_feedback)))
    return red, Hd, errors


def choose_order(Hff: control.StateSpace, G0: control.StateSpace, joints, ts: float, anticipation: int,
                 base: int, cross_feedback=None, parallel_map=None):
    """(reduction, discrete H_ff) of the smallest adequate order (ORDER_STEP, ORDER_HEADROOM,
    ORDER_TOLERANCE): the errors are those of :func:`design.analysis.tracking.coupled_errors` on
    the ZOH-sampled ``G0`` with the joints' discrete H_fb (and the discrete ``cross_feedback``).

    The reference and the first candidate are computed together through ``parallel_map``
    (:mod:`design.mapping`), the further candidates one at a time, or two at a time with a
    ``parallel_map``: the choice is the same, the smallest adequate order."""
    Gd = zoh(G0, ts)
    fb = tuple(j.feedback for j in joints)
    run = mapper(parallel_map)

    def candidates(orders) -> list:
        return run(_order_candidate, [(Hff, k, Gd, fb, ts, anticipation, cross_feedback) for k in orders])

    asked = min(base + ORDER_HEADROOM, Hff.nstates - 1)
    first = [asked] + ([base] if base < asked else [])  # the reference and the first candidate
    tried = dict(zip(first, candidates(first), strict=True))
    top = tried[asked]
    orders = list(range(base, top[0].system.nstates, ORDER_STEP))
    width = 1 if parallel_map is None else 2
    for i, k in enumerate(orders):
        if k not in tried:
            tried |= dict(zip(orders[i:i + width], candidates(orders[i:i + width]), strict=True))
        red, Hd, errors = tried[k]
        if np.all(errors <= ORDER_TOLERANCE * top[2]):
            return red, Hd
    return top[:2]
