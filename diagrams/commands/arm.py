"""``elastic-hinf arm --out arm.json``: write the built-in arm's parameters as a starting point."""

from __future__ import annotations

from pathlib import Path

from diagrams.outputs import add_force_option, check_output_file, staged_file
from systems.arm_parameters import assist_arm


def register(sub) -> None:
    p = sub.add_parser("arm", help="write the default ArmParameters as JSON (edit it for your robot)")
    p.add_argument("--out", required=True, type=Path, help="output JSON file")
    add_force_option(p)
    p.set_defaults(func=run)


def run(args) -> int:
    check_output_file(args.out, force=args.force)
    with staged_file(args.out) as tmp:
        assist_arm().save(tmp)
    print(f"wrote {args.out}")
    return 0
