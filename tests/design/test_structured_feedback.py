"""The fixed-structure H_fb of design/control/structured_feedback.py: realization, grid margins, search."""

import control
import numpy as np
import pytest
from numpy.testing import assert_allclose

from design.analysis.lti import freqresp
from design.analysis.margins import loop_margins, sampled_loop_margins
from design.analysis.spec import DesignSpec
from design.analysis.verification import Miss, settling_time, verify_feedback
from design.control import step_response
from design.control.discretize import zoh
from design.control.siso_model import siso_approximation
from design.control.structured_feedback import (
    DAMPING_FLOOR,
    FeedbackShape,
    _closed_loop,
    _Problem,
    _quadratic_roots,
    _zpk_response,
    continuous_zpk,
    discrete_controller,
    initial_shape,
    isolated_controller,
    relaxed_spec,
    tune_structured,
)
from diagrams.design_inputs import model_design_inputs
from systems.arm_parameters import assist_arm
from tests.design.hinf_common import pickled_map

TS = 0.004
RELAXED = DesignSpec(phase_margin_deg=20.0, crossover_hz=5.0, gain_margin_db=2.0, delay_margin_samples=0.3,
                     max_sensitivity_db=12.0, max_complementary_db=12.0, disk_margin=0.3, min_decay_rate=0.05,
                     settling_time_s=2.9, soft_decay_rate=0.05)
"""A spec far inside the frontier: SLSQP meets it within its first iterations (the soft decay goal
off)."""


@pytest.fixture(scope="module")
def inputs():
    return model_design_inputs(assist_arm())


def _shape(di, joint):
    return initial_shape(siso_approximation(di.G0, joint), di.resonance_range_hz, DesignSpec())


def test_shape_vector_round_trip_and_validation():
    s = FeedbackShape(22.0, 0.1, 0.3, 3.0, 5.0, 0.7, biquads=((5.0, 0.2, 0.6), (25.0, 0.5, 0.4)))
    back = FeedbackShape.from_vector(s.vector())
    assert_allclose(back.vector(), s.vector(), atol=1e-14)
    assert_allclose(np.ravel(back.biquads), np.ravel(s.biquads), rtol=1e-14)
    with pytest.raises(ValueError, match="integral_ratio"):
        FeedbackShape(22.0, -0.1, 0.3, 3.0, 5.0, 0.7)
    with pytest.raises(ValueError, match=r"biquads\[0\]"):
        FeedbackShape(22.0, 0.1, 0.3, 3.0, 5.0, 0.7, biquads=((5.0, 0.2),))
    with pytest.raises(ValueError, match="6 \\+ 3 r"):
        FeedbackShape.from_vector(np.zeros(7))
    # no controller resonance lighter than DAMPING_FLOOR, whatever the search variables
    with pytest.raises(ValueError, match="DAMPING_FLOOR"):
        FeedbackShape(22.0, 0.1, 0.3, 3.0, 5.0, 0.7, biquads=((5.0, 0.2, 0.01),))
    far = FeedbackShape.from_vector(np.full(12, -40.0))
    assert min(far.filter_damping, *far.biquads[0][1:], *far.biquads[1][1:]) > DAMPING_FLOOR


def test_initial_shape_comes_from_the_model(inputs):
    # the first biquad sits at G~_0j's lowest antiresonance, the second at the centre of the
    # identified second-resonance range; the crossover at 1.1 x the spec's
    m = siso_approximation(inputs.G0, 1)
    s = _shape(inputs, 1)
    z = np.asarray(m.zeros)
    anti = np.abs(z[np.abs(z.imag) > 0]).min() / (2 * np.pi)
    lo, hi = inputs.resonance_range_hz[1]
    got = [s.crossover_hz, s.biquads[0][0], s.biquads[1][0]]
    assert_allclose(got, [22.0, anti, np.sqrt(lo * hi)], rtol=1e-12)


