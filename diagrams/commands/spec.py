"""``elastic-hinf spec --out spec.json``: the default design spec as JSON, to edit for your robot.

The file is what ``elastic-hinf design --spec`` reads (:class:`design.analysis.spec.DesignSpec`): the
paper's Table I at the nominal configuration, a balanced disk margin at every configuration, a
decay rate of the MIMO loop's poles (2 1/s, with 2.5 1/s as a soft goal the search seeks once
the rest is met) and a step-rejection time. ``--spread`` turns on the spread
item at the Section V-A spread (:meth:`DesignSpec.with_spread_item`): Table II's bounds on the
MIMO loop with an unknown payload up to 3 kg and K, F_v, F_vm within +/-30 %.
"""

from __future__ import annotations

from design.analysis.spec import DesignSpec
from diagrams.outputs import add_file_command, save_file


def register(sub) -> None:
    p = add_file_command(sub, "spec", "write the default design spec (JSON) to edit", "spec file to write")
    p.add_argument("--spread", action="store_true",
                   help="turn on the spread item (Table II's bounds; payload up to 3 kg, "
                        "K, F_v, F_vm +/-30 %%)")
    p.set_defaults(func=run)


def run(args) -> int:
    spec = DesignSpec().with_spread_item() if args.spread else DesignSpec()
    what = "the default design spec with the spread item on" if args.spread else "the default design spec"
    save_file(args.out, spec.save, what, force=args.force)
    return 0
