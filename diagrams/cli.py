"""The ``elastic-hinf`` command line.

Each sub-command lives in its own module of :mod:`diagrams.commands` and defines
``register(subparsers)``, which adds its parser and sets ``func`` (called with the parsed
arguments, returning an exit code). Modules are discovered, so adding a command touches no other
file.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys

import diagrams.commands


def build_parser() -> argparse.ArgumentParser:
    """Parser with every sub-command of :mod:`diagrams.commands`."""
    parser = argparse.ArgumentParser(
        prog="elastic-hinf",
        description="Identification and preview H-infinity control of elastic-joint arms.",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    for info in sorted(pkgutil.iter_modules(diagrams.commands.__path__), key=lambda m: m.name):
        module = importlib.import_module(f"diagrams.commands.{info.name}")
        module.register(sub)
    return parser


EXIT_BAD_INPUT = 2
"""Exit status of a refused input: a bad option, file, field or value, or a path that cannot be
read or written (the message names it)."""

EXIT_RUN_FAILED = 4
"""Exit status of a run that failed on valid input: a simulation diverged, an identification
experiment failed, or memory ran out (the message names the experiment, time and state).
``elastic-hinf design`` uses 3 for missed spec targets (:mod:`diagrams.commands.design`)."""


def main(argv: list[str] | None = None) -> int:
    """Entry point of the console script: one line on standard error and a documented exit status
    (:data:`EXIT_BAD_INPUT`, :data:`EXIT_RUN_FAILED`) instead of a traceback."""
    from diagrams.identification.experiments import CampaignError
    from diagrams.loops.closed_loop import SimulationDivergedError

    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except (ValueError, TypeError, OSError) as err:
        print(f"elastic-hinf {args.command}: error: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except (SimulationDivergedError, CampaignError, MemoryError) as err:
        print(f"elastic-hinf {args.command}: failed: {type(err).__name__}: {err}", file=sys.stderr)
        return EXIT_RUN_FAILED


if __name__ == "__main__":
    sys.exit(main())
