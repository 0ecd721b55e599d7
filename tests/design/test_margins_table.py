"""Table I margins on a dense grid: analytic loops, python-control's MATLAB references, the
default arm's targets."""

import control
import numpy as np
import pytest
from numpy.testing import assert_allclose

from design.analysis.lti import freqresp
from design.analysis.margins import (
    PAPER_TABLE_I,
    TARGETS,
    Margins,
    balanced_disk_margin,
    disk_gain_phase_margins,
    grid_margins,
    loop_margins,
    meets_targets,
)
from tests.design.hinf_common import default_design

TS = 0.004

# Tolerance of the analytic references: crossings are bisected to machine precision; the grid
# stops 1e-5 below Nyquist, which moves a maximum attained at Nyquist by O(1e-9).
ATOL_ANALYTIC = 1e-6


def test_margins_of_a_discrete_integrator_are_analytic():
    # L(z) = a/(z - 1). On z = e^{j theta}: |L| = a / (2 sin(theta/2)), arg L = -(pi/2 + theta/2)
    # (lagging), so |L| = 1 at theta_c = 2 asin(a/2); PM = 90 deg - theta_c/2;
    # delay margin = (pi/2 - theta_c/2)/theta_c samples. arg L = -180 deg only at Nyquist,
    # L(-1) = -a/2: upward GM = 20 log10(2/a), no downward GM.
    # S - 1/2 = (z - 1 - a)/(2 (z - 1 + a)): |S - 1/2|^2 is a Moebius function of cos(theta),
    # 1/4 at DC and ((2 + a)/(2 (2 - a)))^2 at Nyquist, so alpha = 2 (2 - a)/(2 + a);
    # |S| = |z - 1|/|z - 1 + a| peaks at Nyquist, 2/(2 - a); |T| = a/|z - 1 + a| peaks at DC, 1.
    a = 0.5
    L = control.ss([[1.0]], [[1.0]], [[a]], [[0.0]], TS)
    m = loop_margins(L)
    tc = 2 * np.arcsin(a / 2)
    alpha = 2 * (2 - a) / (2 + a)  # 1.2
    table = {  # field: analytic reference (source: the derivation above)
        "crossover_hz": tc / (2 * np.pi * TS),  # 20.1077 Hz
        "phase_margin_deg": 90 - np.degrees(tc) / 2,  # 75.5225 deg
        "delay_margin_samples": (np.pi / 2 - tc / 2) / tc,  # 2.60827 samples
        "gain_margin_db": 20 * np.log10(2 / a),  # 12.0412 dB
        "max_sensitivity_db": 20 * np.log10(2 / (2 - a)),  # 2.49877 dB
        "max_complementary_db": 0.0,
        "disk_margin": alpha,
        "disk_gain_margin_db": 20 * np.log10((2 + alpha) / (2 - alpha)),  # 12.0412 dB = GM here
        "disk_phase_margin_deg": np.degrees(2 * np.arctan(alpha / 2)),  # 61.9275 deg
    }
    out = [getattr(m, k) for k in table]
    assert_allclose(out, list(table.values()), rtol=0, atol=ATOL_ANALYTIC)
    assert m.crossings_hz == (m.crossover_hz,) and m.n_gain_crossovers == 1
    assert m.phase_crossings_hz == (0.5 / TS,)
    assert m.gain_margin_down_db == float("inf")
    assert m.stable


def _leading_loop():
    # L(z) = k (z - 1)/z = k (1 - z^-1): on z = e^{j theta}, L = 2 k sin(theta/2) e^{j(pi/2 - theta/2)}
    # (a differentiator: phase lead). k = 1/(2 sin(1.1 deg)) puts |L| = 1 at theta_c = 2.2 deg,
    # where arg L = +88.9 deg.
    k = 1 / (2 * np.sin(np.radians(1.1)))
    return control.ss([[0.0]], [[1.0]], [[-k]], [[k]], TS), k


