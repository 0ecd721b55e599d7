"""Experiment 1 on a sampled arm the project never saw, through the user's commands: the default
``elastic-hinf design`` (structured H_fb, coupled H_ff with each joint's weights divided by its
per-joint gamma) of acceptance arm 0 (seed 2016, 0.91 kg mounted and declared), simulated on the
true arm beside the inversion-based loop tuned on it (the nominal target of the coupling-aware
design: preview max |e| at most 2x the inversion-based loop's, per joint and part).

| max \\|e\\| preview / inversion-based, joint 1 / 2 | low part | high part | source |
|---|---|---|---|
| weights divided, cross payload goal (the default) | 0.50 / 1.41 | 0.21 / 0.07 | measured (b) |
| weights divided, the goal off | 0.47 / 1.54 | 0.11 / 0.10 | measured (a) |
| weights undivided (before) | 5.99 / 0.91 | 1.41 / 0.10 | measured |
| asserted | <= 2 | <= 2 | the coupling-aware design's nominal target |

(a) docs/design.md; 0.76 / 1.42 and 0.29 / 0.07 on a later identification, (b)'s.
(b) docs/design.md, "Payload tracking goal".

The design is the one of the design acceptance (tests/diagrams/test_sampled_arms_design.py),
whatever its exit status: the tracking target is the feedforward's.
"""

import numpy as np
import pytest

from design.control.controller_file import load_controllers
from diagrams.experiments import build_tracking_loop, run_tracking
from diagrams.pid_tuning import tune_pid

pytestmark = pytest.mark.slow

RATIO_BOUND = 2.0


def test_coupled_preview_tracks_within_2x_of_the_inversion_based_loop(sampled_arm_designs):
    # the design of the acceptance run (exit status 0 or 3: the file is written either way, and
    # --allow-missed-targets changes only the status)
    run = sampled_arm_designs[0].run
    assert run.index == 0
    design = load_controllers(sampled_arm_designs[0].design_path)
    assert design.structure == "coupled" and design.nominal_configuration == (0.0, 0.0)
    arm = run.true_arm
    pid = tune_pid(arm, sample_time=design.sample_time)
    errors = {}
    for kind, ctrl in (("preview", design), ("pid", pid)):
        r = run_tracking(build_tracking_loop(ctrl, arm), arm)
        errors[kind] = np.array([[m.max_abs_error for m in r.metrics[p]] for p in ("low", "high")])
    ratio = errors["preview"] / errors["pid"]
    assert np.all(ratio <= RATIO_BOUND), ratio
