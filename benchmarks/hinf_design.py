"""Benchmark: wall time of the controller design of both joints.

Two routes on the built-in arm's Drake linearizations (G_0, W_Delta and the seven configuration
models are computed once, not timed):

- the paper's four-block synthesis with the hand-tuned weights (verified-gamma bisection,
  isolation, reduction, Tustin) plus the preview feedforward: 3 runs (target <= 2 s);
- the default of ``elastic-hinf design``: the structured H_fb tuned against the default spec on
  the seven configurations (:mod:`design.control.structured_feedback`) plus the same feedforward, then
  the spec verification: 1 run (target <= 15 s). It prints the candidates evaluated, the decay
  bound the kept design was tuned to (the soft goal's or the hard one) and whether
  every target is met; then the same search on a pool of 2 workers, as ``design`` runs it
  (the joints' searches and each SLSQP Jacobian of the MIMO stages in parallel), which must give
  the same shapes bit for bit;
- the coupled n x n preview H_ff on the same H_fb (:mod:`design.control.coupled_preview`), and the whole
  default design (structured H_fb, per-joint and coupled H_ff): target <= 30 s.

Run::

    .venv/bin/python benchmarks/hinf_design.py
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from design.analysis.spec import DesignSpec  # noqa: E402
from design.analysis.verification import verify_feedback  # noqa: E402
from design.control.pipeline import design_controllers  # noqa: E402
from design.control.structured_feedback import design_structured_controllers  # noqa: E402
from diagrams.design_inputs import model_design_inputs  # noqa: E402


def main() -> int:
    di = model_design_inputs()
    walls, cpus = [], []
    for k in range(3):
        w0, c0 = time.perf_counter(), time.process_time()
        d = design_controllers(di.G0, di.w_delta, di.resonance_range_hz)
        walls.append(time.perf_counter() - w0)
        cpus.append(time.process_time() - c0)
        print(f"four-block run {k + 1}: wall {walls[-1]:.2f} s, cpu {cpus[-1]:.2f} s")
    orders = ", ".join(
        f"joint {i + 1}: H_fb {j.feedback.nstates}, H_ff {j.feedforward.nstates}"
        for i, j in enumerate(d.joints)
    )
    print(
        f"four-block design of both joints ({orders}): median wall {statistics.median(walls):.2f} s "
        f"(target <= 2 s), median cpu {statistics.median(cpus):.2f} s"
    )
    spec = DesignSpec()
    w0, c0 = time.perf_counter(), time.process_time()
    d, tuning = design_structured_controllers(di.G0, di.w_delta, di.resonance_range_hz, di.models, spec)
    v = verify_feedback([j.feedback for j in d.joints], di.models, spec)
    wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    print(
        f"tuned (structured) design of both joints with verification: wall {wall:.2f} s (target <= 15 s), "
        f"cpu {cpu:.2f} s, {tuning.evaluations} candidates evaluated, "
        f"{'every target met' if v.met else f'{len(v.misses)} target(s) missed'}; tuned to the decay bound "
        f"{tuning.decay_bound:g} 1/s (soft goal {spec.soft_decay_rate:g}), slowest MIMO decay "
        f"{min(v.min_decay_rate):.3f} 1/s"
    )
    from design.blas import single_threaded_blas
    from design.control.coupled_preview import design_coupled_feedforward
    from diagrams.parallel import Jobs, local_first_map

    # as `elastic-hinf design` runs it: the joints' searches and each Jacobian of the MIMO stages
    # through a pool of 2 workers (design.control.minimax), the same design bit for bit
    with Jobs(2) as jobs:
        w0, c0 = time.perf_counter(), time.process_time()
        with single_threaded_blas():
            dp, tp = design_structured_controllers(di.G0, di.w_delta, di.resonance_range_hz, di.models, spec,
                                                   parallel_map=local_first_map(jobs.executor))
        pooled = time.perf_counter() - w0
    same = tp.evaluations == tuning.evaluations and all(
        a.vector().tobytes() == b.vector().tobytes() for a, b in zip(tp.shapes, tuning.shapes, strict=True))
    print(
        f"tuned (structured) design on a pool of 2 workers: wall {pooled:.2f} s (target <= 15 s), "
        f"cpu of this process {time.process_time() - c0:.2f} s, {tp.evaluations} candidates, "
        f"{'the same shapes bit for bit' if same else 'ANOTHER DESIGN'}"
    )

    w1 = time.perf_counter()
    # single-threaded BLAS, as design.control.pipeline.design_controllers runs it: called bare, the
    # synthesis ran with OpenBLAS threads and took 37-52 s at load 5 against 2.7-4.7 s
    with single_threaded_blas():
        c = design_coupled_feedforward(di.G0, d.joints, d.sample_time, d.anticipation_samples)
    coupled = time.perf_counter() - w1
    print(
        f"coupled preview H_ff ({c.full.nstates} -> {c.discrete.nstates} states, gamma "
        f"{c.synthesis.gamma_verified:.3g}, {c.synthesis.iterations} levels): wall {coupled:.2f} s; "
        f"whole default design (structured H_fb, both H_ff structures, verification): wall "
        f"{wall + coupled:.2f} s, with the pooled H_fb {pooled + coupled:.2f} s (target <= 30 s)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