def test_a_leading_crossing_has_a_positive_phase_margin():
    # The old code reported PM = arg L - 180 = -91.1 deg and a negative delay margin here.
    # (python-control and MATLAB's `margin` report -91.1 deg too: their PM is arg L + 180 wrapped
    # to (-180, 180]; ours is the angular distance of L to -1.)
    L, k = _leading_loop()
    # closed-loop stability independently: 1 + k (1 - 1/z) = 0 -> z = k/(1 + k)
    poles = control.feedback(L, 1).poles()
    assert_allclose(poles, [k / (1 + k)], atol=1e-12)
    assert np.all(np.abs(poles) < 1)
    m = loop_margins(L)
    theta_c = np.radians(2.2)
    # |S - 1/2|^2 = (|(1 - k) z + k|^2)/(4 |(1 + k) z - k|^2); the denominator exceeds the
    # numerator by 4 k (1 - cos theta) >= 0, so max |S - 1/2| = 1/2 (at DC): alpha = 2.
    table = {  # field: analytic reference (source: the comments above)
        "crossover_hz": theta_c / (2 * np.pi * TS),  # 1.52778 Hz
        "phase_margin_deg": 180 - 88.9,  # 91.1 deg
        # smallest tau >= 0 with arg L - w_c tau = -180 deg (mod 360): w_c tau = 88.9 + 180 deg
        "delay_margin_samples": (88.9 + 180) / 2.2,  # 122.227 samples
        "disk_margin": 2.0,
        "disk_phase_margin_deg": 90.0,
    }
    out = [getattr(m, k) for k in table]
    assert_allclose(out, list(table.values()), rtol=0, atol=ATOL_ANALYTIC)
    assert m.crossing_phase_margins_deg == pytest.approx((91.1,), abs=ATOL_ANALYTIC)
    # arg L is in (0, 90] deg: no phase crossover, no gain margin either way
    assert m.phase_crossings_hz == ()
    assert m.gain_margin_db == float("inf") and m.gain_margin_down_db == float("inf")
    assert m.disk_gain_margin_db == float("inf")
    assert m.stable
    # the delay margin is the definition's delay: L e^{-j w_c tau} = -1
    tau = m.delay_margin_samples * TS
    wc = 2 * np.pi * m.crossover_hz
    v = complex(L(np.exp(1j * wc * TS))) * np.exp(-1j * wc * tau)
    assert abs(v + 1) < 1e-6


# python-control 0.10.2, control/tests/margin_test.py, test_stability_margins_discrete: continuous
# transfer functions num/den sampled with ZOH at dt, reference (gm [linear], pm [deg], sm, wpc,
# wgc, wms [rad/s]) computed with MATLAB, and python-control's rtol for each (the rounding of the
# printed MATLAB values, 5 to 6 significant digits). sm = min |1 + L| = 1/max |S|; wms is not a
# field of ours and is not compared. For every case below the loop has one gain crossover and
# the crossing has arg L < 0, so python-control's PM (arg L + 180 wrapped to (-180, 180]) is
# ours; its single gm is the one closest to 0 dB, which here is also the smallest upward one.
# In gh-523 a we also find a phase crossover at Nyquist (L(-1) = -5.79e-4, GM 64.7 dB) that
# python-control does not list; it does not set the gain margin, the 11.71 rad/s one does.
PYTHON_CONTROL_DISCRETE = [
    ("gh-465", [2], [1, 3, 2, 0], 1e-2, [2.955761, 32.398492, 0.429535, 1.403725, 0.749367, 0.923898], 1e-5),
    ("2/(s+1)^3", [2], [1, 3, 3, 1], 0.1, [3.4927, 65.4212, 0.5763, 1.6283, 0.76625, 1.2019], 1e-4),
    (
        "gh-523 a",
        [1.1 * 4 * np.pi**2],
        [1, 2 * 0.2 * 2 * np.pi, 4 * np.pi**2],
        0.05,
        [2.3842, 18.161, 0.26953, 11.712, 8.7478, 9.1504],
        1e-4,
    ),
    (
        "gh-523 b",
        [5e4],
        [1.0, 101.0, 10101.0, 10100.0, 10000.0],
        1e-3,
        [18.8766, 26.3564, 0.406841, 9.76358, 2.32933, 2.55986],
        1e-5,
    ),
]


