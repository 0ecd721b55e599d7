"""``elastic-hinf reproduce``: the paper's Sections III-V end to end on the built-in arm.

Stages (each timed; the report prints the breakdown):

1. identification (Section III): the simulated closed-loop multisine campaign written as data
   files, read back, FRF + variance, grey-box fit per configuration, Delta_G and W_Delta;
2. design (Section IV-A): H_fb and preview H_ff per joint from the identified G_0 and W_Delta by
   the route of ``elastic-hinf design`` (structured H_fb tuned against the default spec on the
   identified configurations, verified), the controller file; the paper's four-block H_fb on the
   same W_Delta and on the FRF-based one, for Table I; the inversion-based PID R(z) tuned on the
   nominal model (Section V-A);
3. experiments (Section IV-B): experiment 1 with and without a 1 kg payload, experiment 2 (load
   drop), the Section V-C output step, both controllers;
4. Monte Carlo (Section V): Table II over the frequency-domain sets, Figs 11-12 over the
   time-domain sets, all seeded by ``seed``.

Every size, seed, configuration and experiment comes from one :class:`~diagrams.scenario.Scenario`
(default: the built-in one; ``elastic-hinf reproduce --scenario FILE``).

The controllers know only the identified model: the rigid parameters of the default arm (taken as
known from CAD and rigid identification, as in the paper) with the identified K, F_v, F_vm.
``Scenario.quick`` runs its ``quick_sizes`` (by default 3 configurations, 3 realizations, 20 + 4
Monte Carlo sets).
"""

from __future__ import annotations

import sys
import time
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from pathlib import Path

from design.analysis.spec import DesignSpec
from design.analysis.verification import verify_feedback
from design.control.controller_file import from_design, save_controllers
from design.control.pipeline import design_controllers
from design.control.structured_feedback import design_structured_controllers
from diagrams.campaign import run_batched_campaign, run_campaign
from diagrams.design_inputs import configuration_models
from diagrams.experiments import (
    load_drop_experiment,
    output_step_experiment,
    tracking_experiment,
)
from diagrams.identification.model import with_flexible
from diagrams.identification.pipeline import run_identification
from diagrams.load_drop_tradeoff import load_drop_tradeoff
from diagrams.monte_carlo.sensitivity import SensitivityStudy
from diagrams.monte_carlo.studies import TimeDomainStudy, table_ii, time_domain_summary
from diagrams.pid_tuning import pid_margins, tune_pid
from diagrams.scenario import Scenario
from systems.arm_parameters import ArmParameters, assist_arm
from systems.uncertain_parameters import sample_parameter_sets


@dataclass
class Timer:
    """Wall time per stage, s; with ``echo``, one line per finished stage on standard error."""

    stages: dict = field(default_factory=dict)
    echo: bool = False

    @contextmanager
    def stage(self, name: str):
        start = time.perf_counter()
        try:
            yield
        finally:
            self.stages[name] = time.perf_counter() - start
            if self.echo:
                print(f"reproduce: {name} done in {self.stages[name]:.1f} s", file=sys.stderr, flush=True)


@dataclass
class RunResults:
    """Everything the report needs (plain values and result objects)."""

    scenario: Scenario
    truth: ArmParameters
    estimate: ArmParameters
    model: object
    design: object
    design_four_block: object
    design_frf: object
    verification: object
    pid: object
    pid_margins: list
    tracking: dict
    load_drop: dict
    output_step: dict
    table2: object
    sensitivity_results: list
    frequency_failures: list
    time_outcomes: list
    time_failures: list
    time_summary: dict
    timer: Timer
    frequency_payloads: list = field(default_factory=list)
    """Tip payload (kg) of each frequency-domain set, in ``sensitivity_results`` order."""
    tradeoff: list = field(default_factory=list)
    """:class:`~diagrams.load_drop_tradeoff.TradeoffPoint` per decay bound (empty unless
    ``scenario.tradeoff``)."""


def estimated_arm(rigid: ArmParameters, model) -> ArmParameters:
    """The controllers' arm: known rigid parameters with the identified K, F_v, F_vm."""
    return with_flexible(rigid, model.nominal_parameters)


