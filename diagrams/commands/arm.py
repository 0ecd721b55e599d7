"""``elastic-hinf arm --out arm.json``: write the built-in arm's parameters as a starting point."""

from __future__ import annotations

from pathlib import Path

from systems.arm_parameters import assist_arm


def register(sub) -> None:
    p = sub.add_parser("arm", help="write the default ArmParameters as JSON (edit it for your robot)")
    p.add_argument("--out", required=True, type=Path, help="output JSON file")
    p.set_defaults(func=run)


def run(args) -> int:
    args.out.parent.mkdir(parents=True, exist_ok=True)
    assist_arm().save(args.out)
    print(f"wrote {args.out}")
    return 0
