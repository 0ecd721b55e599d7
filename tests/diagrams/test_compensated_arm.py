"""The compensated arm Sigma and its linearization G(s), eqs (4)-(6)."""

import control
import numpy as np
import pytest

from design.analysis.modal import antiresonances_hz, resonances_hz
from diagrams.loops.compensated_arm import build_compensated_arm, equilibrium, linearize_compensated_arm
from diagrams.scenario import Scenario
from systems.arm_parameters import assist_arm
from systems.rigid_body import rigid_terms

CONFIGS = Scenario().configuration_array


@pytest.fixture(scope="module")
def models():
    p = assist_arm()
    return [linearize_compensated_arm(p, q) for q in CONFIGS]


def _xdot(diagram, ctx, x, u):
    ctx.SetContinuousState(x)
    diagram.GetInputPort("u").FixValue(ctx, u)
    return diagram.EvalTimeDerivatives(ctx).CopyToVector()


@pytest.mark.parametrize("k", [0, 3, 6])
def test_linearize_agrees_with_central_differences_of_the_float_path(models, k):
    p = assist_arm()
    eq = equilibrium(p, CONFIGS[k])
    diagram = build_compensated_arm(p)
    ctx = diagram.CreateDefaultContext()
    diagram.GetInputPort("joint_disturbance_torque").FixValue(ctx, np.zeros(2))
    x0 = np.concatenate([eq.q0, eq.theta0, np.zeros(4)])
    h = 1e-6
    def f(x, u):
        return _xdot(diagram, ctx, x, u)

    A = np.column_stack([(f(x0 + h * e, eq.u0) - f(x0 - h * e, eq.u0)) / (2 * h) for e in np.eye(8)])
    B = np.column_stack([(f(x0, eq.u0 + h * e) - f(x0, eq.u0 - h * e)) / (2 * h) for e in np.eye(2)])
    G = models[k]
    np.testing.assert_allclose(G.A, A, rtol=1e-6, atol=1e-6 * np.max(np.abs(A)))
    np.testing.assert_allclose(G.B, B, rtol=1e-6, atol=1e-6 * np.max(np.abs(B)))
    np.testing.assert_array_equal(G.C, np.hstack([np.zeros((2, 2)), np.eye(2), np.zeros((2, 4))]))


@pytest.mark.parametrize("k", range(7))
def test_equilibrium_is_held_by_u0(k):
    p = assist_arm()
    eq = equilibrium(p, CONFIGS[k])
    diagram = build_compensated_arm(p)
    ctx = diagram.CreateDefaultContext()
    diagram.GetInputPort("joint_disturbance_torque").FixValue(ctx, np.zeros(2))
    xdot = _xdot(diagram, ctx, np.concatenate([eq.q0, eq.theta0, np.zeros(4)]), eq.u0)
    assert np.max(np.abs(xdot)) < 1e-9
    # with the exact rigid model the holding input is tiny: gravity differs only through theta0 - q0
    assert np.max(np.abs(eq.u0)) < 0.5
    np.testing.assert_allclose(np.asarray(p.stiffness) * (eq.theta0 - eq.q0), eq.tau0, rtol=1e-12, atol=1e-12)


def test_structure_of_eq_6(models):
    """Per diagonal element: 8 poles = 2 near s = 0, 2 real (friction), 2 pairs; antiresonance < resonance.

    Eq (6) has 7 poles s (s + b1)(s + b2)(two pairs) and 5 zeros. The realization has one more
    near-zero pole and one more near-zero zero: the other joint's rigid mode, which eq (6) cancels
    exactly because it assumes perfect gravity compensation. Here the compensator evaluates
    tau_G at theta instead of q, which leaves the two rigid poles at |s| < 0.02 rad/s (slightly
    unstable in some configurations) and the pole/zero pair uncancelled.
    """
    for G in models:
        p = control.poles(G)
        near_zero = p[np.abs(p) < 0.05]
        assert near_zero.size == 2 and np.all(np.abs(near_zero) < 0.02)
        real = p[(np.abs(p.imag) < 1e-9) & (np.abs(p) >= 0.05)]
        assert real.size == 2 and np.all(real < -1.0)
        assert np.sum(p.imag > 0) == 2
        res, _ = resonances_hz(G)
        for i in range(2):
            anti, _ = antiresonances_hz(G[i, i])
            assert anti.size == 2
            assert anti[0] < res[0]  # collocated: the antiresonance comes first
            # the second mode is nearly unobservable in G_11: its zero pair all but cancels the pole pair
            assert anti[1] <= res[1] * (1 + 1e-3)
            z = control.zeros(control.minreal(G[i, i], verbose=False))
            assert z.size == 6


def test_resonances_match_section_iii_c(models):
    first = np.array([resonances_hz(G)[0][0] for G in models])
    second = np.array([resonances_hz(G)[0][1] for G in models])
    assert 5.5 <= first[0] <= 6.5
    assert 0.5 <= np.ptp(first) <= 1.5  # "ca. 1-Hz dispersion"
    assert np.all((second >= 13.0) & (second <= 30.0))
    # visibly resonant: |G_11| has a local peak near the first resonance, above its antiresonance dip
    f = np.linspace(3.0, 10.0, 3000)
    m = 20 * np.log10(np.abs(models[0][0, 0](2j * np.pi * f)))
    peaks = [k for k in range(1, f.size - 1) if m[k - 1] < m[k] > m[k + 1]]
    dips = [k for k in range(1, f.size - 1) if m[k - 1] > m[k] < m[k + 1]]
    assert len(peaks) == 1 and len(dips) == 1
    assert m[peaks[0]] - m[dips[0]] > 3.0


def test_payload_lowers_the_first_resonance(models):
    loaded = linearize_compensated_arm(assist_arm().with_payload(1.0), [0.0, 0.0],
                                       estimate=assist_arm())
    assert resonances_hz(loaded)[0][0] < resonances_hz(models[0])[0][0] - 0.1


def test_rigid_limit_is_a_double_integrator_with_friction():
    p = assist_arm()
    stiff = p.replace(stiffness=tuple(1e4 * k for k in p.stiffness))
    q0 = np.array([0.3, -0.5])
    # K = 7e6 N m/rad: the spring torque K (theta0 - q0) carries round-off of order 1e-9 N m
    G = linearize_compensated_arm(stiff, q0, estimate=stiff, equilibrium_tolerance=1e-6)
    M, _, _ = rigid_terms(p, q0, np.zeros(2))
    M0 = M + np.diag(p.rotor_inertias)
    F = np.diag(np.add(p.link_friction, p.motor_friction))
    for f in np.logspace(-1, 1, 30):
        s = 2j * np.pi * f
        rigid = np.linalg.solve(M0 * s**2 + F * s, M0)
        err = np.linalg.norm(G(s) - rigid, 2) / np.linalg.norm(rigid, 2)
        assert err < 0.01, f"{f} Hz: {err}"


def test_bad_configuration_raises():
    with pytest.raises(ValueError, match="q0 must be 2 finite angles"):
        linearize_compensated_arm(assist_arm(), [0.0, np.nan])
    with pytest.raises(ValueError, match="q0 must be 2 finite angles"):
        equilibrium(assist_arm(), [0.0, 0.0, 0.0])
