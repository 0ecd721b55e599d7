"""The structured H_fb tuned by minimizing its largest normalized goal over every model.

Two stages, each a run of :func:`~design.control.structured.optimize.minimize_max` on the pieces
of :mod:`design.control.structured.goals`:

1. per joint: the SISO goals of G_jj H_j at every configuration (disk margin) and at the nominal
   one (phase and delay margins, crossover, max|S|, max|T|), the poles and the step rejection of
   the nominal SISO loop, from the start of least largest goal among the 12 of
   :func:`start_vectors` around :func:`~design.control.structured_feedback.initial_shape`
   (with ``all_starts``, from each of them, the lowest end kept);
2. all joints together: every joint's SISO goals, the poles of the MIMO loop u = -diag(H_j) y at
   every configuration, and, with spread models, the MIMO loop's stability and sigma_max(S),
   sigma_max(T) on each (each joint then has one more biquad, starting neutral at
   :func:`~design.control.structured_feedback.spread_zero_hz`);
3. optionally, when stage 2 misses, stage 2 again with the link-mode cross terms' gains as further
   variables and the loop-at-a-time disk margins as further goals.

Both stages run to a stationary point of the largest goal (not to the first feasible point), so
the result is a property of the problem: the largest normalized goal is at most 1 when every goal
is met, and its distance below 1 is the margin the structure leaves. Both stages also hold the
step-rejection settling of the nominal loop (:func:`~design.control.structured.goals.step_pieces`).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import control
import numpy as np

from design.analysis.lti import freqresp
from design.analysis.spec import DesignSpec
from design.control.discretize import zoh
from design.control.structured import goals
from design.control.structured.loop import MimoFeedback
from design.control.structured.optimize import MinimaxResult, minimize_max
from design.control.structured.response import JointResponse, joint_response, realization
from design.control.structured_feedback import (
    NYQUIST_BAND,
    NYQUIST_POINTS,
    SPREAD_GRID_LOW_HZ,
    SPREAD_GRID_POINTS,
    START_CROSSOVER_FACTORS,
    START_LEAD_POLE_RATIOS,
    START_LEAD_ZERO_RATIOS,
    FeedbackShape,
    discrete_controller,
    initial_shape,
    spread_zero_hz,
)
from design.mapping import mapper

SEARCH_GRID_POINTS = 1000
"""Log-spaced points of the search grid before its refinement at lightly damped plant modes."""

ITERATIONS = {"joint": 150, "mimo": 150}
"""Budget of LP steps of each stage (each step is one evaluation of every piece)."""


class SearchProblem:
    """The continuous models sampled once at ``ts`` (ZOH) with their responses on the search
    grids: the identified configurations (nominal first) and the spread models."""

    def __init__(self, models, spec: DesignSpec, ts: float, spread=(), n_freq: int = SEARCH_GRID_POINTS):
        from design.analysis.verification import SETTLING_HORIZON_S, loop_grid

        self.spec, self.ts = spec, float(ts)
        self.models = [control.ss(g) for g in models]
        self.sampled = [zoh(control.ss(g), ts) for g in models]
        self.spread = [zoh(control.ss(g), ts) for g in spread]
        self.n = self.sampled[0].ninputs
        w_nyq = np.pi / ts
        near = np.linspace(NYQUIST_BAND * w_nyq, 0.9999 * w_nyq, NYQUIST_POINTS)
        self.w = np.unique(np.concatenate([loop_grid(self.sampled, ts, n_freq, f_min_hz=1e-4), near]))
        self.g = [np.moveaxis(freqresp(g, self.w), 2, 0) for g in self.sampled]
        f_lo, f_hi = np.log10(SPREAD_GRID_LOW_HZ), np.log10(0.4999 / ts)
        self.spread_w = 2 * np.pi * np.logspace(f_lo, f_hi, SPREAD_GRID_POINTS)
        self.spread_g = [np.moveaxis(freqresp(g, self.spread_w), 2, 0) for g in self.spread]
        self.loops = [[goals.SisoLoop(s, j, self.w, self.g[i][:, j, j]) for i, s in enumerate(self.sampled)]
                      for j in range(self.n)]
        self.settle_steps = int(round(max(SETTLING_HORIZON_S, 4 * spec.settling_time_s) / ts))
        g0 = self.sampled[0]
        self.joint_plants = [control.ss(g0.A, g0.B[:, [j]], g0.C[[j], :], g0.D[[j]][:, [j]], g0.dt)
                             for j in range(self.n)]

    def response(self, shape: FeedbackShape, joint: int) -> JointResponse:
        """Joint ``joint``'s :class:`JointResponse`, its gain set on the nominal sampled G_jj."""
        return joint_response(shape, self.sampled[0], joint, self.ts)

    def joint_pieces(self, joint: int, x) -> goals.Pieces:
        """Stage 1's pieces of joint ``joint`` at its shape vector ``x``."""
        shape = FeedbackShape.from_vector(x)
        h = self.response(shape, joint)
        fb = MimoFeedback([h], [realization(h)])
        plant, label = self.joint_plants[joint], f"joint {joint + 1} SISO loop"
        return goals.Pieces.join([
            goals.joint_pieces(self.loops[joint], h, self.spec),
            goals.pole_pieces(plant, fb, self.spec, label),
            goals.step_pieces(plant, fb, self.spec, self.settle_steps, label),
        ], h.size)

    def feedback(self, sizes, x, cross=None) -> tuple[list, MimoFeedback]:
        """The shapes and the :class:`MimoFeedback` of the variables ``x``: the joints' shape
        vectors (``sizes`` each), then, with ``cross`` (a CrossFeedback), its gains."""
        cuts = np.concatenate([[0], np.cumsum(sizes)]).astype(int)
        shapes = [FeedbackShape.from_vector(x[cuts[j]:cuts[j + 1]]) for j in range(len(sizes))]
        hs = [self.response(sh, j) for j, sh in enumerate(shapes)]
        real = [realization(h) for h in hs]
        cx = None if cross is None else cross.with_vector(x[cuts[-1]:])
        return shapes, MimoFeedback(hs, real, cx)

    def mimo_pieces(self, sizes, x, cross=None) -> goals.Pieces:
        """Stage 2's pieces at the variables ``x`` (:meth:`feedback`); with cross terms, the
        loop-at-a-time disk margins at every configuration too (the cross terms must not buy the
        MIMO goals with the loops' margins)."""
        _, fb = self.feedback(sizes, x, cross)
        total, spec = fb.size, self.spec
        parts = []
        for j, h in enumerate(fb.hs):
            p = goals.joint_pieces(self.loops[j], h, spec)
            grad = np.zeros((p.values.size, total))
            grad[:, fb.offsets[j]:fb.offsets[j + 1]] = p.gradients
            parts.append(goals.Pieces(p.values, grad, tuple(f"joint {j + 1} {n}" for n in p.names)))
        for i, g in enumerate(self.sampled):
            parts.append(goals.pole_pieces(g, fb, spec, f"MIMO loop, config {i}"))
            if cross is not None:
                parts.append(goals.loop_disk_pieces(self.g[i], self.w, fb, spec.disk_margin, f"config {i}"))
        parts.append(goals.step_pieces(self.sampled[0], fb, spec, self.settle_steps, "MIMO loop"))
        b_s = 10 ** (spec.max_sensitivity_spread_db / 20)
        b_t = 10 ** (spec.max_complementary_spread_db / 20)
        for k, (g, gr) in enumerate(zip(self.spread, self.spread_g, strict=True)):
            parts.append(goals.pole_pieces(g, fb, spec, f"spread model {k}", decay=False))
            parts.append(goals.sigma_pieces(gr, self.spread_w, fb, b_s, b_t, f"spread model {k}"))
        return goals.Pieces.join(parts, total)

    def cross_start(self, sizes, x):
        """The cross terms' start: every pair at zero gain, w_0 the nominal link-mode zero, g_i
        joint i's |H_i| there."""
        from design.control.cross_feedback import CrossFeedback, link_mode_frequency_hz

        f0 = link_mode_frequency_hz(self.models[0])
        _, fb = self.feedback(sizes, x)
        z0 = np.array([np.exp(1j * 2 * np.pi * f0 * self.ts)])
        return CrossFeedback.zero(self.n, f0, [abs(h.at(z0, False)[0][0]) for h in fb.hs])


