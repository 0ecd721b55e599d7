"""The cross payload goal (design/analysis/payload_tracking.py): the model-error response E_p, the
ratio r_i, and their place in the spec, the search and the verification.

Reference values (source; tolerance):

| quantity | value | source | tolerance |
|---|---|---|---|
| E_p with G_p = G_0 | 0 | exact | 0 |
| r_i, cross terms at zero gain | 1 | exact (the same K) | 1e-12 rel. |
| E_p R | steady state of a simulated loop | python-control forced_response | 1e-8 rel. |
| verification's r_i | evalfr and numpy's inv | same formula, another route | 1e-7 rel. (a) |
| search goal | (r_i - bound + PAYLOAD_SLACK) / bound | python-control responses | 1e-7 rel. (a) |
| r_1, arm 9090/1's search end | > 3 | measured 12.2 (docs/design.md) | bound |
| r_1, arm 9090/1 polished, before | >= 3 | measured 12.52 (path-dependent) | bound |
| same, after two descent steps | <= 0.75x before | each step's bound 0.85x | bound |

(a) the two routes' responses of the ~50-state loop differ by 1.1e-9 relative (measured). The
search end of sampled arm 9090/1 was tuned without the goal; docs/design.md, "Payload tracking
goal", has the measurement.
"""

from dataclasses import replace

import control
import numpy as np
import pytest

from design import paper
from design.analysis.payload_tracking import (
    SEARCH_POINTS,
    VERIFICATION_POINTS,
    band_frequencies,
    cross_payload_ratio,
    model_error_response,
    relative_model_error,
)
from design.analysis.spec import DesignSpec
from design.analysis.verification import verify_feedback
from design.blas import single_threaded_blas
from design.control import step_response
from design.control import structured_feedback as sf
from design.control.discretize import zoh
from diagrams.design_inputs import configuration_models, tracking_payload_model
from diagrams.identification.model import with_flexible
from tests.design.test_polish_stage import CONFIGURATIONS, IDENTIFIED, SEARCH_END, SEARCH_END_CROSS
from tests.support.sampled_arms import declared_arm, draw_arm

TS = 0.004
ON = DesignSpec().with_payload_goal()


def _two_by_two(scale: float, ts: float) -> control.StateSpace:
    """A stable, coupled 2 x 2 discrete model (ZOH of a continuous one with poles -1, -2, -3 1/s)."""
    a = np.diag([-1.0, -2.0, -3.0])
    b = np.array([[1.0, 0.2], [0.3, 1.0], [0.5, -0.4]])
    c = scale * np.array([[1.0, 0.5, 0.1], [-0.2, 1.0, 0.7]])
    return control.c2d(control.ss(a, b, c, np.zeros((2, 2))), ts, "zoh")


def _response(system, z) -> np.ndarray:
    return np.asarray(control.evalfr(system, z), dtype=complex).reshape(system.noutputs, system.ninputs)


def test_band_and_bad_inputs():
    w = band_frequencies(5)
    np.testing.assert_allclose(w / (2 * np.pi), np.logspace(np.log10(0.1), np.log10(2.0), 5), rtol=1e-14)
    with pytest.raises(ValueError, match="points"):
        band_frequencies(1)
    with pytest.raises(ValueError, match="gp must be"):
        relative_model_error(np.ones((3, 2)), np.ones((3, 2, 2)))
    with pytest.raises(ValueError, match="same shape"):
        relative_model_error(np.ones((3, 2, 2)), np.ones((4, 2, 2)))


def test_no_model_error_no_payload_error_and_a_diagonal_k_has_ratio_one():
    rng = np.random.default_rng(7)
    g = rng.normal(size=(6, 2, 2)) + 1j * rng.normal(size=(6, 2, 2))
    k = rng.normal(size=(6, 2, 2)) + 1j * rng.normal(size=(6, 2, 2))
    assert np.array_equal(relative_model_error(g, g), np.zeros((6, 2, 2)))
    gp = g * 1.3
    delta = relative_model_error(gp, g)
    np.testing.assert_allclose(cross_payload_ratio(gp, delta, k, k), [1.0, 1.0], rtol=1e-12)


