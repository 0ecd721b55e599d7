"""Batches of arms in one Context (systems.arm_batch): each arm of a batched plant, compensator and
identification controller computes what the same system built for one arm computes.

Reference values: the single-arm systems themselves (the ordinary path). Tolerance 1e-12
relative, the bound the batched simulations promise; the float paths are in fact equal bit for
bit (asserted separately where the order of operations is the same), the generic path (n = 3)
runs the single arm's code once per arm.
"""

import numpy as np
import pytest
from pydrake.autodiffutils import AutoDiffXd, ExtractValue, InitializeAutoDiff

from systems.arm_batch import arm_count, arm_selection, per_arm
from systems.arm_parameters import ArmParameters, assist_arm
from systems.elastic_joint_plant import ElasticJointPlant
from systems.identification_controller import IdentificationController
from systems.rigid_compensator import RigidCompensator

THREE_LINK = ArmParameters(
    link_lengths=(0.4, 0.3, 0.2), masses=(2.0, 1.2, 0.6), centers_of_mass=(0.18, 0.12, 0.08),
    inertias=(0.04, 0.02, 0.01), rotor_inertias=(3.0, 0.2, 0.05), stiffness=(700.0, 600.0, 300.0),
    link_friction=(1.0, 0.5, 0.2), motor_friction=(30.0, 5.0, 2.0), payload=0.5,
)


def _arms(base: ArmParameters):
    """Three different arms: the base, with a payload, and stiffer with more friction."""
    return [base, base.with_payload(1.3),
            base.replace(stiffness=tuple(1.5 * k for k in base.stiffness),
                         motor_friction=tuple(2.0 * f for f in base.motor_friction))]


def _single_plant_derivatives(p, x, tau, dist):
    plant = ElasticJointPlant(p)
    ctx = plant.CreateDefaultContext()
    ctx.SetContinuousState(x)
    plant.get_input_port(0).FixValue(ctx, tau)
    plant.get_input_port(1).FixValue(ctx, dist)
    return plant.EvalTimeDerivatives(ctx).CopyToVector()


@pytest.mark.parametrize("base", [assist_arm(), THREE_LINK], ids=["n=2 numpy path", "n=3 generic path"])
def test_batched_plant_derivatives_equal_single_arms(base):
    arms = _arms(base)
    n = base.n
    rng = np.random.default_rng(11)
    xs = rng.uniform(-1.5, 1.5, (3, 4 * n))
    taus = rng.uniform(-30, 30, (3, n))
    dists = rng.uniform(-2, 2, (3, n))
    plant = ElasticJointPlant(base, arms=3)
    ctx = plant.CreateDefaultContext()
    for a, p in enumerate(arms):
        plant.set_arm_parameters(ctx, p, arm=a)
    plant.set_state(ctx, *[xs[:, k * n:(k + 1) * n] for k in range(4)])
    plant.get_input_port(0).FixValue(ctx, taus.ravel())
    plant.get_input_port(1).FixValue(ctx, dists.ravel())
    batch = plant.EvalTimeDerivatives(ctx).CopyToVector().reshape(4, 3, n)
    for a, p in enumerate(arms):
        single = _single_plant_derivatives(p, xs[a], taus[a], dists[a])
        np.testing.assert_allclose(batch[:, a].ravel(), single, rtol=1e-12, atol=0)
        if n == 2:  # same expressions in the same order: bit for bit
            np.testing.assert_array_equal(batch[:, a].ravel(), single)
        assert plant.get_arm_parameters(ctx, a) == p
    angles = plant.GetOutputPort("motor_angle").Eval(ctx).reshape(3, n)
    np.testing.assert_array_equal(angles, xs[:, n:2 * n])
    tips = plant.GetOutputPort("tip_position").Eval(ctx).reshape(3, 2)
    for a, p in enumerate(arms):
        single = ElasticJointPlant(p)
        sctx = single.CreateDefaultContext()
        sctx.SetContinuousState(xs[a])
        np.testing.assert_array_equal(tips[a], single.GetOutputPort("tip_position").Eval(sctx))


