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

Independent work of these stages runs side by side on one pool of worker processes
(:class:`diagrams.parallel.Jobs`, see :func:`run_all`): the results are those of one process
running everything in order, bit for bit (``--workers 1`` does that).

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
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from pathlib import Path

from design.analysis.verification import verify_feedback
from design.control.controller_file import from_design, save_controllers
from design.control.pipeline import design_controllers
from design.control.structured_feedback import design_structured_controllers
from design.control.weights import DesignConfig, default_config
from diagrams.campaign import CampaignResult, run_batched_campaign
from diagrams.design_inputs import (
    configuration_models,
    identified_spread_models,
    identified_tracking_payload_model,
)
from diagrams.experiments import (
    load_drop_experiment,
    output_step_experiment,
    tracking_experiment,
)
from diagrams.identification.model import with_flexible
from diagrams.identification.pipeline import run_identification
from diagrams.load_drop_tradeoff import load_drop_tradeoff
from diagrams.monte_carlo.sensitivity import SensitivityStudy
from diagrams.monte_carlo.studies import TimeDomainStudy, join_outcomes, table_ii, time_domain_summary
from diagrams.parallel import Jobs, local_first_map, local_threads
from diagrams.pid_tuning import pid_margins, tune_pid
from diagrams.scenario import Scenario
from diagrams.search_progress import search_progress
from systems.arm_parameters import ArmParameters, assist_arm
from systems.uncertain_parameters import sample_parameter_sets


@dataclass
class Timer:
    """Wall time per stage, s; with ``echo``, one line per finished stage on standard error and,
    when ``expected`` names the run's stages, a tqdm bar over them (the stages' own bars, where
    they have one, run inside it)."""

    stages: dict = field(default_factory=dict)
    echo: bool = False
    expected: tuple = ()
    _bar: object = field(default=None, repr=False)

    def __post_init__(self):
        if self.echo and self.expected:
            from tqdm import tqdm

            self._bar = tqdm(total=len(self.expected), desc="reproduce stages", unit="stage", file=sys.stderr)

    def close(self) -> None:
        """Close the stage bar, if any."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None

    @contextmanager
    def stage(self, name: str):
        start = time.perf_counter()
        try:
            yield
        finally:
            self.record(name, time.perf_counter() - start)

    def record(self, name: str, seconds: float) -> None:
        """A stage timed elsewhere (one that ran beside others)."""
        self.stages[name] = seconds
        if self.echo:
            line = f"reproduce: {name} done in {seconds:.1f} s"
            if self._bar is None:
                print(line, file=sys.stderr, flush=True)
            else:
                self._bar.write(line, file=sys.stderr)
                self._bar.update(1)


def _timed(fn, /, *args):
    """``(fn(*args), its wall time in s)``."""
    start = time.perf_counter()
    out = fn(*args)
    return out, time.perf_counter() - start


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
    table2_paper_route: object = None
    """Table II of the paper's route (four-block H_fb, per-joint H_ff: ``design_four_block``) on
    the same sets; its ``preview_hinf`` row (None when every set failed)."""
    report_lines: dict = field(default_factory=dict)
    """Report sections already written (their figures and tables are in the output folder):
    section function name -> its lines (:data:`EARLY_SECTIONS`, rendered beside the design)."""


def estimated_arm(rigid: ArmParameters, model) -> ArmParameters:
    """The controllers' arm: known rigid parameters with the identified K, F_v, F_vm."""
    return with_flexible(rigid, model.nominal_parameters)


def design_bounds(model) -> tuple[list, list]:
    """(W_Delta of the design, the Section III-D diagnostic bound) of an identified model.

    The design uses ``model.w_delta`` as it is, like ``elastic-hinf design model.json``.
    """
    return model.w_delta, model.w_delta_frf


