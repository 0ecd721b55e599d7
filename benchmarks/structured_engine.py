"""Benchmark: the structured H_fb's design engine (design/control/structured/) on arms it never saw.

For the built-in arm and the 8 acceptance arms (the Section V-A sampler, seed 2016, as the
suite's sampled-arm tests draw them), the design inputs are the true arm's Drake linearizations
at the seven identification configurations (not timed); the engine tunes both joints against the
default spec (with ``--spread``: the spec's spread item, its 10 corner models too), and the dense
verification (verify_feedback, 20000 points) checks every target. Printed per arm: wall time,
LP steps and evaluations per stage, the largest normalized goal (<= 1 met), the verification's
verdict with the misses, and Table I's PM and crossover. Targets (printed, not asserted):
<= 30 s worst and <= 15 s median per arm, <= 10 s on the built-in arm.

Run::

    .venv/bin/python benchmarks/structured_engine.py [--spread] [--cross] [--all-starts] [--arms N]
        [--workers N]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from design.analysis.spec import DesignSpec  # noqa: E402
from design.analysis.verification import verify_feedback  # noqa: E402
from design.control.discretize import zoh  # noqa: E402
from design.control.siso_model import siso_approximation  # noqa: E402
from design.control.structured.tune import tune  # noqa: E402
from design.control.structured_feedback import discrete_controller  # noqa: E402
from diagrams.design_inputs import model_design_inputs, spread_models  # noqa: E402
from diagrams.parallel import Jobs, local_first_map  # noqa: E402
from systems.arm_parameters import assist_arm  # noqa: E402
from tests.support.sampled_arms import SEED, draw_arm  # noqa: E402


def _one(label: str, arm, spec: DesignSpec, ts: float, cross: bool, parallel_map,
         all_starts: bool = False) -> float:
    di = model_design_inputs(arm)
    spread = spread_models(arm, spec) if spec.has_spread else ()
    joint_models = [siso_approximation(di.G0, j) for j in range(di.G0.ninputs)]
    t0 = time.perf_counter()
    r = tune(di.models, joint_models, di.resonance_range_hz, spec, ts, spread=spread,
             cross_feedback=cross, parallel_map=parallel_map, all_starts=all_starts)
    wall = time.perf_counter() - t0
    s0 = zoh(di.models[0], ts)
    ctrls = [discrete_controller(s, s0, j, ts) for j, s in enumerate(r.shapes)]
    v = verify_feedback(ctrls, di.models, spec, spread=list(spread) or None,
                        cross=None if r.cross is None else r.cross.discrete(ts))
    stages = "; ".join(f"{st.iterations} steps / {st.evaluations} evals" for st in r.stages)
    table = ", ".join(f"joint {j + 1} PM {m.phase_margin_deg:.2f} deg at {m.crossover_hz:.2f} Hz"
                      for j, m in enumerate(v.margins[0]))
    misses = "" if v.met else " misses: " + ", ".join(f"{m.name} (joint {m.joint}, config {m.configuration})"
                                                      for m in v.misses)
    print(f"{label}: {wall:.1f} s, stages [{stages}], worst goal {r.worst:.4f}, "
          f"verification {'met' if v.met else 'MISSED'}; {table}{misses}", flush=True)
    return wall


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--spread", action="store_true", help="with the spec's spread item")
    ap.add_argument("--arms", type=int, default=8, metavar="N", help="acceptance arms (default 8)")
    ap.add_argument("--cross", action="store_true", help="the cross-term stage when the diagonal misses")
    ap.add_argument("--all-starts", action="store_true", help="the joint stage from each of its 12 starts")
    ap.add_argument("--workers", type=int, default=None, metavar="N", help="processes (default: all cores)")
    args = ap.parse_args(argv)
    spec = DesignSpec().with_spread_item() if args.spread else DesignSpec()
    ts = 0.004
    with Jobs(args.workers) as jobs:
        pmap = local_first_map(jobs.executor)
        built_in = _one("built-in arm", assist_arm(), spec, ts, args.cross, pmap, args.all_starts)
        walls = [_one(f"arm {SEED}/{k}", draw_arm(SEED, k), spec, ts, args.cross, pmap, args.all_starts)
                 for k in range(args.arms)]
    if walls:
        print(f"acceptance arms: median {statistics.median(walls):.1f} s (target <= 15 s), "
              f"worst {max(walls):.1f} s (target <= 30 s); built-in arm {built_in:.1f} s (target <= 10 s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
