"""``elastic-hinf scenario --out scenario.json``: the default scenario as JSON, to edit and run with
``elastic-hinf reproduce --scenario``.

The file is :class:`diagrams.scenario.Scenario`: sample time, Na, the identification
configurations, the campaign and Monte Carlo sizes (full and ``--quick``), the seed, the design
structure and experiments 1-3.
"""

from __future__ import annotations

from pathlib import Path

from diagrams.outputs import add_force_option, check_output_file, staged_file


def register(sub) -> None:
    p = sub.add_parser("scenario", help="write the default scenario of 'reproduce' (JSON) to edit")
    p.add_argument("--out", required=True, type=Path, help="scenario file to write")
    add_force_option(p)
    p.set_defaults(func=run)


def run(args) -> int:
    from diagrams.scenario import Scenario

    check_output_file(args.out, force=args.force)
    with staged_file(args.out) as tmp:
        Scenario().save(tmp)
    print(f"wrote the default scenario to {args.out}")
    return 0
