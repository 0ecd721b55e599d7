"""The coupling-aware preview H_ff (issue 10): the n x n Fig. 6 plant, the synthesized norm
recomputed independently, and the coupling it removes on the nominal sampled 2x2 G_0.

The per-joint H_ff of the default design (four-block H_fb, default weights) is the reference:
the coupled H_ff is designed on the same H_fb and weights.
"""

from dataclasses import replace

import control
import numpy as np
import pytest

from design.analysis.lti import freqresp
from design.analysis.tracking import EXPERIMENT_1, TARGET_ERRORS, coupled_errors
from design.control.discretize import delay_allpass, zoh
from design.control.preview import hold_delay
from design.control.synthesis import preview_plant
from tests.design.hinf_common import coupled_design, inputs, pickled_map

TS = 0.004


coupled = coupled_design


def test_two_joint_plant_with_a_diagonal_G_is_two_siso_plants():
    """With G12 = G21 = 0 the n x n generalized plant splits into the per-joint ones: each
    w_i -> z_i entry equals the SISO plant's, and the cross entries vanish (to rounding)."""
    rng = np.random.default_rng(7)
    siso = []
    for _ in range(2):
        g = control.rss(4, 1, 1)
        g = control.ss(g.A, g.B, g.C, 0 * g.D)
        h, w1, w2 = (control.rss(k, 1, 1) for k in (3, 2, 1))
        siso.append((g, h, delay_allpass(3, TS), w1, w2))
    blocks = [control.append(*[s[k] for s in siso]) for k in range(5)]
    P = preview_plant(*blocks)
    w = 2 * np.pi * np.array([0.1, 3.0, 40.0]) * (1 + 0.01 * rng.random())
    R = freqresp(P, w)
    for i, parts in enumerate(siso):
        r = freqresp(preview_plant(*parts), w)  # outputs [z1, z2, y], inputs [w, u]
        for a in range(3):
            for b in range(2):
                np.testing.assert_allclose(R[2 * a + i, 2 * b + i], r[a, b], rtol=1e-9, atol=1e-12)
        other = 1 - i
        for a in range(3):
            for b in range(2):
                assert np.all(np.abs(R[2 * a + i, 2 * b + other]) <= 1e-9 * (1 + np.abs(r[a, b])))


def test_shape_errors_name_the_block():
    g = control.ss(control.rss(2, 2, 2).A, control.rss(2, 2, 2).B, np.ones((2, 2)), np.zeros((2, 2)))
    one = control.ss([], [], [], [[1.0]])
    with pytest.raises(ValueError, match="H must be 2 x 2"):
        preview_plant(g, one, control.append(one, one), control.append(one, one), control.append(one, one))


def test_synthesized_norm_recomputed_from_the_loop_equations():
    """||[W1 e; W2 u_tot]|| over theta_ahead with the full continuous coupled H_ff, recomputed
    from e = S (D - G H_ff) theta_ahead, u_tot = H e + H_ff theta_ahead on a grid, is at most the
    verified gamma (1 % grid allowance) and within 10 % of it (the bound is attained). Joint j's
    weights are divided by its per-joint gamma_j, taken here from the per-joint designs."""
    d = coupled()
    c = d.coupled
    G = control.ss(inputs().G0) * control.append(*[hold_delay(TS / 2)] * 2)
    H = control.append(*[j.feedback_design.full for j in d.joints])
    levels = [j.feedforward_design.synthesis.gamma for j in d.joints]
    np.testing.assert_array_equal(c.joint_levels, levels)
    pairs = list(zip(d.joints, levels, strict=True))
    W1 = control.append(*[j.feedforward_design.weights.w1 * (1 / g) for j, g in pairs])
    W2 = control.append(*[j.feedforward_design.weights.w2 * (1 / g) for j, g in pairs])
    w = np.logspace(-3, np.log10(2 * np.pi * 2000), 3000)
    g, h, k = (np.moveaxis(freqresp(s, w), 2, 0) for s in (G, H, c.full))
    w1, w2 = (np.moveaxis(freqresp(s, w), 2, 0) for s in (W1, W2))
    dly = np.asarray(freqresp(delay_allpass(d.anticipation_samples, TS), w))[0, 0][:, None, None] * np.eye(2)
    S = np.linalg.inv(np.eye(2) + g @ h)
    e = S @ (dly - g @ k)
    u = h @ e + k
    z = np.concatenate([w1 @ e, w2 @ u], axis=1)
    peak = np.linalg.svd(z, compute_uv=False)[:, 0].max()
    assert peak <= c.synthesis.gamma_verified * 1.01
    assert peak >= 0.9 * c.synthesis.gamma_verified


def test_coupled_feedforward_removes_the_coupling_on_the_nominal_2x2_loop():
    """Every joint moving at once on the sampled 2x2 G_0 (eq (29) at the experiment-1
    components): the per-joint H_ff misses the tracking targets on joint 2 (G21 feeds joint 1's
    motion into joint 2), the coupled one meets them on both joints.

    | design | 1 rad 0.2 Hz joint 1 / 2 | 0.05 rad 2 Hz joint 1 / 2 | source |
    |---|---|---|---|
    | per-joint H_ff | 4.0e-4 / 2.1e-3 | 2.1e-4 / 1.6e-3 | measured, four-block H_fb |
    | coupled H_ff | 2.9e-6 / 1.1e-5 | 1.9e-6 / 2.0e-6 | measured, four-block H_fb |
    | target | 1e-4 | 5e-5 | design.analysis.tracking.TARGET_ERRORS |
    """
    d = coupled()
    Gd = zoh(control.ss(inputs().G0), TS)
    ours = coupled_errors(Gd, d.law)
    theirs = coupled_errors(Gd, replace(d, coupled=None).law)
    for (a, f), target, e_c, e_d in zip(EXPERIMENT_1, TARGET_ERRORS, ours, theirs, strict=True):
        assert max(e_c) <= target, (a, f, e_c)
        assert e_d[1] > target, (a, f, e_d)  # the coupling is real: the per-joint design misses
        assert e_d[1] > 20 * e_c[1]