def test_realization_matches_the_tustin_zpk_and_keeps_the_integrator(inputs):
    # the state-space H_j (integrator as state 0, pole exactly 1) has the response of Tustin's
    # image of the continuous zpk, and the nominal loop has gain 1 at the crossover target
    gd = zoh(inputs.models[0], TS)
    for j in range(2):
        s = _shape(inputs, j)
        H = discrete_controller(s, gd, j, TS)
        assert H.A[0, 0] == 1.0 and np.all(H.A[0, 1:] == 0) and np.all(H.A[1:, 0] == 0)
        p = _Problem([gd], DesignSpec(), TS, 200)
        ref = _zpk_response(*p.controller(s, j), p.zgrid)
        # 1e-7: the grid reaches 0.9999 x Nyquist, where the response is 1e-11 absolute
        assert_allclose(freqresp(H, p.w)[0, 0], ref, rtol=1e-7)
        # continuous zpk at the warped frequency: Tustin maps response onto response
        z, pc = continuous_zpk(s)
        sw = 2 / TS * 1j * np.tan(p.w * TS / 2)
        hc = np.prod(sw[:, None] - z[None], 1) / np.prod(sw[:, None] - pc[None], 1)
        assert_allclose(np.abs(ref / hc), np.abs(ref[0] / hc[0]), rtol=1e-8)
        wc = 2 * np.pi * s.crossover_hz
        L1 = freqresp(gd, [wc])[j, j, 0] * freqresp(H, [wc])[0, 0, 0]
        assert abs(L1) == pytest.approx(1.0, rel=1e-9)


def test_grid_margins_agree_with_the_refined_calculator(inputs):
    # the search's grid margins against design.analysis.margins.loop_margins (refined crossings) on the
    # nominal loops; tolerances from the grid spacing (800 points over 4 decades: 1.2 %)
    gd = zoh(inputs.models[0], TS)
    p = _Problem([gd], DesignSpec(), TS, 800)
    for j in range(2):
        s = _shape(inputs, j)
        H = discrete_controller(s, gd, j, TS)
        gjj = control.ss(gd.A, gd.B[:, [j]], gd.C[[j], :], gd.D[[j]][:, [j]], TS)
        ref = loop_margins(gjj * H)
        got = sampled_loop_margins(p.g[0][:, j, j] * _zpk_response(*p.controller(s, j), p.zgrid), p.w, TS)
        assert got["crossover_hz"] == pytest.approx(ref.crossover_hz, rel=0.012)
        assert got["phase_margin_deg"] == pytest.approx(ref.phase_margin_deg, abs=1.0)
        assert got["max_sensitivity_db"] == pytest.approx(ref.max_sensitivity_db, abs=0.1)
        assert got["disk_margin"] == pytest.approx(ref.disk_margin, rel=0.02)


def test_closed_loop_poles_and_settling_match_python_control(inputs):
    # the search's closed loop (u = -diag(H) theta + d) against control.feedback: same spectral
    # radius and the same settling time from control's step response
    gd = zoh(inputs.models[0], TS)
    import scipy.signal as sig

    p = _Problem([gd], DesignSpec(), TS, 100)
    shapes = [_shape(inputs, j) for j in range(2)]
    ctrls = [sig.zpk2ss(*p.controller(s, j)) for j, s in enumerate(shapes)]
    rho, _, settle = _closed_loop(gd, ctrls, TS, 1.0, 750, 0.05)
    hs = [control.ss(*c, TS) for c in ctrls]
    cl = control.feedback(gd, control.append(*hs))
    assert rho == pytest.approx(np.abs(np.linalg.eigvals(cl.A)).max(), rel=1e-9)
    y = np.asarray(control.step_response(cl, np.arange(750) * TS).outputs)
    assert_allclose(settle, [settling_time(y[j, j], TS, 0.05) for j in range(2)], atol=1e-12)


def test_search_meets_a_relaxed_spec_quickly_and_reports_its_size(inputs):
    # a spec far inside the frontier: SLSQP meets it within its first iterations (measured 119
    # evaluations), and the dense verification agrees
    relaxed = RELAXED
    models = [siso_approximation(inputs.G0, j) for j in range(2)]
    r = tune_structured(inputs.models, models, inputs.resonance_range_hz, relaxed, TS)
    assert r.score == 0.0 and r.evaluations <= 500
    assert all(c.A[0, 0] == 1.0 for c in r.controllers)
    assert verify_feedback(r.controllers, inputs.models, relaxed).met


def test_isolated_form_is_the_continuous_zpk(inputs):
    # k_I/s + rest(s) (the form the controller file and the preview plant use) against
    # gain prod(s - z)/prod(s - p) evaluated directly, and k_I = gain R(0)
    s = _shape(inputs, 1)
    iso = isolated_controller(s, 3.7)
    w = 2 * np.pi * np.logspace(-2, 2, 50)
    z, p = continuous_zpk(s)
    ref = 3.7 * np.prod(1j * w[:, None] - z[None], 1) / np.prod(1j * w[:, None] - p[None], 1)
    assert_allclose(freqresp(iso.system(), w)[0, 0], ref, rtol=1e-9)
    assert iso.integral_gain == pytest.approx(3.7 * np.real(np.prod(-z) / np.prod(-p[1:])), rel=1e-9)


