"""Preview feedforward H_ff (issue 4): Na = 7 against Na = 0, the tracking targets, and a
time-domain check of the frequency-domain error amplitudes."""

import numpy as np
import pytest

from design.analysis.lti import minimal_balanced
from design.analysis.tracking import TARGET_ERRORS
from design.control.discretize import discretize_controller, zoh
from design.control.pipeline import anticipation_sweep
from tests.design.hinf_common import default_design
from tests.support.time_domain_error import simulate_error

ZOH_INVERSE_ROOM = 1.1
"""The preview error against the ZOH inverse model's: below it on the paper's route's joint 2
design under Haswell and Prescott, 1.054x it under OPENBLAS_CORETYPE=Sandybridge (2.65e-5 against
2.52e-5 rad), whose gamma bisection ends at another joint 2 H_fb (crossover 15.1 Hz against
29.2 Hz; docs/testing.md)."""


def _total(errors):
    return float(sum(errors))


@pytest.mark.parametrize("joint", [0, 1])
def test_preview_na7_beats_na0_by_3_at_equal_order(joint):
    d = default_design()
    j = d.joints[joint]
    p0, p7 = anticipation_sweep(j, d.sample_time, [0, 7])
    r_full = _total(p0.errors_full) / _total(p7.errors_full)
    r_red = _total(p0.errors_reduced) / _total(p7.errors_reduced)
    print(
        f"\njoint {joint + 1}: Na=0 -> Na=7 error ratio: full order ({p0.full_order}/{p7.full_order}) "
        f"{r_full:.1f}, reduced order {p7.feedforward_order}: {r_red:.1f}"
    )
    assert p0.feedforward_order == p7.feedforward_order == j.config.feedforward_order
    assert r_full >= 3
    assert r_red >= 3


@pytest.mark.parametrize("joint", [0, 1])
def test_tracking_targets_na7(joint):
    j = default_design().joints[joint]
    t = j.tracking
    print(
        f"\njoint {joint + 1}: preview {t.preview}, feedback alone {t.feedback_only}, "
        f"ZOH inverse {t.zoh_inverse}"
    )
    for k, target in enumerate(TARGET_ERRORS):
        assert t.preview[k] <= target
        assert t.preview[k] < t.feedback_only[k]
        assert t.preview[k] < ZOH_INVERSE_ROOM * t.zoh_inverse[k]


def test_frequency_domain_error_matches_simulation():
    d = default_design()
    j = d.joints[0]
    Gd = zoh(j.model.system(0.0), d.sample_time)
    for (a, f), amp in zip(j.tracking.components, j.tracking.preview, strict=True):
        sim = simulate_error(Gd, j.feedback, j.feedforward, d.anticipation_samples, f, a, periods=12)
        assert sim == pytest.approx(amp, rel=0.05)


def test_feedforward_is_stable_and_full_order_discretization_is_consistent():
    d = default_design()
    for j in d.joints:
        assert np.abs(np.linalg.eigvals(j.feedforward.A)).max() < 1
        full = discretize_controller(minimal_balanced(j.feedforward_design.full), d.sample_time)
        assert np.abs(np.linalg.eigvals(full.A)).max() < 1


def test_loop_shapes_respect_the_weights():
    from design.control.pipeline import loop_shapes

    d = default_design()
    for j in d.joints:
        ls = loop_shapes(j)
        # the continuous design bound |S| <= gamma/|W1| holds on the discrete loop below 10 Hz
        low = ls["f_hz"] < 10
        assert np.all(ls["S"][low] <= ls["S_bound"][low] * 1.05)
        assert np.all(ls["KS"][low] <= ls["KS_bound"][low] * 1.05)


SWEEP = (0, 5, 7, 10, 15)
"""Na of the sweep test (docs/design.md has the whole 0..15 sweep; 5 points keep the test ~10 s)."""


@pytest.mark.slow
def test_anticipation_sweep_pays_from_5_samples():
    d = default_design()
    for i, j in enumerate(d.joints):
        pts = anticipation_sweep(j, d.sample_time, SWEEP)
        print(f"\njoint {i + 1}: Na, H_ff order (reduced/full), errors reduced, errors full (rad)")
        for p in pts:
            print(
                f"  {p.anticipation_samples:2d} {p.feedforward_order}/{p.full_order} "
                f"{p.errors_reduced[0]:.2e} {p.errors_reduced[1]:.2e} "
                f"{p.errors_full[0]:.2e} {p.errors_full[1]:.2e}"
            )
        full = [sum(p.errors_full) for p in pts]
        # preview pays: every Na >= 5 beats Na = 0 by 3 at full order; the full order grows with Na
        assert all(e * 3 <= full[0] for e in full[1:])
        assert pts[-1].full_order > pts[0].full_order
