"""``elastic-hinf design`` on arms the project never saw, identified through the user's commands.

The first acceptance arms of :mod:`tests.support.sampled_arms` (seed 2016, payload 0-1 kg,
taken through ``experiment`` and ``identify --arm``; 3 of the 8 by default, all 8 with
``ELASTIC_HINF_DESIGN_ARMS=8``) go through ``elastic-hinf design MODEL --arm declared.json``
with the default (structured) feedback and the default spec, no option changed between arms.
The verification is then recomputed here from the written controller file on the
per-configuration models, independently of the command's own printout.

Measured (docs/design.md, "Link-mode cross feedback"; default budgets, 2 designs at a time on 2
busy cores, 50-220 s per arm): every arm meets every target. On arm 4 the decentralized H_fb
does; on the other seven the diagonal MIMO stage missed and the link-mode cross terms were added
(arms 1 and 2 met the spec with a diagonal H_fb in an earlier build, by a hair: the search is
rounding-sensitive). Before the cross terms, 5 of 8 arms missed the link-mode decay (worst 1.69
1/s), |T_y| (0.66 dB), the nominal PM (61.96 deg) or the settling (0.76 s). The loop-at-a-time
disk margins (each plant input broken, the other loop closed) are >= 1 as well. With the spec's
soft decay goal (2.5 1/s, docs/design.md "Soft decay goal"): every arm still meets every target,
32-157 s per arm, the soft goal reached on arms 0, 2, 3, 5 and 6. In the CI run of 2026-12-22 (a
2.2x slower machine, all 8 arms): every arm met every target, 6580-32791 candidates per arm, the
soft goal reached on arms 0, 1, 3, 5 and 6; the 8 designs took 1058 s of the suite, which is why
the default suite designs the first 3 only.

The search's path is sensitive to rounding (a different BLAS threading changed which arms
met), so the stability and violation bounds of the first test carry room.
"""

import json

import pytest

from design.analysis.spec import DesignSpec
from design.analysis.verification import verify_feedback
from design.control.controller_file import load_controllers
from diagrams.commands.design import EXIT_TARGETS_MISSED
from diagrams.design_inputs import configuration_models, identified_tracking_payload_model
from tests.support.sampled_arms import design_arm_count

pytestmark = pytest.mark.slow

VIOLATION_BOUND = 2.0
DISK_MARGIN_FLOOR = 0.95


@pytest.fixture(scope="module")
def designed(sampled_arm_designs):
    """(exit status, verification recomputed here from the written file) per designed arm."""
    out = []
    for d in sampled_arm_designs:
        m = d.run.model
        models = configuration_models(d.run.declared, m.configurations, m.configuration_parameters)
        cf = load_controllers(d.design_path)
        feedback = [j.feedback for j in cf.joints]
        out.append((d.status, verify_feedback(feedback, models, DesignSpec(), cross=cf.cross_feedback)))
    return out


def test_the_designed_arms_are_the_first_acceptance_arms(sampled_arm_designs):
    assert [d.run.index for d in sampled_arm_designs] == list(range(design_arm_count()))


def test_exit_status_tells_whether_the_spec_is_met(designed):
    for status, v in designed:
        assert status == (0 if v.met else EXIT_TARGETS_MISSED)


def test_every_sampled_arm_is_stable_with_bounded_misses(designed):
    spec = DesignSpec()
    for k, (_, v) in enumerate(designed):
        assert all(v.mimo_stable), k
        assert min(min(d) for d in v.disk_margin) >= DISK_MARGIN_FLOOR, k
        assert v.violation(spec) <= VIOLATION_BOUND, (k, [m.describe() for m in v.misses])


def test_every_sampled_arm_meets_every_target(designed):
    assert all(v.met for _, v in designed), [[m.describe() for m in v.misses] for _, v in designed]


def test_the_payload_descent_keeps_the_bound_it_records_and_reaches_the_goal(sampled_arm_designs):
    """The cross payload goal (on in the default spec) through ``elastic-hinf design``: on every
    arm whose H_fb carries cross terms, the tuning file records whether the descent kept a step
    and to which bound, and r_i recomputed here from the written controller file is within that
    bound. Measured on the first three arms (docs/design.md, "Payload tracking goal"): 2016/0
    stopped at r_1 8.27, 2016/1 reached the goal, 2016/2 is diagonal; so the goal must be reached
    on one arm at least."""
    spec = DesignSpec()
    reached = []
    for d in sampled_arm_designs:
        tuning = json.loads(d.design_path.with_name(d.design_path.stem + "_tuning.json").read_text())
        cf = load_controllers(d.design_path)
        assert ("cross_feedback" in tuning) == (cf.cross_feedback is not None), d.run.index
        if cf.cross_feedback is None:
            continue
        m = d.run.model
        models = configuration_models(d.run.declared, m.configurations, m.configuration_parameters)
        payload = identified_tracking_payload_model(d.run.declared, m.configurations,
                                                    m.configuration_parameters, spec)
        v = verify_feedback([j.feedback for j in cf.joints], models, spec, cross=cf.cross_feedback,
                            payload=payload)
        assert len(v.cross_payload_ratio) == 2, d.run.index
        if tuning["cross_payload_goal"]:
            bound = tuning["cross_payload_bound"]
            assert bound >= spec.soft_cross_payload_ratio, d.run.index
            assert max(v.cross_payload_ratio) <= bound, (d.run.index, v.cross_payload_ratio, bound)
            reached.append(bound == spec.soft_cross_payload_ratio and v.payload_goal_met(spec))
        else:
            assert "cross_payload_bound" not in tuning, d.run.index
    assert any(reached), reached
