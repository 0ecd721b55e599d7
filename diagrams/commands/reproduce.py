"""``elastic-hinf reproduce --out DIR [--scenario FILE] [--quick] [--seed S] [--sets N]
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


def scenario_from_args(args):
    """The scenario of ``--scenario`` (or the default) with the options given on the command line."""
    from diagrams.scenario import Scenario

    if args.seed is not None and args.seed < 0:
        raise ValueError(f"--seed must be >= 0, got {args.seed}")
    if args.sets is not None and args.sets < 1:
        raise ValueError(f"--sets must be >= 1, got {args.sets}")
    scenario = Scenario() if args.scenario is None else load_input(Scenario.load, args.scenario, "--scenario")
    given = {"quick": True if args.quick else None, "seed": args.seed, "structure": args.structure,
             "tradeoff": True if args.tradeoff else None}
    scenario = replace(scenario, **{k: v for k, v in given.items() if v is not None})
    return scenario if args.sets is None else scenario.with_time_sets(args.sets)


def run(args) -> int:
    from diagrams.reproduce import reproduce

    if args.workers is not None and args.workers < 1:
        raise ValueError(f"--workers must be >= 1, got {args.workers}")
    check_output_folder(args.out, inputs=[args.scenario], force=args.force)
    scenario = scenario_from_args(args)
    with staged_folder(args.out, last=("report.md",)) as out:
        path = reproduce(out, scenario, max_workers=args.workers, progress=False if args.quiet else None)
    print(f"wrote {args.out / path.relative_to(out)}")
    return 0
