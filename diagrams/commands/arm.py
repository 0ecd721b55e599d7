"""``elastic-hinf arm --out arm.json [--urdf robot.urdf [--elastic arm.json] [--rotor-inertias J1,J2]]``.

Without ``--urdf``: the built-in arm's parameters as a starting point to edit. With it: the rigid
model of the robot's URDF (a planar serial revolute arm) read through Drake's parser and
MultibodyPlant (:mod:`diagrams.urdf_arm`): link lengths, masses, centres of mass, inertias, the
actuators' reflected rotor inertias (or ``--rotor-inertias``, kg m^2), checked against the
plant's M(q) and gravity at random q; K, F_v, F_vm from ``--elastic`` (default: the built-in
arm's, the starting values ``identify`` fits).
"""

from __future__ import annotations

from pathlib import Path

from diagrams.inputs import load_input
from diagrams.outputs import add_file_command, save_file
from systems.arm_parameters import ArmParameters, assist_arm


def register(sub) -> None:
    p = add_file_command(sub, "arm", "write the default ArmParameters as JSON (edit it for your robot), or "
                         "those of a URDF", "output JSON file")
    p.add_argument("--urdf", type=Path, default=None,
                   help="the robot's URDF (a planar serial revolute arm): its rigid model")
    p.add_argument("--elastic", type=Path, default=None,
                   help="ArmParameters JSON whose K, F_v, F_vm are taken with --urdf (default: the built-in "
                        "arm's)")
    p.add_argument("--rotor-inertias", default=None,
                   help="comma-separated reflected rotor inertias, kg m^2, with --urdf (default: the URDF "
                        "actuators' drake:rotor_inertia x drake:gear_ratio^2)")
    p.set_defaults(func=run)


def run(args) -> int:
    if args.urdf is None:
        if args.elastic is not None or args.rotor_inertias is not None:
            raise ValueError("--elastic and --rotor-inertias need --urdf")
        save_file(args.out, assist_arm().save, "the built-in arm's parameters", force=args.force)
        return 0
    from diagrams.inputs import check_input_file
    from diagrams.urdf_arm import load_urdf_arm

    check_input_file(args.urdf, "--urdf")
    elastic = (assist_arm() if args.elastic is None
               else load_input(ArmParameters.load, args.elastic, "--elastic"))
    arm = load_urdf_arm(args.urdf, elastic, args.rotor_inertias)
    save_file(args.out, arm.save, f"the rigid model of {args.urdf} ({arm.n} links, checked against "
              "MultibodyPlant)", force=args.force)
    return 0
