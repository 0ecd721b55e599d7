"""``elastic-hinf replay DESIGN.json LOG.csv --out DIR [--u0 U1,U2] [--arm ARM.json] [--python]``.

Runs the controller file on a recorded ``t,theta_ahead_*,theta_*`` log (format in
:mod:`diagrams.replay`) and writes ``DIR/u.csv``, the u it would have sent, and ``DIR/tau.csv``,
the torque of eq (4) with the arm the controller file records (:mod:`diagrams.recorded_arm`), so
a user can compare them with what the robot's controller sent before switching over. The
exported C step function runs the log when a C compiler is found (``--python``: the numpy path).
The controller file is checked first (:mod:`diagrams.controller_proof`; ``--allow-edited``).
"""

from __future__ import annotations

from pathlib import Path

from diagrams.controller_proof import add_allow_edited_option, check_controller_file
from diagrams.inputs import check_input_file, load_input
from diagrams.outputs import add_force_option, check_output_folder, staged_folder
from diagrams.recorded_arm import add_arm_options, controller_arm, controller_estimate


def register(sub) -> None:
    p = sub.add_parser("replay", help="run a controller file on a recorded log: the u it would send")
    p.add_argument("design", type=Path, help="controller file (elastic-hinf design)")
    p.add_argument("log", type=Path, help="CSV log t,theta_ahead_1..n,theta_1..n (rad)")
    p.add_argument("--out", required=True, type=Path, help="output folder (u.csv)")
    p.add_argument("--u0", default=None, help="comma-separated holding u at the first sample, rad/s^2 "
                                              "(default 0)")
    add_arm_options(p, "the compensator of eq (4) (tau.csv)")
    add_allow_edited_option(p)
    p.add_argument("--python", action="store_true", help="numpy path even if a C compiler is found")
    add_force_option(p)
    p.set_defaults(func=run)


def run(args) -> int:
    import shutil

    from design.control.controller_file import load_controllers
    from diagrams.replay import (
        check_finite_u,
        compensated_torque,
        parse_u0,
        read_log,
        replay_c,
        replay_python,
        write_u,
    )

    check_output_folder(args.out, inputs=[args.design, args.log, args.arm], force=args.force)
    cf = load_input(load_controllers, args.design)
    law = cf.law
    arm, where = controller_arm(cf, args.design, args.arm, args.arm_override)
    estimate = controller_estimate(cf, args.design, arm)
    check_controller_file(cf, args.design, estimate, where, args.allow_edited)
    check_input_file(args.log)
    t, ahead, theta = read_log(args.log, law.n, law.sample_time)
    u0 = None if args.u0 is None else parse_u0("--u0", args.u0, law.n)
    use_c = not args.python and shutil.which("cc") is not None
    u = replay_c(law, ahead, theta, u0) if use_c else replay_python(law, ahead, theta, u0)
    check_finite_u(t, u, f"{args.design} on {args.log}")  # no u.csv of inf / nan
    tau = compensated_torque(arm, theta, u, law.sample_time)
    with staged_folder(args.out) as out:
        write_u(out / "u.csv", t, u)
        write_u(out / "tau.csv", t, tau, "tau")
    print(f"wrote {args.out / 'u.csv'} and {args.out / 'tau.csv'}: {len(t)} samples, "
          f"{'C' if use_c else 'numpy'} step function, eq (4) of {where}")
    if law.structure == "coupled":
        print("note: u is the step's (H_fb and H_ff); the coupled loop's remainder feedforward u_res, which "
              "needs the link motion, is not in u.csv or tau.csv (docs/export.md)")
    return 0
