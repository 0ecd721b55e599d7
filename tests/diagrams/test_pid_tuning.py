"""The inversion-based controller's PID R(z) (Section V-A): crossover, margins, stability."""

import control
import numpy as np
import pytest

from diagrams.monte_carlo.sensitivity import pid_system
from diagrams.pid_tuning import DEFAULT_CROSSOVER_HZ, pid_margins, torque_to_motor_angle, tune_pid
from systems.arm_parameters import assist_arm


def test_pid_meets_its_crossover_and_gain_margin_and_stabilizes_the_mimo_arm():
    arm = assist_arm()
    pid = tune_pid(arm, 0.004, min_gain_margin_db=6.0)
    margins = pid_margins(pid, arm)
    for m, fc in zip(margins, DEFAULT_CROSSOVER_HZ, strict=True):
        assert m.stable
        assert m.crossover_hz == pytest.approx(fc, rel=1e-6)  # k_p scaled to cross exactly there
        assert m.gain_margin_db >= 6.0 and m.phase_margin_deg > 45.0
    G = control.c2d(torque_to_motor_angle(arm), 0.004, method="zoh")
    cl = control.feedback(G * pid_system(pid, 0.004), np.eye(2))
    assert np.max(np.abs(np.linalg.eigvals(cl.A))) < 1.0


def test_unreachable_gain_margin_raises():
    with pytest.raises(ValueError, match="no PID reaches a 40.0 dB gain margin"):
        tune_pid(assist_arm(), 0.004, min_gain_margin_db=40.0)