def test_model_error_response_is_the_steady_state_error_of_the_sampled_loop():
    """e = E_p R for r = Re(R e^{j w t}) and the feedforward G_0^-1 applied to r, simulated."""
    ts, w = 0.1, 0.7
    g0, gp = _two_by_two(1.0, ts), _two_by_two(1.4, ts)
    k = control.ss([], [], [], [[0.3, 0.05], [-0.02, 0.4]], ts)
    z = np.exp(1j * w * ts)
    r_amp = np.array([1.0, 0.5j])
    u_amp = np.linalg.solve(_response(g0, z), r_amp)  # the steady-state perfect-model feedforward
    t = np.arange(3000) * ts
    phasor = np.exp(1j * w * t)
    r = np.real(r_amp[:, None] * phasor)
    u_ff = np.real(u_amp[:, None] * phasor)
    # e = (I + G_p K)^-1 (r - G_p u_ff), simulated in the time domain
    y_ff = control.forced_response(gp, t, u_ff).outputs
    sensitivity = control.feedback(control.ss([], [], [], np.eye(2), ts), gp * k)
    e = control.forced_response(sensitivity, t, r - y_ff).outputs
    tail = slice(2000, None)  # transients decay as e^{-t} at the slowest
    basis = np.stack([np.cos(w * t[tail]), -np.sin(w * t[tail])], axis=1)
    fitted = np.array([complex(*np.linalg.lstsq(basis, e[i, tail], rcond=None)[0]) for i in range(2)])
    gp_r, g0_r, k_r = (_response(s, z)[None] for s in (gp, g0, k))
    expected = model_error_response(gp_r, relative_model_error(gp_r, g0_r), k_r)[0] @ r_amp
    np.testing.assert_allclose(fitted, expected, rtol=1e-8)


@pytest.fixture(scope="module")
def arm_9090_1():
    """Sampled arm 9090/1's per-configuration models, the payload model of the default spec and
    its search end's discrete H_fb (stored in tests/design/test_polish_stage.py)."""
    rigid = declared_arm(draw_arm(9090, 1))
    models = configuration_models(rigid, CONFIGURATIONS, IDENTIFIED)
    nominal = with_flexible(rigid, np.asarray(IDENTIFIED[0]))
    payload = tracking_payload_model(nominal, ON, CONFIGURATIONS[0])
    sampled = zoh(control.ss(models[0]), TS)
    controllers = [sf.discrete_controller(s, sampled, j, TS) for j, s in enumerate(SEARCH_END)]
    return models, payload, controllers


def _ratio_by_evalfr(payload, nominal, controllers, cross, w) -> np.ndarray:
    """r_i recomputed point by point with python-control's evalfr and an explicit inverse."""
    k_diag = control.append(*controllers)
    k = control.parallel(k_diag, cross)
    rows = []
    for wk in w:
        z = np.exp(1j * wk * TS)
        gp, g0, kc, kd = (_response(s, z) for s in (payload, nominal, k, k_diag))
        d = (g0 - gp) @ np.linalg.inv(g0)
        rows.append([np.linalg.norm(np.linalg.inv(np.eye(2) + gp @ kk) @ d, axis=1) for kk in (kc, kd)])
    rows = np.array(rows)
    return (rows[:, 0] / rows[:, 1]).max(axis=0)


def test_payload_model_carries_the_papers_payload_unknown_to_the_compensator(arm_9090_1):
    models, payload, _ = arm_9090_1
    assert ON.tracking_payload_kg == paper.UNMODELED_PAYLOAD_KG == 1.0
    off = DesignSpec().without_payload_goal()
    assert tracking_payload_model(declared_arm(draw_arm(9090, 1)), off) is None
    # the payload lowers the link mode: the lightest transmission zero between 1 and 15 Hz
    from design.control.cross_feedback import link_mode_frequency_hz

    assert link_mode_frequency_hz(payload) < 0.85 * link_mode_frequency_hz(models[0])


def test_verification_reports_the_ratio_of_the_cross_terms(arm_9090_1):
    models, payload, controllers = arm_9090_1
    cross = SEARCH_END_CROSS.discrete(TS)
    v = verify_feedback(controllers, models, ON, cross=cross, payload=payload)
    expected = _ratio_by_evalfr(zoh(payload, TS), zoh(control.ss(models[0]), TS), controllers, cross,
                                band_frequencies(VERIFICATION_POINTS))
    np.testing.assert_allclose(v.cross_payload_ratio, expected, rtol=1e-7)
    # the search without the goal left cross terms that raise joint 1's payload error several-fold
    assert v.cross_payload_ratio[0] > 3.0
    assert not any(m.name.startswith("cross") for m in v.misses)  # a soft goal, never a miss
    zero = SEARCH_END_CROSS.with_vector(np.zeros(4)).discrete(TS)
    v0 = verify_feedback(controllers, models, cross=zero, payload=payload)
    np.testing.assert_allclose(v0.cross_payload_ratio, [1.0, 1.0], rtol=1e-12)
    assert not v.payload_goal_met(ON) and v0.payload_goal_met(ON)
    assert verify_feedback(controllers, models, payload=payload).cross_payload_ratio == ()
    with pytest.raises(ValueError, match="payload model 0 must be continuous 2x2"):
        verify_feedback(controllers, models, cross=cross, payload=zoh(payload, TS))