def test_a_settling_bound_inside_the_slack_is_not_met_by_the_tail(inputs):
    # regression: with settling_time_s below the search's slack (0.03 s) the goal read the last
    # samples of the step response (a negative index), so the search reported "every goal met"
    # for a 1 ms bound that the verification then missed by 1.25 s. A step response is 0 at
    # sample 0 and at its peak later, so no loop settles within one sample: the goal must be > 0.
    gd = zoh(inputs.models[0], TS)
    shapes = [_shape(inputs, j) for j in range(2)]
    import scipy.signal as sig

    for bound in (0.001, 0.02):
        p = _Problem([gd], DesignSpec(settling_time_s=bound), TS, 100)
        ctrls = [sig.zpk2ss(*p.controller(s, j)) for j, s in enumerate(shapes)]
        settle_goals = step_response.run_one(p._pole_goals_steps(gd, ctrls, True))[2:]
        assert len(settle_goals) == 2 and min(settle_goals) > 1.0


def test_quadratic_roots_are_numpy_roots_bit_for_bit():
    # complex pairs, real pairs (damping > 1) and a repeated root, in one LAPACK call
    pairs = [(2 * np.pi * 5.0, 0.05), (30.0, 0.7), (12.0, 1.0), (7.0, 3.5), (1e-3, 0.2), (400.0, 0.051)]
    got = _quadratic_roots(pairs)
    for (w, d), r in zip(pairs, got, strict=True):
        ref = np.roots([1.0, 2.0 * d * w, w * w]).astype(complex)
        assert r.tobytes() == ref.tobytes(), (w, d)


def test_a_parallel_map_and_a_progress_report_change_no_result(inputs):
    # the joint searches on copies of the problem (as in worker processes), in another order,
    # with a progress report: the same shapes, count, score and report to the bit
    relaxed = RELAXED
    models = [siso_approximation(inputs.G0, j) for j in range(2)]
    serial = tune_structured(inputs.models, models, inputs.resonance_range_hz, relaxed, TS)
    calls = []
    spread = tune_structured(inputs.models, models, inputs.resonance_range_hz, relaxed, TS,
                             parallel_map=pickled_map, progress=lambda *a: calls.append(a))
    assert [s.vector().tobytes() for s in spread.shapes] == [s.vector().tobytes() for s in serial.shapes]
    assert (spread.evaluations, spread.score, spread.report) == (serial.evaluations, serial.score,
                                                                 serial.report)
    # the joints searched on copies report when they return, the MIMO stage at every candidate
    stages = [s for s, _ in calls]
    assert stages[0] == "MIMO" and set(stages) == {"MIMO"}
    counts = [c for _, c in calls]
    assert counts == sorted(counts) and counts[-1] == serial.evaluations
    here = []
    tune_structured(inputs.models, models, inputs.resonance_range_hz, relaxed, TS,
                    progress=lambda *a: here.append(a))
    # here, every candidate of every stage as it is evaluated
    assert [c for _, c in here] == sorted(c for _, c in here) and here[-1][1] == serial.evaluations
    assert {c for _, c in here} == set(range(1, serial.evaluations + 1))
    assert [s for s, _ in here if s != "MIMO"][:1] == ["joint 1"] and "joint 2" in {s for s, _ in here}


def test_soft_decay_goal_refines_a_met_design_or_keeps_it_bit_for_bit(inputs):
    # the soft goal runs one more MIMO stage from the design that met the hard goals; it keeps
    # the refined design only when it meets every goal at the raised bound (dense verification)
    from dataclasses import replace

    models = [siso_approximation(inputs.G0, j) for j in range(2)]
    hard = tune_structured(inputs.models, models, inputs.resonance_range_hz, RELAXED, TS)
    v_hard = verify_feedback(hard.controllers, inputs.models, RELAXED)
    assert hard.decay_bound == RELAXED.min_decay_rate and v_hard.met
    goal = SOFT_GOAL_PER_S
    assert min(v_hard.min_decay_rate) < goal  # else the soft stage would have nothing to do
    soft = tune_structured(inputs.models, models, inputs.resonance_range_hz,
                           replace(RELAXED, soft_decay_rate=goal), TS)
    v_soft = verify_feedback(soft.controllers, inputs.models, replace(RELAXED, min_decay_rate=goal))
    assert soft.decay_bound == goal and v_soft.met and min(v_soft.min_decay_rate) >= goal
    assert soft.evaluations > hard.evaluations
    # an unreachable soft goal: the stage runs, misses, and the hard design stays, to the bit; its
    # Jacobians on 2 worker processes (the longest stage of this test), the hard design serial
    from diagrams.parallel import Jobs, local_first_map

    with Jobs(2) as jobs:
        kept = tune_structured(inputs.models, models, inputs.resonance_range_hz,
                               replace(RELAXED, soft_decay_rate=UNREACHABLE_DECAY_PER_S), TS,
                               parallel_map=local_first_map(jobs.executor))
    assert kept.decay_bound == RELAXED.min_decay_rate and kept.evaluations > hard.evaluations
    assert [s.vector().tobytes() for s in kept.shapes] == [s.vector().tobytes() for s in hard.shapes]


