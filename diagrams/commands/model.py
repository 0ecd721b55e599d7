"""``elastic-hinf model --out DIR``: Bode plot and resonance table of G(s) at the seven configurations."""

from __future__ import annotations

from pathlib import Path

from systems.arm_parameters import ArmParameters, assist_arm


def register(sub) -> None:
    p = sub.add_parser("model", help="linearize the compensated arm at the seven configurations")
    p.add_argument("--out", required=True, type=Path, help="output folder")
    p.add_argument("--arm", type=Path, help="ArmParameters JSON (default: the built-in arm)")
    p.set_defaults(func=run)


def run(args) -> int:
    from diagrams.model_report import write_model_report

    params = ArmParameters.load(args.arm) if args.arm else assist_arm()
    report = write_model_report(params, args.out)
    print(report.read_text())
    return 0
