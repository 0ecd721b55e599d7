"""``elastic-hinf model --out DIR``: Bode plot and resonance table of G(s) at the seven configurations."""

from __future__ import annotations

from pathlib import Path

from diagrams.inputs import load_input
from diagrams.outputs import add_force_option, check_output_folder, staged_folder
from systems.arm_parameters import ArmParameters, assist_arm


def register(sub) -> None:
    p = sub.add_parser("model", help="linearize the compensated arm at the seven configurations")
    p.add_argument("--out", required=True, type=Path, help="output folder")
    p.add_argument("--arm", type=Path, help="ArmParameters JSON (default: the built-in arm)")
    add_force_option(p)
    p.set_defaults(func=run)


def run(args) -> int:
    from diagrams.model_report import write_model_report

    check_output_folder(args.out, inputs=[args.arm], force=args.force)
    params = load_input(ArmParameters.load, args.arm, "--arm") if args.arm else assist_arm()
    try:
        with staged_folder(args.out) as out:
            text = write_model_report(params, out).read_text()
    except ValueError as err:  # the arm's physics (a lost mode, no equilibrium): name its file
        raise ValueError(f"--arm {args.arm}: {err}" if args.arm else str(err)) from err
    print(text)
    return 0
