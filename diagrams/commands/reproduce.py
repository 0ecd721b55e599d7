"""``elastic-hinf reproduce --out DIR [--quick] [--seed S] [--sets N] [--structure coupled|decentralized]
[--tradeoff]``:
the whole paper on the built-in arm."""

from __future__ import annotations

from pathlib import Path

from design.control.law import STRUCTURES
from diagrams.outputs import add_force_option, check_output_folder, staged_folder


def register(sub) -> None:
    p = sub.add_parser("reproduce", help="identification, design, experiments and Monte Carlo, as a report")
    p.add_argument("--out", required=True, type=Path, help="output folder (report.md, figures/, tables/)")
    p.add_argument("--quick", action="store_true", help="fewer configurations, realizations and sets")
    p.add_argument("--seed", type=int, default=0, help="seed of noise, phases and Monte Carlo sets (>= 0)")
    p.add_argument("--workers", type=int, default=None, help="worker processes (default: all cores)")
    p.add_argument("--sets", type=int, default=None,
                   help="time-domain Monte Carlo sets (default 20, 4 with --quick; run in batches)")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.add_argument("--structure", choices=STRUCTURES, default="coupled",
                   help="preview H_ff: 'coupled' (n x n on the full G_0, default) or 'decentralized' (the "
                        "paper's per-joint H_ff)")
    p.add_argument("--tradeoff", action="store_true",
                   help="also design one H_fb per decay bound and show the load drop against the margins "
                        "(10-100 s per design; 'elastic-hinf tradeoff' runs it on any model)")
    add_force_option(p)
    p.set_defaults(func=run)


def run(args) -> int:
    from diagrams.reproduce import ReproduceSettings, reproduce

    if args.seed < 0:
        raise ValueError(f"--seed must be >= 0, got {args.seed}")
    if args.workers is not None and args.workers < 1:
        raise ValueError(f"--workers must be >= 1, got {args.workers}")
    if args.sets is not None and args.sets < 1:
        raise ValueError(f"--sets must be >= 1, got {args.sets}")
    check_output_folder(args.out, force=args.force)
    settings = ReproduceSettings(quick=args.quick, seed=args.seed, max_workers=args.workers,
                                 progress=False if args.quiet else None, structure=args.structure,
                                 tradeoff=args.tradeoff, sets=args.sets)
    with staged_folder(args.out, last=("report.md",)) as out:
        path = reproduce(out, settings)
    print(f"wrote {args.out / path.relative_to(out)}")
    return 0
