"""Benchmark: the identification campaign (7 configurations x 12 experiments of 2 periods).

Simulates every experiment of the default campaign on the built-in arm (one batched simulation per
worker process, ``--workers 1``: one batch of all 84 in this process), writes the data folder, and
prints the wall time with the process count and the machine's load average; then identifies the
model from the files and prints the fit and its time. Target: <= 8 s on 2 cores for the
campaign (52-58 s with one simulation per experiment). Run::

    .venv/bin/python benchmarks/identification_campaign.py [--workers N] [--out DIR]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

import numpy as np


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=os.cpu_count(), help="processes (default: CPUs)")
    parser.add_argument("--out", default=None, help="data folder (default: a temporary one)")
    parser.add_argument("--seed", type=int, default=2026)
    args = parser.parse_args()

    from design.identification.excitation import ExcitationPlan
    from diagrams.identification.experiments import (
        Campaign,
        MeasurementNoise,
        campaign_batches,
        record_campaign,
    )
    from diagrams.identification.model import elastic_vector
    from diagrams.identification.pipeline import identify_from_folder
    from diagrams.scenario import Scenario
    from systems.arm_parameters import assist_arm

    arm = assist_arm()
    out = args.out or tempfile.mkdtemp(prefix="ident_campaign_")
    campaign = Campaign(arm, Scenario().configuration_array, ExcitationPlan(seed=args.seed), n_periods=2,
                        discard_periods=1, noise=MeasurementNoise(), seed=args.seed)
    n_exp = len(campaign.tasks())
    load = os.getloadavg()[0]
    t0 = time.perf_counter()
    record_campaign(campaign, out, max_workers=args.workers)
    wall = time.perf_counter() - t0
    samples = n_exp * 2 * campaign.plan.period_samples
    print(f"campaign: {len(campaign.configurations)} configurations x "
          f"{n_exp // len(campaign.configurations)} experiments x 2 periods = {samples} samples")
    print(f"wall time {wall:.1f} s with {args.workers} processes on {os.cpu_count()} CPUs, batches of "
          f"{[len(b) for b in campaign_batches(n_exp, args.workers)]} experiments "
          f"({wall / samples * 1e6 * args.workers:.1f} us per "
          f"experiment-sample per process; load average before {load:.2f}, after {os.getloadavg()[0]:.2f})")

    truth = elastic_vector(arm)
    t0 = time.perf_counter()
    model = identify_from_folder(out, arm, initial_guess=truth * np.array([1.3, 0.75, 2.0, 0.5, 0.6, 1.6]))
    print(f"identification from the files: {time.perf_counter() - t0:.1f} s")
    est = model.nominal_parameters
    for name, i in (("K", 0), ("Fv", 1), ("Fvm", 2)):
        sl = slice(i * arm.n, (i + 1) * arm.n)
        err = 100 * (est[sl] / truth[sl] - 1)
        print(f"  {name:3s} fit {np.round(est[sl], 3)}  truth {truth[sl]}  error % {np.round(err, 2)}")
    print(f"  W_Delta orders {model.metadata['w_delta_order']}, resonance ranges Hz "
          f"{np.round(model.resonance_range_hz, 2).tolist()}")
    print(f"data folder: {out}")


if __name__ == "__main__":
    main()
