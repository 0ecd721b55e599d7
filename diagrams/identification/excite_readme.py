"""``README.md`` of an ``elastic-hinf excite`` folder: what the references are and what to log.

The references r (rad) are motor-angle offsets added inside the identification PD F_ident that
the robot runs at Ts during each file (Section III-A-1, :mod:`systems.identification_controller`)::

    e[k] = theta_0 + r[k] - theta[k]                         (rad)
    u[k] = u_0 + K_p e[k] + K_d (e[k] - e[k-1]) / Ts          (rad/s^2)
    tau[k] = (M_L(theta[k]) + J) u[k] + C dtheta + tau_G(theta[k])   (eq (4), N m)

:func:`excite_readme` writes that down with the folder's numbers: the sample time, the gains the
references were shaped for (eq (10) divides the input spectrum by |S_G F_ident|^2) in u's units
and, through eq (4) of the arm, in torque units at each configuration, the rest pose theta_0 and
holding input u_0 of each configuration, the columns and units to log, and the file names and the
manifest ``identify`` reads back.
"""

from __future__ import annotations

import numpy as np

from design.identification.data import header
from diagrams.loops.compensated_arm import equilibrium
from systems.rigid_body import rigid_terms

LOG_MANIFEST = "manifest_for_logs.json"
"""The manifest of the logged folder, written beside the references: ``identify`` reads it as
``LOGDIR/manifest.json`` (the references' own manifest says ``"content": "references"``)."""


def _vec(values, fmt: str = "{!r}") -> str:
    """``(v1, v2, ...)`` with ``fmt``; rounding residues below 1e-12 print as 0."""
    return "(" + ", ".join(fmt.format(float(v) if abs(v) > 1e-12 else 0.0) for v in values) + ")"


def excite_readme(arm, configurations, plan, periods: int, discard_periods: int) -> str:
    """The folder's README text (module docstring).

    Parameters
    ----------
    arm : ArmParameters
        The arm the references are for (``--arm``): its rigid model gives the torque-level gains
        and the rest poses, its K the spring deflection at rest.
    configurations : (c, n) array
        q_0 per configuration, link angles in rad.
    plan : design.identification.excitation.ExcitationPlan
        Ts, N_p, the band, the input RMS and F_ident's gains K_p (1/s^2), K_d (1/s).
    periods, discard_periods : int
        Periods per file and periods ``identify`` discards as transient.
    """
    n = arm.n
    ts = plan.sample_time
    cols = ",".join(header(n))
    kp, kd = np.asarray(plan.kp, dtype=float), np.asarray(plan.kd, dtype=float)
    samples = periods * plan.period_samples
    rows = []
    for c, q in enumerate(np.asarray(configurations, dtype=float)):
        eq = equilibrium(arm, q)
        M, _, _ = rigid_terms(arm, eq.theta0, np.zeros(n))
        Mj = np.diag(M + np.diag(arm.rotor_inertias))
        g4 = "{:.4g}"
        rows.append(f"| {c} | {_vec(q, g4)} | {_vec(eq.theta0, '{:.6g}')} | {_vec(eq.tau0, g4)} | "
                    f"{_vec(eq.u0, g4)} | {_vec(Mj * kp, g4)} | {_vec(Mj * kd, g4)} |")
    joints = ", ".join(str(j + 1) for j in range(n))
    return "\n".join([
        "# Identification references (`elastic-hinf excite`)",
        "",
        "Play every reference file of this folder on the robot under the identification PD below, log "
        "each run, and give the logs to `elastic-hinf identify` (Section III of Makarov et al. 2016).",
        "",
        "## What r is",
        "",
        f"`r_1..r_{n}` (rad) are motor-angle offsets added to the set point of the identification PD "
        f"F_ident, which runs on the robot at Ts = {ts!r} s during each file, in front of the rigid "
        "compensator of eq (4):",
        "",
        "```",
        "e[k]   = theta0 + r[k] - theta[k]                              (rad)",
        "u[k]   = u0 + Kp e[k] + Kd (e[k] - e[k-1]) / Ts                 (rad/s^2; e[-1] = e[0])",
        "tau[k] = (M_L(theta[k]) + J) u[k] + C(theta, dtheta) dtheta + tau_G(theta[k])   (N m)",
        "```",
        "",
        "theta is the measured motor angle (encoder after the reduction, rad), theta0 the motor angles "
        "at rest at the file's configuration and u0 the input that holds them there (below). Only the "
        "excited joint's r is non-zero; the others hold their joint at theta0.",
        "",
        "## The PD the references were shaped for",
        "",
        f"Kp = {_vec(kp)} 1/s^2 and Kd = {_vec(kd)} 1/s per joint, in u's units (rad/s^2 per rad and per "
        "rad/s; `excite --kp/--kd` set them). The multisines' spectra are shaped for this PD (eq (10)); "
        "run the PD with these gains. Through eq (4) of this arm they act as torque gains "
        "(M_L(theta0) + J) Kp and (M_L(theta0) + J) Kd; their diagonals per configuration are in the "
        "table (N m/rad, N m s/rad). With the arm at rest at its configuration, theta0 = q0 + "
        "K^-1 tau_G(q0) (the spring carries gravity) and u0 = (M_L(theta0) + J)^-1 (tau0 - "
        "tau_G(theta0)) with tau0 = tau_G(q0) the holding torque (on the robot: the torque that holds "
        "it there now; the exported C code's `PREFIX_rest_input` computes u0 from it).",
        "",
        "| configuration | q0 (rad) | theta0 (rad) | tau0 (N m) | u0 (rad/s^2) | Kp as torque gain "
        "(N m/rad) | Kd as torque gain (N m s/rad) |",
        "|---|---|---|---|---|---|---|",
        *rows,
        "",
        "## The files",
        "",
        f"`cC_jJ_rM.csv`: configuration C (row of the table, q0 also in `manifest.json`), excited joint "
        f"J (0-based: j0 is joint 1), realization M. Columns `t,r_1..r_{n}`: t in s (row k at k Ts), r in "
        f"rad; {samples} rows = {periods} periods of N_p = {plan.period_samples} samples "
        f"({plan.period_samples * ts:g} s each), excited at {plan.lines.size} odd lines "
        f"{plan.frequencies[0]:.3f}-{plan.frequencies[-1]:.3f} Hz.",
        "",
        "## What to log and give back",
        "",
        f"For every reference file, one CSV with the same file name, one row per sample of the run "
        f"(the same {samples} rows), with the header",
        "",
        "```",
        cols,
        "```",
        "",
        f"t in s, r_j the offsets played (rad), u_j the PD's output above in rad/s^2 (the compensator's "
        f"input, not the torque), theta_j the measured motor angles in rad, for joints {joints} in the "
        f"robot's joint order. The first {discard_periods} period(s) are discarded as the transient. "
        f"Put the logs in one folder with `{LOG_MANIFEST}` of this folder copied as `manifest.json`, "
        "then:",
        "",
        "```",
        "elastic-hinf identify LOGDIR --arm arm.json --out model.json",
        "```",
        "",
        "`identify` refuses a file whose header is not the one above, naming the missing and extra "
        "columns, the file and the line.",
        "",
    ])