def run_all(out_dir, scenario: Scenario | None = None, *, max_workers: int | None = None,
            progress: bool | None = None) -> RunResults:
    """Run every stage of ``scenario`` (default ``Scenario()``), writing data, model and controller
    files into ``out_dir``; ``max_workers`` worker processes (default: all cores), progress bars
    (default: only on a terminal). Neither changes a result.

    Independent work runs side by side on one pool of worker processes (:class:`Jobs`): the
    identification batches and fits; the structured design's independent pieces (its per-joint
    searches, the per-joint H_ff, the coupled H_ff's order candidates) and beside it, the
    four-block designs and the whole inversion-based route (PID tuning, its experiments and its
    time-domain sets) and the report sections that need only the model; beside the preview
    experiments, Table II and the
    preview time-domain sets. The identification, design and experiments stage times are this
    process's; the Monte Carlo stages' are their own spans, which overlap the experiments. With
    one worker (``max_workers=1`` or one CPU) everything runs in this process, one piece after the
    other."""
    scenario = Scenario() if scenario is None else scenario
    run = _Run(scenario, max_workers, progress)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    stages = ("identification", "design", "experiments", *(("tradeoff",) if scenario.tradeoff else ()),
              "monte_carlo_frequency", "monte_carlo_time")
    timer = Timer(echo=sys.stderr.isatty() if progress is None else bool(progress), expected=stages)
    truth = assist_arm()
    if truth.n != scenario.n:
        raise ValueError(f"the scenario has {scenario.n}-joint configurations, the built-in arm "
                         f"{truth.n} joints")
    with Jobs(max_workers) as jobs:
        with timer.stage("identification"):
            model = _identify(out, truth, run, jobs)
        estimate = estimated_arm(truth, model)
        fsets = sample_parameter_sets(estimate, scenario.frequency_sets, seed=scenario.seed)
        tsets = sample_parameter_sets(estimate, scenario.time_sets, seed=scenario.seed)
        with timer.stage("design"):
            d = _design(out, truth, estimate, model, run, jobs, fsets, tsets)
        # Table II's sets and the preview half of the time-domain sets run in the workers while
        # this process runs the preview experiments; their stage times are their own spans
        timed_preview = jobs.background(_timed, _time_study, d.design, None, estimate, tsets,
                                        scenario.experiments, ("preview_hinf",), jobs, progress)
        frequency = jobs.background(_timed, _frequency_study, d.design, d.four_block, d.pid, estimate, fsets,
                                    d.inversion.plant_sides, run, jobs)
        with timer.stage("experiments"):
            tracking, load_drop, output_step = _experiments(d.design, d.inversion, truth, estimate, scenario,
                                                            jobs)
        tradeoff = []
        if scenario.tradeoff:
            with timer.stage("tradeoff"):
                tradeoff = load_drop_tradeoff(model.G0, d.w_delta, model.resonance_range_hz, d.models, truth,
                                              estimate, spec=scenario.spec, experiments=scenario.experiments,
                                              spread=d.spread, config=design_config_at(model))
        (freq, t2, t2_paper), seconds = frequency.result()
        timer.record("monte_carlo_frequency", seconds)
        timed, seconds = timed_preview.result()
        timed = _join_campaigns(d.inversion.timed, timed)
        summary = time_domain_summary(timed.succeeded) if timed.succeeded else {}
        timer.record("monte_carlo_time", seconds)
    timer.close()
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
        frequency_payloads=[p.payload for p in fsets],
        tradeoff=tradeoff,
        report_lines=d.report_lines,
        table2_paper_route=t2_paper,
    )


@dataclass(frozen=True)
class _Run:
    """The scenario and how to execute it (neither option changes a result)."""

    scenario: Scenario
    max_workers: int | None
    progress: bool | None


def _identify(out: Path, truth: ArmParameters, run: _Run, jobs: Jobs):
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
        max_workers=jobs.workers,
        progress=run.progress,
        executor=jobs.executor,
    )
    # ``out`` is the run's staging folder, renamed at the end: record the data where it will be,
    # beside model.json (relative), not the staging path
    model = replace(model, metadata={**model.metadata, "data_folder": "data"})
    model.save(out / "model.json")
    return model


@dataclass(frozen=True)
class _Inversion:
    """The inversion-based route, computed beside the preview design: R(z), its Table I margins,
    its experiments (keyed as in :func:`_experiments`), its half of the time-domain sets and the
    plant side of each frequency-domain set (:meth:`SensitivityStudy.plant_side`)."""

    pid: object
    margins: list
    tracking: dict
    load_drop: dict
    output_step: dict
    timed: object
    plant_sides: list