@dataclass(frozen=True)
class EngineTuning:
    """Result of :func:`tune`: the shapes, the largest normalized goal at the end (met when <= 1),
    the names of the pieces within 1e-3 of it, each stage's :class:`MinimaxResult`, and the cross
    terms (a CrossFeedback, None for a diagonal H_fb)."""

    shapes: tuple
    worst: float
    active: tuple
    stages: tuple
    cross: object = None

    @property
    def evaluations(self) -> int:
        """Evaluations of the pieces over every stage."""
        return sum(r.evaluations for r in self.stages)


def tune(models, joint_models, resonance_ranges, spec: DesignSpec | None = None, ts: float = 0.004,
         spread=(), iterations=None, cross_feedback: bool = False, parallel_map=None,
         all_starts: bool = False) -> EngineTuning:
    """Tune every joint's :class:`FeedbackShape` (module docstring).

    Parameters
    ----------
    models : sequence of control.StateSpace
        Continuous n x n G_i(s) per configuration (u in rad/s^2 to theta in rad), the nominal first.
    joint_models : sequence of SisoModel
        G~_0j per joint (starting points).
    resonance_ranges : array_like, shape (modes, 2)
        Resonance ranges over the configurations, Hz.
    spec : DesignSpec, optional
    ts : float
        Sample time, s.
    spread : sequence of control.StateSpace
        Continuous n x n spread models (their MIMO goals join stage 2).
    iterations : dict, optional
        Budgets per stage (default :data:`ITERATIONS`).
    cross_feedback : bool
        When stage 2 ends with a goal missed, run it again with the link-mode cross terms of
        :mod:`design.control.cross_feedback` as further variables (from zero gains) and the
        loop-at-a-time disk margins as further goals, and keep it if its largest goal is smaller.
    parallel_map : callable, optional
        ``parallel_map(fn, items)`` (:mod:`design.mapping`) for the joint stage's runs, one per
        joint and start; the result does not depend on it.
    all_starts : bool
        Run the joint stage from each of :func:`start_vectors` and keep the lowest end, instead of
        from the one start of least largest goal among them (:func:`_least_start`). It meets the
        spec on more arms and costs 12 times the joint stage; its choice among ends within a few
        1e-4 of each other follows the last bits (docs/decisions/design-engine.md).
    """
    spec = DesignSpec() if spec is None else spec
    budget = {**ITERATIONS, **(iterations or {})}
    prob = SearchProblem(models, spec, ts, spread)
    tasks = []
    for j in range(prob.n):
        shape = initial_shape(joint_models[j], resonance_ranges, spec, spread_zero_hz(spread, j))
        if all_starts:
            tasks += [(prob, j, x, budget["joint"]) for x in start_vectors(shape)]
        else:
            tasks.append((prob, j, _least_start(lambda x, j=j: prob.joint_pieces(j, x).worst, shape),
                          budget["joint"]))
    runs = mapper(parallel_map)(_joint_run, tasks)
    stages, xs = [], []
    for j in range(prob.n):
        mine = [r for (_, jt, _, _), r in zip(tasks, runs, strict=True) if jt == j and r is not None]
        if not mine:
            raise ValueError(f"joint {j + 1}: no start of the structured H_fb can be evaluated")
        best = min(mine, key=lambda r: r.worst)  # the first of equals: the order of the starts
        stages.append(best)
        xs.append(best.x)
    sizes = [x.size for x in xs]
    r = minimize_max(lambda x: prob.mimo_pieces(sizes, x), np.concatenate(xs), iterations=budget["mimo"])
    stages.append(r)
    best, cross = r, None
    if cross_feedback and r.worst > 1.0:
        start = prob.cross_start(sizes, r.x)
        rc = minimize_max(lambda x: prob.mimo_pieces(sizes, x, start), np.concatenate([r.x, start.vector()]),
                          iterations=budget["mimo"])
        stages.append(rc)
        if rc.worst < r.worst:
            best, cross = rc, start
    final = prob.mimo_pieces(sizes, best.x, cross)
    shapes, fb = prob.feedback(sizes, best.x, cross)
    active = tuple(n for n, v in zip(final.names, final.values, strict=True) if v >= final.worst - 1e-3)
    return EngineTuning(tuple(shapes), final.worst, active, tuple(stages), fb.cross)


