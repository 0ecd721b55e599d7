"""Study: the structured H_fb search with Section V-A payload corners, its time and its Table II.

The default spec covers the identified configurations of the nominal arm; Table II's worst sets
carry ~3 kg (docs/design.md, "Table II"). This probe adds four corner models at q_0 = (0, 0) to
the search of :mod:`design.control.structured_feedback` (plant with the corner's parameters,
compensator with the nominal arm):

- 1.5 kg, nominal K and F_v;
- 3 kg with (K, F_v) scaled by (0.7, 0.7), (1.3, 0.7) and (0.7, 1.3), both joints,

and MIMO goals sigma_max(S) <= 7.02 dB and sigma_max(T) <= 8.46 dB on them (the paper's Table II,
slack 0.2 dB; SISO versions in the per-joint stage), by subclassing the search's private problem
(a probe, not a supported API). It prints the search time, the default spec's verification, and
the worst |S|max / |T|max of eqs (28)-(31) over the 100 Table II sets of seed 0 (the per-joint
H_ff, the built-in arm as the estimate). Measured on the 2-core machine: 334-361 s, 17103
candidates; slowest decay 1.96 1/s and |T_y| 0.52 dB (two default targets missed by a hair);
Table II 6.00 / 6.86 dB (the default design's: 11.9 / 12.2 dB).

Run (about 6 min)::

    .venv/bin/python benchmarks/payload_corner_probe.py
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import control  # noqa: E402
import numpy as np  # noqa: E402
import scipy.signal as sig  # noqa: E402

import design.control.structured_feedback as sf  # noqa: E402
from design import paper  # noqa: E402
from design.analysis.lti import freqresp  # noqa: E402
from design.analysis.spec import DesignSpec  # noqa: E402
from design.analysis.verification import verify_feedback  # noqa: E402
from design.control.discretize import zoh  # noqa: E402
from diagrams.design_inputs import model_design_inputs  # noqa: E402
from diagrams.loops.compensated_arm import linearize_compensated_arm  # noqa: E402
from diagrams.monte_carlo.sensitivity import SensitivityStudy  # noqa: E402
from diagrams.pid_tuning import tune_pid  # noqa: E402
from systems.arm_parameters import assist_arm  # noqa: E402
from systems.uncertain_parameters import sample_parameter_sets  # noqa: E402

CORNERS = ((1.5, 1.0, 1.0), (3.0, 0.7, 0.7), (3.0, 1.3, 0.7), (3.0, 0.7, 1.3))
"""(payload kg, K factor, F_v factor) of each extra model."""

S_BOUND, T_BOUND, SLACK_DB = 7.02, 8.46, 0.2


def corner_models(arm, ts: float) -> list:
    """ZOH-sampled Sigma at (0, 0) for each corner, compensator with ``arm``."""
    out = []
    for p, kf, ff in CORNERS:
        a = arm.with_payload(p).replace(stiffness=tuple(kf * np.asarray(arm.stiffness)),
                                        link_friction=tuple(ff * np.asarray(arm.link_friction)))
        out.append(zoh(control.ss(linearize_compensated_arm(a, (0.0, 0.0), estimate=arm)), ts))
    return out


def problem_with_corners(corners):
    """A subclass of the search's problem adding the corner goals."""

    class Problem(sf._Problem):
        def __init__(self, *args, **kw):
            super().__init__(*args, **kw)
            self.corner_responses = [np.moveaxis(freqresp(g, self.w), 2, 0) for g in corners]

        def _siso(self, shape, joint):
            h = sf._zpk_response(*self.controller(shape, joint), self.zgrid)
            out = []
            for g in self.corner_responses:
                L = g[:, joint, joint] * h
                S = 1.0 / (1.0 + L)
                out += [20 * np.log10(np.abs(S).max()) - S_BOUND + SLACK_DB,
                        20 * np.log10(np.abs(L * S).max()) - T_BOUND + SLACK_DB]
            return out

        def _mimo(self, shapes):
            h = np.stack([sf._zpk_response(*self.controller(s, j), self.zgrid)
                          for j, s in enumerate(shapes)], -1)
            ctrls = [sig.zpk2ss(*self.controller(s, j)) for j, s in enumerate(shapes)]
            out = []
            for g, gd in zip(self.corner_responses, corners, strict=True):
                S = np.linalg.inv(np.eye(self.n) + g * h[:, None, :])
                s_db = 20 * np.log10(np.linalg.svd(S, compute_uv=False)[:, 0].max())
                t_db = 20 * np.log10(np.linalg.svd(np.eye(self.n) - S, compute_uv=False)[:, 0].max())
                rho = sf._closed_loop(gd, ctrls, self.ts, 1.0, 0, 0.05)[0]
                out.append((rho, s_db, t_db))
            return out

        def joint_goals(self, shape, joint, with_poles):
            return np.concatenate([super().joint_goals(shape, joint, with_poles), self._siso(shape, joint)])

        def joint_violations(self, shape, joint, with_poles):
            v, report = super().joint_violations(shape, joint, with_poles)
            return v + [max(0.0, x) for x in self._siso(shape, joint)], report

        def mimo_goals(self, shapes):
            g = list(super().mimo_goals(shapes))
            for rho, s_db, t_db in self._mimo(shapes):
                g += [(rho - 0.999) * 100.0, s_db - S_BOUND + SLACK_DB, t_db - T_BOUND + SLACK_DB]
            return np.asarray(g)

        def mimo_violations(self, shapes):
            v, report = super().mimo_violations(shapes)
            m = self._mimo(shapes)
            for rho, s_db, t_db in m:
                v += [sf._instability(rho), max(0.0, s_db - S_BOUND + SLACK_DB),
                      max(0.0, t_db - T_BOUND + SLACK_DB)]
            report["corners"] = m
            return v, report

    return Problem


def main() -> int:
    arm = assist_arm()
    ts = paper.SAMPLE_TIME
    di = model_design_inputs()
    default_problem = sf._Problem
    sf._Problem = problem_with_corners(corner_models(arm, ts))
    try:
        t0 = time.perf_counter()
        d, tuning = sf.design_structured_controllers(di.G0, di.w_delta, di.resonance_range_hz, di.models,
                                                     DesignSpec(), structure="decentralized")
        wall = time.perf_counter() - t0
    finally:
        sf._Problem = default_problem
    print(f"search with {len(CORNERS)} corner models: {wall:.1f} s, {tuning.evaluations} candidates, "
          f"score {tuning.score:.3g}")
    for (p, kf, ff), (rho, s_db, t_db) in zip(CORNERS, tuning.report["mimo"]["corners"], strict=True):
        print(f"  corner {p:g} kg, K x {kf:g}, F_v x {ff:g}: sigma_max S {s_db:.2f} dB, T {t_db:.2f} dB, "
              f"spectral radius {rho:.4f}")
    v = verify_feedback([j.feedback for j in d.joints], di.models, DesignSpec())
    print("default spec: " + ("every target met" if v.met else "; ".join(m.describe() for m in v.misses)))
    study = SensitivityStudy(d, tune_pid(arm, sample_time=ts), arm)
    r = [study.evaluate(s) for s in sample_parameter_sets(arm, 100, seed=0)]
    print(f"Table II over 100 sets (seed 0): preview worst |S|max {max(x.s2_peak_db for x in r):.2f} dB, "
          f"|T|max {max(x.t2_peak_db for x in r):.2f} dB (paper 7.02 / 8.46)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
