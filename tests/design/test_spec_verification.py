"""The design spec file and the verification of discrete feedback on every configuration."""

import json

import control
import numpy as np
import pytest
from numpy.testing import assert_allclose

from design.analysis.spec import DesignSpec
from design.analysis.verification import settling_time, verify_feedback

TS = 0.004


def test_default_spec_is_table_i():
    # source: the paper's Table I rounded over both joints, and the default spec of the design docs
    s = DesignSpec()
    ref = {"phase_margin_deg": 65.0, "crossover_hz": 20.0, "gain_margin_db": 8.0, "delay_margin_samples": 1.5,
           "max_sensitivity_db": 5.0, "max_complementary_db": 0.5, "disk_margin": 1.0, "min_decay_rate": 2.0,
           "settling_time_s": 0.5}
    for k, v in ref.items():
        assert getattr(s, k) == v, k


def test_spec_file_round_trip_and_partial_file(tmp_path):
    p = tmp_path / "spec.json"
    DesignSpec(phase_margin_deg=60.0).save(p)
    assert DesignSpec.load(p) == DesignSpec(phase_margin_deg=60.0)
    p.write_text(json.dumps({"crossover_hz": 12.5}))
    assert DesignSpec.load(p) == DesignSpec(crossover_hz=12.5)


@pytest.mark.parametrize(
    "doc, match",
    [({"phase_margn_deg": 60}, "unknown keys"), ({"disk_margin": 2.5}, "disk_margin"),
     ({"crossover_hz": -1}, "crossover_hz"), ({"settling_band": 1.0}, "settling_band"),
     ({"format": "other"}, "format")],
)
def test_bad_spec_files_are_refused(doc, match):
    with pytest.raises(ValueError, match=match):
        DesignSpec.from_dict(doc)


def test_settling_time_of_known_signals():
    t = np.arange(1000) * TS
    y = np.exp(-t / 0.1)  # peak 1 at t = 0, |y| < 0.05 after 0.1 ln 20 = 0.29957 s
    assert_allclose(settling_time(y, TS, 0.05), np.ceil(0.1 * np.log(20) / TS) * TS, atol=1e-12)
    assert settling_time(np.ones(100), TS, 0.05) == np.inf


def _integrator_loop(k):
    """G_i = diag(1/s, 1/s) and H = k (discrete static gain): the sampled loop is exact."""
    G = control.ss(np.zeros((2, 2)), np.eye(2), np.eye(2), np.zeros((2, 2)))
    return G, [control.ss([], [], [], [[k]], TS) for _ in range(2)]


def test_verification_of_an_integrator_loop_against_analytic_values():
    # ZOH of 1/s is Ts/(z - 1); with u = -k y the closed-loop pole is z = 1 - k Ts (exact).
    k = 50.0
    G, H = _integrator_loop(k)
    v = verify_feedback(H, [G, G], DesignSpec(), n_grid=4000)
    z = 1 - k * TS
    assert all(v.mimo_stable)
    # natural frequency |ln z|/(2 pi Ts) = 8.9 Hz > 1 Hz: its decay rate -ln(z)/Ts = 55.79 1/s counts
    assert_allclose(v.min_decay_rate, [-np.log(z) / TS] * 2, rtol=1e-9)
    # a step at the input: y[m] = (1 - z^m)/k; settles within 5 % of its final (= peak) value?
    # the response rises and stays, so it never settles back: inf (a loop without integral action)
    assert v.settling_time_s == (np.inf, np.inf)
    # disk margin of L = k Ts/(z - 1): S = (z - 1)/(z - 1 + k Ts); max |S - 1/2| at z = -1
    s_nyq = -2 / (-2 + k * TS)
    assert_allclose(v.disk_margin[0][0], 1 / abs(s_nyq - 0.5), rtol=1e-6)
    # decoupled plant: the MIMO unstructured disk margin equals the SISO one
    assert_allclose(v.mimo_disk_margin[0], v.disk_margin[0][0], rtol=1e-9)
    names = {m.name for m in v.misses}
    assert "settling_time_s" in names and "stability" not in names
    assert z == pytest.approx(0.8)


def test_an_unstable_mimo_loop_is_a_miss():
    G, _ = _integrator_loop(1.0)
    H = [control.ss([], [], [], [[-5.0]], TS)] * 2  # positive feedback: pole z = 1 + 5 Ts > 1
    v = verify_feedback(H, [G], DesignSpec())
    assert v.mimo_stable == (False,)
    assert any(m.name == "stability" and m.joint == 0 for m in v.misses)
    assert v.mimo_disk_margin == (0.0,)


def test_verification_refuses_mismatched_inputs():
    G, H = _integrator_loop(1.0)
    with pytest.raises(ValueError, match="same sample time"):
        verify_feedback([H[0], control.ss([], [], [], [[1.0]], 0.01)], [G])
    with pytest.raises(ValueError, match="continuous 2x2"):
        verify_feedback(H, [control.ss([[0.0]], [[1.0]], [[1.0]], [[0.0]])])


def test_margins_see_a_lightly_damped_closed_loop_pole_between_grid_points():
    # G = 1/s^2 (one joint: also the 1 x 1 case of the step test) with H(z) = k (z - a)/z; a is
    # solved so that the closed loop has a pole pair of damping 3e-4 at 5.81 Hz, whose |S| peak
    # (half-width ~ zeta w_n = 0.011 rad/s) falls between the points of a log grid (measured: the
    # plant-refined grid gave a disk margin 4.1x, loop_margins' log grid 1.38x the true one).
    # Reference: 1 / max|S - 1/2| on 400001 points spanning +/-2 % around the pole, to 1e-6.
    from scipy.optimize import brentq

    from design.analysis.lti import freqresp
    from design.analysis.margins import balanced_disk_margin, loop_margins
    from design.control.discretize import zoh

    G = control.ss([[0.0, 1.0], [0.0, 0.0]], [[0.0], [1.0]], [[1.0, 0.0]], [[0.0]])
    Gd = zoh(G, TS)

    def controller(a):
        return control.ss([[0.0]], [[1.0]], [[-2000.0 * a]], [[2000.0]], TS)

    def pole(a):
        p = np.linalg.eigvals(control.feedback(Gd * controller(a), 1).A).astype(complex)
        return np.log(p[p.imag > 0][0]) / TS

    a = brentq(lambda a: -pole(a).real / abs(pole(a)) - 3e-4, 0.0, 0.5)
    h = controller(a)
    w0 = abs(pole(a))
    L = freqresp(Gd * h, np.linspace(0.98 * w0, 1.02 * w0, 400001))[0, 0]
    ref = balanced_disk_margin(1.0 / (1.0 + L))
    v = verify_feedback([h], [G])
    assert v.mimo_stable == (True,)
    got = [v.disk_margin[0][0], v.mimo_disk_margin[0], loop_margins(Gd * h).disk_margin]
    assert_allclose(got, ref, rtol=1e-6)