def test_search_goal_counts_only_with_cross_terms_and_a_payload_model(arm_9090_1):
    models, payload, controllers = arm_9090_1
    spec = ON
    sampled = [zoh(control.ss(g), TS) for g in models]
    prob = sf._Problem(sampled, spec, TS, 1000, (), zoh(payload, TS))
    without = sf._Problem(sampled, spec, TS, 1000)  # no payload model: the goal is not sought

    def goals(p, cross):
        return step_response.run_one(p._mimo_goals(list(SEARCH_END), cross))

    base = goals(without, SEARCH_END_CROSS)
    assert goals(prob, None).size == goals(without, None).size  # a diagonal H_fb: never counted
    sought = goals(prob, SEARCH_END_CROSS)
    assert sought.size == base.size + 2
    np.testing.assert_array_equal(sought[:-2], base)
    ratio = _ratio_by_evalfr(zoh(payload, TS), sampled[0], controllers, SEARCH_END_CROSS.discrete(TS),
                             band_frequencies(SEARCH_POINTS))
    bound = spec.soft_cross_payload_ratio
    np.testing.assert_allclose(sought[-2:], (ratio - bound + sf.PAYLOAD_SLACK) / bound, rtol=1e-7)
    v, report = prob.mimo_violations(list(SEARCH_END), SEARCH_END_CROSS)
    np.testing.assert_allclose(report["cross_payload_ratio"], ratio, rtol=1e-7)
    np.testing.assert_allclose(v[-2:], np.maximum(0.0, sought[-2:]), rtol=1e-12)
    off = sf._Problem(sampled, DesignSpec().without_payload_goal(), TS, 1000, (), zoh(payload, TS))
    assert off._payload is None  # the goal off: no band data


DESCENT_9090_1 = {"r_1 before, at least": 3.0, "r_1 after two steps, fraction of before, at most": 0.75}
"""Sampled arm 9090/1, from its polished search end (single-threaded BLAS): r_1 = 12.52 / r_2 =
1.19 before the descent; five steps kept, the last to the bound 4.64 (measured 4.51 / 1.12, the
same as its whole `design` run, docs/design.md, "Payload tracking goal"), and the sixth failed
(the polish 13 s; the descent 94 s, 46 s of it the failed step; idle machine). The polish's end
follows the last bits (r_1 before: 12.52 on one machine, outside 2 % of it on another), so what
is asserted holds on every path: r_1 before at least 3 (twice the goal, so that both steps have
work to do) and, after two steps, at most 0.75x of it (the two steps' bound: 0.85^2 = 0.72x)."""


def _near_miss(models) -> sf.StructuredTuning:
    """Sampled arm 9090/1's search end (tests/design/test_polish_stage.py) as the search left it."""
    sampled = zoh(control.ss(models[0]), TS)
    controllers = tuple(sf.discrete_controller(s, sampled, j, TS) for j, s in enumerate(SEARCH_END))
    return sf.StructuredTuning(shapes=tuple(SEARCH_END), controllers=controllers, score=0.0085,
                               evaluations=34689, report={}, cross=SEARCH_END_CROSS, decay_bound=2.0)


def test_descent_leaves_a_design_that_misses_as_it_is(arm_9090_1):
    models, payload, _ = arm_9090_1
    hard = replace(ON, soft_decay_rate=ON.min_decay_rate)
    tuning = _near_miss(models)  # misses both settling times in the dense verification
    assert sf._payload_descent(tuning, models, hard, TS, 1000, 2000, (), None, None, payload) is tuning


