"""``elastic-hinf arm --out arm.json``: write the built-in arm's parameters as a starting point."""

from __future__ import annotations

from diagrams.outputs import add_file_command, save_file
from systems.arm_parameters import assist_arm


def register(sub) -> None:
    add_file_command(sub, "arm", "write the default ArmParameters as JSON (edit it for your robot)",
                     "output JSON file").set_defaults(func=run)


def run(args) -> int:
    save_file(args.out, assist_arm().save, "the built-in arm's parameters", force=args.force)
    return 0
