"""Benchmark: wall time of ``elastic-hinf reproduce`` (quick and full) with a stage breakdown.

Targets on the 2-core machine: ``--quick`` <= 15 s, full <= 25 s (the README's "Benchmarks" list;
the measurements, the stages on the critical path and why the targets are not reached:
docs/monte_carlo.md "reproduce"; the earlier targets were 45 s and 3 min). Prints the measured
numbers with the load average before and after, the stage times (the Monte Carlo stages run
beside the experiments: their times overlap), the report's time and the Table II / settling
targets of the run. Run:

    .venv/bin/python benchmarks/reproduce.py [--quick-only] [--workers N]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

from diagrams.reproduce import run_all
from diagrams.scenario import Scenario


def _one(quick: bool, workers: int | None) -> None:
    from diagrams.report import write_report

    load = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        results = run_all(tmp, Scenario(quick=quick), max_workers=workers, progress=False)
        report_start = time.perf_counter()
        write_report(tmp, results, report_start - start)
        total = time.perf_counter() - start
    label = "quick" if quick else "full"
    target = 15.0 if quick else 25.0
    print(f"reproduce {label}: {total:.1f} s wall on {os.cpu_count()} cores, {workers or 'all'} workers "
          f"(target <= {target:.0f} s; load average before {load:.2f}, after {os.getloadavg()[0]:.2f})")
    for name, t in results.timer.stages.items():
        print(f"  {name:<24} {t:7.1f} s")
    print(f"  {'report':<24} {total - (report_start - start):7.1f} s")
    adv = results.table2.advantage_db
    print(f"  Table II advantage: |S| {adv['S']:.2f} dB (target >= 5.3), "
          f"|T| {adv['T']:.2f} dB (target >= 11.6)")
    if results.time_summary:
        st = results.time_summary["preview_hinf"]["step_settling_s"]
        print(f"  preview H-inf output step settled within 1 s: {st['within_1s']} of {st['sets']} sets")


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--quick-only", action="store_true")
    parser.add_argument("--workers", type=int, default=None, help="worker processes (default: all cores)")
    args = parser.parse_args()
    _one(quick=True, workers=args.workers)
    if not args.quick_only:
        _one(quick=False, workers=args.workers)


if __name__ == "__main__":
    main()
