"""H-infinity synthesis (issue 4): verified gamma, stability, rank checks, integrator, reduction,
robust stability of the decentralized loop at the seven configurations."""

import control
import numpy as np
import pytest

from design.analysis.lti import freqresp, hinf_norm
from design.control.discretize import zoh
from design.control.reduction import isolate_integrator, reduce_balanced
from design.control.siso_model import siso_approximation
from design.control.synthesis import _attempt, check_regularity, four_block_plant, lower_lft, synthesize
from tests.design.hinf_common import default_design, inputs


def _syntheses():
    d = default_design()
    for i, j in enumerate(d.joints):
        yield f"fb{i + 1}", j.feedback_design.synthesis
        yield f"ff{i + 1}", j.feedforward_design.synthesis


def test_every_synthesis_is_stable_and_its_gamma_verified():
    for name, syn in _syntheses():
        ev = np.linalg.eigvals(syn.closed_loop.A)
        assert ev.real.max() < 0, name
        # two independent norms of the same closed loop: dense sweep (ours) and SLICOT ab13dd
        sweep, _ = hinf_norm(syn.closed_loop, n_grid=4000)
        ab13dd = float(control.linfnorm(syn.closed_loop)[0])
        print(f"{name}: level {syn.gamma:.4g}, verified {syn.gamma_verified:.4g}, ab13dd {ab13dd:.4g}")
        assert abs(sweep - ab13dd) <= 0.01 * ab13dd, name
        assert abs(syn.gamma_verified - ab13dd) <= 0.01 * ab13dd, name
        assert syn.gamma_verified <= syn.gamma * 1.01, name


def test_synthesis_agrees_with_hinfsyn_on_a_well_posed_problem():
    # mixed sensitivity on a benign plant, where control.hinfsyn is reliable
    G = control.ss(control.tf([1.0], [1.0, 2.0, 1.0]))
    W1 = control.ss(control.tf([0.5, 2.0], [1.0, 0.02]))
    W2 = control.ss(control.tf([0.1], [1.0]))
    W3 = control.ss(control.tf([1.0, 1.0], [0.01, 1.0]))
    P = four_block_plant(G, W1, W2, W3)
    ours = synthesize(P, 1, 1, tolerance=0.002)
    _, cl, gam, _ = control.hinfsyn(P, 1, 1)
    ref = float(control.linfnorm(cl)[0])
    print(
        f"hinfsyn: reported {gam:.4g}, true closed-loop norm {ref:.4g}; "
        f"ours verified {ours.gamma_verified:.4g}"
    )
    assert ours.gamma_verified <= ref * 1.01
    # the bisection is tight: 2 % below our level no verified controller exists
    res = _attempt(P, 1, 1, 0.98 * ours.gamma, 2000)
    assert res is None or res[2] > 0.98 * ours.gamma * 1.01


def test_four_block_plant_realizes_eq_17():
    G = control.ss(control.tf([3.0], [1.0, 0.5, 0.0]) * control.tf([1.0], [0.01, 1.0]))
    G = control.ss(G.A - 0.01 * np.eye(G.nstates), G.B, G.C, G.D)
    W1, W2, W3 = (
        control.ss(control.tf(n, d))
        for n, d in (([1.0, 5.0], [1.0, 0.05]), ([0.2, 1.0], [0.01, 1.0]), ([2.0, 1.0], [1.0, 4.0]))
    )
    P = four_block_plant(G, W1, W2, W3)
    K = control.ss(control.tf([2.0, 1.0], [0.02, 1.0]))
    cl = lower_lft(P, K, 1, 1)
    w = np.array([0.1, 1.0, 7.0, 40.0])
    g, h, w1, w2, w3 = (freqresp(x, w)[0, 0] for x in (G, K, W1, W2, W3))
    s = 1 / (1 + g * h)
    ref = np.array([[w1 * s, -w1 * s * g * w3], [w2 * h * s, -w2 * (h * g * s) * w3]])
    assert np.allclose(freqresp(cl, w), ref, rtol=1e-8)


def test_strictly_proper_w2_is_rejected_before_synthesis():
    G = control.ss(control.tf([1.0], [1.0, 1.0, 0.1]))
    W1 = control.ss(control.tf([1.0, 1.0], [1.0, 0.01]))
    W2 = control.ss(control.tf([1.0], [1.0, 10.0]))  # D = 0: D12 = 0
    W3 = control.ss(control.tf([1.0], [1.0]))
    P = four_block_plant(G, W1, W2, W3)
    with pytest.raises(ValueError, match="W2"):
        check_regularity(P, 1, 1)
    with pytest.raises(ValueError, match="W2_fb"):
        synthesize(P, 1, 1, names=("W2_fb", "theta_ref"))


def test_infeasible_weights_name_the_weight():
    di = inputs()
    from design.control.feedback import design_feedback
    from design.control.weights import JointDesignConfig

    m = siso_approximation(di.G0, 0)
    wd, rr = di.w_delta[0][0], di.resonance_range_hz[0]
    # a W_I pole above the plant's integrator shift: the isolated loop would be unstable
    with pytest.raises(ValueError, match="W_I pole"):
        JointDesignConfig(w_i_hz=20.0, eps_i=1e-3, integrator_shift=0.01)
    # ill-posed notch parameters and resonance range
    with pytest.raises(ValueError, match="eps_max"):
        design_feedback(m, wd, rr, JointDesignConfig(eps_max=0.6, eps_bar=0.5), 0.004)
    with pytest.raises(ValueError, match="resonance range"):
        design_feedback(m, wd, (6.5, 5.7), JointDesignConfig(), 0.004)
    # an infeasible level: the four-block optimum of joint 1 is ~2.9 > gamma_max = 1
    from design.control.feedback import four_block_plant as fbp
    from design.control.weights import feedback_weights

    cfg = JointDesignConfig(w_i_hz=20.0, eps_i=1e-5, integrator_shift=0.01, k1=0.3, k2=1.0, k13=0.3)
    W = feedback_weights(cfg, wd, rr)
    G = m.system(cfg.integrator_shift)
    sigma = 1 / abs(freqresp(G, [2 * np.pi * 25])[0, 0, 0])
    P = fbp(G * sigma, W.w1, W.w2 * sigma, W.w3 * (1 / sigma))
    with pytest.raises(ValueError, match="W2_fb"):
        synthesize(P, 1, 1, gamma_start=0.5, gamma_max=1.0, names=("W2_fb", "theta_ref"))