def test_automatic_order_is_the_smallest_adequate_candidate_and_is_stable():
    """The reduced order is a candidate (per-joint sum + 5 k, at most + 20), its experiment-1
    errors are within 1.5x of the reference order's (recomputed here from a fresh reduction), and
    the next smaller candidate, if any, is not (measured on this design: 40, the per-joint sum)."""
    from design.control.coupled_preview import ORDER_HEADROOM, ORDER_STEP, ORDER_TOLERANCE
    from design.control.discretize import discretize_controller
    from design.control.law import PreviewLaw
    from design.control.reduction import reduce_balanced

    d = coupled()
    c = d.coupled
    base = sum(j.feedforward.nstates for j in d.joints)
    k = c.discrete.nstates
    assert base <= k <= base + ORDER_HEADROOM and (k - base) % ORDER_STEP == 0, k
    assert np.abs(np.linalg.eigvals(c.discrete.A)).max() < 1.0
    assert d.law.structure == "coupled" and d.law.feedforward_order() == k
    Gd = zoh(control.ss(inputs().G0), TS)
    fb = tuple(j.feedback for j in d.joints)

    def errors(order):
        Hd = discretize_controller(reduce_balanced(c.full, order).system, TS)
        return np.array(coupled_errors(Gd, PreviewLaw(TS, d.anticipation_samples, fb, Hd)))

    reference = errors(min(base + ORDER_HEADROOM, c.full.nstates - 1))
    np.testing.assert_allclose(errors(k), np.array(coupled_errors(Gd, d.law)), rtol=1e-9)
    assert np.all(errors(k) <= ORDER_TOLERANCE * reference)
    if k > base:
        assert not np.all(errors(k - ORDER_STEP) <= ORDER_TOLERANCE * reference)


def test_coupled_design_does_not_depend_on_the_size_of_one_joints_weights():
    """Joint 2's feedforward weights scaled by 10 (k1_ff, k2_ff and the effort term: W1_ff and
    W2_ff x 10, as a 10x larger W_Delta with a 10x stricter tracking weight would) raise its
    per-joint gamma 10x. Each joint's rows being divided by its per-joint gamma, the coupled H_ff
    is the same: its experiment-1 errors move by at most 0.4 %. Undivided, joint 2's rows set the
    coupled level and joint 1's errors grow 59x / 91x.

    | quantity | measured | asserted | source |
    |---|---|---|---|
    | per-joint gamma of joint 2, scaled / default | 69.04 / 6.912 | 10x within 2 % | bisection tolerance |
    | coupled errors, scaled / default, normalized | 0.996-1.003 | within 3 % | fixed order 40 |
    | joint-1 errors, scaled / default, undivided | 59x (0.2 Hz), 91x (2 Hz) | > 10x | the defect removed |
    """
    from design.control.coupled_preview import design_coupled_feedforward
    from design.control.preview import design_feedforward

    d = coupled()
    di = inputs()
    ts, na = d.sample_time, d.anticipation_samples
    j2 = d.joints[1]
    cfg = replace(j2.config, k1_ff=10 * j2.config.k1_ff, k2_ff=10 * j2.config.k2_ff,
                  effort_hf=10 * j2.config.effort_hf)
    ff = design_feedforward(j2.model, j2.feedback_design.full, di.w_delta[1][1],
                            j2.feedback_design.weights.notch, cfg, ts, na)
    np.testing.assert_allclose(ff.synthesis.gamma, 10 * j2.feedforward_design.synthesis.gamma, rtol=0.02)
    scaled = [d.joints[0], replace(j2, feedforward_design=ff)]
    Gd = zoh(control.ss(di.G0), ts)

    def errors(joints, normalize):
        c = design_coupled_feedforward(di.G0, joints, ts, na, order=40, normalize_joints=normalize)
        return np.array(coupled_errors(Gd, replace(d, coupled=c).law))

    np.testing.assert_allclose(errors(scaled, True), errors(d.joints, True), rtol=0.03)
    undivided = errors(scaled, False) / errors(d.joints, False)
    assert np.all(undivided[:, 0] > 10), undivided


def test_order_candidates_through_a_parallel_map_give_the_same_h_ff():
    """The reference and the first candidate go through the map together (then two candidates at
    a time): the same reduced and discrete H_ff as one candidate after the other, bit for bit."""
    from design.control.coupled_preview import ORDER_HEADROOM, choose_order

    d = coupled()
    c = d.coupled
    base = sum(j.feedforward.nstates for j in d.joints)
    G0 = control.ss(inputs().G0)
    asked = []

    def spy(fn, items):
        asked.append([item[1] for item in items])
        return pickled_map(fn, items)

    serial = choose_order(c.full, G0, d.joints, TS, d.anticipation_samples, base)
    spread = choose_order(c.full, G0, d.joints, TS, d.anticipation_samples, base, parallel_map=spy)
    assert asked[0] == [min(base + ORDER_HEADROOM, c.full.nstates - 1), base]
    for here, there in ((serial[0].system, spread[0].system), (serial[1], spread[1])):
        for k in "ABCD":
            assert getattr(here, k).tobytes() == getattr(there, k).tobytes()
    assert spread[1].nstates == c.discrete.nstates
