"""Physics of the elastic-joint plant, eqs (1)-(2): energy, equilibria, the two code paths."""

import numpy as np
import pytest
from pydrake.autodiffutils import AutoDiffXd, ExtractValue, InitializeAutoDiff
from pydrake.systems.analysis import ResetIntegratorFromFlags, Simulator

from diagrams.scenario import Scenario
from systems.arm_parameters import ArmParameters, assist_arm
from systems.elastic_joint_plant import ElasticJointPlant
from systems.rigid_body import potential_energy, rigid_terms, rigid_terms_2link
from systems.rigid_compensator import RigidCompensator


def total_energy(p: ArmParameters, x) -> float:
    """Kinetic (links + rotors) + gravity + spring energy, J."""
    n = p.n
    q, th, dq, dth = x[:n], x[n:2 * n], x[2 * n:3 * n], x[3 * n:]
    M, _, _ = rigid_terms(p, q, dq)
    K = np.asarray(p.stiffness)
    J = np.asarray(p.rotor_inertias)
    return (0.5 * dq @ M @ dq + 0.5 * dth @ (J * dth) + potential_energy(p, q)
            + 0.5 * (q - th) @ (K * (q - th)))


def simulate_free(p: ArmParameters, x0, t_final, accuracy=1e-10, samples=50):
    """Unforced motion with a tight error-controlled RK5 (the 'tight integrator' of the tests)."""
    plant = ElasticJointPlant(p)
    sim = Simulator(plant)
    ctx = sim.get_mutable_context()
    ctx.SetContinuousState(x0)
    plant.get_input_port(0).FixValue(ctx, np.zeros(p.n))
    ResetIntegratorFromFlags(sim, "runge_kutta5", 1e-3)
    sim.get_mutable_integrator().set_target_accuracy(accuracy)
    out = []
    for t in np.linspace(0, t_final, samples + 1):
        sim.AdvanceTo(t)
        out.append(ctx.get_continuous_state_vector().CopyToVector())
    return np.array(out)


def frictionless(p: ArmParameters) -> ArmParameters:
    return p.replace(link_friction=(0.0,) * p.n, motor_friction=(0.0,) * p.n)


def three_link() -> ArmParameters:
    return ArmParameters(
        link_lengths=(0.4, 0.3, 0.2), masses=(2.0, 1.2, 0.6), centers_of_mass=(0.18, 0.12, 0.08),
        inertias=(0.04, 0.02, 0.01), rotor_inertias=(3.0, 0.2, 0.05), stiffness=(700.0, 600.0, 300.0),
        link_friction=(1.0, 0.5, 0.2), motor_friction=(30.0, 5.0, 2.0), payload=0.5,
    )


@pytest.mark.parametrize(
    "params, t_final",
    [(frictionless(assist_arm().with_payload(1.0)), 5.0), (frictionless(three_link()), 0.5)],
    ids=["2-link fast path, 5 s", "3-link generic path, 0.5 s"],
)
def test_energy_is_conserved_without_friction(params, t_final):
    n = params.n
    x0 = np.concatenate([np.linspace(0.3, -0.4, n), np.linspace(0.31, -0.38, n),
                         np.linspace(0.5, -1.0, n), np.linspace(-0.2, 0.6, n)])
    xs = simulate_free(params, x0, t_final)
    e = np.array([total_energy(params, x) for x in xs])
    # the energy exchanged between kinetic, gravity and spring terms is O(e0): relative to e0
    assert abs(e[0]) > 1.0
    assert np.max(np.abs(e - e[0])) / abs(e[0]) < 1e-6
    assert np.ptp(xs[:, 0]) > 0.05  # the arm really moved


def test_energy_never_increases_with_friction():
    p = assist_arm()
    x0 = np.array([0.3, -0.4, 0.32, -0.39, 1.0, -2.0, 0.5, 0.3])
    xs = simulate_free(p, x0, 3.0, samples=300)
    e = np.array([total_energy(p, x) for x in xs])
    assert np.all(np.diff(e) <= 1e-9 * abs(e[0]) + 1e-12)
    assert e[-1] < e[0] - 1.0  # and friction dissipates for real


@pytest.mark.parametrize("q0", list(Scenario().configuration_array))
def test_gravity_holding_torque_is_an_equilibrium(q0):
    p = assist_arm()
    plant = ElasticJointPlant(p)
    ctx = plant.CreateDefaultContext()
    _, _, tau_g = rigid_terms(p, q0, np.zeros(2))
    theta0 = q0 + tau_g / np.asarray(p.stiffness)
    plant.set_state(ctx, q0, theta0)
    plant.get_input_port(0).FixValue(ctx, tau_g)
    xdot = plant.EvalTimeDerivatives(ctx).CopyToVector()
    assert np.max(np.abs(xdot)) < 1e-9


def test_fast_and_generic_rigid_terms_agree():
    p = assist_arm().with_payload(0.8)
    rng = np.random.default_rng(1)
    v = p.to_vector().tolist()
    for _ in range(20):
        q, dq = rng.uniform(-3, 3, 2), rng.uniform(-5, 5, 2)
        M, h, g = rigid_terms(p, q, dq)
        m11, m12, m22, h1, h2, g1, g2 = rigid_terms_2link(v, *q, *dq)
        np.testing.assert_allclose([[m11, m12], [m12, m22]], M, rtol=1e-13, atol=1e-14)
        np.testing.assert_allclose([h1, h2], h, rtol=1e-12, atol=1e-13)
        np.testing.assert_allclose([g1, g2], g, rtol=1e-13, atol=1e-13)


