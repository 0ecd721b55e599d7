"""``elastic-hinf spec --out spec.json``: the default design spec as JSON, to edit for your robot.

The file is what ``elastic-hinf design --spec`` reads (:class:`design.analysis.spec.DesignSpec`): the
paper's Table I at the nominal configuration, a balanced disk margin at every configuration, a
decay rate of the MIMO loop's poles (2 1/s, with 2.5 1/s as a soft goal the search seeks once
the rest is met) and a step-rejection time. ``--spread`` turns on the spread
item at the Section V-A spread (:meth:`DesignSpec.with_spread_item`): Table II's bounds on the
MIMO loop with an unknown payload up to 3 kg and K, F_v, F_vm within +/-30 %. The cross payload
goal is on (the link-mode cross terms of a coupled H_fb may raise no joint's tracking error with
the paper's unmodeled 1 kg by more than 1.5x in experiment 1's band, sought while the hard goals
allow it); ``--no-payload-goal`` turns it off (:meth:`DesignSpec.without_payload_goal`).
"""

from __future__ import annotations

from design.analysis.spec import DesignSpec
from diagrams.outputs import add_file_command, save_file


def register(sub) -> None:
    p = add_file_command(sub, "spec", "write the default design spec (JSON) to edit", "spec file to write")
    p.add_argument("--spread", action="store_true",
                   help="turn on the spread item (Table II's bounds; payload up to 3 kg, "
                        "K, F_v, F_vm +/-30 %%)")
    p.add_argument("--no-payload-goal", action="store_true",
                   help="turn off the cross payload goal (on by default: the cross terms of a coupled H_fb "
                        "may raise no joint's error with an unmodeled 1 kg payload by more than 1.5x at "
                        "0.1-2 Hz; soft)")
    p.set_defaults(func=run)


def run(args) -> int:
    spec = DesignSpec()
    items = []
    if args.spread:
        spec, items = spec.with_spread_item(), items + ["the spread item"]
    what = "the default design spec" + (f" with {' and '.join(items)} on" if items else "")
    if args.no_payload_goal:
        spec = spec.without_payload_goal()
        what += (" and" if items else " with") + " the cross payload goal off"
    save_file(args.out, spec.save, what, force=args.force)
    return 0
