"""Fig. 4 and Fig. 10 diagrams end to end: delay placement, eq (29), the perfect-model inversion
bound, steady start, divergence errors, Graphviz output.

The preview loop here runs the TEST-ONLY fixture design of tests/support/fixture_design.py (same
interface as issue 4's ControllerDesign); tests that need the real H-infinity design are in
test_experiments.py.
"""

import re
from dataclasses import replace

import numpy as np
import pytest

from diagrams.graphviz import write_diagram_graphviz
from diagrams.loops.closed_loop import IntegratorConfig, SimulationDivergedError
from diagrams.loops.inversion import build_inversion_loop
from diagrams.loops.preview import build_preview_loop
from diagrams.pid_tuning import PidDesign, tune_pid
from systems.arm_parameters import assist_arm
from systems.pid import PidGains
from systems.references import LinkMotion, SinusoidSegment, hold
from tests.support.fixture_design import fixture_design
from tests.support.linear_prediction import predicted_error, sampled_compensated_arm

ACCURATE = IntegratorConfig(fixed_step=False, accuracy=1e-10, step_fraction=1.0)
SMOOTH = LinkMotion((0.0, 0.0), (
    SinusoidSegment((0.5, 0.3), 0.5, start=0.2, duration=3.0, ramp=0.8),
    SinusoidSegment((0.03, 0.03), 2.0, start=1.0, duration=2.0, ramp=0.4),
))


@pytest.fixture(scope="module")
def arm():
    return assist_arm()


@pytest.fixture(scope="module")
def design():
    return fixture_design(na=7)


@pytest.fixture(scope="module")
def pid(arm):
    return tune_pid(arm)


@pytest.mark.parametrize("na", [0, 1, 7])
def test_theta_ref_is_theta_ahead_delayed_by_exactly_na_samples(arm, na):
    des = fixture_design(na=max(na, 1))
    des = replace(des, anticipation_samples=na,
                  feedforward=tuple(h * 0.0 for h in des.feedforward) if na == 0 else des.feedforward)
    loop = build_preview_loop(des, SMOOTH, arm)
    log = loop.run(0.6)
    ahead, ref = log["theta_ahead"], log["theta_ref"]
    np.testing.assert_array_equal(ref[na:], ahead[:len(ahead) - na])
    # and theta_ref[k] is theta_d at the sample time k Ts itself
    ctx = loop.diagram.CreateDefaultContext()
    src_ctx = loop.reference.GetMyContextFromRoot(ctx)
    for k in (0, 10, 100):
        np.testing.assert_allclose(ref[k], loop.reference.theta_d(src_ctx, k * loop.sample_time), atol=1e-15)


def test_preview_loop_matches_eq29_linear_prediction(arm, design):
    """Small amplitudes: the simulated motor error equals eq (29) on the sampled linearization
    within 0.1 % of its peak (measured ~2e-5; the residual scales with the amplitude, i.e. it is
    the arm's nonlinearity). One extra sample of delay would be off by far more."""
    motion = LinkMotion((0.0, 0.0), (SinusoidSegment((1e-3, 1e-3), 1.5, 0.1, 2.0, 0.4),))
    log = build_preview_loop(design, motion, arm).run(2.5, integrator=ACCURATE)
    th0 = log["theta_ahead"][0]
    G = sampled_compensated_arm(arm, arm, th0, design.sample_time)
    e = log.motor_error()
    e_lin = predicted_error(design, G, log["theta_ahead"] - th0)
    peak = np.max(np.abs(e), axis=0)
    assert np.all(peak > 5e-5)
    assert np.all(np.max(np.abs(e - e_lin), axis=0) < 1e-3 * peak)
    wrong = replace(design, anticipation_samples=design.anticipation_samples + 1)
    e_wrong = predicted_error(wrong, G, log["theta_ahead"] - th0)
    assert np.all(np.max(np.abs(e - e_wrong), axis=0) > 0.05 * peak)


def test_inversion_based_perfect_model_tracks_within_sampling_bound(arm, pid):
    """Perfect model: the only error is the ZOH, which holds tau_d(k Ts) over a sample, i.e.
    applies the feedforward on average Ts/2 late. Without feedback this shifts theta by at most
    (Ts/2) max|dtheta_d/dt|; the feedback (|S| < 1 below ~10 Hz) only reduces it at these
    frequencies. We require max|e| below 15 % of that bound (measured: 2.7 % and 8.5 %)."""
    loop = build_inversion_loop(pid, SMOOTH, arm)
    log = loop.run(3.4)
    dtheta = np.diff(log["theta_ref"], axis=0) / loop.sample_time
    bound = 0.5 * loop.sample_time * np.max(np.abs(dtheta), axis=0)
    err = np.max(np.abs(log.motor_error()), axis=0)
    assert np.all(err < 0.15 * bound)
    assert np.all(err < 1e-3)
    # 10 % wrong rigid and flexible model: the error is not small any more (measured 10 % and
    # 32 % of the bound, ~4x the perfect-model error)
    wrong = arm.replace(masses=tuple(1.1 * m for m in arm.masses),
                        inertias=tuple(1.1 * i for i in arm.inertias),
                        stiffness=tuple(0.9 * k for k in arm.stiffness),
                        motor_friction=tuple(1.1 * f for f in arm.motor_friction))
    err_wrong = np.max(np.abs(loop.run(3.4, plant_params=wrong).motor_error()), axis=0)
    assert np.all(err_wrong > 3 * err)
    assert np.max(err_wrong / bound) > 0.15


