"""``elastic-hinf spec --out spec.json``: the default design spec as JSON, to edit for your robot.

The file is what ``elastic-hinf design --spec`` reads (:class:`design.analysis.spec.DesignSpec`): the
paper's Table I at the nominal configuration, a balanced disk margin at every configuration, a
decay rate of the MIMO loop's poles and a step-rejection time.
"""

from __future__ import annotations

from pathlib import Path

from design.analysis.spec import DesignSpec
from diagrams.outputs import add_force_option, check_output_file, staged_file


def register(sub) -> None:
    p = sub.add_parser("spec", help="write the default design spec (JSON) to edit")
    p.add_argument("--out", required=True, type=Path, help="spec file to write")
    add_force_option(p)
    p.set_defaults(func=run)


def run(args) -> int:
    check_output_file(args.out, force=args.force)
    with staged_file(args.out) as tmp:
        DesignSpec().save(tmp)
    print(f"wrote the default design spec to {args.out}")
    return 0
