"""Experiments 1-3 on the nonlinear arm, with both controllers.

Fast tests use the TEST-ONLY fixture preview design (tests/support) and the tuned PID; the slow
ones use the issue-4 H-infinity design computed from the Drake model (~20 s, once per module).
"""

import numpy as np
import pytest

from diagrams.experiment_plots import (
    plot_load_drop,
    plot_motor_references,
    plot_output_step,
    plot_tracking_errors,
)
from diagrams.experiments import (
    build_tracking_loop,
    load_drop_experiment,
    output_step_experiment,
    payload_targets,
    run_tracking,
    settling_time,
    tracking_experiment,
)
from diagrams.loops.closed_loop import IntegratorConfig
from diagrams.loops.compensated_arm import equilibrium
from diagrams.loops.preview import build_preview_loop
from diagrams.pid_tuning import tune_pid
from diagrams.scenario import Experiments
from systems.arm_parameters import assist_arm
from systems.references import LinkMotion, SinusoidSegment
from tests.support.fixture_design import fixture_design
from tests.support.linear_prediction import (
    input_disturbance_residual,
    predicted_error,
    sampled_compensated_arm,
)


@pytest.fixture(scope="module")
def arm():
    return assist_arm()


@pytest.fixture(scope="module")
def pid(arm):
    return tune_pid(arm)


@pytest.fixture(scope="module")
def hinf_design():
    from design.control.pipeline import design_controllers
    from diagrams.design_inputs import model_design_inputs

    di = model_design_inputs()
    return design_controllers(di.G0, di.w_delta, di.resonance_range_hz)


def test_settling_time():
    t = np.arange(0, 1.0, 0.01)
    y = np.where(t < 0.3, 0.5, 1.0)
    assert settling_time(t, y, 1.0, 0.05, 0.0) == pytest.approx(0.3)
    assert settling_time(t, np.ones_like(t), 1.0, 0.05, 0.0) == 0.0
    assert settling_time(t, np.zeros_like(t), 1.0, 0.05, 0.0) == np.inf


def test_tracking_metrics_and_payload_effect(arm, pid):
    loop = build_tracking_loop(pid, arm)
    nominal = run_tracking(loop, arm)
    loaded = run_tracking(loop, arm.with_payload(1.0))
    e = nominal.log.motor_error()
    sel = (nominal.log.times >= 11.5) & (nominal.log.times <= 14.5)
    assert nominal.metrics["high"][1].max_abs_error == pytest.approx(np.max(np.abs(e[sel, 1])))
    assert nominal.metrics["high"][1].rms_error <= nominal.metrics["high"][1].max_abs_error
    # experiment 1's reference: 1 rad on j1 at 0.2 Hz, theta_d from eq (1)
    assert np.max(nominal.log["theta_ref"][:, 0]) == pytest.approx(1.0, abs=0.05)
    # the unknown payload degrades the model-inversion controller on both joints
    for i in range(2):
        assert loaded.metrics["all"][i].max_abs_error > 3 * nominal.metrics["all"][i].max_abs_error
    assert loaded.payload == 1.0


def test_load_drop_final_displacement_is_the_spring_deflection(arm, pid):
    """With integral action the motors return to theta_d, so the tip rises by the links' spring
    relaxation: dy = m g sum_i (dy/dq_i)^2 / K_i at q = (0, 0) (within 3 %)."""
    r = load_drop_experiment(pid, 0.0)
    dydq = np.array([sum(arm.link_lengths), arm.link_lengths[1]])
    expected = Experiments().load_drop.mass * arm.gravity * np.sum(dydq**2 / np.asarray(arm.stiffness))
    assert r.final_displacement == pytest.approx(expected, rel=0.03)
    assert r.normalized_displacement[-1] == pytest.approx(1.0, abs=0.02)
    assert np.isfinite(r.settling_time)


def test_output_step_response(arm):
    r = output_step_experiment(fixture_design())
    # right after the step the measured angle of joint 2 is off by the full 0.1 rad
    step = Experiments().output_step
    assert r.deviation[0, step.joint] == pytest.approx(step.amplitude, abs=1e-3)
    assert abs(r.deviation[-1, step.joint]) < 0.05 * step.amplitude
    assert 0.0 < r.settling_time < 2.0
    assert r.overshoot_percent >= 0.0 and r.peak_other_joint > 0.0


def test_plots_are_written(tmp_path, arm, pid):
    tr = tracking_experiment(pid, 0.0)
    ld = load_drop_experiment(pid, 0.0)
    st = output_step_experiment(pid)
    for fn, arg, name in ((plot_motor_references, tr, "fig7"), (plot_tracking_errors, [tr], "fig8"),
                          (plot_load_drop, [ld], "fig9"), (plot_output_step, [st], "fig12")):
        fn(arg, tmp_path / f"{name}.png")
        assert (tmp_path / f"{name}.png").stat().st_size > 10_000