@pytest.mark.parametrize("kind", ["preview", "inversion"])
def test_loops_start_at_rest_with_a_model_error(arm, design, pid, kind):
    """A 1 kg payload unknown to the controller: the integrators start holding it, nothing moves."""
    build = build_preview_loop if kind == "preview" else build_inversion_loop
    loop = build(design if kind == "preview" else pid, hold((0.3, -0.4)), arm)
    log = loop.run(0.5, plant_params=arm.with_payload(1.0))
    assert np.max(np.abs(log.motor_error())) < 1e-9
    assert np.max(np.abs(np.diff(log["link_angle"], axis=0))) < 1e-9


def test_parameters_change_in_the_context_without_rebuild(arm, design):
    loop = build_preview_loop(design, SMOOTH, arm)
    a = loop.run(1.0)
    b = loop.run(1.0, plant_params=arm.with_payload(2.0))
    c = loop.run(1.0)
    np.testing.assert_array_equal(a["motor_angle"], c["motor_angle"])
    assert np.max(np.abs(a["motor_angle"] - b["motor_angle"])) > 1e-5
    assert b.plant_params.payload == 2.0 and b.estimate.payload == 0.0


def test_divergence_stops_with_time_and_state(arm):
    # 300 x the tuned gain on joint 1: far beyond its ~9.5 dB gain margin
    absurd = PidDesign(gains=(PidGains(kp=5e6, ki=0.0, kd=2e5, tf=1e-3),
                              PidGains(kp=1e3, ki=0.0, kd=0.0, tf=1e-3)), sample_time=0.004)
    loop = build_inversion_loop(absurd, SMOOTH, arm)
    with pytest.raises(SimulationDivergedError, match=r"diverged at t = .* state") as info:
        loop.run(3.0)
    assert 0.0 < info.value.time < 3.0
    assert info.value.state.shape == (8,)


def test_graphviz_written(tmp_path, arm, design, pid):
    out = write_diagram_graphviz(build_preview_loop(design, SMOOTH, arm).diagram, tmp_path / "fig4")
    text = out["dot"].read_text()
    for name in ("preview_controller", "preview_delay", "compensator", "torque_hold", "plant"):
        assert name in text
    out = write_diagram_graphviz(build_inversion_loop(pid, SMOOTH, arm).diagram, tmp_path / "fig10.dot")
    assert "inversion_controller" in out["dot"].read_text()
    with pytest.raises(ValueError, match="max_depth"):
        write_diagram_graphviz(None, tmp_path / "x", max_depth=-1)


def test_bad_builder_arguments(arm, design):
    with pytest.raises(ValueError, match="anticipation_samples"):
        build_preview_loop(replace(design, anticipation_samples=-1), SMOOTH, arm)
    with pytest.raises(ValueError, match="duration"):
        build_preview_loop(design, SMOOTH, arm).run(-1.0)
    with pytest.raises(TypeError, match="gains"):
        build_inversion_loop(object(), SMOOTH, arm)


def test_an_error_controlled_run_that_makes_no_progress_stops(monkeypatch):
    # a budget of 2 steps per sample, below the 27.9 this run takes at accuracy 1e-10 (measured),
    # stands in for a run whose steps shrink without progress: it stops in the first sample
    # period that needs more, not after 2 x the run's samples (the budget was once the whole run's)
    import diagrams.loops.closed_loop as cl
    from diagrams.experiments import build_tracking_loop
    from diagrams.loops.closed_loop import SimulationDivergedError
    from diagrams.pid_tuning import tune_pid
    from systems.arm_parameters import assist_arm

    arm = assist_arm()
    loop = build_tracking_loop(tune_pid(arm), arm)
    monkeypatch.setattr(cl, "MAX_STEPS_PER_SAMPLE", 2)
    message = (r"more than 2 integrator steps within the sample period from t = ([0-9.]+) s \(the budget "
               r"per sample\): the error-controlled run makes no progress")
    with pytest.raises(SimulationDivergedError, match=message) as info:
        loop.run(2.0, integrator=ACCURATE)
    start = float(re.search(message, str(info.value)).group(1))  # the sample period it stopped in
    assert start <= info.value.time < start + 0.004
