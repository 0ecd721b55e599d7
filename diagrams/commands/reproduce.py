"""``elastic-hinf reproduce --out DIR [--scenario FILE] [--spec FILE] [--quick] [--seed S] [--sets N]
[--structure coupled|decentralized] [--tradeoff]``: the whole paper on the built-in arm.

The run is a :class:`diagrams.scenario.Scenario`: the file of ``--scenario`` (``elastic-hinf
scenario`` writes the default one) or the built-in default; the other options, when given, replace
its values."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from design.control.law import STRUCTURES
from diagrams.inputs import load_input
from diagrams.outputs import add_force_option, check_output_folder, staged_folder


def register(sub) -> None:
    p = sub.add_parser("reproduce", help="identification, design, experiments and Monte Carlo, as a report")
    p.add_argument("--out", required=True, type=Path, help="output folder (report.md, figures/, tables/)")
    p.add_argument("--scenario", type=Path, default=None,
                   help="scenario JSON (default: the built-in one; see 'elastic-hinf scenario')")
    p.add_argument("--spec", type=Path, default=None,
                   help="design spec JSON the structured H_fb is tuned and verified against (default: the "
                        "scenario's, the default spec; see 'elastic-hinf spec', e.g. --spread)")
    p.add_argument("--quick", action="store_true",
                   help="the scenario's quick sizes: fewer configurations, realizations and sets")
    p.add_argument("--seed", type=int, default=None,
                   help="seed of noise, phases and Monte Carlo sets (>= 0; default: the scenario's, 0)")
    p.add_argument("--workers", type=int, default=None, help="worker processes (default: all cores)")
    p.add_argument("--sets", type=int, default=None,
                   help="time-domain Monte Carlo sets (default: the scenario's, 20 or 4 with --quick; run "
                        "in batches)")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.add_argument("--structure", choices=STRUCTURES, default=None,
                   help="preview H_ff: 'coupled' (n x n on the full G_0; the default scenario's) or "
                        "'decentralized' (the paper's per-joint H_ff)")
    p.add_argument("--tradeoff", action="store_true",
                   help="also design one H_fb per decay bound and show the load drop against the margins "
                        "(10-100 s per design; 'elastic-hinf tradeoff' runs it on any model)")
    add_force_option(p)
    p.set_defaults(func=run)


MAX_SIZES = {"realizations": 100, "frequency_sets": 100_000, "time_sets": 10_000}
"""Largest sizes a run accepts (the default study: 6 realizations, 100 + 20 sets; a time set is a
few seconds of nonlinear simulation): ``--sets 1000000000`` or a scenario's ``realizations`` of 1e9
ran without end."""


def check_scenario_budget(scenario, source: str) -> None:
    """``ValueError`` naming ``source`` and the field when the run of ``scenario`` would not end:
    sizes above :data:`MAX_SIZES`, identification experiments of more than
    :data:`diagrams.identification.options.MAX_EXPERIMENT_SAMPLES` samples (``periods`` 1e9 once ended in
    "MemoryError: Unable to allocate 59.6 TiB"), experiments 1-3 longer than a simulation
    accepts. Checked before any work."""
    from dataclasses import fields

    from design.identification.excitation import ExcitationPlan
    from diagrams.identification.options import MAX_EXPERIMENT_SAMPLES
    from diagrams.loops.closed_loop import check_duration

    key = "quick_sizes" if scenario.quick else "sizes"
    for name, cap in MAX_SIZES.items():
        if getattr(scenario, name) > cap:
            raise ValueError(f"{source}: {key}.{name} {getattr(scenario, name)} is more than the {cap} a run "
                             "accepts")
    try:  # the plan reproduce's identification builds (its message names no file)
        ExcitationPlan(n_joints=scenario.n, sample_time=scenario.sample_time,
                       n_realizations=scenario.realizations, seed=scenario.seed)
    except ValueError as err:
        raise ValueError(f"{source}: sample_time {scenario.sample_time:g} s: the identification "
                         f"multisine: {err}") from None
    period = next(f.default for f in fields(ExcitationPlan) if f.name == "period_samples")
    if scenario.periods * period > MAX_EXPERIMENT_SAMPLES:
        raise ValueError(f"{source}: periods {scenario.periods} x {period} samples is more than the "
                         f"{MAX_EXPERIMENT_SAMPLES} samples an identification experiment accepts")
    ex = scenario.experiments
    for name in ("tracking", "load_drop", "output_step"):
        check_duration(getattr(ex, name).duration, scenario.sample_time,
                       f"{source}: experiments.{name}.duration")


def scenario_from_args(args):
    """The scenario of ``--scenario`` (or the default) with the options given on the command line."""
    from diagrams.scenario import Scenario

    if args.seed is not None and args.seed < 0:
        raise ValueError(f"--seed must be >= 0, got {args.seed}")
    if args.sets is not None and args.sets < 1:
        raise ValueError(f"--sets must be >= 1, got {args.sets}")
    if args.sets is not None and args.sets > MAX_SIZES["time_sets"]:
        raise ValueError(f"--sets {args.sets} is more than the {MAX_SIZES['time_sets']} a run accepts")
    scenario = Scenario() if args.scenario is None else load_input(Scenario.load, args.scenario, "--scenario")
    from systems.arm_parameters import assist_arm

    if scenario.n != assist_arm().n:  # before the budget check, which would trip on a plan's sizes
        raise ValueError(f"--scenario {args.scenario}: {scenario.n}-joint configurations; reproduce runs "
                         f"the built-in arm, {assist_arm().n} joints")
    from design.analysis.spec import DesignSpec

    given = {"quick": True if args.quick else None, "seed": args.seed, "structure": args.structure,
             "tradeoff": True if args.tradeoff else None,
             "spec": None if args.spec is None else load_input(DesignSpec.load, args.spec, "--spec")}
    scenario = replace(scenario, **{k: v for k, v in given.items() if v is not None})
    scenario = scenario if args.sets is None else scenario.with_time_sets(args.sets)
    check_scenario_budget(scenario, f"--scenario {args.scenario}" if args.scenario else "the scenario")
    return scenario


def run(args) -> int:
    from diagrams.reproduce import reproduce

    if args.workers is not None and args.workers < 1:
        raise ValueError(f"--workers must be >= 1, got {args.workers}")
    check_output_folder(args.out, inputs=[args.scenario, args.spec], force=args.force)
    scenario = scenario_from_args(args)
    with staged_folder(args.out, last=("report.md",)) as out:
        path = reproduce(out, scenario, max_workers=args.workers, progress=False if args.quiet else None)
    print(f"wrote {args.out / path.relative_to(out)}")
    return 0