def start_vectors(shape: FeedbackShape) -> list:
    """The joint stage's 12 starts: ``shape`` with its crossover scaled by
    :data:`~design.control.structured_feedback.START_CROSSOVER_FACTORS` and its lead from
    ``START_LEAD_ZERO_RATIOS`` x ``START_LEAD_POLE_RATIOS`` (same module). The joint problem has
    several local minima (a lead zero far below the crossover is one basin, near it another): the
    stage runs from each start and keeps the lowest end."""
    return [replace(shape, crossover_hz=shape.crossover_hz * c, lead_zero_ratio=rz,
                    lead_pole_ratio=rp).vector()
            for c in START_CROSSOVER_FACTORS for rz in START_LEAD_ZERO_RATIOS
            for rp in START_LEAD_POLE_RATIOS]


def _least_start(worst, shape: FeedbackShape) -> np.ndarray:
    """The first of :func:`start_vectors` of least ``worst(x)`` (the largest goal); starts that
    cannot be evaluated are passed over, and ``shape`` itself is the start when none can be."""
    best = (np.inf, shape.vector())
    for x in start_vectors(shape):
        try:
            v = float(worst(x))
        except (ValueError, np.linalg.LinAlgError):
            continue
        if np.isfinite(v) and v < best[0]:
            best = (v, x)
    return best[1]