def _inversion_route(estimate: ArmParameters, sample_time: float, truth: ArmParameters, scenario: Scenario,
                     fsets, tsets) -> _Inversion:
    """The inversion-based PID R(z) tuned on the nominal model (Section V-A), its margins, its
    experiments, its time-domain sets (one batch) and the frequency-domain sets' plant sides:
    everything that does not need H_fb."""
    ex = scenario.experiments
    pid = tune_pid(estimate, sample_time)
    margins = pid_margins(pid, estimate)
    payloads = (0.0, ex.payload)
    c = "inversion_based"
    tracking = {(c, p): tracking_experiment(pid, payload=p, plant_params=truth, estimate=estimate,
                                            experiments=ex)
                for p in payloads}
    load_drop = {(c, p): load_drop_experiment(pid, payload=p, plant_params=truth, estimate=estimate,
                                              experiments=ex)
                 for p in payloads}
    output_step = {c: output_step_experiment(pid, plant_params=truth, estimate=estimate, experiments=ex)}
    timed = _time_study(None, pid, estimate, tsets, ex, (c,))
    plant_sides = SensitivityStudy(None, pid, estimate).plant_batch(fsets)
    return _Inversion(pid, margins, tracking, load_drop, output_step, timed, plant_sides)


def design_config_at(model) -> DesignConfig:
    """The default weights at the identified model's sample time (s): every design of the run is
    at the rate the identification data were taken at, the scenario's Ts."""
    return replace(default_config(model.G0.ninputs), sample_time=model.sample_time)


@dataclass(frozen=True)
class RouteFailure:
    """The paper's four-block route could not be designed on the run's model: ``reason``, the
    synthesis pipeline's message (its hand-tuned weights leave no margin: on some identified
    models the synthesized H_fb has no real integral pole to isolate)."""

    reason: str


def paper_route_design(G0, w_delta, resonance_range_hz, config: DesignConfig, anticipation: int):
    """The paper's four-block H_fb and per-joint H_ff (:func:`design_controllers`), or a
    :class:`RouteFailure` when the pipeline refuses the synthesized controllers (ValueError): the
    paper's route is a comparison, and the run goes on without it."""
    try:
        return design_controllers(G0, w_delta, resonance_range_hz, config, anticipation=anticipation)
    except ValueError as err:
        return RouteFailure(str(err))


def _four_block_designs(G0, w_delta, w_delta_frf, resonance_range_hz, anticipation: int,
                        config: DesignConfig) -> tuple:
    """The paper's four-block route (:func:`paper_route_design`) on the design's W_Delta and on the
    FRF-based one, with the weights ``config`` (at the run's sample time)."""
    return (paper_route_design(G0, w_delta, resonance_range_hz, config, anticipation),
            paper_route_design(G0, w_delta_frf, resonance_range_hz, config, anticipation))


EARLY_SECTIONS = ("arm_section", "identification_section")
"""The report sections (of :data:`diagrams.report.SECTIONS`) that need only the scenario, the arms
and the identified model: written beside the design."""


def _early_report(out: Path, scenario: Scenario, truth: ArmParameters, estimate: ArmParameters,
                  model) -> dict:
    """The :data:`EARLY_SECTIONS` of the report, their figures and tables written into ``out``;
    the results they do not read are None."""
    from diagrams.report import SECTIONS

    r = RunResults(scenario, truth, estimate, model, *[None] * 15, timer=None)
    figs, tabs = out / "figures", out / "tables"
    figs.mkdir(parents=True, exist_ok=True)
    tabs.mkdir(parents=True, exist_ok=True)
    return {f.__name__: f(r, figs, tabs) for f in SECTIONS if f.__name__ in EARLY_SECTIONS}


def _side_of_design(G0, w_delta, w_delta_frf, resonance_range_hz, estimate, sample_time, truth, scenario,
                    fsets, tsets, out: Path, model) -> tuple:
    """What the design stage hands to one worker, one after the other (so the structured design
    keeps a core): :func:`_four_block_designs`, :func:`_inversion_route`, :func:`_early_report`."""
    config = replace(default_config(G0.ninputs), sample_time=sample_time)
    four_block = _four_block_designs(G0, w_delta, w_delta_frf, resonance_range_hz, scenario.anticipation,
                                     config)
    inversion = _inversion_route(estimate, sample_time, truth, scenario, fsets, tsets)
    return four_block, inversion, _early_report(out, scenario, truth, estimate, model)