def test_grid_screen_agrees_with_the_refined_calculator():
    # L(z) = a / ((z - 1)(z - 0.5)): one downward gain crossover, one phase crossover below
    # Nyquist. The screen (PID tuner's) on the tuner's 6000-point grid against loop_margins: the
    # phase margin is interpolated (measured 1.1e-5 deg off), the gain margin is taken at the larger
    # |L| of the two grid points, so it is low by at most |d log|L| / d log w| times the grid's
    # log spacing (measured 0.0134 dB; bound 0.04 dB for a slope of two decades per decade)
    w = np.logspace(np.log10(2 * np.pi * 1e-4), np.log10(0.999 * np.pi / TS), 6000)
    for a in (0.05, 0.1, 0.2):
        L = control.ss(control.tf([a], [1.0, -1.5, 0.5], TS))
        ref = loop_margins(L)
        pm, gm = grid_margins(freqresp(L, w)[0, 0], w)
        assert pm == pytest.approx(ref.phase_margin_deg, abs=1e-3)
        assert ref.gain_margin_db - 0.04 <= gm <= ref.gain_margin_db


def test_grid_screen_needs_a_downward_crossover():
    # the differentiator's |L| rises through 1: no crossover for the screen
    L, _ = _leading_loop()
    w = np.logspace(-2, np.log10(0.999 * np.pi / TS), 500)
    with pytest.raises(ValueError, match="never crosses 0 dB downwards"):
        grid_margins(freqresp(L, w)[0, 0], w)


@pytest.mark.parametrize(
    "num, den, dt, ref, rtol",
    [c[1:] for c in PYTHON_CONTROL_DISCRETE],
    ids=[c[0] for c in PYTHON_CONTROL_DISCRETE],
)
def test_margins_match_python_controls_matlab_references(num, den, dt, ref, rtol):
    L = control.ss(control.tf(num, den).sample(dt, method="zoh"))
    m = loop_margins(L)
    assert m.stable and m.n_gain_crossovers == 1
    # the phase crossover that sets the (upward) gain margin: |L| = 10^(-GM/20) there
    mags = {f: abs(complex(L(np.exp(2j * np.pi * f * dt)))) for f in m.phase_crossings_hz}
    wpc = 2 * np.pi * max((f for f in mags if mags[f] < 1), key=mags.get)
    ours = [
        10 ** (m.gain_margin_db / 20),
        m.phase_margin_deg,
        10 ** (-m.max_sensitivity_db / 20),
        wpc,
        2 * np.pi * m.crossover_hz,
    ]
    assert_allclose(ours, ref[:5], rtol=rtol)
    # delay margin = PM / w_c for a lagging crossing, in samples
    assert m.delay_margin_samples == pytest.approx(np.radians(ref[1]) / (ref[4] * dt), rel=2 * rtol)


def test_margins_agree_with_python_control_on_a_simple_loop():
    G = control.c2d(control.tf([20.0], [1.0, 3.0, 0.0]), TS, "zoh")
    K = control.tf([1.0, -0.9], [1.0, -0.5], TS) * 2.0
    L = control.ss(G * K)
    m = loop_margins(L)
    gm, pm, _, wpc, wgc, _ = control.stability_margins(G * K)
    assert m.phase_margin_deg == pytest.approx(pm, abs=0.05)
    assert m.crossover_hz == pytest.approx(wgc / (2 * np.pi), rel=1e-3)
    assert m.gain_margin_db == pytest.approx(20 * np.log10(gm), abs=0.05)


