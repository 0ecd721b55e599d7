"""``elastic-hinf excite --out DIR``: multisine reference files and manifest for a robot to play.

Writes one CSV ``t,r_1..r_n`` per experiment (configuration x realization x excited joint,
``--periods`` periods each), a ``manifest.json`` (``"content": "references"``), the manifest of
the logged folder (``manifest_for_logs.json``) and a ``README.md``
(:mod:`diagrams.identification.excite_readme`): r is a motor-angle offset added inside the
identification PD, u = F_ident(theta_0 + r - theta), the gains it assumes, the columns and units
to log and the file names ``elastic-hinf identify`` reads back.
"""

from __future__ import annotations

import json

import numpy as np

from design.identification.data import ExperimentInfo, Manifest, write_csv, write_manifest
from diagrams.identification.excite_readme import LOG_MANIFEST, excite_readme
from diagrams.identification.options import add_plan_arguments, campaign_inputs
from diagrams.outputs import add_force_option, check_output_folder, staged_folder


def register(sub) -> None:
    p = sub.add_parser("excite", help="write multisine reference files (eqs (7)-(10)) and a manifest")
    p.add_argument("--out", required=True, help="output folder")
    add_plan_arguments(p)
    add_force_option(p)
    p.set_defaults(func=run)


def run(args) -> int:
    check_output_folder(args.out, inputs=[args.arm], force=args.force)
    arm, configs, plan = campaign_inputs(args)
    n = arm.n
    if not 0 <= args.discard_periods < args.periods:
        raise ValueError(f"need 0 <= --discard-periods < --periods, got "
                         f"{args.discard_periods}, {args.periods}")
    N = args.periods * plan.period_samples
    t = np.arange(N) * plan.sample_time
    infos = []
    with staged_folder(args.out, last=("manifest.json",)) as out:
        for c, q in enumerate(configs):
            for m in range(plan.n_realizations):
                for j in range(n):
                    name = f"c{c}_j{j}_r{m}.csv"
                    write_csv(out / name, t, plan.reference_table(m, j, args.periods))
                    infos.append(ExperimentInfo(name, tuple(q.tolist()), j, m, args.discard_periods))
        gains = (tuple(plan.kp), tuple(plan.kd))
        logs = Manifest(plan.sample_time, plan.period_samples, n, tuple(infos), pd_gains=gains)
        (out / LOG_MANIFEST).write_text(json.dumps(logs.to_dict(), indent=1))
        (out / "README.md").write_text(excite_readme(arm, configs, plan, args.periods, args.discard_periods))
        write_manifest(out, Manifest(plan.sample_time, plan.period_samples, n, tuple(infos), "references",
                                     gains))
    cf = plan.crest_factors()
    print(f"wrote {len(infos)} reference files, manifest.json, {LOG_MANIFEST} and README.md (what r is, "
          f"what to log) to {args.out}")
    print(f"{plan.lines.size} odd lines {plan.frequencies[0]:.3f}-{plan.frequencies[-1]:.3f} Hz; "
          f"crest factors {cf.min():.2f}-{cf.max():.2f}")
    return 0