def design_bounds(model) -> tuple[list, list]:
    """(W_Delta of the design, the Section III-D diagnostic bound) of an identified model.

    The design uses ``model.w_delta`` as it is, like ``elastic-hinf design model.json``.
    """
    return model.w_delta, model.w_delta_frf


@dataclass(frozen=True)
class _Designs:
    """The controllers of the design stage and what the later stages reuse."""

    design: object
    verification: object
    four_block: object
    frf: object
    pid: object
    pid_margins: list
    models: list
    w_delta: list


def run_all(out_dir, scenario: Scenario | None = None, *, max_workers: int | None = None,
            progress: bool | None = None) -> RunResults:
    """Run every stage of ``scenario`` (default ``Scenario()``), writing data, model and controller
    files into ``out_dir``; ``max_workers`` worker processes (default: all cores), progress bars
    (default: only on a terminal). Neither changes a result."""
    scenario = Scenario() if scenario is None else scenario
    run = _Run(scenario, max_workers, progress)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    timer = Timer(echo=sys.stderr.isatty() if progress is None else bool(progress))
    truth = assist_arm()
    if truth.n != scenario.n:
        raise ValueError(f"the scenario has {scenario.n}-joint configurations, the built-in arm "
                         f"{truth.n} joints")
    with timer.stage("identification"):
        model = _identify(out, truth, run)
    estimate = estimated_arm(truth, model)
    with timer.stage("design"):
        d = _design(out, truth, estimate, model, scenario)
    with timer.stage("experiments"):
        tracking, load_drop, output_step = _experiments(d.design, d.pid, truth, estimate, scenario)
    tradeoff = []
    if scenario.tradeoff:
        with timer.stage("tradeoff"):
            tradeoff = load_drop_tradeoff(model.G0, d.w_delta, model.resonance_range_hz, d.models, truth,
                                          estimate, experiments=scenario.experiments)
    with timer.stage("monte_carlo_frequency"):
        sets, freq, t2 = _frequency_study(d.design, d.pid, estimate, run)
    with timer.stage("monte_carlo_time"):
        timed, summary = _time_study(d.design, d.pid, estimate, run)
    return RunResults(
        scenario,
        truth,
        estimate,
        model,
        d.design,
        d.four_block,
        d.frf,
        d.verification,
        d.pid,
        d.pid_margins,
        tracking,
        load_drop,
        output_step,
        t2,
        freq.results,
        freq.failures,
        timed.results,
        timed.failures,
        summary,
        timer,
        frequency_payloads=[p.payload for p in sets],
        tradeoff=tradeoff,
    )


@dataclass(frozen=True)
class _Run:
    """The scenario and how to execute it (neither option changes a result)."""

    scenario: Scenario
    max_workers: int | None
    progress: bool | None


def _identify(out: Path, truth: ArmParameters, run: _Run):
    """Stage 1: the identification campaign into ``out/data``, the model into ``out/model.json``."""
    s = run.scenario
    plan = s.excitation_plan()
    model = run_identification(
        out / "data",
        plant_params=truth,
        rigid=truth,
        configurations=s.identification_configurations,
        plan=plan,
        seed=s.seed,
        n_periods=s.periods,
        max_workers=run.max_workers,
        progress=run.progress,
    )
    model.save(out / "model.json")
    return model


