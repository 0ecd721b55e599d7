"""Benchmark: real-time factor of the two closed loops (Fig. 4 preview H-inf, Fig. 10
inversion-based) on experiment 1 (15 s of tracking), Ts = 4 ms.

Prints, for each loop and integrator setting, the real-time factor (simulated seconds per wall
second and per CPU second of this process, median of 3 runs; CPU time is less disturbed by other
load on the machine). Target: RTF >= 40 (the README's "Benchmarks" list; measurements and the
per-sample costs in docs/closed_loops.md "Speed"). The preview loop uses the paper's four-block
H-infinity design (``design_controllers``) computed from the Drake model (``--fixture`` uses the
test fixture design instead, which
has the same interface; the controller order hardly matters since the controller is a C++
``LinearSystem``). Run::

    .venv/bin/python benchmarks/closed_loops.py [--fixture]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from diagrams.experiments import build_tracking_loop  # noqa: E402
from diagrams.loops.closed_loop import IntegratorConfig  # noqa: E402
from diagrams.pid_tuning import tune_pid  # noqa: E402
from diagrams.scenario import Experiments  # noqa: E402
from systems.arm_parameters import assist_arm  # noqa: E402

EXPERIMENT_1 = Experiments().tracking
"""Experiment 1 of the default scenario (its duration is the simulated time)."""


def preview_design(fixture: bool):
    """(design, label) of the preview loop: the test fixture's or the four-block design from the
    Drake model (also :mod:`benchmarks.batched_throughput`'s)."""
    if fixture:
        from tests.support.fixture_design import fixture_design

        return fixture_design(), "fixture design (test-only)"
    from design.control.pipeline import design_controllers
    from diagrams.design_inputs import model_design_inputs

    di = model_design_inputs()
    design = design_controllers(di.G0, di.w_delta, di.resonance_range_hz)
    return design, "four-block design from the Drake model"


def time_run(loop, integrator) -> tuple[float, float]:
    start, cpu = time.perf_counter(), time.process_time()
    loop.run(EXPERIMENT_1.duration, integrator=integrator)
    d = EXPERIMENT_1.duration
    return d / (time.perf_counter() - start), d / (time.process_time() - cpu)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fixture", action="store_true", help="use the test fixture preview design")
    args = parser.parse_args(argv)
    arm = assist_arm()
    design, label = preview_design(args.fixture)
    loops = {"preview H-inf (Fig. 4)": build_tracking_loop(design, arm),
             "inversion-based (Fig. 10)": build_tracking_loop(tune_pid(arm), arm)}
    print(f"experiment 1, {EXPERIMENT_1.duration:g} s simulated, Ts = 4 ms; preview loop: {label}")
    print(f"{'loop':<28} {'integrator':<26} {'RTF wall':>9} {'RTF cpu':>8}")
    for name, loop in loops.items():
        for frac in (1.0, 0.5):
            cfg = IntegratorConfig(step_fraction=frac)
            runs = [time_run(loop, cfg) for _ in range(3)]
            wall = statistics.median(r[0] for r in runs)
            cpu = statistics.median(r[1] for r in runs)
            step = "RK3 fixed step Ts" + ("" if frac == 1.0 else f" x {frac:g}")
            print(f"{name:<28} {step:<26} {wall:9.1f} {cpu:8.1f}")
    print("target: RTF >= 40 (README, Benchmarks; docs/closed_loops.md, Speed)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
