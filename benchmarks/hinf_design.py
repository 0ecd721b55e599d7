"""Benchmark: wall time of the H-infinity design of both joints (issue 4, target <= 2 s).

Feedback (four-block synthesis with verified-gamma bisection, isolation, reduction, Tustin) and
preview feedforward (model matching, reduction, Tustin) of both joints of the default arm, from
the Drake model's G_0 and W_Delta (the inputs are computed once, not timed). Prints the wall and
CPU time of each of 3 runs and their median. Run::

    .venv/bin/python benchmarks/hinf_design.py
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from design.pipeline import design_controllers  # noqa: E402
from diagrams.design_inputs import model_design_inputs  # noqa: E402


def main() -> int:
    di = model_design_inputs()
    walls, cpus = [], []
    for k in range(3):
        w0, c0 = time.perf_counter(), time.process_time()
        d = design_controllers(di.G0, di.w_delta, di.resonance_range_hz)
        walls.append(time.perf_counter() - w0)
        cpus.append(time.process_time() - c0)
        print(f"run {k + 1}: wall {walls[-1]:.2f} s, cpu {cpus[-1]:.2f} s")
    orders = ", ".join(
        f"joint {i + 1}: H_fb {j.feedback.nstates}, H_ff {j.feedforward.nstates}"
        for i, j in enumerate(d.joints)
    )
    print(
        f"design of both joints ({orders}): median wall {statistics.median(walls):.2f} s "
        f"(target <= 2 s), median cpu {statistics.median(cpus):.2f} s"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
