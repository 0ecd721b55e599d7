"""``elastic-hinf experiment --out DIR``: simulate the identification campaign on the arm.

Runs every experiment (configurations x realizations x joints) of the closed-loop
identification on the simulated arm in parallel processes and writes the data folder
(manifest.json + one ``t,r,u,theta`` CSV each) that ``elastic-hinf identify`` reads.
"""

from __future__ import annotations

import time

from diagrams.identification.experiments import (
    DEFAULT_COUNTS_PER_REVOLUTION,
    DEFAULT_NOISE_STD,
    Campaign,
    MeasurementNoise,
    record_campaign,
)
from diagrams.identification.options import add_plan_arguments, campaign_inputs
from diagrams.outputs import add_force_option, check_output_folder, staged_folder


def register(sub) -> None:
    p = sub.add_parser("experiment", help="simulate the identification experiments, write a data folder")
    p.add_argument("--out", required=True, help="output data folder")
    add_plan_arguments(p)
    p.add_argument("--counts-per-rev", type=int, default=DEFAULT_COUNTS_PER_REVOLUTION,
                   help="encoder counts per revolution after the reduction (0: no quantization)")
    p.add_argument("--noise-std", type=float, default=DEFAULT_NOISE_STD,
                   help="white measurement noise on theta, rad")
    p.add_argument("--workers", type=int, default=None, help="processes (default: CPU count)")
    add_force_option(p)
    p.set_defaults(func=run)


def run(args) -> int:
    check_output_folder(args.out, inputs=[args.arm], force=args.force)
    if args.workers is not None and args.workers < 1:
        raise ValueError(f"--workers must be >= 1, got {args.workers}")
    arm, configs, plan = campaign_inputs(args)
    noise = MeasurementNoise(args.counts_per_rev, args.noise_std)
    campaign = Campaign(arm, configs, plan, args.periods, args.discard_periods, noise, args.seed)
    t0 = time.perf_counter()
    with staged_folder(args.out, last=("manifest.json",)) as out:
        manifest = record_campaign(campaign, out, max_workers=args.workers)
    print(f"wrote {len(manifest.experiments)} experiments to {args.out} in "
          f"{time.perf_counter() - t0:.1f} s (seed {args.seed})")
    return 0
