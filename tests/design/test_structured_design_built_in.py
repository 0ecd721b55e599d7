"""The default (structured) feedback design on the built-in arm's exact-linearization model,
against the paper's four-block synthesis with the hand-tuned weights, both verified on the sampled
loops of the seven configurations with the default spec, and with the spread item on."""

import pytest

from design.analysis.spec import DesignSpec
from design.analysis.verification import verify_feedback
from design.control.pipeline import design_controllers
from design.control.structured_feedback import design_structured_controllers
from diagrams.design_inputs import model_design_inputs, spread_models
from diagrams.parallel import Jobs, local_first_map
from systems.arm_parameters import assist_arm

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def verifications():
    di = model_design_inputs(assist_arm())
    spec = DesignSpec()
    # on 2 workers as `design` runs it (the same design bit for bit: benchmarks/hinf_design.py)
    with Jobs(2) as jobs:
        structured, tuning = design_structured_controllers(
            di.G0, di.w_delta, di.resonance_range_hz, di.models, spec,
            parallel_map=local_first_map(jobs.executor))
    four_block = design_controllers(di.G0, di.w_delta, di.resonance_range_hz)
    return {name: verify_feedback([j.feedback for j in d.joints], di.models, spec)
            for name, d in (("structured", structured), ("four-block", four_block))}, structured, tuning


@pytest.fixture(scope="module")
def spread_verifications():
    """The structured and the four-block H_fb verified with the spread item on (the Section V-A
    spread, :meth:`DesignSpec.with_spread_item`), the structured one tuned with it. The soft
    decay goal is off here, as when the item was measured (with it the fixture took 73 s against
    19 s in the suite)."""
    di = model_design_inputs(assist_arm())
    spec = DesignSpec(soft_decay_rate=DesignSpec().min_decay_rate).with_spread_item()
    spread = spread_models(assist_arm(), spec)
    with Jobs(2) as jobs:
        structured, _ = design_structured_controllers(
            di.G0, di.w_delta, di.resonance_range_hz, di.models, spec, spread=spread,
            parallel_map=local_first_map(jobs.executor))
    four_block = design_controllers(di.G0, di.w_delta, di.resonance_range_hz)
    return {name: verify_feedback([j.feedback for j in d.joints], di.models, spec, spread=spread)
            for name, d in (("structured", structured), ("four-block", four_block))}


def test_structured_design_improves_on_the_four_block_design(verifications):
    # measured (docs/design.md): structured every target met (settling 0.468 s, |T_y| 0.45 dB,
    # slowest MIMO decay 2.1 1/s); four-block 9 misses (MIMO decay 0.92 1/s, settling 2.20 s)
    v, _, _ = verifications
    s, f = v["structured"], v["four-block"]
    assert all(s.mimo_stable) and min(s.min_decay_rate) >= DesignSpec().min_decay_rate
    assert min(min(d) for d in s.disk_margin) >= DesignSpec().disk_margin
    assert s.violation(DesignSpec()) < f.violation(DesignSpec())
    assert len(s.misses) < len(f.misses)
    assert max(s.settling_time_s) < 0.6 < max(f.settling_time_s)


def test_structured_preview_tracking_meets_the_targets(verifications):
    # the preview H_ff of Fig. 6 on the structured H_fb: the design targets of docs/design.md
    # (1 rad at 0.2 Hz within 1e-4 rad, 0.05 rad at 2 Hz within 5e-5 rad)
    _, d, _ = verifications
    for j in d.joints:
        low, high = j.tracking.preview
        assert low <= 1e-4 and high <= 5e-5
        assert all(p < f for p, f in zip(j.tracking.preview, j.tracking.feedback_only, strict=True))


def test_structured_design_meets_every_target_on_the_built_in_arm(verifications):
    v, _, _ = verifications
    assert v["structured"].met, [m.describe() for m in v["structured"].misses]


def test_spread_item_bounds_table_ii_on_the_corners(spread_verifications):
    # measured (docs/design.md, "Spread item"): worst sigma_max(S) 6.81 dB, sigma_max(T) 7.29 dB on
    # the ten spread models against 7.02 / 8.46; the four-block H_fb 12-14 dB at 3 kg
    s, f = spread_verifications["structured"], spread_verifications["four-block"]
    assert s.met, [m.describe() for m in s.misses]
    assert len(s.spread_sensitivity_db) == 10
    assert max(s.spread_sensitivity_db) <= DesignSpec().max_sensitivity_spread_db
    assert max(s.spread_complementary_db) <= DesignSpec().max_complementary_spread_db
    assert any(m.name == "max_sensitivity_spread_db" for m in f.misses)
