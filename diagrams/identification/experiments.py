"""Closed-loop identification experiments on the simulated arm (Section III-A, III-C-2).

The loop is a Drake diagram: the compensated arm Sigma (plant + rigid compensator, continuous)
and the discrete PD F_ident (:class:`~systems.identification_controller.IdentificationController`)
at Ts with zero-order hold on u, holding the configuration theta_0 with the reference
theta_0 + r(t) on the excited joint and the feedforward u_0 of the equilibrium. The arm starts at
rest at the equilibrium; the first ``discard_periods`` periods (transient) are simulated and
written to the file, and the FRF leaves them out (the manifest says how many).

Measurement: the encoder quantizes theta to ``counts_per_revolution`` counts per revolution of
the motor angle after the reduction (default 2^17 = 131072, 4.79e-5 rad) and white Gaussian noise
of ``noise_std`` (default 1e-5 rad) is added. The integrator is Drake's fixed-step RK5 at Ts
(RK3 at Ts misplaces the 28 Hz mode by up to 13 % in the FRF; RK5 at Ts stays within 0.3 %).

Experiments are independent. :func:`run_experiments` simulates a batch of them in one diagram
(the batched LeafSystems of :mod:`systems.arm_batch`, one Python callback per evaluation for all
arms); with the fixed-step integrator every arm's samples are those of its experiment simulated
alone. The campaign splits its experiments into one batch per worker of
:func:`diagrams.campaign.run_campaign` (parallel processes by default); each experiment's noise
is seeded from (seed, configuration index, joint, realization), so the data are the same
whatever the number of workers.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput

from design.identification.data import ExperimentInfo, Manifest, write_csv, write_manifest
from design.identification.excitation import ExcitationPlan
from diagrams.loops.compensated_arm import build_compensated_arm, equilibrium
from systems.arm_parameters import ArmParameters
from systems.identification_controller import IdentificationController

DEFAULT_COUNTS_PER_REVOLUTION = 2**17
DEFAULT_NOISE_STD = 1e-5


@dataclass(frozen=True)
class MeasurementNoise:
    """Encoder quantization (counts per revolution after the reduction; 0 = none) and white
    noise standard deviation (rad)."""

    counts_per_revolution: int = DEFAULT_COUNTS_PER_REVOLUTION
    noise_std: float = DEFAULT_NOISE_STD

    def __post_init__(self):
        if not isinstance(self.counts_per_revolution, (int, np.integer)) or self.counts_per_revolution < 0:
            raise ValueError(
                f"counts_per_revolution must be an integer >= 0, got {self.counts_per_revolution!r}"
            )
        if not (math.isfinite(self.noise_std) and self.noise_std >= 0):
            raise ValueError(f"noise_std must be >= 0 rad, got {self.noise_std!r}")

    @property
    def quantum(self) -> float:
        """Encoder resolution, rad (0 without quantization)."""
        return 0.0 if self.counts_per_revolution == 0 else 2.0 * math.pi / self.counts_per_revolution


NOISE_FREE = MeasurementNoise(0, 0.0)


def build_identification_loop(plant_params: ArmParameters, sample_time: float, n_samples: int,
                              estimate: ArmParameters | None = None, arms: int = 1):
    """Diagram: subsystems ``arm`` (Sigma) and ``controller`` (F_ident), a logger of ``record``.

    ``arms`` = N > 1 builds a batch of N independent loops (ports stacked over the arms).

    Returns
    -------
    (diagram, controller, arm, logger)
    """
    builder = DiagramBuilder()
    arm = builder.AddNamedSystem("arm", build_compensated_arm(plant_params, estimate, arms=arms))
    ctl = builder.AddNamedSystem("controller",
                                 IdentificationController(plant_params.n, sample_time, n_samples, arms=arms))
    builder.Connect(arm.GetOutputPort("motor_angle"), ctl.GetInputPort("motor_angle"))
    builder.Connect(ctl.GetOutputPort("u"), arm.GetInputPort("u"))
    logger = LogVectorOutput(ctl.GetOutputPort("record"), builder, sample_time)
    logger.set_name("logger")
    diagram = builder.Build()
    diagram.set_name("identification_loop")
    return diagram, ctl, arm, logger


def run_experiment(plant_params: ArmParameters, configuration, reference, kp, kd, sample_time: float,
                   noise: MeasurementNoise = NOISE_FREE, seed=0, estimate: ArmParameters | None = None):
    """Simulate one experiment; returns (t, r, u, theta_meas), each (N, n) but t (N,).

    Parameters
    ----------
    configuration : array_like, shape (n,)
        Link configuration q_0, rad.
    reference : array_like, shape (N, n)
        Reference offsets r_k, rad, for k = 0 .. N - 1.
    kp, kd : array_like, shape (n,)
        PD gains, 1/s^2 and 1/s.
    noise : MeasurementNoise
        Encoder quantization and white noise.
    seed : int or sequence of int
        Seed of the white noise.

    Raises
    ------
    RuntimeError
        When the arm's state is not finite at the end.
    """
    (outcome,) = run_experiments(plant_params, [configuration], [reference], kp, kd, sample_time, noise,
                                 [seed], estimate)
    if isinstance(outcome, Exception):
        raise outcome
    return outcome


def run_experiments(plant_params: ArmParameters, configurations, references, kp, kd, sample_time: float,
                    noise: MeasurementNoise = NOISE_FREE, seeds=None, estimate: ArmParameters | None = None):
    """Simulate a batch of experiments on the same arm in one diagram (one arm of the batch each).

    Parameters
    ----------
    configurations : sequence of array_like, shape (n,)
        Link configuration q_0 of each experiment, rad.
    references : sequence of array_like, shape (N, n)
        Reference offsets r_k of each experiment, rad, all of the same length N.
    kp, kd : array_like, shape (n,)
        PD gains shared by the experiments, 1/s^2 and 1/s.
    noise : MeasurementNoise
        Encoder quantization and white noise.
    seeds : sequence of (int or sequence of int), optional
        Seed of each experiment's white noise (default 0 for each).

    Returns
    -------
    list
        Per experiment, (t, r, u, theta_meas) as :func:`run_experiment` returns it, or a
        ``RuntimeError`` (not raised) when that arm's state is not finite at the end: the other
        arms of the batch are independent of it and kept.
    """
    n = plant_params.n
    refs = [np.asarray(r, dtype=float) for r in references]
    for r in refs:
        if r.ndim != 2 or r.shape[1] != n:
            raise ValueError(f"reference must have shape (N, {n}), got {r.shape}")
    if not refs or len({r.shape[0] for r in refs}) != 1:
        raise ValueError(f"references must be one or more tables of the same length, got "
                         f"{[r.shape[0] for r in refs]} samples")
    arms = len(refs)
    seeds = [0] * arms if seeds is None else list(seeds)
    if len(configurations) != arms or len(seeds) != arms:
        raise ValueError(f"need one configuration and one seed per reference ({arms}), got "
                         f"{len(configurations)} and {len(seeds)}")
    N = refs[0].shape[0]
    eqs = [equilibrium(plant_params, q, estimate) for q in configurations]
    diagram, ctl, arm, logger = build_identification_loop(plant_params, sample_time, N + 1, estimate, arms)
    sim = Simulator(diagram)
    ApplySimulatorConfig(SimulatorConfig(integration_scheme="runge_kutta5", max_step_size=sample_time,
                                         use_error_control=False), sim)
    ctx = sim.get_mutable_context()
    ctl_ctx = diagram.GetMutableSubsystemContext(ctl, ctx)
    for a, (eq, ref, seed) in enumerate(zip(eqs, refs, seeds, strict=True)):
        white = np.random.default_rng(seed).normal(0.0, noise.noise_std, size=(N + 1, n))
        ctl.configure(ctl_ctx, theta0=eq.theta0, u0=eq.u0, kp=kp, kd=kd, quantum=noise.quantum,
                      reference=np.vstack([ref, ref[-1:]]), noise=white, arm=a if arms > 1 else None)
    arm_ctx = diagram.GetMutableSubsystemContext(arm, ctx)
    x0 = np.stack([np.concatenate([eq.q0, eq.theta0, np.zeros(2 * n)]) for eq in eqs])  # (arms, 4n)
    arm_ctx.SetContinuousState(x0.reshape(arms, 4, n).transpose(1, 0, 2).reshape(-1))
    arm.GetInputPort("joint_disturbance_torque").FixValue(arm_ctx, np.zeros(n * arms))
    sim.Initialize()
    sim.AdvanceTo(N * sample_time)
    x = np.asarray(arm_ctx.get_continuous_state_vector().CopyToVector()).reshape(4, arms, n)
    rec = logger.FindLog(ctx).data()
    k = np.rint(rec[0]).astype(int)
    keep = k >= 0
    k, rec = k[keep], rec[:, keep]
    if not np.array_equal(k, np.arange(N)):
        raise RuntimeError(f"logger returned samples {k[:3]}..{k[-3:]}, expected 0..{N - 1}")
    m = n * arms
    t = np.arange(N) * sample_time
    outcomes = []
    for a in range(arms):
        xa = x[:, a].reshape(-1)
        cols = slice(a * n, (a + 1) * n)
        r, theta, u = (rec[1 + b * m:1 + (b + 1) * m][cols].T for b in range(3))
        if not np.all(np.isfinite(xa)):
            bad = ~(np.isfinite(theta).all(axis=1) & np.isfinite(u).all(axis=1))
            when = (f"at t = {t[int(np.argmax(bad))]:.6g} s (its first logged sample of u or theta that "
                    "is not finite)" if bad.any() else f"by t = {N * sample_time:.6g} s")
            outcomes.append(RuntimeError(f"identification experiment diverged {when}; state at the end, "
                                         f"t = {N * sample_time:.6g} s: {xa}"))
            continue
        outcomes.append((t, r, u, theta))
    return outcomes


@dataclass(frozen=True)
class Campaign:
    """The whole identification campaign: configurations x (realizations x joints).

    Parameters
    ----------
    plant_params : ArmParameters
        The simulated (true) arm.
    configurations : array_like, shape (n_config, n)
        q_0 per configuration, rad (row 0 nominal).
    plan : ExcitationPlan
        Multisine design (Ts, N_p, band, realizations, PD gains).
    n_periods, discard_periods : int
        Periods simulated per experiment and leading periods the FRF leaves out.
    noise : MeasurementNoise
        Measurement model.
    seed : int
        Seed of the measurement noise.
    """

    plant_params: ArmParameters
    configurations: np.ndarray
    plan: ExcitationPlan
    n_periods: int = 2
    discard_periods: int = 1
    noise: MeasurementNoise = MeasurementNoise()
    seed: int = 0

    def __post_init__(self):
        cfg = np.atleast_2d(np.asarray(self.configurations, dtype=float))
        n = self.plant_params.n
        if cfg.shape[1] != n or not np.all(np.isfinite(cfg)):
            raise ValueError(f"configurations must be finite with shape (n_config, {n}), got {cfg.shape}")
        object.__setattr__(self, "configurations", cfg)
        if self.plan.n_joints != n:
            raise ValueError(f"plan.n_joints = {self.plan.n_joints}, the arm has {n} joints")
        if not (isinstance(self.n_periods, int) and isinstance(self.discard_periods, int)
                and 0 <= self.discard_periods < self.n_periods):
            raise ValueError(f"need integers 0 <= discard_periods < n_periods, got "
                             f"{self.discard_periods}, {self.n_periods}")

    def tasks(self):
        """(configuration index, joint, realization) of every experiment, in manifest order."""
        return [(c, j, m) for c in range(len(self.configurations))
                for m in range(self.plan.n_realizations) for j in range(self.plan.n_joints)]


def _file_name(c, j, m):
    return f"c{c}_j{j}_r{m}.csv"


def _run_batch(campaign: Campaign, tasks, out_dir: str):
    """Simulate the experiments ``tasks`` as one batch and write their files; returns, per task,
    None or the error text of a failed experiment (its file is not written)."""
    plan = campaign.plan
    refs = [plan.reference_table(m, j, campaign.n_periods) for c, j, m in tasks]
    outcomes = run_experiments(campaign.plant_params, [campaign.configurations[c] for c, _, _ in tasks], refs,
                               plan.kp, plan.kd, plan.sample_time, campaign.noise,
                               seeds=[[campaign.seed, c, j, m] for c, j, m in tasks])
    errors = []
    for (c, j, m), outcome in zip(tasks, outcomes, strict=True):
        if isinstance(outcome, Exception):
            errors.append(f"{type(outcome).__name__}: {outcome}")
            continue
        write_csv(Path(out_dir) / _file_name(c, j, m), *outcome)
        errors.append(None)
    return errors


def campaign_batches(n_tasks: int, workers: int) -> list[range]:
    """Contiguous batches of task indices, one per worker (fewer when there are fewer tasks),
    sizes differing by at most one."""
    count = max(1, min(workers, n_tasks))
    edges = np.linspace(0, n_tasks, count + 1).round().astype(int)
    return [range(a, b) for a, b in zip(edges[:-1], edges[1:], strict=True) if b > a]


SHARED_BATCH = 32
"""Fewest experiments per batch on a shared pool: a batch's fixed cost (Drake's bookkeeping per
step, ~3 s) is that of ~70 experiments added to a batch, and a worker's first batch adds its
imports, so small campaigns (the quick run's 18) run as one batch in this process; the full run's
84 run as two of 42 (measured 1-2 s faster than one of 84: docs/identification.md)."""


def shared_batches(n_tasks: int, workers: int) -> int:
    """Batches of a campaign of ``n_tasks`` on a shared pool of ``workers``: one per
    :data:`SHARED_BATCH` experiments, at least one, at most one per worker."""
    return max(1, min(workers, n_tasks // SHARED_BATCH))


class CampaignError(RuntimeError):
    """An identification experiment failed: the data folder would be incomplete."""


def record_campaign(campaign: Campaign, out_dir, max_workers: int | None = None,
                    progress: bool | None = None, executor=None) -> Manifest:
    """Simulate every experiment (configuration, joint, realization) and write the data folder,
    the manifest last. The experiments run as one batch per worker of
    :func:`diagrams.campaign.run_campaign` (:func:`run_experiments`).

    Parameters
    ----------
    out_dir : path
        Data folder to write (manifest.json + one CSV per experiment).
    max_workers : int, optional
        Processes (default: the CPU count). 1 runs in this process. With ``executor``: the most
        batches (:func:`shared_batches`).
    progress : bool, optional
        Progress bar (default: only when standard error is a terminal).
    executor : concurrent.futures.Executor, optional
        Where the batches run (a pool shared with other work, e.g. :class:`diagrams.parallel.Jobs`'s),
        but the first, which runs in this process meanwhile (it has the simulation's modules
        imported already); default: a process pool of ``max_workers`` created for the campaign.

    Returns
    -------
    Manifest
        The manifest written.

    Raises
    ------
    CampaignError
        Naming the first failed experiment (configuration, joint, realization) and its error; no
        manifest is written.
    """
    from functools import partial

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    tasks = campaign.tasks()
    workers = max_workers or os.cpu_count() or 1
    count = workers if executor is None else shared_batches(len(tasks), workers)
    batches = campaign_batches(len(tasks), count)
    done = _run_batches(partial(_run_batch, campaign, out_dir=str(out)),
                        [[tasks[i] for i in b] for b in batches], executor, workers, progress)
    errors: list[str | None] = [None] * len(tasks)
    for b, batch in enumerate(batches):
        for i, error in zip(batch, done.results[b] or [None] * len(batch), strict=True):
            errors[i] = error
    for f in done.failures:  # a batch that raised: every experiment of it failed
        for i in batches[f.index]:
            errors[i] = f.error
    failed = [i for i, e in enumerate(errors) if e is not None]
    if failed:
        c, j, m = tasks[failed[0]]
        q = campaign.configurations[c].tolist()
        raise CampaignError(f"identification experiment configuration {c} (q0 = {q} rad), joint {j + 1}, "
                            f"realization {m}: {errors[failed[0]]} ({len(failed)} of {len(tasks)} "
                            "experiments failed)")
    plan = campaign.plan
    infos = tuple(ExperimentInfo(_file_name(c, j, m), tuple(campaign.configurations[c].tolist()), j, m,
                                 campaign.discard_periods) for c, j, m in tasks)
    manifest = Manifest(plan.sample_time, plan.period_samples, plan.n_joints, infos,
                        pd_gains=(tuple(plan.kp), tuple(plan.kd)))
    write_manifest(out, manifest)
    return manifest


def _run_batches(func, batches: list, executor, workers: int, progress):
    """:func:`diagrams.campaign.run_campaign` of ``func`` over ``batches``: on a process pool of
    ``workers`` created for them, in this process (one worker), or on ``executor`` but the first
    batch, which runs here meanwhile (:func:`_here_and_on`)."""
    from diagrams.campaign import run_campaign
    from diagrams.parallel import local_threads

    if executor is not None:
        return _here_and_on(func, batches, executor, progress)
    if workers > 1:
        return run_campaign(func, batches, None, max_workers=min(workers, len(batches)),
                            progress=progress, description="identification experiment batches")
    with local_threads() as local:
        return run_campaign(func, batches, local, max_workers=1, progress=progress,
                            description="identification experiment batches")


def _here_and_on(func, batches: list, executor, progress):
    """The campaign of ``batches``: all but the first on ``executor`` (waited for on a thread),
    the first in this process meanwhile; one result, the batches in order."""
    from diagrams.campaign import CampaignResult, run_campaign
    from diagrams.parallel import local_threads

    if len(batches) == 1:
        with local_threads() as here:
            return run_campaign(func, batches, here, progress=progress,
                                description="identification experiment batches")
    with local_threads() as waiter, local_threads() as here:
        rest = waiter.submit(run_campaign, func, batches[1:], executor, progress=progress,
                             description="identification experiment batches")
        first = run_campaign(func, batches[:1], here, progress=False)
        rest = rest.result()
    failures = first.failures + [replace(f, index=f.index + 1) for f in rest.failures]
    return CampaignResult(first.results + rest.results, failures)
