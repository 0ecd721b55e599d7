"""Table I margins on a dense grid (issue 4): analytic loops, the default arm's targets."""

import control
import numpy as np
import pytest

from design.margins import PAPER_TABLE_I, TARGETS, loop_margins, meets_targets
from tests.design.hinf_common import default_design

TS = 0.004


def test_margins_of_a_discrete_integrator_are_analytic():
    # L(z) = a/(z - 1): |L| = 1 at 2 sin(wT/2) = a, arg L = -(pi/2 + wT/2), -180 deg at Nyquist
    a = 0.5
    L = control.ss([[1.0]], [[1.0]], [[a]], [[0.0]], TS)
    m = loop_margins(L)
    wt = 2 * np.arcsin(a / 2)
    assert m.crossover_hz == pytest.approx(wt / (2 * np.pi * TS), rel=1e-6)
    assert m.phase_margin_deg == pytest.approx(np.degrees(np.pi / 2 - wt / 2), rel=1e-6)
    assert m.delay_margin_samples == pytest.approx((np.pi / 2 - wt / 2) / wt, rel=1e-6)
    assert m.stable
    # the phase reaches -180 deg only at Nyquist (not on the open grid): GM from |L(-1)| = a/2
    assert m.gain_margin_db == float("inf") or m.gain_margin_db == pytest.approx(
        20 * np.log10(2 / a), abs=0.05
    )


def test_margins_agree_with_python_control_on_a_simple_loop():
    G = control.c2d(control.tf([20.0], [1.0, 3.0, 0.0]), TS, "zoh")
    K = control.tf([1.0, -0.9], [1.0, -0.5], TS) * 2.0
    L = control.ss(G * K)
    m = loop_margins(L)
    gm, pm, _, wpc, wgc, _ = control.stability_margins(G * K)
    assert m.phase_margin_deg == pytest.approx(pm, abs=0.05)
    assert m.crossover_hz == pytest.approx(wgc / (2 * np.pi), rel=1e-3)
    assert m.gain_margin_db == pytest.approx(20 * np.log10(gm), abs=0.05)


def test_unstable_loop_is_flagged():
    L = control.ss([[1.0]], [[1.0]], [[2.5]], [[0.0]], TS)  # closed-loop pole 1 - 2.5
    assert not loop_margins(L).stable


def _print_table(design):
    names = list(TARGETS)
    print("\n joint | " + " | ".join(names))
    for i, j in enumerate(design.joints):
        print(f" ours {i + 1} | " + " | ".join(f"{getattr(j.margins, k):.3g}" for k in names))
        print(f" paper {i + 1} | " + " | ".join(f"{getattr(PAPER_TABLE_I[i], k):.3g}" for k in names))


def test_table_i_targets_joint_1():
    d = default_design()
    _print_table(d)
    m = d.joints[0].margins
    assert m.stable
    ok = meets_targets(m)
    assert all(ok.values()), ok


def test_table_i_targets_joint_2():
    # joint 2 meets the targets on a knife edge (PM 65.01 deg for a 65 deg target): docs/design.md
    m = default_design().joints[1].margins
    assert m.stable
    ok = meets_targets(m)
    assert all(ok.values()), ok
