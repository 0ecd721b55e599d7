"""The nonlinear remainder feedforward (systems/residual_feedforward.py): zero at rest, second
order in the motion, equal to an independent computation, parameters taken from the Context.

The independent reference builds u* from the inversion-based controller's model code
(``nominal_torque``) and the generic rigid-body terms (``rigid_terms``, not the 2-link fast path),
and the linear part from central differences of that u* and a continuous simulation of the
linearized link dynamics on a 0.5 ms grid (python-control), instead of the system's cache entries
and exact ZOH recursion.
"""

import dataclasses

import control
import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import VectorLogSink

from systems.arm_parameters import assist_arm
from systems.inverse_elastic_model import motor_reference, nominal_torque
from systems.references import LinkMotion, SinusoidSegment, hold
from systems.residual_feedforward import NonlinearResidualFeedforward
from systems.rigid_body import rigid_terms

TS = 0.004


def _motion(scale=1.0, q0=(0.0, 0.0)):
    low = SinusoidSegment((1.0 * scale, 0.5 * scale), 0.2, start=0.2, duration=4.0, ramp=1.0)
    high = SinusoidSegment((0.05 * scale, 0.05 * scale), 2.0, start=4.4, duration=1.5, ramp=0.5)
    return LinkMotion(q0, (low, high))


def _run(motion, arm, duration=6.0):
    """u_residual at the sample instants (the values the held torque uses), shape (N, 2)."""
    b = DiagramBuilder()
    res = b.AddSystem(NonlinearResidualFeedforward(motion, arm, TS))
    log = b.AddSystem(VectorLogSink(2, TS))
    b.Connect(res.get_output_port(), log.get_input_port())
    d = b.Build()
    sim = Simulator(d)
    sim.AdvanceTo(duration)
    data = log.FindLog(sim.get_context())
    return data.sample_times(), data.data().T


def _reference(motion, arm, times):
    """u* - u_lin by the independent route of the module docstring, at times + Ts/2."""
    v = arm.to_vector().tolist()

    def u_star(jet):
        (th, dth, _), (_, tau) = motor_reference(v, jet), nominal_torque(v, jet)
        M, h, g = rigid_terms(arm, np.array(th), np.array(dth))
        M = np.array(M, dtype=float) + np.diag(arm.rotor_inertias)
        return np.linalg.solve(M, np.array(tau) - np.asarray(h, float) - np.asarray(g, float))

    def jet_of(x):  # x = [q, dq, ddq, d3q, d4q] flattened (10)
        return [list(x[2 * k:2 * k + 2]) for k in range(5)]

    rest = np.concatenate([motion.offset, np.zeros(8)])
    h = 1e-5
    J = np.column_stack([(u_star(jet_of(rest + h * e)) - u_star(jet_of(rest - h * e))) / (2 * h)
                         for e in np.eye(10)])
    u0 = u_star(jet_of(rest))
    # the H_ff's linear inverse acts on theta_d: the link motion it implies is that of the
    # linearized link dynamics driven by theta_d; express it through the same J (u depends on the
    # link jet only): q_lin solves M0 ddq + Fv dq + (K + G') (q - q0) = K (theta_d - theta0)
    M0 = np.array(rigid_terms(arm, np.array(motion.offset), np.zeros(2))[0], dtype=float)

    def gravity(q):
        return np.asarray(rigid_terms(arm, np.asarray(q), np.zeros(2))[2], dtype=float)

    Gp = np.column_stack([(gravity(motion.offset + h * e) - gravity(motion.offset - h * e)) / (2 * h)
                          for e in np.eye(2)])
    K, Fv = np.diag(arm.stiffness), np.diag(arm.link_friction)
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-np.linalg.solve(M0, K + Gp), -np.linalg.solve(M0, Fv)]])
    B = np.vstack([np.zeros((2, 2)), np.linalg.solve(M0, K)])
    fine = np.arange(0.0, times[-1] + 2 * TS, 0.0005)
    th0 = np.array(motor_reference(v, jet_of(rest))[0])
    thd = np.array([motor_reference(v, motion.derivatives(t))[0] for t in fine])
    C = np.vstack([np.eye(4), A[2:]])  # q, dq, ddq of the linear link
    D = np.vstack([np.zeros((4, 2)), B[2:]])
    y = control.forced_response(control.ss(A, B, C, D), T=fine, U=(thd - th0).T).outputs.T
    out = []
    for t in times + TS / 2:
        jet = motion.derivatives(t)
        yl = np.array([np.interp(t, fine, y[:, j]) for j in range(6)])
        # the 3rd and 4th derivatives of q_lin follow from differentiating the linear ODE
        _, thd1, thd2 = (np.array(x) for x in motor_reference(v, jet))
        d3 = A[2:] @ np.concatenate([yl[2:4], yl[4:6]]) + B[2:] @ thd1
        d4 = A[2:] @ np.concatenate([yl[4:6], d3]) + B[2:] @ thd2
        # J acts on the deviation of the linear link jet from rest
        out.append(u_star(jet) - u0 - J @ np.concatenate([yl[0:2], yl[2:4], yl[4:6], d3, d4]))
    return np.array(out)