POLISHED_BOUNDS = [
    # (bound, default spec, its search slack, relaxed when met: default -/+ 3/4 of the slack)
    ("phase_margin_deg", 65.0, 1.0, 64.25),
    ("crossover_hz", 20.0, 0.5, 19.625),
    ("gain_margin_db", 8.0, 0.3, 7.775),
    ("delay_margin_samples", 1.5, 0.1, 1.425),
    ("max_sensitivity_db", 5.0, 0.2, 5.15),
    ("max_complementary_db", 0.5, 0.05, 0.5375),
    ("min_decay_rate", 2.0, 0.1, 1.925),
]
"""Source: design.control.structured_feedback.SLACK and POLISH_SLACK_FRACTION = 0.25 (exact
arithmetic up to rounding: atol 1e-12 in the bound's unit)."""


def test_polish_spec_gives_up_most_of_the_slack_of_met_goals_and_none_of_the_missed():
    from design.control.structured_feedback import SLACK

    spec = DesignSpec()
    missed = [Miss("settling_time_s", 1, 0, 0.816, 0.5, "<="),
              Miss("loop_disk_margin", 2, 3, 0.98, 1.0, ">=")]
    relaxed = relaxed_spec(spec, missed)
    for name, default, slack, expected in POLISHED_BOUNDS:
        assert getattr(spec, name) == default and SLACK[name] == slack
        assert_allclose(getattr(relaxed, name), expected, atol=1e-12, err_msg=name)
    # the missed goals keep their bounds, so the search still asks for their whole slack
    assert relaxed.settling_time_s == spec.settling_time_s and relaxed.disk_margin == spec.disk_margin
    assert not relaxed.has_soft_decay  # the polish is a hard-goal stage
    assert relaxed.settling_band == spec.settling_band and relaxed.decay_above_hz == spec.decay_above_hz
    # an unstable loop: nothing to trade, every bound stays
    assert relaxed_spec(spec, [Miss("stability", 0, 2, 0.0, 1.0, ">=")]) == spec


SOFT_GOAL_PER_S = 5.0
"""A soft decay goal (1/s) above the relaxed hard design's slowest decay and within reach."""

UNREACHABLE_DECAY_PER_S = 500.0
"""A decay rate (1/s) far beyond this search: 100x the soft goal above; the link mode's
transmission zeros, which a stiff motor loop pins the pole to, decay at about 1.25 1/s
(docs/design.md)."""


def test_remembered_goals_are_the_recomputed_ones_and_copies(inputs):
    # the search remembers the latest per-joint goals and controllers (a finite-difference step of
    # the MIMO stage moves one joint): each remembered value must be the fresh computation's bits,
    # and a caller that changes what it got must not change what the next caller gets
    gd = zoh(inputs.models[0], TS)
    p = _Problem([gd], DesignSpec(), TS, 100)
    shapes = [_shape(inputs, j) for j in range(2)]
    first = [p.joint_goals(s, j, True) for j, s in enumerate(shapes)]
    violations = p.joint_violations(shapes[0], 0, True)
    for g in first:
        g[:] = np.nan
    violations[0][:] = []
    violations[1].clear()
    fresh = _Problem([gd], DesignSpec(), TS, 100)
    for j, s in enumerate(shapes):
        np.testing.assert_array_equal(p.joint_goals(s, j, True), fresh.joint_goals(s, j, True))
        for a, b in zip(p.controller_ss(s, j), fresh.controller_ss(s, j), strict=True):
            np.testing.assert_array_equal(a, b)
    assert p.joint_violations(shapes[0], 0, True) == fresh.joint_violations(shapes[0], 0, True)


