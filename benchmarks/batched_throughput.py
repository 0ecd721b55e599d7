"""Benchmark: throughput of the batched closed loops (N arms in one diagram, systems/arm_batch.py).

Prints, measured in this one run on experiment 1 (15 s of tracking, RK3 at a fixed step Ts = 4 ms):

1. the single-arm real-time factor of the preview H-inf loop (Fig. 4) and of the inversion-based
   loop (Fig. 10), as ``benchmarks/closed_loops.py`` measures it (median of 3), and that of the
   all-C++ Drake preview loop built by ``benchmarks/cpp_baseline.py`` with the same law and arm;
2. for each batch size N of ``--arms``, simulated arm-seconds per second of one batched
   simulation (``ClosedLoop.run_batch``) of N arms drawn by the Section V-A sampler;
3. a time-domain Monte Carlo of ``--sets`` sets (default 500; both controllers, experiment 1 and
   the Section V-C output step, as ``reproduce`` runs it: ``run_batched_campaign`` over
   ``--workers`` processes, one batch per worker) and its linear extrapolation to 10^4 sets
   (the work per set is fixed; the per-batch start-up is counted 10^4 / sets times, which
   overestimates).

Wall and CPU time (of this process; the pool's workers for the Monte Carlo are not in it) are
printed with the load average: the machine is shared, timings are noisy. Targets of the batched
loops (measured numbers and what limits them: docs/closed_loops.md "Batches of arms"): batched
throughput >= 5x the all-C++ baseline's arm-seconds per second (column "x C++ cpu", on CPU time),
single-arm RTF not below ~44 (preview) and ~49 (inversion), 10^4 sets within 15 min. Run::

    .venv/bin/python benchmarks/batched_throughput.py [--fixture] [--arms 10,50,150] [--sets 500]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.closed_loops import EXPERIMENT_1, preview_design  # noqa: E402
from diagrams.experiments import build_tracking_loop  # noqa: E402
from diagrams.pid_tuning import tune_pid  # noqa: E402
from diagrams.scenario import Experiments  # noqa: E402
from systems.arm_parameters import assist_arm  # noqa: E402
from systems.uncertain_parameters import sample_parameter_sets  # noqa: E402


def timed(f) -> tuple[float, float]:
    """(wall s, CPU s of this process) of ``f()``."""
    start, cpu = time.perf_counter(), time.process_time()
    f()
    return time.perf_counter() - start, time.process_time() - cpu


def load() -> str:
    return f"load average {os.getloadavg()[0]:.2f}"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fixture", action="store_true", help="use the test fixture preview design")
    parser.add_argument("--arms", default="10,50,150", help="batch sizes N, comma-separated")
    parser.add_argument("--sets", type=int, default=500, help="Monte Carlo sets to measure (0: skip)")
    parser.add_argument("--workers", type=int, default=os.cpu_count(), help="processes of the Monte Carlo")
    args = parser.parse_args(argv)
    arm = assist_arm()
    design, label = preview_design(args.fixture)
    controllers = {"preview H-inf (Fig. 4)": design, "inversion-based (Fig. 10)": tune_pid(arm)}
    print(f"experiment 1, {EXPERIMENT_1.duration:g} s simulated, RK3 fixed step Ts = 4 ms; preview "
          "loop: "
          f"{label}; {os.cpu_count()} CPUs")
    print("single arm (ClosedLoop.run), median of 3:")
    print(f"  {'loop':<28} {'RTF wall':>9} {'RTF cpu':>8}")
    for name, ctl in controllers.items():
        loop = build_tracking_loop(ctl, arm)
        runs = [timed(lambda loop=loop: loop.run(EXPERIMENT_1.duration)) for _ in range(3)]
        print(f"  {name:<28} {EXPERIMENT_1.duration / statistics.median(r[0] for r in runs):9.1f} "
              f"{EXPERIMENT_1.duration / statistics.median(r[1] for r in runs):8.1f}   ({load()})")
    from benchmarks.cpp_baseline import run_cpp_preview_loop

    runs = [run_cpp_preview_loop(design.law, Experiments().tracking_motion(), arm, arm,
                                 EXPERIMENT_1.duration)[:2]
            for _ in range(3)]
    cpp_wall = EXPERIMENT_1.duration / statistics.median(r[0] for r in runs)
    cpp_cpu = EXPERIMENT_1.duration / statistics.median(r[1] for r in runs)
    print(f"  {'all-C++ baseline (preview)':<28} {cpp_wall:9.1f} {cpp_cpu:8.1f}   ({load()}; "
          "benchmarks/cpp_baseline.py, same law and arm)")
    print("batched (ClosedLoop.run_batch), simulated arm-seconds per second:")
    print(f"  {'loop':<28} {'N':>5} {'wall':>8} {'cpu':>8} {'x single cpu':>13} {'x C++ cpu':>10}")
    for name, ctl in controllers.items():
        single = build_tracking_loop(ctl, arm)
        base = EXPERIMENT_1.duration / timed(lambda single=single: single.run(EXPERIMENT_1.duration))[1]
        for n_arms in (int(v) for v in args.arms.split(",")):
            loop = build_tracking_loop(ctl, arm, arm, arms=n_arms)
            sets = sample_parameter_sets(arm, n_arms, seed=1)
            wall, cpu = timed(lambda loop=loop, sets=sets: loop.run_batch(EXPERIMENT_1.duration, sets))
            rate = n_arms * EXPERIMENT_1.duration
            print(f"  {name:<28} {n_arms:5d} {rate / wall:8.0f} {rate / cpu:8.0f} {rate / cpu / base:13.1f} "
                  f"{rate / cpu / cpp_cpu:10.2f}   ({load()})")
    if args.sets > 0:
        from diagrams.campaign import run_batched_campaign
        from diagrams.monte_carlo.studies import TimeDomainStudy

        study = TimeDomainStudy(design, tune_pid(arm), arm)
        sets = sample_parameter_sets(arm, args.sets, seed=0)
        before = load()
        start = time.perf_counter()
        done = run_batched_campaign(study.batch, sets, max_workers=args.workers, progress=False)
        wall = time.perf_counter() - start
        print(f"time-domain Monte Carlo, {args.sets} sets x 2 controllers x (experiment 1 + output step), "
              f"{args.workers} workers, batches of {-(-args.sets // args.workers)}: {wall:.1f} s wall "
              f"({done.summary()}; {before} before, {load()} after)")
        print(f"  extrapolated to 10^4 sets: {wall * 1e4 / args.sets / 60:.1f} min (x {1e4 / args.sets:g}, "
              "linear in the sets; target <= 15 min)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