@dataclass(frozen=True)
class _Designs:
    """The controllers of the design stage and what the later stages reuse."""

    design: object
    verification: object
    four_block: object
    frf: object
    inversion: _Inversion
    models: list
    w_delta: list
    report_lines: dict
    spread: list = ()

    @property
    def pid(self):
        return self.inversion.pid

    @property
    def pid_margins(self) -> list:
        return self.inversion.margins


def _design(out: Path, truth: ArmParameters, estimate: ArmParameters, model, run: _Run, jobs: Jobs, fsets,
            tsets) -> _Designs:
    """Stage 2: the structured design (verified, saved to ``out/design.json``), its independent
    pieces on the workers of ``jobs`` too, with a progress bar of its search
    (:func:`~diagrams.search_progress.search_progress`); beside it, the four-block designs on both
    bounds and the inversion-based route (:func:`_side_of_design`)."""
    scenario = run.scenario
    # the model's W_Delta, as `elastic-hinf design model.json` uses it; the Section III-D
    # diagnostic bound is designed too, for the report (docs/identification.md)
    w_delta, w_delta_frf = design_bounds(model)
    # every design of the run at the identified model's sample time (the scenario's Ts)
    config = design_config_at(model)
    ts = config.sample_time
    side = jobs.submit(_side_of_design, model.G0, w_delta, w_delta_frf, model.resonance_range_hz, estimate,
                       ts, truth, scenario, fsets, tsets, out, model)
    # the default route of `elastic-hinf design`: the structured H_fb tuned against the scenario's
    # spec (the default one unless `--spec`) on the identified configurations (rigid model: the one
    # identify held fixed)
    spec = scenario.spec
    models = configuration_models(truth, model.configurations, model.configuration_parameters)
    spread = identified_spread_models(truth, model.configurations, model.configuration_parameters, spec)
    payload = identified_tracking_payload_model(truth, model.configurations, model.configuration_parameters,
                                                spec)
    with search_progress(run.progress) as bar:
        design, _ = design_structured_controllers(
            model.G0, w_delta, model.resonance_range_hz, models, spec, config,
            anticipation=scenario.anticipation, structure=scenario.structure, spread=spread, payload=payload,
            parallel_map=local_first_map(jobs.executor), progress=bar,
        )
    if design.sample_time != ts or ts != scenario.sample_time:  # pragma: no cover - by construction
        raise RuntimeError(f"the design's Ts {design.sample_time} s is not the PID's {ts} s or the "
                           f"scenario's {scenario.sample_time} s")
    verification = verify_feedback([j.feedback for j in design.joints], models, spec,
                                   cross=design.law.cross_feedback, spread=spread, payload=payload)
    save_controllers(out / "design.json", from_design(design, nominal_configuration=model.configurations[0],
                                                      rigid_model=truth.to_dict(),
                                                      estimated_arm=estimate.to_dict()))
    (design_four_block, design_frf), inversion, report_lines = side.result()
    return _Designs(design, verification, design_four_block, design_frf, inversion, models, w_delta,
                    report_lines, spread)


def _experiments(design, inversion: _Inversion, truth: ArmParameters, estimate: ArmParameters,
                 scenario: Scenario, jobs: Jobs) -> tuple[dict, dict, dict]:
    """Stage 3: experiment 1 (tracking), experiment 2 (load drop) and the output step, without and
    with the experiments' payload; the inversion-based loop's runs come from ``inversion``, the
    per-joint H_ff's tracking runs from the workers of ``jobs``."""
    ex = scenario.experiments
    payloads = (0.0, ex.payload)
    # the paper's per-joint H_ff on the same H_fb, beside the coupled one; a loop runs its
    # design's law, which pickles
    compared = (("preview_hinf", design), ("inversion_based", None))
    aside = {}
    if design.coupled is not None:
        per_joint = replace(design, coupled=None).law
        compared += (("preview_decentralized", per_joint),)
        aside = {("preview_decentralized", p): jobs.submit(
            tracking_experiment, per_joint, payload=p, plant_params=truth, estimate=estimate, experiments=ex)
            for p in payloads}

    def track(c, ctl, p):
        if c == "inversion_based":
            return inversion.tracking[(c, p)]
        if (c, p) in aside:
            return aside[(c, p)].result()
        return tracking_experiment(ctl, payload=p, plant_params=truth, estimate=estimate, experiments=ex)

    tracking = {(c, p): track(c, ctl, p) for c, ctl in compared for p in payloads}
    load_drop = {
        ("preview_hinf", p): load_drop_experiment(design, payload=p, plant_params=truth, estimate=estimate,
                                                  experiments=ex)
        for p in payloads
    }
    load_drop |= inversion.load_drop
    output_step = {"preview_hinf": output_step_experiment(design, plant_params=truth, estimate=estimate,
                                                          experiments=ex)}
    output_step |= inversion.output_step
    return tracking, load_drop, output_step