def test_zero_at_rest_at_the_linearization_configuration():
    """Held at q_0 the remainder and its link-filter state are exactly zero (to rounding)."""
    t, u = _run(hold((0.0, 0.0)), assist_arm(), duration=0.5)
    assert np.max(np.abs(u)) < 1e-12


def test_second_order_in_the_amplitude():
    """Scaling the motion by 0.1 scales the remainder by 0.1^2: exponent 1.85-2.15 per joint (a
    first-order term left in would give 1; measured 1.96 / 1.92, the third-order terms)."""
    arm = assist_arm()
    big = np.max(np.abs(_run(_motion(0.2), arm)[1]), axis=0)
    small = np.max(np.abs(_run(_motion(0.02), arm)[1]), axis=0)
    exponent = np.log(big / small) / np.log(10.0)
    assert np.all((exponent > 1.85) & (exponent < 2.15)), exponent


def test_equals_the_independent_computation():
    """Against the reference of the module docstring: max deviation <= 2 % of the remainder's
    peak per joint (the ZOH recursion of the link filter against a 0.5 ms continuous simulation;
    measured 0.13 / 0.16 % of peaks 0.054 / 0.31 rad/s^2)."""
    arm = assist_arm()
    motion = _motion()
    t, u = _run(motion, arm)
    ref = _reference(motion, arm, t)
    peak = np.max(np.abs(ref), axis=0)
    assert np.all(peak > 0.02), peak  # rad/s^2: the remainder is not trivially small here
    assert np.all(np.max(np.abs(u - ref), axis=0) <= 0.02 * peak), (np.max(np.abs(u - ref), axis=0), peak)


def test_estimate_is_read_from_the_context():
    """A different estimate set in the Context gives the remainder of a system built with it (the
    cached Jacobians follow the parameters)."""
    arm = assist_arm()
    other = dataclasses.replace(arm, stiffness=tuple(0.7 * k for k in arm.stiffness), payload=0.5)
    motion = _motion()
    b = DiagramBuilder()
    res = b.AddSystem(NonlinearResidualFeedforward(motion, arm, TS))
    log = b.AddSystem(VectorLogSink(2, TS))
    b.Connect(res.get_output_port(), log.get_input_port())
    d = b.Build()
    sim = Simulator(d)
    res.set_estimate(res.GetMyMutableContextFromRoot(sim.get_mutable_context()), other)
    sim.AdvanceTo(6.0)
    u = log.FindLog(sim.get_context()).data().T
    _, u_other = _run(motion, other)
    _, u_arm = _run(motion, arm)
    np.testing.assert_allclose(u, u_other, rtol=0, atol=1e-12)
    assert np.max(np.abs(u - u_arm)) > 1e-3


@pytest.mark.parametrize("kw, match", [
    (dict(sample_time=0.0), "sample_time must be finite and > 0"),
    (dict(sample_time=True), "sample_time must be a number"),
    (dict(configuration=(0.0,)), "configuration must be 2 finite angles"),
    (dict(configuration=(0.0, float("nan"))), "configuration must be 2 finite angles"),
])
def test_bad_arguments_name_the_argument(kw, match):
    args = dict(motion=_motion(), estimate=assist_arm(), sample_time=TS)
    args.update(kw)
    with pytest.raises((ValueError, TypeError), match=match):
        NonlinearResidualFeedforward(**args)


def test_a_motion_of_another_joint_count_is_refused():
    with pytest.raises(ValueError, match="motion has 3 joints, estimate has 2"):
        NonlinearResidualFeedforward(LinkMotion((0.0, 0.0, 0.0)), assist_arm(), TS)


def test_rest_output_is_the_output_after_initialization():
    """Held away from q_0 the remainder is a constant (the static, gravity-related part): the
    initialization event puts the link filter at rest, and ``rest_output`` is that output
    (the closed loop subtracts it from the integrators' holding input)."""
    motion = hold((0.6, -0.4))
    res = NonlinearResidualFeedforward(motion, assist_arm(), TS)
    t, u = _run(motion, assist_arm(), duration=1.0)
    expected = res.rest_output(res.CreateDefaultContext())
    assert np.max(np.abs(expected)) > 1e-4  # rad/s^2: not trivially zero here
    np.testing.assert_allclose(u, np.tile(expected, (u.shape[0], 1)), rtol=0, atol=1e-12)
