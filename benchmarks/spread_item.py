"""Benchmark: the spec's spread item on the built-in arm, its design time and its Table II.

The spread item (off in the default spec; ``elastic-hinf spec --spread`` turns it on) bounds
sigma_max(S) and sigma_max(T) of the MIMO loop at (0, 0) by Table II's 7.02 / 8.46 dB on ten corner
models of the Section V-A spread (payload up to 3 kg; K x 0.7-1.3,
F_v and F_vm x 0.7: :mod:`design.analysis.spread`). This designs the default structured H_fb with
the coupled H_ff (``elastic-hinf design``'s route) on the built-in arm's Drake linearizations with
the spread item (:meth:`DesignSpec.with_spread_item`) and without it (the default), verifies each
against its spec, and prints the design time, the candidates, every target's status, the spread
models' peaks and the worst |S|max / |T|max of eqs (28)-(31) over the 100 Table II sets of seed 0
(:class:`diagrams.monte_carlo.sensitivity.SensitivityStudy`, the built-in arm as the estimate).

Run (about 1 min)::

    .venv/bin/python benchmarks/spread_item.py
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from design import paper  # noqa: E402
from design.analysis.spec import DesignSpec  # noqa: E402
from design.analysis.verification import verify_feedback  # noqa: E402
from design.control.structured_feedback import design_structured_controllers  # noqa: E402
from diagrams.design_inputs import model_design_inputs, spread_models  # noqa: E402
from diagrams.monte_carlo.sensitivity import SensitivityStudy  # noqa: E402
from diagrams.pid_tuning import tune_pid  # noqa: E402
from systems.arm_parameters import assist_arm  # noqa: E402
from systems.uncertain_parameters import sample_parameter_sets  # noqa: E402


def run(spec: DesignSpec, name: str, di, arm) -> None:
    """Design, verify and evaluate Table II with ``spec``; print one block."""
    spread = spread_models(arm, spec)
    t0 = time.perf_counter()
    d, tuning = design_structured_controllers(di.G0, di.w_delta, di.resonance_range_hz, di.models, spec,
                                              structure="coupled", spread=spread)
    wall = time.perf_counter() - t0
    v = verify_feedback([j.feedback for j in d.joints], di.models, spec, cross=d.law.cross_feedback,
                        spread=spread)
    print(f"{name}: design {wall:.1f} s, {tuning.evaluations} candidates, "
          + ("every target met" if v.met else "; ".join(m.describe() for m in v.misses)))
    m = v.margins[0]
    print("  PM " + " / ".join(f"{x.phase_margin_deg:.1f}" for x in m) + " deg, crossover "
          + " / ".join(f"{x.crossover_hz:.1f}" for x in m) + " Hz, |T_y| "
          + " / ".join(f"{x.max_complementary_db:.2f}" for x in m)
          + f" dB, slowest decay {min(v.min_decay_rate):.3f} 1/s, settling "
          + " / ".join(f"{t:.3f}" for t in v.settling_time_s) + " s")
    if v.spread_sensitivity_db:
        print(f"  {len(spread)} spread models: worst sigma_max(S) {max(v.spread_sensitivity_db):.2f} dB, "
              f"sigma_max(T) {max(v.spread_complementary_db):.2f} dB")
    study = SensitivityStudy(d, tune_pid(arm, sample_time=paper.SAMPLE_TIME), arm)
    sets = sample_parameter_sets(arm, 100, seed=0)
    r = [study.evaluate(s) for s in sets]
    light = [x for x, s in zip(r, sets, strict=True) if s.payload <= 1.0]
    print(f"  Table II over 100 sets (seed 0): preview worst |S|max {max(x.s2_peak_db for x in r):.2f} dB, "
          f"|T|max {max(x.t2_peak_db for x in r):.2f} dB (paper 7.02 / 8.46); sets up to 1 kg: "
          f"{max(x.s2_peak_db for x in light):.2f} / {max(x.t2_peak_db for x in light):.2f} dB")


def main() -> int:
    arm = assist_arm()
    di = model_design_inputs()
    run(DesignSpec().with_spread_item(), "spread item on (spec --spread)", di, arm)
    run(DesignSpec(), "default spec (spread item off)", di, arm)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
