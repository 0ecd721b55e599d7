"""Benchmark: wall time of ``elastic-hinf reproduce`` (quick and full) with a stage breakdown.

Targets on the 2-core CI machine (issue 6): ``--quick`` <= 45 s, full <= 3 min. Prints the
measured numbers, the stage times and the Table II / settling targets of the run. Run:

    .venv/bin/python benchmarks/reproduce.py [--quick-only]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

from diagrams.reproduce import run_all
from diagrams.scenario import Scenario


def _one(quick: bool) -> None:
    from diagrams.report import write_report

    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        results = run_all(tmp, Scenario(quick=quick), progress=False)
        write_report(tmp, results, time.perf_counter() - start)
        total = time.perf_counter() - start
    label = "quick" if quick else "full"
    target = 45.0 if quick else 180.0
    print(f"reproduce {label}: {total:.1f} s wall on {os.cpu_count()} cores (target <= {target:.0f} s)")
    for name, t in results.timer.stages.items():
        print(f"  {name:<24} {t:7.1f} s")
    print(f"  {'report':<24} {total - sum(results.timer.stages.values()):7.1f} s")
    adv = results.table2.advantage_db
    print(f"  Table II advantage: |S| {adv['S']:.2f} dB (target >= 5.3), "
          f"|T| {adv['T']:.2f} dB (target >= 11.6)")
    if results.time_summary:
        st = results.time_summary["preview_hinf"]["step_settling_s"]
        print(f"  preview H-inf output step settled within 1 s: {st['within_1s']} of {st['sets']} sets")


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--quick-only", action="store_true")
    args = parser.parse_args()
    _one(quick=True)
    if not args.quick_only:
        _one(quick=False)


if __name__ == "__main__":
    main()