def test_batched_plant_parameters_are_context_values_and_autodiff_converts():
    base = assist_arm()
    plant = ElasticJointPlant(base, arms=2)
    ctx = plant.CreateDefaultContext()
    plant.set_state(ctx, [0.2, -0.1], [0.21, -0.09])
    plant.get_input_port(0).FixValue(ctx, np.zeros(4))
    before = plant.EvalTimeDerivatives(ctx).CopyToVector().reshape(4, 2, 2)
    np.testing.assert_array_equal(before[:, 0], before[:, 1])  # same arm twice
    plant.set_arm_parameters(ctx, base.with_payload(2.0), arm=1)  # the cached coefficients follow
    after = plant.EvalTimeDerivatives(ctx).CopyToVector().reshape(4, 2, 2)
    np.testing.assert_array_equal(after[:, 0], before[:, 0])
    assert np.max(np.abs(after[:, 1] - before[:, 1])) > 1.0
    # the AutoDiff copy (generic path per arm) gives the float values
    ad = plant.ToAutoDiffXd()
    actx = ad.CreateDefaultContext()
    actx.SetTimeStateAndParametersFrom(ctx)
    x = ctx.get_continuous_state_vector().CopyToVector()
    actx.SetContinuousState(InitializeAutoDiff(x).ravel())
    ad.get_input_port(0).FixValue(actx, np.array([AutoDiffXd(0.0) for _ in range(4)]))
    fa = ExtractValue(ad.EvalTimeDerivatives(actx).CopyToVector().reshape(-1, 1)).ravel()
    np.testing.assert_allclose(fa, after.ravel(), rtol=1e-12, atol=1e-12)


def test_a_diverged_arm_leaves_the_others_alone():
    base = assist_arm()
    plant = ElasticJointPlant(base, arms=3)
    ctx = plant.CreateDefaultContext()
    x = np.tile([[0.3, -0.2], [0.31, -0.19], [1.0, -2.0], [0.5, 0.4]], (1, 3)).reshape(4, 3, 2)
    x[:, 1] = np.nan
    ctx.SetContinuousState(x.ravel())
    plant.get_input_port(0).FixValue(ctx, np.zeros(6))
    with np.errstate(invalid="ignore"):
        d = plant.EvalTimeDerivatives(ctx).CopyToVector().reshape(4, 3, 2)
    single = _single_plant_derivatives(base, x[:, 0].ravel(), np.zeros(2), np.zeros(2))
    for a in (0, 2):
        np.testing.assert_array_equal(d[:, a].ravel(), single)
    assert np.all(np.isnan(d[2:, 1]))


@pytest.mark.parametrize("base", [assist_arm(), THREE_LINK], ids=["n=2 numpy path", "n=3 generic path"])
def test_batched_compensator_equals_single_compensators(base):
    arms = _arms(base)
    n = base.n
    rng = np.random.default_rng(12)
    u, th, dth = (rng.uniform(-3, 3, (3, n)) for _ in range(3))
    comp = RigidCompensator(base, arms=3)
    ctx = comp.CreateDefaultContext()
    for a, p in enumerate(arms):
        comp.set_estimate(ctx, p, arm=a)
    for port, value in zip(("u", "motor_angle", "motor_velocity"), (u, th, dth), strict=True):
        comp.GetInputPort(port).FixValue(ctx, value.ravel())
    batch = comp.get_output_port(0).Eval(ctx).reshape(3, n)
    for a, p in enumerate(arms):
        single = RigidCompensator(p)
        sctx = single.CreateDefaultContext()
        for port, value in zip(("u", "motor_angle", "motor_velocity"), (u, th, dth), strict=True):
            single.GetInputPort(port).FixValue(sctx, value[a])
        expected = single.get_output_port(0).Eval(sctx)
        np.testing.assert_allclose(batch[a], expected, rtol=1e-12, atol=0)
        if n == 2:
            np.testing.assert_array_equal(batch[a], expected)
        assert comp.get_estimate(ctx, a) == p


