"""References q_d with four exact derivatives, and the inverse elastic model of eqs (1)-(2)."""

import math

import numpy as np
import pytest
from pydrake.systems.analysis import ResetIntegratorFromFlags, Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem

from systems.arm_parameters import assist_arm
from systems.elastic_joint_plant import ElasticJointPlant
from systems.inverse_elastic_model import link_angles_to_motor_angles, motor_reference, nominal_torque
from systems.references import LinkMotion, PointToPointSegment, SinusoidSegment, smooth_step
from systems.rigid_body import rigid_terms

MOTION = LinkMotion(
    (0.1, -0.2),
    (SinusoidSegment((0.6, 0.4), 0.7, start=0.2, duration=3.0, ramp=0.8),
     PointToPointSegment((0.3, -0.4), start=0.5, duration=1.2)),
)


def theta_d_generic(p, motion, t):
    """Eq (1) through the generic (independent) rigid_terms."""
    d = motion.derivatives(t)
    q, dq, ddq = (np.array(d[k]) for k in range(3))
    M, h, g = rigid_terms(p, q, dq)
    return q + (M @ ddq + h + g + np.array(p.link_friction) * dq) / np.array(p.stiffness)


@pytest.mark.parametrize("t", [0.35, 0.9, 1.45, 2.1, 2.95])
def test_derivatives_match_finite_differences(t):
    h = 1e-5
    d = np.array(MOTION.derivatives(t))
    for k in range(4):
        fd = (np.array(MOTION.derivatives(t + h)[k]) - np.array(MOTION.derivatives(t - h)[k])) / (2 * h)
        scale = max(1.0, np.max(np.abs(d[k + 1])))
        # central difference error h^2/6 |d^(k+3) q| stays below 1e-5 of the scale here
        assert np.max(np.abs(fd - d[k + 1])) < 1e-5 * scale * 10 ** k


def test_window_is_c4_at_its_edges():
    seg = MOTION.segments[0]
    for t in (seg.start, seg.end):
        for dt in (-1e-12, 1e-12):
            w = seg.window(t + dt)
            assert max(abs(v) for v in w) < 1e-6
    s = smooth_step(0.5)
    assert s[0] == pytest.approx(0.5, abs=1e-15)


@pytest.mark.parametrize("t", [0.35, 0.9, 1.45, 2.95])
def test_motor_reference_derivatives_match_finite_differences(t):
    p = assist_arm().with_payload(0.7)
    v = p.to_vector().tolist()
    th, dth, ddth = (np.array(x) for x in motor_reference(v, MOTION.derivatives(t)))
    np.testing.assert_allclose(th, theta_d_generic(p, MOTION, t), atol=1e-13)
    np.testing.assert_allclose(link_angles_to_motor_angles(v, MOTION.derivatives(t)), th, atol=1e-14)
    h = 1e-4
    fd1 = (theta_d_generic(p, MOTION, t + h) - theta_d_generic(p, MOTION, t - h)) / (2 * h)
    fd2 = (theta_d_generic(p, MOTION, t + h) - 2 * theta_d_generic(p, MOTION, t)
           + theta_d_generic(p, MOTION, t - h)) / h**2
    np.testing.assert_allclose(dth, fd1, atol=1e-6)
    np.testing.assert_allclose(ddth, fd2, atol=1e-4)


class _TorqueFromMotion(LeafSystem):
    """tau_d(t) of eq (2) evaluated continuously (test helper)."""

    def __init__(self, p, motion):
        super().__init__()
        self._v = p.to_vector().tolist()
        self._m = motion
        self.DeclareVectorOutputPort("tau", 2, self._calc, {self.time_ticket()})

    def _calc(self, context, output):
        output.SetFromVector(np.array(nominal_torque(self._v, self._m.derivatives(context.get_time()))[1]))


def test_nominal_torque_drives_the_exact_plant_along_q_d():
    """tau_d applied continuously to the true model reproduces q_d: checks eq (2), eq (1) and the
    four derivatives together (error only from the integrator, 1e-10 accuracy)."""
    p = assist_arm()
    builder = DiagramBuilder()
    plant = builder.AddSystem(ElasticJointPlant(p))
    src = builder.AddSystem(_TorqueFromMotion(p, MOTION))
    builder.Connect(src.get_output_port(), plant.GetInputPort("motor_torque"))
    diagram = builder.Build()
    ctx = diagram.CreateDefaultContext()
    pc = plant.GetMyMutableContextFromRoot(ctx)
    v = p.to_vector().tolist()
    d0 = MOTION.derivatives(0.0)
    th0, dth0, _ = motor_reference(v, d0)
    plant.set_state(pc, d0[0], th0, d0[1], dth0)
    sim = Simulator(diagram, ctx)
    ResetIntegratorFromFlags(sim, "runge_kutta3", 0.01)
    sim.get_mutable_integrator().set_target_accuracy(1e-10)
    worst = 0.0
    for t in np.linspace(0.25, 3.2, 12):
        sim.AdvanceTo(t)
        q = pc.get_continuous_state_vector().CopyToVector()[:2]
        worst = max(worst, np.max(np.abs(q - np.array(MOTION.derivatives(t)[0]))))
    assert worst < 1e-6


def test_bad_motions_raise():
    with pytest.raises(ValueError, match="ramp"):
        SinusoidSegment((1.0,), 1.0, 0.0, 1.0, 0.6)
    with pytest.raises(ValueError, match="frequency_hz"):
        SinusoidSegment((1.0,), -1.0, 0.0, 1.0, 0.1)
    with pytest.raises(ValueError, match="amplitudes"):
        SinusoidSegment((math.nan,), 1.0, 0.0, 1.0, 0.1)
    with pytest.raises(ValueError, match="segments\\[0\\]"):
        LinkMotion((0.0, 0.0), (PointToPointSegment((1.0,), 0.0, 1.0),))
    with pytest.raises(TypeError, match="segments\\[0\\]"):
        LinkMotion((0.0,), ("sine",))