def _joint_run(task) -> MinimaxResult | None:
    """:func:`minimize_max` of joint ``j``'s pieces from ``x0``, ``task`` = (problem, j, x0,
    budget); None when the start cannot be evaluated (a loop whose gain cannot be set).
    Module-level, so that a parallel map can send it to a worker process."""
    prob, j, x0, budget = task
    try:
        return minimize_max(lambda x: prob.joint_pieces(j, x), x0, iterations=budget)
    except (ValueError, np.linalg.LinAlgError):
        return None


def stage_result(result: MinimaxResult) -> dict:
    """JSON-ready summary of one stage."""
    return {"worst": result.worst, "iterations": result.iterations, "evaluations": result.evaluations,
            "converged": result.converged}


def structured_tuning(G0, resonance_ranges, models, spec: DesignSpec | None = None, ts: float = 0.004,
                      spread=(), cross_feedback: bool = False, parallel_map=None):
    """:func:`tune` of the models' joints as the
    :class:`~design.control.structured_feedback.StructuredTuning` the design pipeline takes
    (:func:`~design.control.structured_feedback.design_structured_controllers`' ``tuning``), its
    score the largest normalized goal's excess over 1 (0 when every goal is met), tuned with the
    spec's hard decay bound; ``cross_feedback`` and ``parallel_map`` as :func:`tune`'s."""
    from design.control.siso_model import siso_approximation
    from design.control.structured_feedback import StructuredTuning

    spec = DesignSpec() if spec is None else spec
    G0 = control.ss(G0)
    joint_models = [siso_approximation(G0, j) for j in range(G0.ninputs)]
    r = tune(models, joint_models, resonance_ranges, spec, ts, spread=spread, cross_feedback=cross_feedback,
             parallel_map=parallel_map)
    nominal = zoh(control.ss(models[0]), ts)
    controllers = tuple(discrete_controller(s, nominal, j, ts) for j, s in enumerate(r.shapes))
    report = {"engine": "minimax", "worst_goal": r.worst, "active_goals": list(r.active),
              "stages": [stage_result(st) for st in r.stages]}
    return StructuredTuning(shapes=r.shapes, controllers=controllers, score=max(0.0, r.worst - 1.0),
                            evaluations=r.evaluations, report=report, cross=r.cross,
                            decay_bound=spec.min_decay_rate)