@pytest.mark.slow
def test_two_descent_steps_lower_r_and_keep_every_hard_target_on_sampled_arm_9090_1(arm_9090_1, monkeypatch):
    models, payload, _ = arm_9090_1
    hard = replace(ON, soft_decay_rate=ON.min_decay_rate)
    tuning = _near_miss(models)
    with single_threaded_blas():  # as design_structured_controllers runs the search
        misses = sf._verification(tuning, models, hard, TS).misses
        start, _, _ = sf._refine(tuning, models, sf.relaxed_spec(hard, misses), hard, "polish", TS, 1000,
                                 2000, (), None)
        real, steps = sf._refine, []

        def two_steps(*args, **kwargs):  # the third step fails without running (the stop is tested below)
            steps.append(args[0].payload_bound)
            return real(*args, **kwargs) if len(steps) <= 2 else (None, args[0].evaluations, None)

        monkeypatch.setattr(sf, "_refine", two_steps)
        descended = sf._payload_descent(start, models, hard, TS, 1000, 2000, (), None, None, payload)
    # recomputed independently of the descent's own acceptance, on the dense grids
    before = verify_feedback(list(start.controllers), models, hard, cross=start.cross.discrete(TS),
                             payload=payload)
    after = verify_feedback(list(descended.controllers), models, hard, cross=descended.cross.discrete(TS),
                            payload=payload)
    assert before.met and after.met, [m.describe() for m in after.misses]
    assert len(steps) == 3 and descended.payload_bound == steps[1]
    np.testing.assert_allclose(steps[0], sf.PAYLOAD_STEP * max(before.cross_payload_ratio), rtol=1e-12)
    assert descended.evaluations > start.evaluations
    assert max(after.cross_payload_ratio) <= descended.payload_bound
    assert before.cross_payload_ratio[0] >= DESCENT_9090_1["r_1 before, at least"], before.cross_payload_ratio
    fraction = DESCENT_9090_1["r_1 after two steps, fraction of before, at most"]
    assert after.cross_payload_ratio[0] <= fraction * before.cross_payload_ratio[0], \
        (before.cross_payload_ratio, after.cross_payload_ratio)


class _Check:
    """What the descent reads of a verification: ``met`` and the r_i."""

    def __init__(self, ratio, met=True):
        self.met, self.cross_payload_ratio = met, tuple(ratio)


@pytest.mark.parametrize("start, kept, bounds, final, evaluations", [
    # r_1 10 -> 8.4 -> 7.1 -> (fails): the last kept design stays, with its step's bound; the
    # failed step's candidates are counted
    (10.0, [8.4, 7.1], [8.5, 0.85 * 8.4, 0.85 * 7.1], 0.85 * 8.4, 127),
    # each step's bound from the r_i the dense verification found, never below the goal
    (2.0, [1.6, 1.4], [1.7, 1.5], 1.5, 120),
    # the first step fails: the design as it was, no bound
    (3.0, [], [2.55], None, 107),
])
def test_descent_steps_by_the_verified_ratio_and_stops_at_the_goal_or_a_failed_step(
        monkeypatch, start, kept, bounds, final, evaluations):
    """The descent's bookkeeping with the search stages replaced (each accepted step returns the r_i
    listed in ``kept``, then a step fails): the bounds it seeks, where it stops, what it keeps."""
    tuning = sf.StructuredTuning(shapes=(), controllers=(), score=0.0, evaluations=100, report={},
                                 cross=object(), decay_bound=2.0)
    sought = []

    def refine(t, models, search, accept, stage, *rest):
        assert stage == "cross payload goal" and t.payload_bound == accept.soft_cross_payload_ratio
        assert search.soft_cross_payload_ratio == accept.soft_cross_payload_ratio
        sought.append(accept.soft_cross_payload_ratio)
        k = len(sought) - 1
        if k >= len(kept):
            return None, t.evaluations + 7, None
        return replace(t, evaluations=t.evaluations + 10), t.evaluations + 10, _Check([kept[k], 1.0])

    monkeypatch.setattr(sf, "_refine", refine)
    monkeypatch.setattr(sf, "_verification", lambda *args: _Check([start, 1.0]))
    out = sf._payload_descent(tuning, (), ON, TS, 1000, 2000, (), None, None, payload=object())
    np.testing.assert_allclose(sought, bounds, rtol=1e-12)
    assert out.payload_bound == (pytest.approx(final) if final is not None else None)
    assert out.evaluations == evaluations


@pytest.mark.parametrize("doc, match", [({"soft_cross_payload_ratio": 0.0}, "soft_cross_payload_ratio"),
                                        ({"tracking_payload_kg": -1.0}, "tracking_payload_kg")])
def test_bad_goal_values_are_refused(doc, match):
    with pytest.raises(ValueError, match=match):
        DesignSpec.from_dict(doc)
    assert DesignSpec(tracking_payload_kg=0.0).has_cross_payload_goal is False
