"""Experiments 1 and 2 (Section IV-B2, Figs 7-9) and the Section V-C disturbance, on the nonlinear arm.

Each experiment is a pair: ``build_*_loop(controller, ...)`` builds its closed loop once (either
controller: a preview design with ``joints`` (Fig. 4) or a :class:`~diagrams.pid_tuning.PidDesign`
(Fig. 10)), and ``run_*(loop, plant_params=...)`` simulates it for one true arm and returns a
result dataclass (logs + metrics). A Monte Carlo study builds once and runs per parameter set.
``*_experiment(...)`` does both for a single run. Plotting is in :mod:`diagrams.experiment_plots`.

Signals (all from rest, the controller holding the arm at theta_d(0), Ts = 4 ms); the numbers are
the defaults of :class:`diagrams.scenario.Experiments`, which every function here takes as
``experiments`` (default ``Experiments()``)
--------------------------------------------------------------------------------------------------
1. Tracking (Figs 7-8): q_d(t) = q_0 + windowed sinusoids, q_0 = (0, 0) rad, both joints at once:
   * low-frequency part, t in [1, 11] s: (1.0, 0.5) rad at 0.2 Hz (2 periods; 1 rad on j1 moves
     the tip 1.35 m vertically), smooth 1.5 s window edges;
   * high-frequency part, t in [11.5, 14.5] s: (0.05, 0.05) rad at 2 Hz, 0.5 s window edges.
   theta_d follows from eq (1) with the nominal arm; the paper plots these motor references.
   Metrics per joint and part: max |e|, RMS e (e = theta_ref - theta at the samples), max |tau|.
2. Load drop (Fig. 9): hold q_d = (0, 0) with a 1 kg load at the tip; the load is released at
   t = 1 s; the tip's vertical displacement y(t) - y(t_release), normalized by its final value
   (mean over the last 0.2 s of a 4 s record after the release), and its 5 % settling time.
   Cases: nominal arm, and arm with a 1 kg payload that stays on (unknown to the controllers).
3. Output step (Section V-C, Fig. 12): hold (0, 0); at t = 0.5 s a 0.1 rad step is added to the
   *measured* angle of motor 2 (see :mod:`systems.disturbances`). Reported: measured motor angles,
   5 % settling time of joint 2's measured angle back to its reference, overshoot (% of 0.1 rad
   beyond the reference on the other side), peak deviation of joint 1.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from diagrams.loops.closed_loop import ClosedLoop, IntegratorConfig, SimulationLog
from diagrams.loops.inversion import build_inversion_loop
from diagrams.loops.preview import build_preview_loop
from diagrams.scenario import Experiments
from systems.arm_parameters import ArmParameters, assist_arm
from systems.references import LinkMotion

CONTROLLER_LABELS = {
    "preview_hinf": "preview H-inf",
    "preview_decentralized": "preview H-inf, per-joint H_ff (paper)",
    "inversion_based": "inversion-based (PID)",
}
"""Names of the controllers in tables and figures (keys as in the results)."""



def _or_default(experiments: Experiments | None) -> Experiments:
    return Experiments() if experiments is None else experiments


def controller_kind(controller) -> str:
    """``"inversion_based"`` for a :class:`~diagrams.pid_tuning.PidDesign`, ``"preview_hinf"`` for
    a preview design, a controller file or a :class:`~design.control.law.PreviewLaw`."""
    from design.control.controller_file import ControllerFile
    from design.control.law import PreviewLaw
    from design.control.pipeline import ControllerDesign
    from diagrams.pid_tuning import PidDesign

    if isinstance(controller, PidDesign):
        return "inversion_based"
    if isinstance(controller, ControllerDesign | ControllerFile | PreviewLaw):
        return "preview_hinf"
    raise TypeError(
        "controller must be a preview design (ControllerDesign, ControllerFile or PreviewLaw) or a "
        f"PidDesign, got {type(controller).__name__}"
    )


def build_loop(controller, motion: LinkMotion, plant_params=None, estimate=None, *, tip_load=False,
               output_step=False, arms: int = 1):
    """Fig. 4 or Fig. 10 for ``controller`` (see :func:`controller_kind`), for ``arms`` arms."""
    plant_params = assist_arm() if plant_params is None else plant_params
    builder = build_preview_loop if controller_kind(controller) == "preview_hinf" else build_inversion_loop
    return builder(controller, motion, plant_params, estimate, tip_load=tip_load, output_step=output_step,
                   arms=arms)


@dataclass(frozen=True)
class JointMetrics:
    """max |e| (rad), RMS e (rad), max |tau| (N m) of one joint over a time window."""

    max_abs_error: float
    rms_error: float
    max_abs_torque: float


def joint_metrics(log: SimulationLog, window: tuple[float, float]) -> list[JointMetrics]:
    """Per-joint metrics of ``log`` over ``window`` (s)."""
    sel = (log.times >= window[0]) & (log.times <= window[1])
    if not np.any(sel):
        raise ValueError(f"window {window} s holds no samples of the log (0 to {log.times[-1]} s)")
    e = log.motor_error()[sel]
    tau = log["torque"][sel]
    return [
        JointMetrics(float(np.max(np.abs(e[:, i]))), float(np.sqrt(np.mean(e[:, i] ** 2))),
                     float(np.max(np.abs(tau[:, i]))))
        for i in range(e.shape[1])
    ]


@dataclass(frozen=True)
class TrackingResult:
    """Experiment 1: the logs and metrics per part (``"low"``, ``"high"``, ``"all"``) and joint."""

    controller: str
    payload: float
    log: SimulationLog
    metrics: dict


def build_tracking_loop(controller, plant_params=None, estimate=None, arms: int = 1, *,
                        experiments: Experiments | None = None) -> ClosedLoop:
    motion = _or_default(experiments).tracking_motion()
    return build_loop(controller, motion, plant_params, estimate, arms=arms)


def run_tracking(loop: ClosedLoop, plant_params: ArmParameters | None = None, *,
                 integrator: IntegratorConfig | None = None,
                 experiments: Experiments | None = None) -> TrackingResult:
    """Experiment 1 on ``loop`` (from :func:`build_tracking_loop`) with the true arm ``plant_params``."""
    ex = _or_default(experiments)
    log = loop.run(ex.tracking.duration, plant_params, integrator=integrator)
    return tracking_result(loop.kind, log, experiments=ex)


def tracking_result(kind: str, log: SimulationLog, *,
                    experiments: Experiments | None = None) -> TrackingResult:
    """The experiment-1 metrics of a simulated log (of :meth:`ClosedLoop.run` or one arm of
    :meth:`ClosedLoop.run_batch`)."""
    windows = _or_default(experiments).tracking.windows
    metrics = {name: joint_metrics(log, w) for name, w in windows.items()}
    return TrackingResult(kind, log.plant_params.payload, log, metrics)


def tracking_experiment(controller, payload: float = 0.0, plant_params=None, estimate=None, *,
                        experiments: Experiments | None = None, **kw) -> TrackingResult:
    """Experiment 1 with ``payload`` (kg) added at the tip of ``plant_params`` (to the payload it
    already carries) and unknown to the controllers (the estimate does not have it)."""
    plant_params = assist_arm() if plant_params is None else plant_params
    estimate = plant_params if estimate is None else estimate
    loop = build_tracking_loop(controller, plant_params, estimate, experiments=experiments)
    plant = plant_params.with_payload(plant_params.payload + payload)
    return run_tracking(loop, plant, experiments=experiments, **kw)


def settling_time(times, signal, final: float, band: float, start: float) -> float:
    """Time after ``start`` from which |signal - final| <= band for good, s (inf if never)."""
    sel = times >= start
    t, y = times[sel], signal[sel]
    outside = np.nonzero(np.abs(y - final) > band)[0]
    if outside.size == 0:
        return 0.0
    if outside[-1] == t.size - 1:
        return math.inf
    return float(t[outside[-1] + 1] - start)


@dataclass(frozen=True)
class LoadDropResult:
    """Experiment 2: normalized tip vertical displacement after the release and its 5 % settling."""

    controller: str
    payload: float
    log: SimulationLog
    times: np.ndarray
    normalized_displacement: np.ndarray
    final_displacement: float
    settling_time: float


def build_load_drop_loop(controller, plant_params=None, estimate=None, *,
                         experiments: Experiments | None = None) -> ClosedLoop:
    motion = _or_default(experiments).hold_motion()
    return build_loop(controller, motion, plant_params, estimate, tip_load=True)


def run_load_drop(loop: ClosedLoop, plant_params: ArmParameters | None = None, *,
                  integrator: IntegratorConfig | None = None,
                  experiments: Experiments | None = None) -> LoadDropResult:
    """Experiment 2 on ``loop`` (from :func:`build_load_drop_loop`)."""
    ex = _or_default(experiments)
    drop = ex.load_drop
    log = loop.run(drop.duration, plant_params, tip_load=(drop.mass, drop.release_time),
                   integrator=integrator)
    t = log.times
    y = log["tip_position"][:, 1]
    k0 = int(np.searchsorted(t, drop.release_time))
    dy = y - y[k0]
    final = float(np.mean(dy[t >= t[-1] - drop.final_window]))
    if abs(final) < 1e-9:
        raise ValueError(f"the load drop moved the tip by only {final} m: no displacement to normalize")
    norm = dy / final
    ts = settling_time(t, norm, 1.0, ex.settling_band, drop.release_time)
    sel = t >= drop.release_time
    return LoadDropResult(loop.kind, log.plant_params.payload, log, t[sel] - drop.release_time,
                          norm[sel], final, ts)


def load_drop_experiment(controller, payload: float = 0.0, plant_params=None, estimate=None, *,
                         experiments: Experiments | None = None, **kw) -> LoadDropResult:
    """Experiment 2; ``payload`` (kg), added to the payload ``plant_params`` already carries, stays
    on the arm and is unknown to the controllers."""
    plant_params = assist_arm() if plant_params is None else plant_params
    estimate = plant_params if estimate is None else estimate
    loop = build_load_drop_loop(controller, plant_params, estimate, experiments=experiments)
    plant = plant_params.with_payload(plant_params.payload + payload)
    return run_load_drop(loop, plant, experiments=experiments, **kw)


@dataclass(frozen=True)
class OutputStepResult:
    """Section V-C: response of the measured motor angles to a 0.1 rad output step on joint 2."""

    controller: str
    log: SimulationLog
    times: np.ndarray
    deviation: np.ndarray
    settling_time: float
    overshoot_percent: float
    peak_other_joint: float


def build_output_step_loop(controller, plant_params=None, estimate=None, arms: int = 1, *,
                           experiments: Experiments | None = None) -> ClosedLoop:
    return build_loop(controller, _or_default(experiments).hold_motion(), plant_params, estimate,
                      output_step=True, arms=arms)


def run_output_step(loop: ClosedLoop, plant_params: ArmParameters | None = None, *,
                    integrator: IntegratorConfig | None = None,
                    experiments: Experiments | None = None) -> OutputStepResult:
    """Section V-C disturbance on ``loop`` (from :func:`build_output_step_loop`)."""
    ex = _or_default(experiments)
    log = loop.run(ex.output_step.duration, plant_params, output_step=ex.output_step.step(loop.n),
                   integrator=integrator)
    return output_step_result(loop.kind, log, experiments=ex)


def output_step_result(kind: str, log: SimulationLog, *,
                       experiments: Experiments | None = None) -> OutputStepResult:
    """The Section V-C metrics of a simulated log (one arm of a batch or a single run)."""
    ex = _or_default(experiments)
    step, j = ex.output_step, ex.output_step.joint
    n = log.signals["motor_angle"].shape[1]
    t = log.times
    dev = -log.motor_error()  # measured angle minus reference
    sel = t >= step.time
    y = dev[sel, j] / step.amplitude
    ts = settling_time(t, dev[:, j], 0.0, ex.settling_band * step.amplitude, step.time)
    overshoot = float(max(0.0, -np.min(y)) * 100.0)
    others = [i for i in range(n) if i != j]
    peak = float(np.max(np.abs(dev[sel][:, others]))) if others else 0.0
    return OutputStepResult(kind, log, t[sel] - step.time, dev[sel], ts, overshoot, peak)


def output_step_experiment(controller, plant_params=None, estimate=None, *,
                           experiments: Experiments | None = None, **kw) -> OutputStepResult:
    """Section V-C disturbance for one arm."""
    plant_params = assist_arm() if plant_params is None else plant_params
    loop = build_output_step_loop(controller, plant_params, estimate, experiments=experiments)
    return run_output_step(loop, plant_params, experiments=experiments, **kw)


@dataclass(frozen=True)
class PayloadTargets:
    """Experiment-1 targets with a 1 kg payload, per joint.

    ``payload_ratio[i]`` = preview max|e| (1 kg) / preview max|e| (0 kg) over the whole motion
    (target <= 1.3, the paper's Fig. 8 robustness); ``versus_inversion[i]`` = preview max|e| /
    inversion-based max|e|, both with 1 kg, on the high-frequency part (target <= 0.5).
    """

    payload_ratio: tuple[float, ...]
    versus_inversion: tuple[float, ...]

    @property
    def met(self) -> bool:
        return all(r <= 1.3 for r in self.payload_ratio) and all(r <= 0.5 for r in self.versus_inversion)

    def summary(self) -> str:
        pr = ", ".join(f"{r:.2f}" for r in self.payload_ratio)
        vi = ", ".join(f"{r:.2f}" for r in self.versus_inversion)
        return (f"preview max|e| 1 kg / 0 kg per joint: {pr} (target <= 1.3); preview / inversion-based "
                f"max|e| with 1 kg, high-frequency part: {vi} (target <= 0.5); met: {self.met}")


def payload_targets(preview_nominal: TrackingResult, preview_payload: TrackingResult,
                    inversion_payload: TrackingResult) -> PayloadTargets:
    """Compute :class:`PayloadTargets` from three experiment-1 results."""
    for name, r, kind in (("preview_nominal", preview_nominal, "preview_hinf"),
                          ("preview_payload", preview_payload, "preview_hinf"),
                          ("inversion_payload", inversion_payload, "inversion_based")):
        if r.controller != kind:
            raise ValueError(f"{name} must be a {kind} result, got {r.controller}")
    pairs = zip(preview_payload.metrics["all"], preview_nominal.metrics["all"], strict=True)
    ratio = tuple(p.max_abs_error / q.max_abs_error for p, q in pairs)
    versus = tuple(p.max_abs_error / q.max_abs_error
                   for p, q in zip(preview_payload.metrics["high"], inversion_payload.metrics["high"],
                                   strict=True))
    return PayloadTargets(ratio, versus)


COUPLING_TARGETS = ((False, "low", 2.0), (False, "high", 2.0), (True, "low", 1.0), (True, "high", 0.7))
"""(with the payload, part, bound) of preview max|e| / inversion-based max|e| per joint with the
same payload: the coupling-aware design's targets on experiment 1 (nominal arm and the
experiments' payload, :attr:`diagrams.scenario.Experiments.payload`)."""


def versus_inversion(tracking: dict, controller: str = "preview_hinf", *,
                     experiments: Experiments | None = None) -> list[tuple]:
    """Rows (case, payload, part, joint, ratio, bound, met) of :data:`COUPLING_TARGETS` from
    experiment-1 results keyed ``(controller, payload)`` (``tracking[("inversion_based", p)]``
    the baseline)."""
    payload = _or_default(experiments).payload
    rows = []
    for with_payload, part, bound in COUPLING_TARGETS:
        case, p = (f"{payload:g} kg payload", payload) if with_payload else ("nominal", 0.0)
        ours, base = tracking[(controller, p)].metrics[part], tracking[("inversion_based", p)].metrics[part]
        for i, (a, b) in enumerate(zip(ours, base, strict=True)):
            r = a.max_abs_error / b.max_abs_error
            rows.append((case, p, part, i + 1, r, bound, r <= bound))
    return rows