@pytest.fixture(scope="module")
def hinf_load_drops(hinf_design):
    return {p: load_drop_experiment(hinf_design, p) for p in (0.0, 1.0)}


@pytest.mark.slow
@pytest.mark.parametrize("payload", [0.0, 1.0])
def test_hinf_load_drop_is_rejected_with_integral_action(arm, hinf_design, hinf_load_drops, payload):
    """A load drop is a torque step: H_fb must reject it (integral action) and the tip must settle
    on the spring-relaxation displacement, nominal and with a 1 kg payload that stays on."""
    r = hinf_load_drops[payload]
    print(f"preview H-inf load drop, payload {payload} kg: 5 % settling {r.settling_time:.3f} s")
    G = sampled_compensated_arm(arm, arm, equilibrium(arm, np.zeros(2)).theta0, 0.004)
    assert np.max(input_disturbance_residual(hinf_design, G)) < 0.05
    assert r.settling_time < 2.0  # measured 1.52 s (0 kg) and 1.69 s (1 kg)


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="the paper's Fig. 9 claim (damped within 1 s) is not reached by the "
                   "paper's four-block design: 1.52 s nominal, 1.69 s with 1 kg; H_fb's integral action is "
                   "slow. "
                   "A structured design with a spec decay bound of 4 1/s gets 0.85 s nominal at PM 62 deg, "
                   "none below 1.46 s with 1 kg (docs/design.md, 'Load drop against the margins')")
@pytest.mark.parametrize("payload", [0.0, 1.0])
def test_hinf_load_drop_settles_within_one_second(hinf_load_drops, payload):
    """The paper's Fig. 9 claim, nominal and with a 1 kg payload that stays on."""
    assert hinf_load_drops[payload].settling_time < 1.0


@pytest.mark.slow
def test_hinf_loop_matches_eq29(arm, hinf_design):
    motion = LinkMotion((0.0, 0.0), (SinusoidSegment((1e-3, 1e-3), 2.0, 0.1, 2.0, 0.4),))
    log = build_preview_loop(hinf_design, motion, arm).run(
        2.5, integrator=IntegratorConfig(fixed_step=False, accuracy=1e-10))
    th0 = log["theta_ahead"][0]
    e = log.motor_error()
    G = sampled_compensated_arm(arm, arm, th0, 0.004)
    e_lin = predicted_error(hinf_design, G, log["theta_ahead"] - th0)
    peak = np.max(np.abs(e), axis=0)
    print("eq (29) relative mismatch per joint:", np.max(np.abs(e - e_lin), axis=0) / peak)
    assert np.all(np.max(np.abs(e - e_lin), axis=0) < 2e-3 * peak)


@pytest.mark.slow
def test_payload_targets_reported(hinf_design, pid):
    """Issue 5's experiment-1 targets are computed and printed (their pass/fail depends on the
    design; the ratios are checked against the logged signals themselves)."""
    p0 = tracking_experiment(hinf_design, 0.0)
    p1 = tracking_experiment(hinf_design, 1.0)
    i1 = tracking_experiment(pid, 1.0)
    t = payload_targets(p0, p1, i1)
    print(t.summary())
    # independent reference: max |theta_ref - theta_measured| straight from the logged signals over
    # [1, 14.5] s (the two parts), not through JointMetrics
    def peak(r, j):
        sel = (r.log.times >= 1.0) & (r.log.times <= 14.5)
        return np.max(np.abs(r.log["theta_ref"][sel, j] - r.log["measured_motor_angle"][sel, j]))

    for j in range(2):
        assert t.payload_ratio[j] == pytest.approx(peak(p1, j) / peak(p0, j), rel=1e-12)
    assert all(np.isfinite(t.payload_ratio)) and all(np.isfinite(t.versus_inversion))
    with pytest.raises(ValueError, match="inversion_payload"):
        payload_targets(p0, p1, p1)



class _Log:
    def __init__(self, times, error):
        self.times, self._error = times, error

    def motor_error(self):
        return self._error


class _Run:
    """The fields the Fig. 8 / Fig. 12 plots read of a tracking or output-step result."""

    controller, payload, settling_time, overshoot_percent = "preview_hinf", 0.0, 0.5, 3.0

    def __init__(self, times, error):
        self.times, self.deviation, self.log = times, error, _Log(times, error)


def test_joint_plots_draw_one_row_per_joint_of_a_three_joint_result():
    """The Fig. 8 and Fig. 12 plots size their rows from the result, not from a 2-joint arm."""
    t = np.linspace(0.0, 1.0, 50)
    run = _Run(t, np.stack([np.sin(t), np.cos(t), t], axis=1))
    for fn, scale in ((plot_tracking_errors, 1e3), (plot_output_step, 1.0)):  # Fig. 8 in mrad
        fig = fn([run])
        assert len(fig.axes) == 3
        np.testing.assert_array_equal(fig.axes[2].lines[0].get_ydata(), t * scale)