def test_disk_margin_of_a_static_loop_is_exact():
    # L(z) = g: S = 1/(1 + g) at every frequency, so alpha = 1/|1/(1 + g) - 1/2| = 2 |1 + g|/|1 - g|.
    # g = -0.5: alpha = 2/3, disk GM 20 log10(2) dB, disk PM 2 atan(1/3); L(-1) = -0.5 is a phase
    # crossover with GM 20 log10(2) dB (gain x2 reaches -1); |S| = 2.
    m = loop_margins(control.ss([], [], [], [[-0.5]], TS))
    table = {
        "disk_margin": 2 / 3,
        "disk_gain_margin_db": 20 * np.log10(2.0),  # 6.0206 dB
        "disk_phase_margin_deg": np.degrees(2 * np.arctan(1 / 3)),  # 36.8699 deg
        "gain_margin_db": 20 * np.log10(2.0),
        "max_sensitivity_db": 20 * np.log10(2.0),
    }
    assert_allclose([getattr(m, k) for k in table], list(table.values()), rtol=0, atol=1e-12)
    assert m.n_gain_crossovers == 0 and m.phase_margin_deg == float("inf")
    # g = 3 and g = 0.2 on the function itself: alpha = 4 and 3 (>= 2: disk GM infinite)
    for g, alpha in ((3.0, 4.0), (0.2, 3.0)):
        assert balanced_disk_margin(np.full(5, 1 / (1 + g))) == pytest.approx(alpha, rel=1e-14)
        assert disk_gain_phase_margins(alpha)[0] == float("inf")


def test_downward_gain_margin_of_a_static_loop():
    # L(z) = -2 (closed loop 1/(1 - 2) = -1: static, stable): L is real and negative everywhere,
    # checked at Nyquist; a gain reduction by 2 (6.02 dB) reaches -1, no increase does.
    m = loop_margins(control.ss([], [], [], [[-2.0]], TS))
    assert m.gain_margin_down_db == pytest.approx(20 * np.log10(2.0), abs=1e-12)
    assert m.gain_margin_db == float("inf")


def test_disk_margin_matches_python_controls_matlab_siso_reference():
    # python-control 0.10.2 control/tests/margin_test.py test_siso_disk_margin: L = 25/(s^3 + 10 s^2
    # + 10 s + 10) on logspace(-1, 2, 1001) rad/s, skew 0, MATLAB diskmargin: alpha 0.46,
    # disk GM 4.05 dB, disk PM 25.8 deg. Tolerance: half a unit of the last printed digit.
    w = np.logspace(-1, 2, 1001)
    h = freqresp(control.tf(25, [1, 10, 10, 10]), w)[0, 0]
    alpha = balanced_disk_margin(1 / (1 + h))  # measured 0.4581
    dgm, dpm = disk_gain_phase_margins(alpha)  # measured 4.0513 dB, 25.8046 deg
    assert_allclose([alpha, dgm], [0.46, 4.05], rtol=0, atol=0.005)
    assert_allclose(dpm, 25.8, rtol=0, atol=0.05)


def test_mimo_disk_margin_is_the_unstructured_bound():
    # diagonal S: sigma_max(S - I/2) = max_i |s_i - 1/2|, the worst channel
    s = np.array([[[0.9, 0], [0, 0.6]], [[0.3j, 0], [0, 1.5]]])
    assert balanced_disk_margin(s) == pytest.approx(1 / 1.0, rel=1e-14)
    # S - I/2 = [[0, b], [0, 0]]: sigma_max = |b| although both eigenvalues are 0
    s = np.array([[[0.5, 4.0], [0.0, 0.5]]])
    assert balanced_disk_margin(s) == pytest.approx(0.25, rel=1e-14)
    # python-control 0.10.2 test_mimo_disk_margin (MATLAB diskmargin, multiloop = diagonal
    # structure): the spinning body P = ss([[0, 10], [-10, 0]], I, [[1, 10], [-10, 1]], 0),
    # K = [[1, -2], [0, 1]], alpha 0.3754 at the output and input. The unstructured margin is a
    # lower bound of it (measured 0.1003 at both).
    w = np.logspace(-1, 3, 1001)
    P = control.ss([[0, 10], [-10, 0]], np.eye(2), [[1, 10], [-10, 1]], 0)
    K = control.ss([], [], [], [[1, -2], [0, 1]])
    for Lm in (P * K, K * P):
        r = np.moveaxis(freqresp(Lm, w), 2, 0)
        alpha = balanced_disk_margin(np.linalg.inv(np.eye(2)[None] + r))
        assert 0 < alpha <= 0.3754
    with pytest.raises(ValueError):
        balanced_disk_margin(np.zeros((3, 2, 3)))


