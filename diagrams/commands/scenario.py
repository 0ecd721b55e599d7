"""``elastic-hinf scenario --out scenario.json``: the default scenario as JSON, to edit and run with
``elastic-hinf reproduce --scenario``.

The file is :class:`diagrams.scenario.Scenario`: sample time, Na, the identification
configurations, the campaign and Monte Carlo sizes (full and ``--quick``), the seed, the design
structure and experiments 1-3.
"""

from __future__ import annotations

from diagrams.outputs import add_file_command, save_file


def register(sub) -> None:
    add_file_command(sub, "scenario", "write the default scenario of 'reproduce' (JSON) to edit",
                     "scenario file to write").set_defaults(func=run)


def run(args) -> int:
    from diagrams.scenario import Scenario

    save_file(args.out, Scenario().save, "the default scenario", force=args.force)
    return 0