def _combine(design, pid, estimate: ArmParameters, plant_sides, run: _Run, jobs: Jobs) -> CampaignResult:
    """Eqs (28)-(31) of ``design`` on every set's plant side, one batch per worker of ``jobs`` (one
    worker: one batch here)."""
    study = SensitivityStudy(design, pid, estimate)
    if jobs.parallel:  # a few ms per set: one task per set would unpickle the study per set
        return run_batched_campaign(study.combine_batch, plant_sides, jobs.executor, max_workers=jobs.workers,
                                    progress=run.progress, description="Table II set batches")
    with local_threads() as local:
        return run_batched_campaign(study.combine_batch, plant_sides, local, batch_size=len(plant_sides),
                                    progress=False)


def _frequency_study(design, paper_route, pid, estimate: ArmParameters, fsets, plant_sides, run: _Run,
                     jobs: Jobs):
    """Stage 4a: Table II over the frequency-domain sets ``fsets`` from their plant sides (computed
    beside the design); returns (campaign, Table II, Table II of ``paper_route``), each failure
    naming its set. ``paper_route`` is the paper's four-block H_fb with its per-joint H_ff on the
    same sets (its ``preview_hinf`` row; about 1.6 s of one core for 100 sets), None when that
    route could not be designed (:class:`RouteFailure`)."""
    done = _combine(design, pid, estimate, plant_sides, run, jobs)
    freq = CampaignResult(done.results, [replace(f, item=repr(fsets[f.index])) for f in done.failures])
    t2 = table_ii(freq.succeeded, failed=len(freq.failures))
    t2_paper = None
    if not isinstance(paper_route, RouteFailure):
        paper = _combine(paper_route, pid, estimate, plant_sides, run, jobs)
        t2_paper = table_ii(paper.succeeded, failed=len(paper.failures)) if paper.succeeded else None
    return freq, t2, t2_paper


def _time_study(design, pid, estimate: ArmParameters, tsets, experiments, methods, jobs: Jobs | None = None,
                progress: bool | None = False):
    """Stage 4b: the nonlinear simulations of ``methods`` over the time-domain sets ``tsets``, one
    batched simulation per worker of ``jobs`` (None or one worker: one batch here); returns the
    campaign."""
    tstudy = TimeDomainStudy(design, pid, estimate, experiments=experiments, methods=methods)
    if jobs is None or not jobs.parallel:
        with local_threads() as local:
            return run_batched_campaign(tstudy.batch, tsets, local, batch_size=len(tsets), progress=False)
    return run_batched_campaign(  # one batched simulation per worker
        tstudy.batch,
        tsets,
        jobs.executor,
        max_workers=jobs.workers,
        progress=progress,
        description="time-domain set batches",
    )


def _join_campaigns(first: CampaignResult, second: CampaignResult) -> CampaignResult:
    """The time-domain campaign over both methods from the campaigns of the inversion-based
    (``first``) and the preview (``second``) loops: per set, the first failure in method order or
    the joined outcome (:func:`~diagrams.monte_carlo.studies.join_outcomes`)."""
    failed = {f.index: f for f in second.failures} | {f.index: f for f in first.failures}
    results = [None if k in failed else join_outcomes([a, b])
               for k, (a, b) in enumerate(zip(first.results, second.results, strict=True))]
    return CampaignResult(results, sorted(failed.values(), key=lambda f: f.index))


def reproduce(out_dir, scenario: Scenario | None = None, *, max_workers: int | None = None,
              progress: bool | None = None) -> Path:
    """Run everything (:func:`run_all`) and write ``out_dir/report.md`` with figures, tables and
    artifacts."""
    from diagrams.report import write_report

    start = time.perf_counter()
    results = run_all(out_dir, scenario, max_workers=max_workers, progress=progress)
    return write_report(out_dir, results, time.perf_counter() - start)