def test_unstable_loop_is_flagged():
    L = control.ss([[1.0]], [[1.0]], [[2.5]], [[0.0]], TS)  # closed-loop pole 1 - 2.5
    m = loop_margins(L)
    assert not m.stable
    assert m.disk_margin == 0.0 and m.disk_gain_margin_db == 0.0 and m.disk_phase_margin_deg == 0.0


def test_old_rows_still_construct_and_serialise():
    m = Margins(71.3, 26.7, 8.37, 1.9, 4.89, 0.0, 1, True)
    assert m.crossings_hz == () and np.isnan(m.disk_margin)
    d = m.to_dict()
    assert d["disk_margin"] is None and d["crossings_hz"] == [] and d["phase_margin_deg"] == 71.3
    d = loop_margins(_leading_loop()[0]).to_dict()
    assert d["gain_margin_db"] is None and d["disk_gain_margin_db"] is None
    assert d["crossings_hz"] == pytest.approx([1.5277777777777781], rel=1e-12)
    assert isinstance(d["crossing_phase_margins_deg"], list)


def _print_table(design):
    names = list(TARGETS)
    print("\n joint | " + " | ".join(names))
    for i, j in enumerate(design.joints):
        print(f" ours {i + 1} | " + " | ".join(f"{getattr(j.margins, k):.3g}" for k in names))
        print(f" paper {i + 1} | " + " | ".join(f"{getattr(PAPER_TABLE_I[i], k):.3g}" for k in names))


def _check_consistent(m):
    assert m.crossings_hz == tuple(sorted(m.crossings_hz)) and len(m.crossings_hz) == m.n_gain_crossovers
    assert m.crossover_hz == m.crossings_hz[-1]
    assert m.phase_margin_deg == min(m.crossing_phase_margins_deg)
    # |S| - 1/2 <= |S - 1/2| <= |S| + 1/2
    ms = 10 ** (m.max_sensitivity_db / 20)
    assert 1 / (ms + 0.5) <= m.disk_margin <= 1 / (ms - 0.5)


def test_table_i_targets_joint_1():
    d = default_design()
    _print_table(d)
    m = d.joints[0].margins
    assert m.stable
    _check_consistent(m)
    ok = meets_targets(m)
    assert all(ok.values()), ok


PAPER_ROUTE_JOINT_2_FLOORS = {  # field: (floor, measured over OpenBLAS's kernels)
    # The paper's hand-tuned weights put joint 2's |L| within a fraction of a dB of 0 dB over
    # 15-29 Hz, so whether |L| dips under 1 there (crossings at 15 Hz only) or not (crossings at
    # 15, 28 and 29 Hz) follows the last bits of the gamma bisection (measured on the built-in
    # arm's Drake model, OPENBLAS_CORETYPE Haswell / Prescott / Sandybridge: PM 65.71 / 65.40 /
    # 64.08 deg, crossover 29.21 / 29.13 / 15.07 Hz; 64.66 deg on another machine's Haswell).
    # The floors sit below the lowest measured value; docs/testing.md.
    "phase_margin_deg": (63.5, "64.08-65.71 deg"),
    "crossover_hz": (14.5, "15.07-29.21 Hz"),
}


def test_table_i_targets_joint_2():
    """Joint 2 of the paper's route: every Table I target but the PM and the crossover on every
    path; those two sit on a knife edge (:data:`PAPER_ROUTE_JOINT_2_FLOORS`)."""
    m = default_design().joints[1].margins
    assert m.stable
    _check_consistent(m)
    ok = meets_targets(m)
    assert all(v for k, v in ok.items() if k not in PAPER_ROUTE_JOINT_2_FLOORS), ok
    for field, (floor, measured) in PAPER_ROUTE_JOINT_2_FLOORS.items():
        assert getattr(m, field) >= floor, (field, getattr(m, field), measured)
