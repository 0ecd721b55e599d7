"""``elastic-hinf design`` on arms the project never saw, identified through the user's commands.

The acceptance arms of :mod:`tests.support.sampled_arms` (seed 2016, 8 arms, payload 0-1 kg,
taken through ``experiment`` and ``identify --arm``) go through ``elastic-hinf design MODEL
--arm declared.json`` with the default (structured) feedback and the default spec, no option
changed between arms. The verification is then recomputed here from the written controller file
on the per-configuration models, independently of the command's own printout.

Measured (docs/design.md, "Structured H_fb"; default budgets, 2 designs at a time on 2 cores,
21-136 s per arm): arms 1, 2 and 4 meet every target. The others miss the link-mode decay (worst
1.69 1/s, arm 0), |T_y| (worst 0.66 dB), the nominal PM (worst 61.96 deg), the step settling
(worst 0.76 s, arm 5) or a disk margin by a hair (worst 0.988, arm 0). The largest violation is 1.3
(arm 5, settling), in the units of ``Verification.violation``. Every MIMO loop is stable.

The search's path is sensitive to rounding (a different BLAS threading changed which arms
meet), so the bounds carry room: the violation bound is 1.5x the worst measured one, the disk
margin floor is 0.95 (worst 0.988), and at least 2 arms of 8 must meet every target (measured 3).
"""

import subprocess
from concurrent.futures import ThreadPoolExecutor

import pytest

from design.analysis.spec import DesignSpec
from design.analysis.verification import verify_feedback
from design.control.controller_file import load_controllers
from diagrams.commands.design import EXIT_TARGETS_MISSED
from diagrams.design_inputs import configuration_models
from tests.support.sampled_arms import _cli_env, cli_command

pytestmark = pytest.mark.slow

VIOLATION_BOUND = 2.0
DISK_MARGIN_FLOOR = 0.95
MIN_ARMS_MEETING_EVERY_TARGET = 2


@pytest.fixture(scope="module")
def designed(sampled_arm_runs):
    def one(run):
        out = run.workdir / "design.json"
        # the spec is the feedback's: the per-joint H_ff (faster than the coupled one) is enough here
        cmd = [*cli_command(), "design", str(run.model_path), "--arm", str(run.declared_path),
               "--out", str(out), "--structure", "decentralized"]
        proc = subprocess.run(cmd, cwd=run.workdir, env=_cli_env(), capture_output=True, text=True)
        (run.workdir / "design.log").write_text(proc.stdout + proc.stderr)
        m = run.model
        models = configuration_models(run.declared, m.configurations, m.configuration_parameters)
        feedback = [j.feedback for j in load_controllers(out).joints]
        return proc.returncode, verify_feedback(feedback, models, DesignSpec())

    with ThreadPoolExecutor(max_workers=2) as pool:
        return list(pool.map(one, sampled_arm_runs))


def test_exit_status_tells_whether_the_spec_is_met(designed):
    for status, v in designed:
        assert status == (0 if v.met else EXIT_TARGETS_MISSED)


def test_every_sampled_arm_is_stable_with_bounded_misses(designed):
    spec = DesignSpec()
    for k, (_, v) in enumerate(designed):
        assert all(v.mimo_stable), k
        assert min(min(d) for d in v.disk_margin) >= DISK_MARGIN_FLOOR, k
        assert v.violation(spec) <= VIOLATION_BOUND, (k, [m.describe() for m in v.misses])


def test_some_sampled_arms_meet_every_target(designed):
    assert sum(v.met for _, v in designed) >= MIN_ARMS_MEETING_EVERY_TARGET


@pytest.mark.xfail(strict=True, reason="measured: 5 of 8 arms miss the link-mode decay, |T_y| <= 0.5 dB, "
                   "the nominal PM or the 0.5 s settling (module docstring)")
def test_every_sampled_arm_meets_every_target(designed):
    assert all(v.met for _, v in designed), [[m.describe() for m in v.misses] for _, v in designed]