def _design(out: Path, truth: ArmParameters, estimate: ArmParameters, model,
            scenario: Scenario) -> _Designs:
    """Stage 2: the structured design (verified, saved to ``out/design.json``), the four-block
    designs on both bounds and the inversion-based PID."""
    # the model's W_Delta, as `elastic-hinf design model.json` uses it; the Section III-D
    # diagnostic bound is designed too, for the report (docs/identification.md)
    w_delta, w_delta_frf = design_bounds(model)
    # the default route of `elastic-hinf design`: the structured H_fb tuned against the default
    # spec on the identified configurations (rigid model: the one identify held fixed)
    models = configuration_models(truth, model.configurations, model.configuration_parameters)
    design, _ = design_structured_controllers(
        model.G0, w_delta, model.resonance_range_hz, models, DesignSpec(),
        anticipation=scenario.anticipation, structure=scenario.structure,
    )
    verification = verify_feedback([j.feedback for j in design.joints], models, DesignSpec(),
                                   cross=design.law.cross_feedback)
    design_four_block = design_controllers(
        model.G0, w_delta, model.resonance_range_hz, anticipation=scenario.anticipation
    )
    design_frf = design_controllers(
        model.G0, w_delta_frf, model.resonance_range_hz, anticipation=scenario.anticipation
    )
    save_controllers(out / "design.json", from_design(design, nominal_configuration=model.configurations[0]))
    pid = tune_pid(estimate, design.sample_time)
    margins_pid = pid_margins(pid, estimate)
    return _Designs(design, verification, design_four_block, design_frf, pid, margins_pid, models, w_delta)


def _experiments(design, pid, truth: ArmParameters, estimate: ArmParameters,
                 scenario: Scenario) -> tuple[dict, dict, dict]:
    """Stage 3: experiment 1 (tracking), experiment 2 (load drop) and the output step, without and
    with the experiments' payload."""
    ex = scenario.experiments
    payloads = (0.0, ex.payload)
    # the paper's per-joint H_ff on the same H_fb, beside the coupled one
    compared = (("preview_hinf", design), ("inversion_based", pid))
    if design.coupled is not None:
        compared += (("preview_decentralized", replace(design, coupled=None)),)
    tracking = {
        (c, p): tracking_experiment(ctl, payload=p, plant_params=truth, estimate=estimate, experiments=ex)
        for c, ctl in compared
        for p in payloads
    }
    load_drop = {
        (c, p): load_drop_experiment(ctl, payload=p, plant_params=truth, estimate=estimate, experiments=ex)
        for c, ctl in (("preview_hinf", design), ("inversion_based", pid))
        for p in payloads
    }
    output_step = {
        c: output_step_experiment(ctl, plant_params=truth, estimate=estimate, experiments=ex)
        for c, ctl in (("preview_hinf", design), ("inversion_based", pid))
    }
    return tracking, load_drop, output_step


def _frequency_study(design, pid, estimate: ArmParameters, run: _Run):
    """Stage 4a: Table II over the frequency-domain sets; returns (sets, campaign, Table II)."""
    study = SensitivityStudy(design, pid, estimate)
    sets = sample_parameter_sets(estimate, run.scenario.frequency_sets, seed=run.scenario.seed)
    with ThreadPoolExecutor(1) as ex:  # ~15 ms per set: worker start-up would cost more
        freq = run_campaign(
            study.evaluate, sets, ex, progress=run.progress, description="Table II sets"
        )
    t2 = table_ii(freq.succeeded, failed=len(freq.failures))
    return sets, freq, t2


def _time_study(design, pid, estimate: ArmParameters, run: _Run):
    """Stage 4b: the nonlinear simulations over the time-domain sets; returns (campaign, summary)."""
    tstudy = TimeDomainStudy(design, pid, estimate, experiments=run.scenario.experiments)
    tsets = sample_parameter_sets(estimate, run.scenario.time_sets, seed=run.scenario.seed)
    timed = run_batched_campaign(  # one batched simulation per worker
        tstudy.batch,
        tsets,
        max_workers=run.max_workers,
        progress=run.progress,
        description="time-domain set batches",
    )
    summary = time_domain_summary(timed.succeeded) if timed.succeeded else {}
    return timed, summary


def reproduce(out_dir, scenario: Scenario | None = None, *, max_workers: int | None = None,
              progress: bool | None = None) -> Path:
    """Run everything (:func:`run_all`) and write ``out_dir/report.md`` with figures, tables and
    artifacts."""
    from diagrams.report import write_report

    start = time.perf_counter()
    results = run_all(out_dir, scenario, max_workers=max_workers, progress=progress)
    return write_report(out_dir, results, time.perf_counter() - start)
