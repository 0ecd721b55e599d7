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


def main(argv: list[str] | None = None) -> int:
    """Entry point of the console script."""
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except (ValueError, TypeError, FileNotFoundError) as err:
        print(f"elastic-hinf {args.command}: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