def test_memo_keeps_the_latest_keys():
    from design.control.structured_feedback import _Memo

    memo, calls = _Memo(2), []

    def value(k):
        return memo.get(k, lambda: calls.append(k) or k * 10)

    assert [value(1), value(2), value(1), value(3), value(1), value(2)] == [10, 20, 10, 30, 10, 20]
    # 2 was the least recently used when 3 came in; 1, asked again, stayed
    assert calls == [1, 2, 3, 2]


def _perturbed_shapes(inputs, joint, count, seed):
    # shapes around the search's start, as a Jacobian and a line search visit them
    base = _shape(inputs, joint).vector()
    rng = np.random.default_rng(seed)
    return [FeedbackShape.from_vector(base + rng.normal(scale=0.3, size=base.size)) for _ in range(count)]


def test_a_candidate_with_a_vanishing_leading_numerator_is_realized_without_scipys_warning():
    # found on fresh sampled arms 9090/3 and 31337/1: scipy's BadCoefficients warning of one
    # search candidate reached the user after "every target met"; the realization is scipy's
    import warnings

    import scipy.signal as sig

    from design.control.structured_feedback import _zpk2ss

    z = np.array([0.9, 0.5 + 0.1j, 0.5 - 0.1j])
    p = np.array([1.0, 0.2, 0.3 + 0.2j, 0.3 - 0.2j])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        expected = sig.zpk2ss(z, p, 1e-15)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        got = _zpk2ss(z, p, 1e-15)
    for a, b in zip(got, expected, strict=True):
        np.testing.assert_array_equal(a, b)


def test_controller_realization_is_scipy_zpk2ss_bit_for_bit(inputs):
    # the search's own zpk2ss (scipy's operations without its array-API layers) must give
    # scipy's matrices to the bit: the closed loops' eigenvalues and step responses depend on them
    import warnings

    import scipy.signal as sig

    from design.control.structured_feedback import _zpk2ss

    p = _Problem([zoh(inputs.models[0], TS)], DesignSpec(), TS, 100)
    for j in range(2):
        for s in _perturbed_shapes(inputs, j, 40, 7 + j):
            zpk = p.controller(s, j)
            for a, b in zip(_zpk2ss(*zpk), sig.zpk2ss(*zpk), strict=True):
                assert a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()
    # the cases it leaves to scipy: a gain within 1e-14 of zero (scipy trims and warns), no zeros
    zd, pd, kd = p.controller(_shape(inputs, 0), 0)
    for args in ((zd, pd, 1e-15), (np.array([], dtype=complex), pd, kd)):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", sig.BadCoefficients)
            ours, ref = _zpk2ss(*args), sig.zpk2ss(*args)
        for a, b in zip(ours, ref, strict=True):
            assert a.shape == b.shape and a.tobytes() == b.tobytes()


def test_goals_evaluated_together_are_the_goals_one_by_one(inputs):
    # a Jacobian's points are evaluated together (their step responses in one simulation): each
    # point's goals must be the bits of its evaluation alone, with and without the memo's values
    gd = [zoh(g, TS) for g in inputs.models[:3]]
    for j in range(2):
        shapes = _perturbed_shapes(inputs, j, 9, 3 + j)
        alone = [_Problem(gd, DesignSpec(), TS, 200).joint_goals(s, j, True) for s in shapes]
        p = _Problem(gd, DesignSpec(), TS, 200)
        p.joint_goals(shapes[4], j, True)  # one of them remembered
        together = p.joint_goals_many(shapes, j, True)
        for a, b in zip(alone, together, strict=True):
            assert a.tobytes() == b.tobytes()
    # the MIMO stage's values (every joint's goals and the MIMO loop's, two-input step response)
    from design.control.structured_feedback import _mimo_goal_chunk, _mimo_goal_values

    p = _Problem(gd, DesignSpec(), TS, 200)
    x0 = np.concatenate([_shape(inputs, j).vector() for j in range(2)])
    cuts = (0, x0.size // 2, x0.size)
    xs = [x0 + 1e-4 * np.eye(x0.size)[k] for k in range(6)] + [np.full(x0.size, np.nan)]
    together = _mimo_goal_chunk(((p, cuts, None), xs))
    assert isinstance(together[-1], ValueError)  # a bad point is its own error, the others go on
    for x, v in zip(xs[:-1], together[:-1], strict=True):
        fresh = _Problem(gd, DesignSpec(), TS, 200)
        assert _mimo_goal_values(fresh, cuts, None, x).tobytes() == v.tobytes()
