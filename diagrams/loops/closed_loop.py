"""A built closed-loop diagram (Fig. 4 or Fig. 10) and how to simulate it for any parameter set.

:class:`ClosedLoop` holds the diagram and handles on its named subsystems; nothing mutable. Each
:meth:`ClosedLoop.run` creates a fresh Context, writes the true arm, the controllers' estimate and
the disturbances into it (numeric parameters), starts the arm at rest with the motors at
theta_d(0) and the controller in the steady state that holds it there (zero error, integrators
carrying the holding torque), simulates and returns a :class:`SimulationLog`. A Monte Carlo
campaign therefore builds a loop once and calls ``run`` once per parameter set.

Integration: Drake's RK3 with a fixed step of Ts (4 ms, aligned with the controllers' samples, so
the held torque is constant over every step). On experiment 1 it deviates from an error-controlled
reference run (accuracy 1e-9) by at most 1e-6 rad on the motor angles, 0.6 % of the smallest
tracking error of interest (the perfect-model inversion loop's 1.8e-4 rad); see
docs/closed_loops.md. Error-controlled RK3 (``IntegratorConfig(fixed_step=False)``) is there for
reference runs and the eq (29) test.

The plant's state is checked every ``check_every`` samples (0.1 s by default): non-finite values,
|angle| > ``angle_bound`` or |velocity| > ``velocity_bound`` stop the simulation with
:class:`SimulationDivergedError` naming the time and state, and the first logged sample that left
the bounds.

A loop built for ``arms`` = N > 1 simulates N independent true arms at once
(:meth:`ClosedLoop.run_batch`, :mod:`systems.arm_batch`): with the fixed step nothing is shared
between the arms, so each arm's log is that of its single run (to round-off of the matrix
products, tests/diagrams/test_batched_loops.py). An arm that leaves its bounds is reported with
its own :class:`SimulationDivergedError` and restarted from rest, its results discarded, while the
others go on.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from pydrake.systems.analysis import ResetIntegratorFromFlags, Simulator
from pydrake.systems.framework import EventStatus

from diagrams.loops.compensated_arm import holding_input
from systems.arm_parameters import ArmParameters
from systems.rigid_body import rigid_terms


class SimulationDivergedError(RuntimeError):
    """The closed loop left its state bounds (or produced NaN) at ``time`` with plant ``state``."""

    def __init__(self, time: float, state: np.ndarray, reason: str):
        self.time = float(time)
        self.state = np.array(state, dtype=float)
        super().__init__(
            f"simulation diverged at t = {self.time:.6g} s ({reason}); plant state "
            f"[q, theta, dq, dtheta] = {np.array2string(self.state, precision=4)}"
        )


MAX_RUN_SAMPLES = 1_000_000
"""Longest run, in sample periods Ts (4000 s at 4 ms; experiment 1 is 3750): a scenario duration of
1e300 s would run without end while the logs grow."""


def check_duration(duration, sample_time: float, name: str = "duration") -> float:
    """``duration`` (s) as a float; ``ValueError`` naming ``name`` unless it is finite, > 0 and at
    most :data:`MAX_RUN_SAMPLES` samples of ``sample_time``."""
    duration = float(duration)
    if not math.isfinite(duration) or duration <= 0.0:
        raise ValueError(f"{name} must be finite and > 0 s, got {duration!r}")
    if duration / sample_time > MAX_RUN_SAMPLES:
        raise ValueError(f"{name} {duration:g} s is {duration / sample_time:.3g} samples of "
                         f"{sample_time:g} s, more than the {MAX_RUN_SAMPLES} a simulation accepts")
    return duration


MAX_STEPS_PER_SAMPLE = 2000
"""Step budget of an error-controlled simulation within one sample period Ts: a run that takes more
steps without reaching the next sample instant stops with :class:`SimulationDivergedError` instead
of running for hours (Drake's own floor, a step of 1e-14 s, allows 4e11 steps per sample).
Measured on experiment 1 with the inversion-based loop: 6.7 steps per sample at accuracy 1e-8,
27.9 at 1e-10; a step of that loop costs ~190 us, so a stalled run stops within ~0.4 s. (The
budget was once the whole run's, 2000 x its samples: a run stalled late in experiment 1 went on
for up to 7.5 million steps, ~24 min, before it stopped.)"""


@dataclass(frozen=True)
class IntegratorConfig:
    """How the continuous plant is integrated.

    Parameters
    ----------
    scheme : str
        Drake integration scheme name (default ``"runge_kutta3"``).
    step_fraction : float
        Maximum step as a fraction of Ts (> 0, <= 1); fixed step when ``fixed_step``.
    fixed_step : bool
        Fixed-step mode (no error control).
    accuracy : float
        Target accuracy when not fixed-step.
    """

    scheme: str = "runge_kutta3"
    step_fraction: float = 1.0
    fixed_step: bool = True
    accuracy: float = 1e-8

    def __post_init__(self):
        if not (0.0 < self.step_fraction <= 1.0):
            raise ValueError(f"step_fraction must be in (0, 1], got {self.step_fraction!r}")
        if not (self.accuracy > 0.0):
            raise ValueError(f"accuracy must be > 0, got {self.accuracy!r}")


@dataclass(frozen=True)
class SimulationLog:
    """Signals logged at the sample instants t_k = k Ts.

    Every entry of ``signals`` is an array of shape (len(times), size). At t_k the loggers see
    what the controllers use at sample k: motor and link angles theta(t_k), q(t_k); ``theta_ref``
    is the reference the controller compares with at k, ``torque`` the torque computed at t_k and
    held over [t_k, t_k + Ts). ``tip_position`` (x, y in m) is computed from the logged link angles
    with the true link lengths (the same formula as the plant's ``tip_position`` port, without a
    Python callback per sample).
    """

    times: np.ndarray
    signals: dict
    sample_time: float
    plant_params: ArmParameters
    estimate: ArmParameters

    def __getitem__(self, name: str) -> np.ndarray:
        return self.signals[name]

    def motor_error(self) -> np.ndarray:
        """e = theta_ref - theta_measured at the samples (rad), the error the controller sees."""
        return self.signals["theta_ref"] - self.signals["measured_motor_angle"]


@dataclass(frozen=True)
class ClosedLoop:
    """A closed-loop diagram with handles on its parts (built by :mod:`diagrams.loops.preview` or
    :mod:`diagrams.loops.inversion`; do not construct directly).

    Attributes
    ----------
    kind : str
        ``"preview_hinf"`` or ``"inversion_based"``.
    diagram : pydrake.systems.framework.Diagram
    plant, reference, controller : systems of the diagram
    sample_time : float
        Ts, s.
    loggers : dict
        Logged signal name -> VectorLogSink.
    parts : dict
        Other named subsystems: ``velocity_estimate``, ``compensator``, ``delay``, ``output_step``,
        ``tip_load`` (absent when not in the diagram).
    arms : int
        Number of independent arms N of the diagram (1: :meth:`run`; more: :meth:`run_batch`).
    shared_signals : frozenset
        Logged signals common to every arm of a batch (the references); the others are stacked.
    """

    kind: str
    diagram: object
    plant: object
    reference: object
    controller: object
    sample_time: float
    loggers: dict
    parts: dict = field(default_factory=dict)
    arms: int = 1
    shared_signals: frozenset = frozenset()

    @property
    def n(self) -> int:
        return self.plant.n

    # ----- the Context -----
    def _set_estimate(self, context, estimate: ArmParameters) -> None:
        for sys in (self.reference, self.parts.get("compensator"), self.parts.get("residual_feedforward")):
            if sys is not None and hasattr(sys, "set_estimate"):
                sys.set_estimate(sys.GetMyMutableContextFromRoot(context), estimate)
        if self.kind == "inversion_based":
            self.controller.set_estimate(context, estimate)  # a Diagram: takes the root context

    def theta_d0(self, context) -> np.ndarray:
        """theta_d(0) from eq (1) with the estimate in ``context``, rad."""
        if self.kind == "preview_hinf":
            return self.reference.theta_d(self.reference.GetMyContextFromRoot(context), 0.0)
        ff = self.controller.GetOutputPort("feedforward").Eval(self.controller.GetMyContextFromRoot(context))
        return ff[:self.n]

    def run(
        self,
        duration: float,
        plant_params: ArmParameters | None = None,
        estimate: ArmParameters | None = None,
        *,
        tip_load: tuple[float, float] | None = None,
        output_step: tuple[float, object] | None = None,
        integrator: IntegratorConfig | None = None,
        angle_bound: float = 20.0,
        velocity_bound: float = 1.0e3,
        check_every: int = 25,
    ) -> SimulationLog:
        """Simulate from rest for ``duration`` s and return the logs.

        Parameters
        ----------
        duration : float
            Simulated time, s (> 0).
        plant_params : ArmParameters, optional
            The true arm (default: the plant's construction parameters).
        estimate : ArmParameters, optional
            What the controllers and the compensator believe (default: the construction estimate).
        tip_load : (mass_kg, release_time_s), optional
            Experiment 2's load; needs a loop built with ``tip_load=True``.
        output_step : (time_s, amplitude), optional
            Output step added to the measured motor angles (Section V-C).
        integrator : IntegratorConfig, optional
        angle_bound, velocity_bound : float
            Divergence limits, rad and rad/s.
        check_every : int
            The plant state is checked against the limits every ``check_every`` samples (a
            Python monitor at every step would cost ~10 % of the run time); on a violation the
            logs locate the first sample that left the bounds.
        """
        duration = check_duration(duration, self.sample_time)
        integrator = IntegratorConfig() if integrator is None else integrator
        if not isinstance(check_every, int) or check_every < 1:
            raise ValueError(f"check_every must be an integer >= 1 samples, got {check_every!r}")
        if self.arms != 1:
            raise ValueError(f"this loop holds {self.arms} arms: use run_batch")
        context = self.diagram.CreateDefaultContext()
        plant_ctx = self.plant.GetMyMutableContextFromRoot(context)
        if plant_params is not None:
            self.plant.set_arm_parameters(plant_ctx, plant_params)
        plant_params = self.plant.get_arm_parameters(plant_ctx)
        if estimate is not None:
            self._set_estimate(context, estimate)
        estimate = self.reference_estimate(context)
        tip_mass = self._set_disturbances(context, plant_params, tip_load, output_step)
        theta0 = self.theta_d0(context)
        q0 = link_equilibrium(plant_params, theta0, tip_mass)
        self._start_at_rest(context, theta0, [q0], [plant_params], estimate)
        simulator = self._simulator(context, integrator)
        if not integrator.fixed_step:
            self._limit_steps(simulator, integrator)
        simulator.Initialize()
        self._advance_checked(simulator, context, plant_ctx, duration, check_every, angle_bound,
                              velocity_bound)
        return self._logs(context, [plant_params], estimate)[0]

    def _set_disturbances(self, context, plant_params: ArmParameters, tip_load, output_step) -> float:
        """Write a run's tip load and output step into ``context``; returns the tip mass, kg."""
        tip_mass = 0.0
        if tip_load is not None:
            if "tip_load" not in self.parts:
                raise ValueError("tip_load given but this loop was built without a tip-load source")
            tip_mass, release = tip_load
            sys = self.parts["tip_load"]
            sys.set_load(sys.GetMyMutableContextFromRoot(context), plant_params, tip_mass, release)
            tip_mass = float(tip_mass)
        if output_step is not None:
            if "output_step" not in self.parts:
                raise ValueError("output_step given but this loop was built without an output-step source")
            sys = self.parts["output_step"]
            sys.set_step(sys.GetMyMutableContextFromRoot(context), *output_step)
        return tip_mass

    def _limit_steps(self, simulator, integrator: IntegratorConfig) -> None:
        """Error control at ``integrator.accuracy`` and a monitor failing the run after its step budget."""
        integ = simulator.get_mutable_integrator()
        integ.set_target_accuracy(integrator.accuracy)
        # an error-controlled run that makes no progress (steps shrinking while the state runs
        # away inside a chunk) stops after a step budget per sample period, checked after every step
        ts = self.sample_time
        window = {"sample": -1, "first_step": 0}

        def monitor(root_context):
            k = math.floor(root_context.get_time() / ts)
            taken = integ.get_num_steps_taken()
            if k != window["sample"]:
                window["sample"], window["first_step"] = k, taken
            elif taken - window["first_step"] > MAX_STEPS_PER_SAMPLE:
                return EventStatus.Failed(self.diagram, f"more than {MAX_STEPS_PER_SAMPLE} integrator steps "
                                          f"within the sample period from t = {k * ts:.6g} s (the budget per "
                                          "sample): the error-controlled run makes no progress")
            return EventStatus.DidNothing()

        simulator.set_monitor(monitor)

    def _advance_checked(self, simulator, context, plant_ctx, duration: float, check_every: int,
                         angle_bound: float, velocity_bound: float) -> None:
        """Advance to ``duration`` in chunks of ``check_every`` samples, raising
        :class:`SimulationDivergedError` after a chunk that fails or leaves the bounds."""
        n = self.n
        bounds = np.concatenate([np.full(2 * n, angle_bound), np.full(2 * n, velocity_bound)])
        chunk = check_every * self.sample_time
        k = 0
        while k * chunk < duration:
            k += 1
            try:
                simulator.AdvanceTo(min(duration, k * chunk))
            except (RuntimeError, ValueError, OverflowError, ZeroDivisionError) as err:
                # a blow-up inside a chunk: math.cos(inf), an error-controlled step shrinking...
                x = plant_ctx.get_continuous_state_vector().CopyToVector()
                raise self._diverged(context, x, angle_bound, velocity_bound,
                                     f"{type(err).__name__}: {err}") from None
            x = plant_ctx.get_continuous_state_vector().CopyToVector()
            if not np.all(np.abs(x) < bounds):  # False for NaN as well
                raise self._diverged(context, x, angle_bound, velocity_bound)

    def run_batch(self, duration: float, plant_params, estimate: ArmParameters | None = None, *,
                  output_step: tuple[float, object] | None = None, angle_bound: float = 20.0,
                  velocity_bound: float = 1.0e3, check_every: int = 25) -> list:
        """Simulate the N arms of a batched loop from rest (fixed-step RK3 at Ts, as :meth:`run`).

        Parameters
        ----------
        duration : float
            Simulated time, s (> 0).
        plant_params : sequence of ArmParameters
            The N true arms.
        estimate : ArmParameters, optional
            What the controllers and the compensator believe, shared by the arms.
        output_step : (time_s, amplitude), optional
            Output step (n values, rad) added to every arm's measured motor angles.
        angle_bound, velocity_bound, check_every
            As :meth:`run`.

        Returns
        -------
        list
            Per arm, its :class:`SimulationLog`, or the :class:`SimulationDivergedError` (not
            raised) of an arm that left its bounds; such an arm is restarted from rest, its
            samples discarded, and the others are not disturbed.
        """
        duration = check_duration(duration, self.sample_time)
        if not isinstance(check_every, int) or check_every < 1:
            raise ValueError(f"check_every must be an integer >= 1 samples, got {check_every!r}")
        params = list(plant_params)
        arms, n = self.arms, self.n
        if len(params) != arms or not all(isinstance(p, ArmParameters) for p in params):
            raise ValueError(f"plant_params must be {arms} ArmParameters (one per arm), got {len(params)}")
        context = self.diagram.CreateDefaultContext()
        plant_ctx = self.plant.GetMyMutableContextFromRoot(context)
        for a, p in enumerate(params):
            self.plant.set_arm_parameters(plant_ctx, p, arm=a)
        if estimate is not None:
            self._set_estimate(context, estimate)
        estimate = self.reference_estimate(context)
        if output_step is not None:
            if "output_step" not in self.parts:
                raise ValueError("output_step given but this loop was built without an output-step source")
            sys = self.parts["output_step"]
            step_time, amplitude = output_step
            sys.set_step(sys.GetMyMutableContextFromRoot(context), step_time,
                         np.tile(np.asarray(amplitude, dtype=float).ravel(), arms))
        theta0 = self.theta_d0(context)
        q0s = [link_equilibrium(p, theta0) for p in params]
        self._start_at_rest(context, theta0, q0s, params, estimate)
        start = context.Clone()  # the rest state a diverged arm restarts from
        bounds = np.concatenate([np.full(2 * n, angle_bound), np.full(2 * n, velocity_bound)])
        simulator = self._simulator(context, IntegratorConfig())
        simulator.Initialize()
        failed: dict[int, SimulationDivergedError] = {}
        chunk = check_every * self.sample_time
        k = 0
        while k * chunk < duration and len(failed) < arms:
            k += 1
            with np.errstate(all="ignore"):  # a diverging arm's overflow is reported below
                simulator.AdvanceTo(min(duration, k * chunk))
            x = plant_ctx.get_continuous_state_vector().CopyToVector().reshape(4, arms, n)
            new = [a for a in range(arms)
                   if a not in failed and not np.all(np.abs(x[:, a].ravel()) < bounds)]
            for a in new:
                failed[a] = self._diverged(context, x[:, a].ravel(), angle_bound, velocity_bound, arm=a)
            if new:
                self._restart_arms(context, start, new)
        logs = self._logs(context, params, estimate)
        return [failed.get(a, log) for a, log in enumerate(logs)]

    def _simulator(self, context, integrator: IntegratorConfig) -> Simulator:
        simulator = Simulator(self.diagram, context)
        ResetIntegratorFromFlags(simulator, integrator.scheme, integrator.step_fraction * self.sample_time)
        simulator.get_mutable_integrator().set_fixed_step_mode(integrator.fixed_step)
        return simulator

    def _restart_arms(self, context, start, restart: list[int]) -> None:
        """Put the plant, controller, velocity-estimate and torque-hold states of the arms
        ``restart`` back to their values in ``start`` (each state vector holds one slice per
        arm)."""
        arms = self.arms
        held = (self.plant, self.controller, self.parts.get("velocity_estimate"), self.parts["torque_hold"])
        for sys in held:
            if sys is None:
                continue
            for leaf in (sys.GetSystems() if hasattr(sys, "GetSystems") else [sys]):
                now, then = leaf.GetMyMutableContextFromRoot(context), leaf.GetMyContextFromRoot(start)
                if now.num_continuous_states():  # the plant: blocks [q, theta, dq, dtheta] over the arms
                    x = now.get_continuous_state_vector().CopyToVector().reshape(4, arms, -1)
                    x0 = then.get_continuous_state_vector().CopyToVector().reshape(4, arms, -1)
                    x[:, restart] = x0[:, restart]
                    now.SetContinuousState(x.reshape(-1))
                for i in range(now.num_discrete_state_groups()):
                    x = now.get_discrete_state(i).CopyToVector().reshape(arms, -1)
                    x[restart] = then.get_discrete_state(i).CopyToVector().reshape(arms, -1)[restart]
                    now.get_mutable_discrete_state(i).SetFromVector(x.reshape(-1))

    def _start_at_rest(self, context, theta0, q0s, params, estimate) -> None:
        """Start every arm at rest: motors at theta_d(0), links at ``q0s``, the velocity estimate
        at zero and the controllers as if they had been holding the arms (zero error, the preview
        delay filled with theta_d(0), every filter at rest and the integrators holding the torque
        tau = K (theta - q) that each true arm (and load) needs there)."""
        self.plant.set_state(self.plant.GetMyMutableContextFromRoot(context), np.array(q0s), theta0)
        vel = self.parts.get("velocity_estimate")
        if vel is not None:
            vel.set_previous_angle(context, np.tile(theta0, self.arms))
        holds = [np.asarray(p.stiffness) * (theta0 - q0) for p, q0 in zip(params, q0s, strict=True)]
        if self.kind == "preview_hinf":
            delay = self.parts.get("delay")
            if delay is not None:
                dctx = delay.GetMyMutableContextFromRoot(context)
                for i in range(dctx.num_discrete_state_groups()):
                    size = dctx.get_discrete_state(i).size()
                    dctx.get_mutable_discrete_state(i).SetFromVector(np.resize(theta0, size))
            res = self.parts.get("residual_feedforward")
            u_res = 0.0 if res is None else res.rest_output(res.GetMyContextFromRoot(context))
            x = [self.controller.rest_state(theta0, theta0, theta0,
                                            u=holding_input(estimate, theta0, tau) - u_res)
                 for tau in holds]
        else:
            ff = self.controller.GetOutputPort("feedforward").Eval(
                self.controller.GetMyContextFromRoot(context))
            x = [self.controller.rest_state(np.zeros(self.n), output=tau - ff[self.n:]) for tau in holds]
        self.controller.set_controller_state(context, np.concatenate(x))

    def _logs(self, context, params, estimate) -> list[SimulationLog]:
        """One :class:`SimulationLog` per arm from the loggers in ``context``."""
        n, arms = self.n, self.arms
        raw, times = {}, None
        for name, logger in self.loggers.items():
            log = logger.FindLog(context)
            times = log.sample_times().copy() if times is None else times
            raw[name] = log.data().T
        logs = []
        for a, p in enumerate(params):
            signals = {name: (v if arms == 1 or name in self.shared_signals else v[:, a * n:(a + 1) * n])
                       .copy() for name, v in raw.items()}
            self._derived_signals(signals, p)
            logs.append(SimulationLog(times=times, signals=signals, sample_time=self.sample_time,
                                      plant_params=p, estimate=estimate))
        return logs

    def reference_estimate(self, context) -> ArmParameters:
        """The nominal arm the references are computed with, in ``context``."""
        if self.kind == "inversion_based":
            return self.controller.get_estimate(context)
        return self.reference.get_estimate(self.reference.GetMyContextFromRoot(context))

    def _diverged(self, context, x, angle_bound, velocity_bound, reason=None, arm: int = 0):
        """The error of an arm that left its bounds: its time and state, and its first logged
        sample outside the bounds."""
        n = self.n
        if reason is not None:
            pass
        elif not np.all(np.isfinite(x)):
            reason = "non-finite state"
        elif np.max(np.abs(x[:2 * n])) > angle_bound:
            reason = f"|angle| > {angle_bound} rad"
        else:
            reason = f"|velocity| > {velocity_bound} rad/s"
        q = self.loggers["link_angle"].FindLog(context)
        th = self.loggers["motor_angle"].FindLog(context)
        cols = slice(arm * n, (arm + 1) * n)
        angles = np.vstack([q.data()[cols], th.data()[cols]]).T
        bad = np.nonzero(~np.all(np.abs(angles) < angle_bound, axis=1))[0]
        if bad.size:
            k = int(bad[0])
            first = (f"; first logged sample outside the bounds: t = {q.sample_times()[k]:.6g} s, "
                     f"[q, theta] = {np.array2string(angles[k], precision=4)}")
        else:
            first = ""
        return SimulationDivergedError(context.get_time(), x, reason + first)

    def _derived_signals(self, signals: dict, plant_params: ArmParameters) -> None:
        q = signals["link_angle"]
        phi = np.cumsum(q, axis=1)
        lengths = np.asarray(plant_params.link_lengths)
        signals["tip_position"] = np.stack(
            [np.cos(phi) @ lengths, np.sin(phi) @ lengths], axis=1)
        if "feedforward" in signals:
            ff = signals.pop("feedforward")
            signals["theta_ref"] = ff[:, :self.n]
            signals["tau_d"] = ff[:, self.n:]


def link_equilibrium(p: ArmParameters, theta, tip_mass: float = 0.0, iterations: int = 50) -> np.ndarray:
    """Link angles q at rest for motor angles ``theta``: K (theta - q) = tau_G(q) + m g dy_tip/dq
    (fixed-point iteration; converges because K dominates the gravity stiffness)."""
    theta = np.asarray(theta, dtype=float)
    K = np.asarray(p.stiffness)
    q = theta.copy()
    for _ in range(iterations):
        _, _, tau_g = rigid_terms(p, q, np.zeros(p.n))
        q_new = theta - (tau_g + tip_mass * p.gravity * _tip_height_gradient(p, q)) / K
        if np.max(np.abs(q_new - q)) < 1e-15:
            return q_new
        q = q_new
    return q


def _tip_height_gradient(p: ArmParameters, q) -> np.ndarray:
    """d y_tip / d q, m/rad."""
    phi = np.cumsum(q)
    c = np.asarray(p.link_lengths) * np.cos(phi)
    return np.cumsum(c[::-1])[::-1]