def test_feedback_has_exact_integrator_and_zero_static_error():
    d = default_design()
    for i, j in enumerate(d.joints):
        hd = j.feedback
        assert hd.A[0, 0] == 1.0 and not np.any(hd.A[0, 1:]) and not np.any(hd.A[1:, 0])
        assert np.abs(np.linalg.eigvals(hd.A[1:, 1:])).max() < 1
        Gd = zoh(j.model.system(0.0), d.sample_time)
        T = control.feedback(Gd * hd, 1)
        A, B, C, D = T.A, T.B, T.C, T.D
        assert np.abs(np.linalg.eigvals(A)).max() < 1
        dc = float((C @ np.linalg.solve(np.eye(A.shape[0]) - A, B) + D)[0, 0])
        print(f"joint {i + 1}: 1 - T(z=1) = {1 - dc:.2e}")
        assert abs(1 - dc) < 1e-9


def test_reduction_respects_the_balanced_truncation_bound():
    d = default_design()
    for j in d.joints:
        for red in (j.feedback_design.reduction, j.feedforward_design.reduction):
            print(f"reduction error {red.error:.4g} <= bound {red.bound:.4g}")
            assert red.error <= red.bound * 1.001 + 1e-12
        # and the reduced continuous loop stays stable (eigenvalues, not a grid)
        L = j.model.system(0.0) * j.feedback_design.continuous
        assert np.linalg.eigvals(control.feedback(L, 1).A).real.max() < 0


def test_isolation_is_exact_away_from_the_slow_pole():
    H = control.ss(control.tf([5.0, 40.0, 30.0], [1.0, 11.001, 10.011, 0.01]))  # poles -1e-3, -1, -10
    iso = isolate_integrator(H, target=-1e-3)
    assert iso.slow_pole == pytest.approx(-1e-3, rel=1e-6)
    w = np.array([1.0, 10.0, 100.0])
    ref = freqresp(H, w)[0, 0]
    got = freqresp(iso.system(), w)[0, 0]
    assert np.allclose(got, ref, rtol=2e-3)
    # and the pole is exactly at zero
    assert iso.system().A[0, 0] == 0.0
    with pytest.raises(ValueError, match="integral"):
        isolate_integrator(control.ss(control.tf([1.0], [1.0, 3.0])), target=-1e-3)


def test_reduce_balanced_rejects_unstable():
    with pytest.raises(ValueError, match="stable"):
        reduce_balanced(control.ss(control.tf([1.0], [1.0, -1.0])), 0)


def test_decentralized_loop_stable_at_seven_configurations():
    di = inputs()
    d = default_design()
    ts = d.sample_time
    H = control.append(*[j.feedback for j in d.joints])
    worst = 0.0
    w = np.logspace(-3, np.log10(np.pi / ts * 0.999), 2000)
    for k, G in enumerate(di.models):
        Gd = zoh(G, ts)
        L = Gd * H
        S = control.feedback(control.ss([], [], [], np.eye(2), ts), L)
        rho = np.abs(np.linalg.eigvals(S.A)).max()
        assert rho < 1, f"configuration {k}: spectral radius {rho}"
        r = freqresp(S, w)
        smax = max(np.linalg.svd(r[:, :, i], compute_uv=False)[0] for i in range(w.size))
        worst = max(worst, smax)
    print(f"worst max sigma(S) over the seven configurations: {20 * np.log10(worst):.2f} dB")
    assert np.isfinite(worst)


def test_split_stable_is_exact():
    from design.control.reduction import split_stable

    s = control.ss(control.tf([1.0, 2.0, 3.0], [1.0, 1.0, -2.0, 0.5]) * control.tf([1.0], [1.0, 3.0]))
    st, un = split_stable(s)
    assert np.linalg.eigvals(st.A).real.max() < 0 and np.linalg.eigvals(un.A).real.min() > 0
    w = np.array([0.3, 1.0, 10.0, 100.0])
    assert np.allclose(freqresp(st, w) + freqresp(un, w), freqresp(s, w), rtol=1e-10)


def test_hessenberg_responses_do_not_depend_on_the_chunk(monkeypatch):
    # a defective A (Jordan blocks) takes the Hessenberg path; the response at every frequency
    # is its own solve, so any number of frequencies at a time gives the same bits
    from design.analysis import lti

    rng = np.random.default_rng(3)
    n = 40
    a = -np.eye(n) + np.diag(np.ones(n - 1), 1) + 0.01 * np.triu(rng.normal(size=(n, n)), 2)
    sys = control.ss(a, rng.normal(size=(n, 2)), rng.normal(size=(3, n)), np.zeros((3, 2)))
    w = np.logspace(-2, 3, 700)
    fe = lti.FrequencyEvaluator(sys)
    assert not fe.modal
    ref = fe(w)
    for chunk in (1, 2**10, 2**30):
        monkeypatch.setattr(lti, "HESSENBERG_CHUNK", chunk)
        assert fe(w).tobytes() == ref.tobytes()