def test_coriolis_matches_the_lagrangian_of_a_three_link_arm():
    """C dq from the Christoffel symbols equals dM/dt dq - 1/2 d/dq (dq^T M dq) by differences."""
    p = three_link()
    rng = np.random.default_rng(2)
    q, dq = rng.uniform(-2, 2, 3), rng.uniform(-3, 3, 3)
    eps = 1e-6
    M = lambda x: rigid_terms(p, x, np.zeros(3))[0]  # noqa: E731
    dMdt = (M(q + eps * dq) - M(q - eps * dq)) / (2 * eps)
    grad = np.array([(dq @ M(q + eps * e) @ dq - dq @ M(q - eps * e) @ dq) / (2 * eps) for e in np.eye(3)])
    _, h, _ = rigid_terms(p, q, dq)
    np.testing.assert_allclose(h, dMdt @ dq - 0.5 * grad, rtol=1e-6, atol=1e-8)


@pytest.mark.parametrize("params", [assist_arm().with_payload(0.5), three_link()], ids=["n=2", "n=3"])
def test_autodiff_path_matches_float_path(params):
    n = params.n
    rng = np.random.default_rng(3)
    x = rng.uniform(-1, 1, 4 * n)
    tau = rng.uniform(-20, 20, n)
    plant = ElasticJointPlant(params)
    ctx = plant.CreateDefaultContext()
    ctx.SetContinuousState(x)
    plant.get_input_port(0).FixValue(ctx, tau)
    f = plant.EvalTimeDerivatives(ctx).CopyToVector()
    ad = plant.ToAutoDiffXd()
    actx = ad.CreateDefaultContext()
    actx.SetContinuousState(InitializeAutoDiff(x).ravel())
    ad.get_input_port(0).FixValue(actx, np.array([AutoDiffXd(t) for t in tau]))
    fa = ExtractValue(ad.EvalTimeDerivatives(actx).CopyToVector().reshape(-1, 1)).ravel()
    np.testing.assert_allclose(fa, f, rtol=1e-12, atol=1e-12)


def test_disturbance_torque_enters_the_link_equation():
    p = assist_arm()
    plant = ElasticJointPlant(p)
    ctx = plant.CreateDefaultContext()
    plant.set_state(ctx, [0.1, 0.2], [0.1, 0.2])
    plant.get_input_port(0).FixValue(ctx, np.zeros(2))
    base = plant.EvalTimeDerivatives(ctx).CopyToVector()
    plant.GetInputPort("joint_disturbance_torque").FixValue(ctx, [1.0, 0.0])
    with_d = plant.EvalTimeDerivatives(ctx).CopyToVector()
    M, _, _ = rigid_terms(p, np.array([0.1, 0.2]), np.zeros(2))
    np.testing.assert_allclose(with_d[4:6] - base[4:6], np.linalg.solve(M, [1.0, 0.0]), rtol=1e-12)
    np.testing.assert_allclose(with_d[6:] - base[6:], 0.0, atol=1e-14)


def test_context_parameters_change_the_physics_without_rebuilding():
    p = assist_arm()
    plant = ElasticJointPlant(p)
    ctx_a = plant.CreateDefaultContext()
    ctx_b = plant.CreateDefaultContext()
    heavy = p.with_payload(2.0).replace(stiffness=(500.0, 400.0))
    plant.set_arm_parameters(ctx_b, heavy)
    assert plant.get_arm_parameters(ctx_b) == heavy
    assert plant.get_arm_parameters(ctx_a) == p
    for c in (ctx_a, ctx_b):
        plant.set_state(c, [0.2, 0.1], [0.2, 0.1])
        plant.get_input_port(0).FixValue(c, np.zeros(2))
    out = []
    for c in (ctx_a, ctx_b):
        sim = Simulator(plant, c)
        sim.AdvanceTo(0.5)
        out.append(c.get_continuous_state_vector().CopyToVector())
    assert np.max(np.abs(out[0] - out[1])) > 1e-2


def test_tip_position_of_the_extended_arm():
    p = assist_arm()
    plant = ElasticJointPlant(p)
    ctx = plant.CreateDefaultContext()
    plant.set_state(ctx, [np.pi / 2, -np.pi / 2], [0.0, 0.0])
    np.testing.assert_allclose(plant.GetOutputPort("tip_position").Eval(ctx), [0.35, 0.45], atol=1e-12)


def test_bad_inputs_raise():
    p = assist_arm()
    with pytest.raises(TypeError, match="params must be ArmParameters"):
        ElasticJointPlant({"stiffness": 1})
    with pytest.raises(TypeError, match="estimate must be ArmParameters"):
        RigidCompensator(None)
    plant = ElasticJointPlant(p)
    ctx = plant.CreateDefaultContext()
    with pytest.raises(ValueError, match="n=3 joints, this plant has 2"):
        plant.set_arm_parameters(ctx, three_link())
