"""Where the coupled preview loop's experiment-1 excess comes from: a second-order residual.

On the nonlinear arm, the coupled preview loop's low-part error on joint 2 is 2.6-2.9x the
perfect-model inversion-based loop's (issue 10's target is 2x; tests/diagrams/test_reproduce.py
holds it as a strict xfail). Scaling the 0.2 Hz motion by ``s`` separates the causes: an error from
the linear model (a coupling the H_ff misses, a configuration the H_ff was not designed at) scales
like ``s``; one from the compensated arm's nonlinearity (eq (4) cancels the rigid terms at the
motor angles; the elastic arm leaves products of deflection and motion) scales like ``s^2``. The
inversion-based loop applies the exact nonlinear inverse, so its error scales like ``s``
(measured with the default structured design from the identified model of ``reproduce --seed 0``:
preview 6.1e-5 / 4.8e-6 / 1.9e-6 rad and PID 2.1e-5 / 5.8e-6 / 1.9e-6 rad on joint 2 at
s = 1 / 0.3 / 0.1; docs/design.md, "What the coupled H_ff does not fix").

Here with the four-block H_fb and the coupled H_ff on the Drake model (tests/design/hinf_common),
without and with the remainder feedforward that removes the excess (systems/residual_feedforward.py).
"""

from functools import lru_cache

import numpy as np
import pytest

from diagrams.experiments import build_loop, joint_metrics
from diagrams.loops.preview import build_preview_loop
from diagrams.pid_tuning import tune_pid
from systems.arm_parameters import assist_arm
from systems.references import LinkMotion, SinusoidSegment
from tests.design.hinf_common import coupled_design

SCALES = (1.0, 0.2)
WINDOW = (1.0, 7.0)


@lru_cache(maxsize=1)
def errors():
    """{(controller, scale): max |e| per joint over WINDOW}, 0.2 Hz motion of (1.0, 0.5) rad x s."""
    coupled = coupled_design()
    arm = assist_arm()
    pid = tune_pid(arm, sample_time=coupled.sample_time)
    out = {}
    for s in SCALES:
        motion = LinkMotion((0.0, 0.0), (SinusoidSegment((1.0 * s, 0.5 * s), 0.2, start=1.0, duration=6.0,
                                                          ramp=1.5),))
        loops = {"preview": build_preview_loop(coupled, motion, arm, residual_feedforward=False),
                 "preview_remainder": build_preview_loop(coupled, motion, arm, residual_feedforward=True),
                 "pid": build_loop(pid, motion, arm)}
        for name, loop in loops.items():
            out[(name, s)] = np.array([m.max_abs_error for m in joint_metrics(loop.run(7.5, arm), WINDOW)])
    return out


def _exponent(e, name):
    big, small = SCALES
    return np.log(e[(name, big)] / e[(name, small)]) / np.log(big / small)


@pytest.mark.slow
def test_inversion_based_error_is_linear_in_the_amplitude():
    """The exact inverse leaves an error linear in s: exponent 0.8-1.2 on both joints."""
    p = _exponent(errors(), "pid")
    assert np.all((p > 0.8) & (p < 1.2)), p


@pytest.mark.slow
def test_coupled_preview_excess_is_second_order_in_the_amplitude():
    """Joint 2's preview error grows like s^2 (exponent >= 1.6), and at s = 0.2, where the
    second-order residual is 25x smaller, the preview loop is within 1.3x of the inversion-based
    loop on both joints, while at s = 1 joint 2 is above 2x: the excess is not linear."""
    e = errors()
    assert _exponent(e, "preview")[1] >= 1.6, e
    assert np.all(e[("preview", 0.2)] <= 1.3 * e[("pid", 0.2)]), e
    assert e[("preview", 1.0)][1] > 2.0 * e[("pid", 1.0)][1], e


@pytest.mark.slow
def test_remainder_feedforward_removes_the_second_order_excess():
    """With the nonlinear remainder of the inverse added to u (systems/residual_feedforward.py,
    the default of the coupled loop) joint 2's error at s = 1 drops by at least 5x (measured
    1.5e-4 -> 1.3e-5 rad, 11.6x), and both joints are within 2x of the inversion-based loop,
    issue 10's nominal target (measured 0.37x / 0.64x)."""
    e = errors()
    assert e[("preview_remainder", 1.0)][1] * 5.0 <= e[("preview", 1.0)][1], e
    assert np.all(e[("preview_remainder", 1.0)] <= 2.0 * e[("pid", 1.0)]), e
