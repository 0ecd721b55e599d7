"""Weights of eqs (22)-(27) and the design configuration (issue 4)."""

import json
import math

import control
import numpy as np
import pytest

from design.analysis.lti import freqresp
from design.control.weights import (
    DesignConfig,
    JointDesignConfig,
    biproper_bound,
    default_config,
    feedback_weights,
    feedforward_weights,
    low_frequency_factor,
    notch_weight,
    w10_inverse,
    w13_inverse,
)


def mag(sys, w):
    return np.abs(freqresp(sys, np.atleast_1d(w))[0, 0])


def test_notch_weight_eqs_24_25():
    wmin, wmax, emax, ebar = 2 * np.pi * 5.7, 2 * np.pi * 6.5, 0.1, 0.5
    W = notch_weight(wmin, wmax, emax, ebar)
    w0 = math.sqrt(wmin * wmax)
    assert mag(W, w0)[0] == pytest.approx(1 / emax, rel=1e-9)
    assert mag(W, 1e-4)[0] == pytest.approx(1.0, rel=1e-6)
    assert mag(W, 1e7)[0] == pytest.approx(1.0, rel=1e-6)
    # alpha of (25): the numerator's s coefficient
    alpha = (wmax - wmin) / ebar * math.sqrt((1 - ebar**2) / (1 - emax**2))
    num = np.squeeze(control.tf(W).num[0][0])
    den = np.squeeze(control.tf(W).den[0][0])
    assert num[1] / num[0] == pytest.approx(alpha, rel=1e-9)
    assert den[1] / den[0] == pytest.approx(emax * alpha, rel=1e-9)
    assert num[2] / num[0] == pytest.approx(wmin * wmax, rel=1e-9)


@pytest.mark.parametrize(
    "args, match",
    [
        ((6.0, 5.0, 0.1, 0.5), "w0_max"),
        ((5.0, 6.0, 0.6, 0.5), "eps_max"),
        ((5.0, 6.0, 0.1, 1.2), "eps_bar"),
        ((-1.0, 6.0, 0.1, 0.5), "w0_min"),
        ((5.0, math.inf, 0.1, 0.5), "w0_max"),
    ],
)
def test_notch_weight_rejects_bad_parameters(args, match):
    with pytest.raises(ValueError, match=match):
        notch_weight(*args)


def test_w13_and_w10_limits_eqs_23_27():
    inv13 = w13_inverse(k13=0.5, big_k=2.0, w_c13=100.0, eps13=1e-3)
    assert mag(inv13, 1e-6)[0] == pytest.approx(0.5 * 1e-3, rel=1e-4)
    assert mag(inv13, 1e9)[0] == pytest.approx(0.5 * 2.0, rel=1e-4)
    inv10 = w10_inverse(big_k=2.0, w_c1=300.0, eps10=1e-4)
    assert mag(inv10, 1e-7)[0] == pytest.approx(1e-4, rel=1e-4)
    assert mag(inv10, 1e10)[0] == pytest.approx(2.0, rel=1e-4)
    # it is the square of a first-order section: 1/W10(j w_c1) from (27)
    s = 1j * 300.0
    ref = abs((math.sqrt(2.0) * s + 300.0 * math.sqrt(1e-4)) / (s + 300.0)) ** 2
    assert mag(inv10, 300.0)[0] == pytest.approx(ref, rel=1e-9)
    with pytest.raises(ValueError, match="W13 K"):
        w13_inverse(1.0, -2.0, 10.0, 1e-3)
    with pytest.raises(ValueError, match="W10 eps"):
        w10_inverse(2.0, 10.0, 0.0)


def test_low_frequency_factor():
    wi = low_frequency_factor(100.0, 1e-3)
    assert mag(wi, 1e-6)[0] == pytest.approx(1e3, rel=1e-3)
    assert mag(wi, 1e8)[0] == pytest.approx(1.0, rel=1e-5)
    with pytest.raises(ValueError, match="W_I eps_i"):
        low_frequency_factor(100.0, 1.5)


def test_biproper_bound_is_an_upper_bound_with_nonzero_feedthrough():
    wd = control.tf([1e-3], [1.0, 3.0, 400.0])  # strictly proper (relative degree 2)
    b = biproper_bound(wd, 2 * np.pi * 200)
    assert abs(b.D[0, 0]) > 0
    w = np.logspace(-2, 5, 300)
    assert np.all(mag(b, w) >= mag(control.ss(wd), w) * (1 - 1e-12))
    with pytest.raises(ValueError, match="stable"):
        biproper_bound(control.tf([1.0], [1.0, -1.0]), 100.0)


def test_feedback_weights_w3_is_inverse_of_w13_w1():
    cfg = JointDesignConfig()
    wd = control.tf([1e-4, 1e-3], [1.0, 2.0])
    W = feedback_weights(cfg, wd, (5.7, 6.5))
    w = np.logspace(-3, 4, 50)
    inv13 = w13_inverse(cfg.k13, cfg.big_k13, 2 * np.pi * cfg.w_c13_hz, cfg.eps13)
    ref = freqresp(inv13, w)[0, 0] / freqresp(W.w1, w)[0, 0]
    assert np.allclose(freqresp(W.w3, w)[0, 0], ref, rtol=1e-8)
    assert np.allclose(np.abs(freqresp(W.w2, w)[0, 0]), cfg.k2 * np.abs(freqresp(W.w_delta, w)[0, 0]))
    F = feedforward_weights(cfg, wd, W.notch)
    # W1_ff = k1_ff W_notch W10: high-frequency gain k1_ff / K10
    assert mag(F.w1, 1e9)[0] == pytest.approx(cfg.k1_ff / cfg.big_k10, rel=1e-4)


def test_config_overrides_and_errors(tmp_path):
    p = tmp_path / "w.json"
    p.write_text(json.dumps({"all_joints": {"k2": 0.5}, "joints": [{"k1": 0.7}, {}]}))
    cfg = DesignConfig.load(p)
    assert cfg.joints[0].k1 == 0.7 and cfg.joints[0].k2 == 0.5 and cfg.joints[1].k2 == 0.5
    assert cfg.joints[1].k1 == default_config().joints[1].k1
    with pytest.raises(ValueError, match="unknown weight parameters.*k9"):
        DesignConfig.from_dict({"joints": [{"k9": 1.0}, {}]})
    with pytest.raises(ValueError, match="k2"):
        DesignConfig.from_dict({"all_joints": {"k2": -1.0}})
    with pytest.raises(ValueError, match="unknown keys"):
        DesignConfig.from_dict({"gain": 1})
    # round trip
    assert DesignConfig.from_dict(cfg.to_dict()) == cfg