def test_batched_identification_controller_equals_single_controllers():
    n, N, ts = 2, 6, 0.004
    rng = np.random.default_rng(13)
    settings = [dict(theta0=rng.uniform(-1, 1, n), u0=rng.uniform(-5, 5, n), kp=rng.uniform(10, 50, n),
                     kd=rng.uniform(1, 9, n), quantum=q, reference=rng.uniform(-0.01, 0.01, (N, n)),
                     noise=rng.normal(0, 1e-5, (N, n))) for q in (2 * np.pi / 2**17, 0.0, 2 * np.pi / 2**12)]
    thetas = rng.uniform(-1, 1, (N, 3, n))
    batch = IdentificationController(n, ts, N, arms=3)
    bctx = batch.CreateDefaultContext()
    for a, s in enumerate(settings):
        batch.configure(bctx, **s, arm=a)
    singles = [IdentificationController(n, ts, N) for _ in settings]
    sctx = [c.CreateDefaultContext() for c in singles]
    for c, ctx, s in zip(singles, sctx, settings, strict=True):
        c.configure(ctx, **s)
    for k in range(N - 1):  # k = 0 without, k > 0 with the derivative term
        batch.get_input_port(0).FixValue(bctx, thetas[k].ravel())
        bctx.SetDiscreteState(batch.EvalUniquePeriodicDiscreteUpdate(bctx).value())
        record = batch.GetOutputPort("record").Eval(bctx)
        u = batch.GetOutputPort("u").Eval(bctx).reshape(3, n)
        for a, (c, ctx) in enumerate(zip(singles, sctx, strict=True)):
            c.get_input_port(0).FixValue(ctx, thetas[k, a])
            ctx.SetDiscreteState(c.EvalUniquePeriodicDiscreteUpdate(ctx).value())
            single = c.GetOutputPort("record").Eval(ctx)
            assert record[0] == single[0] == k
            for block in range(3):  # r, theta_meas, u
                got = record[1 + block * 3 * n + a * n:1 + block * 3 * n + (a + 1) * n]
                np.testing.assert_array_equal(got, single[1 + block * n:1 + (block + 1) * n])
            np.testing.assert_array_equal(u[a], c.GetOutputPort("u").Eval(ctx))


def test_arm_arguments_are_validated_by_name():
    assert arm_count("arms", 4) == 4
    for bad in (0, -1, 2.0, True, None):
        with pytest.raises(ValueError, match=r"^arms must be an integer >= 1"):
            arm_count("arms", bad)
    assert arm_selection("arm", None, 3) == range(3)
    assert arm_selection("arm", 2, 3) == range(2, 3)
    with pytest.raises(ValueError, match=r"^arm must be None \(every arm\) or an arm index in 0..2"):
        arm_selection("arm", 3, 3)
    np.testing.assert_array_equal(per_arm("q", [1.0, 2.0], 2, (2,)), [[1.0, 2.0], [1.0, 2.0]])
    with pytest.raises(ValueError, match=r"^q must be finite with shape \(2,\) or \(3, 2\)"):
        per_arm("q", np.zeros((2, 2)), 3, (2,))
    with pytest.raises(ValueError, match="arms must be an integer"):
        ElasticJointPlant(assist_arm(), arms=0)
    with pytest.raises(ValueError, match="arm must be None"):
        RigidCompensator(assist_arm(), arms=2).get_estimate(RigidCompensator(assist_arm(), arms=2)
                                                            .CreateDefaultContext(), 5)
    controller = IdentificationController(2, 0.004, 3, arms=2)
    with pytest.raises(ValueError, match="arm must be None"):
        controller.configure(controller.CreateDefaultContext(), theta0=[0, 0], u0=[0, 0], kp=[1, 1],
                             kd=[1, 1], quantum=0.0, reference=np.zeros((3, 2)), noise=np.zeros((3, 2)),
                             arm=2)


def test_batched_systems_report_their_sizes():
    """n and arms (systems.arm_batch.ArmBatchSizes) of the plant and the compensator, float and
    after scalar conversion, and of the inversion-based controller."""
    from systems.inversion_based_controller import InversionBasedController
    from systems.pid import PidGains

    for system in (ElasticJointPlant(THREE_LINK, arms=4), RigidCompensator(THREE_LINK, arms=4)):
        assert (system.n, system.arms) == (3, 4)
        assert (system.ToAutoDiffXd().n, system.ToAutoDiffXd().arms) == (3, 4)
    gains = (PidGains(kp=2000.0, ki=8000.0, kd=60.0, tf=0.002),) * 2
    ctrl = InversionBasedController(assist_arm(), gains, 0.004, arms=2)
    assert (ctrl.n, ctrl.arms) == (2, 2)
