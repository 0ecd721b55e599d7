"""``elastic-hinf spec --out spec.json``: the default design spec as JSON, to edit for your robot.

The file is what ``elastic-hinf design --spec`` reads (:class:`design.spec.DesignSpec`): the
paper's Table I at the nominal configuration, a balanced disk margin at every configuration, a
decay rate of the MIMO loop's poles and a step-rejection time.
"""

from __future__ import annotations

from pathlib import Path

from design.spec import DesignSpec


def register(sub) -> None:
    p = sub.add_parser("spec", help="write the default design spec (JSON) to edit")
    p.add_argument("--out", required=True, type=Path, help="spec file to write")
    p.set_defaults(func=run)


def run(args) -> int:
    args.out.parent.mkdir(parents=True, exist_ok=True)
    DesignSpec().save(args.out)
    print(f"wrote the default design spec to {args.out}")
    return 0
