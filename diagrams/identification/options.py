"""Command-line options shared by ``elastic-hinf excite`` and ``elastic-hinf experiment``."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from design.identification.excitation import ExcitationPlan
from diagrams.inputs import load_input
from diagrams.scenario import Scenario
from systems.arm_parameters import ArmParameters, assist_arm


def add_plan_arguments(p) -> None:
    """Excitation-plan options (defaults of Section III-C-2)."""
    p.add_argument("--arm", type=Path, default=None,
                   help="ArmParameters JSON (default: the built-in arm; see 'elastic-hinf arm')")
    p.add_argument("--configurations", choices=("seven", "nominal"), default="seven",
                   help="the seven configurations of Section III-C-2 (the default Scenario's; n = 2 "
                        "only) or q = 0 only")
    defaults = Scenario()
    plan = ExcitationPlan()  # the one home of the plan's defaults
    p.add_argument("--realizations", type=int, default=defaults.sizes.realizations,
                   help=f"realizations per joint (>= 2; default {defaults.sizes.realizations})")
    p.add_argument("--period-samples", type=int, default=plan.period_samples, help="N_p (even)")
    p.add_argument("--sample-time", type=float, default=defaults.sample_time, help="Ts, s")
    p.add_argument("--f-min", type=float, default=plan.f_min, help="lowest excited frequency, Hz")
    p.add_argument("--f-max", type=float, default=plan.f_max, help="highest excited frequency, Hz")
    p.add_argument("--input-rms", type=float, default=plan.input_rms[0],
                   help="target RMS of u per joint, rad/s^2")
    p.add_argument("--kp", type=float, default=plan.kp[0], help="PD gain K_p of F_ident, 1/s^2")
    p.add_argument("--kd", type=float, default=plan.kd[0], help="PD gain K_d of F_ident, 1/s")
    p.add_argument("--periods", type=int, default=defaults.periods, help="periods per experiment (whole)")
    p.add_argument("--discard-periods", type=int, default=1, help="leading transient periods")
    p.add_argument("--seed", type=int, default=defaults.seed, help="seed of the random phases (and noise)")


MAX_EXPERIMENT_SAMPLES = 2**22
"""Most samples of one experiment (``--periods`` x ``--period-samples``; 8192 by default): 4.7 h at
4 ms, a CSV of ~400 MB. ``--period-samples 1000000000000`` once ended in "MemoryError: Unable to
allocate 1.44 TiB"."""


def check_experiment_size(args) -> None:
    """``ValueError`` naming the options when one experiment would exceed
    :data:`MAX_EXPERIMENT_SAMPLES` samples."""
    samples = args.periods * args.period_samples
    if samples > MAX_EXPERIMENT_SAMPLES:
        raise ValueError(f"--periods {args.periods} x --period-samples {args.period_samples} = {samples} "
                         f"samples per experiment, more than the {MAX_EXPERIMENT_SAMPLES} accepted")


def arm_from_args(args) -> ArmParameters:
    """The arm of ``--arm`` (checked, its errors naming the option) or the built-in one."""
    return assist_arm() if args.arm is None else load_input(ArmParameters.load, args.arm, "--arm")


def campaign_inputs(args) -> tuple[ArmParameters, np.ndarray, ExcitationPlan]:
    """The arm, q_0 per configuration (rad) and the ExcitationPlan of the options, once the size
    of one experiment is checked."""
    check_experiment_size(args)
    arm = arm_from_args(args)
    return arm, configurations_from_args(args, arm.n), plan_from_args(args, arm.n)


def configurations_from_args(args, n: int) -> np.ndarray:
    """q_0 per configuration (rad)."""
    if args.configurations == "nominal":
        return np.zeros((1, n))
    if n != 2:
        raise ValueError(f"--configurations seven needs a 2-joint arm, this one has {n}; use nominal")
    return Scenario().configuration_array


def plan_from_args(args, n: int) -> ExcitationPlan:
    """The ExcitationPlan of the options (two-mass priors of the built-in arm for n = 2).

    ``--realizations`` above the cap ``reproduce`` applies to a scenario's (its ``MAX_SIZES``) is
    refused: ``excite --realizations 1000000000`` ran without end, writing no file."""
    from diagrams.commands.reproduce import MAX_SIZES

    cap = MAX_SIZES["realizations"]
    if args.realizations > cap:
        raise ValueError(f"--realizations {args.realizations} is more than the {cap} a run accepts")
    kwargs = dict(n_joints=n, period_samples=args.period_samples, sample_time=args.sample_time,
                  f_min=args.f_min, f_max=args.f_max, n_realizations=args.realizations,
                  input_rms=(args.input_rms,) * n, kp=(args.kp,) * n, kd=(args.kd,) * n, seed=args.seed)
    if n != 2:
        from design.identification.multisine import TwoMassModel

        kwargs["g_ident"] = tuple(TwoMassModel(5.0, 6.0) for _ in range(n))
    return ExcitationPlan(**kwargs)
