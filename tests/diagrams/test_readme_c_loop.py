"""The README's C calling sequence is a complete file that compiles and starts bumpless.

The ```c block of README.md that begins with ``/* control_loop.c`` is extracted, compiled with
``cc -std=c99 -Wall -Wextra -Werror -pedantic`` together with the exported controller (``export
--name arm`` of the TEST-ONLY fixture design, the built-in arm recorded; decentralized, and
coupled, whose export adds the remainder feedforward the loop then calls) and a rigid stand-in
plant written here (``robot_io.c``: the rigid arm (M_L(theta) + J) ddtheta + C dtheta + tau_G =
tau, i.e. the plant eq (4) inverts, integrated by RK4 with 8 steps per sample, its dynamics taken
from the exported ``arm_compensate``), and run for its 1000 samples from the rest pose theta0 =
(0.5, -0.3) rad held by the gravity torque tau0 = tau_G(theta0) = (11.10, 1.884) N m (the issue's
pose), the reference a 1 - cos move of (0.05, -0.05) rad over 2 s starting there.

Reference values: tau_G(theta0) of :func:`systems.rigid_body.rigid_terms`. Checks: the first
torque within 2x the holding torque per joint, and equal to tau0 to 1e-9 of it (the bumpless
start: the first u is u0, the delayed reference is theta0); the run ends on the reference
(max |theta - theta_d| below 1e-6 rad from 2.5 s on; measured 1.4e-9 rad decentralized, 1.5e-7
rad coupled, whose remainder (up to 0.014 N m of the torque) assumes an elastic arm; the stand-in
plant is the rigid model eq (4) inverts). The same file with ``theta_prev`` left at zero (the README's earlier
snippet) gives a first torque of (-331, -405) N m (measured), far outside the bound: the check
can fail.
"""

import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from diagrams.cli import main
from systems.arm_parameters import assist_arm
from systems.rigid_body import rigid_terms
from tests.diagrams.test_c_export import save_law
from tests.support.fixture_design import coupled_law, fixture_design

CC = shutil.which("cc")
pytestmark = pytest.mark.skipif(CC is None, reason="no C compiler 'cc': the README's C loop is not checked")
FLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic"]
README = Path(__file__).resolve().parents[2] / "README.md"
THETA0 = (0.5, -0.3)
MOVE = (0.05, -0.05)

PLANT = r"""/* robot_io.c: a rigid stand-in plant for control_loop.c (TEST ONLY). */
#include <math.h>
#include <stdio.h>

#include "arm.h"

static double th[ARM_N] = {%(theta0)s}, om[ARM_N], applied[ARM_N], start[ARM_N] = {%(theta0)s};
static long sample;

static void accel(const double *q, const double *w, const double *tau, double *a)
{
    /* (M_L + J) a = tau - C w - tau_G, with eq (4)'s own terms: f(u) = (M_L + J) u + C w + tau_G */
    double zero[ARM_N] = {0.0}, e1[ARM_N] = {1.0, 0.0}, e2[ARM_N] = {0.0, 1.0};
    double f0[ARM_N], f1[ARM_N], f2[ARM_N], r0, r1, m11, m12, m21, m22, det;
    arm_compensate(q, w, zero, f0);
    arm_compensate(q, w, e1, f1);
    arm_compensate(q, w, e2, f2);
    m11 = f1[0] - f0[0]; m21 = f1[1] - f0[1]; m12 = f2[0] - f0[0]; m22 = f2[1] - f0[1];
    r0 = tau[0] - f0[0]; r1 = tau[1] - f0[1];
    det = m11 * m22 - m12 * m21;
    a[0] = (m22 * r0 - m12 * r1) / det;
    a[1] = (m11 * r1 - m21 * r0) / det;
}

void read_encoders(double *theta)
{
    int i;
    for (i = 0; i < ARM_N; ++i) theta[i] = th[i];
}

void read_torques(double *tau)
{
    double zero[ARM_N] = {0.0};
    arm_compensate(th, zero, zero, tau);   /* at rest: tau_G(theta0) holds the rigid arm */
}

void next_reference(long k, double *theta_ahead)
{
    const double move[ARM_N] = {%(move)s};
    const double t = (k + ARM_NA) * ARM_SAMPLE_TIME;
    const double s = t < 2.0 ? 0.5 * (1.0 - cos(3.141592653589793 * t / 2.0)) : 1.0;
    int i;
    for (i = 0; i < ARM_N; ++i) theta_ahead[i] = start[i] + move[i] * s;
}

void write_torques(const double *tau)
{
    int i;
    for (i = 0; i < ARM_N; ++i) applied[i] = tau[i];
    printf("%%ld %%.17g %%.17g %%.17g %%.17g\n", sample, tau[0], tau[1], th[0], th[1]);
}

void next_link_jet(long k, double *jet)
{
    /* the link motion of next_reference (the stand-in plant is rigid: link = motor) at t_k + Ts/2 */
    const double move[ARM_N] = {%(move)s}, w = 3.141592653589793 / 2.0;
    const double t = (k + 0.5) * ARM_SAMPLE_TIME;
    const double c = t < 2.0 ? cos(w * t) : 1.0, s = t < 2.0 ? sin(w * t) : 0.0;
    const double ds[5] = {t < 2.0 ? 0.5 * (1.0 - c) : 1.0, 0.5 * w * s, 0.5 * w * w * c, -0.5 * w * w * w * s,
                          -0.5 * w * w * w * w * c};
    int i, d;
    for (d = 0; d < 5; ++d) {
        for (i = 0; i < ARM_N; ++i) {
            jet[d * ARM_N + i] = (d == 0 ? start[i] : 0.0) + move[i] * ds[d];
        }
    }
}

void wait_next_sample(void)
{
    /* RK4 over one sample with the torque held (zero-order hold), 8 steps */
    const int steps = 8;
    const double h = ARM_SAMPLE_TIME / steps;
    int n, i;
    for (n = 0; n < steps; ++n) {
        double q[ARM_N], w[ARM_N], k1q[ARM_N], k1w[ARM_N], k2q[ARM_N], k2w[ARM_N], k3q[ARM_N], k3w[ARM_N],
            k4q[ARM_N], k4w[ARM_N];
        for (i = 0; i < ARM_N; ++i) k1q[i] = om[i];
        accel(th, om, applied, k1w);
        for (i = 0; i < ARM_N; ++i) { q[i] = th[i] + 0.5 * h * k1q[i]; w[i] = om[i] + 0.5 * h * k1w[i]; }
        for (i = 0; i < ARM_N; ++i) k2q[i] = w[i];
        accel(q, w, applied, k2w);
        for (i = 0; i < ARM_N; ++i) { q[i] = th[i] + 0.5 * h * k2q[i]; w[i] = om[i] + 0.5 * h * k2w[i]; }
        for (i = 0; i < ARM_N; ++i) k3q[i] = w[i];
        accel(q, w, applied, k3w);
        for (i = 0; i < ARM_N; ++i) { q[i] = th[i] + h * k3q[i]; w[i] = om[i] + h * k3w[i]; }
        for (i = 0; i < ARM_N; ++i) k4q[i] = w[i];
        accel(q, w, applied, k4w);
        for (i = 0; i < ARM_N; ++i) {
            th[i] += h / 6.0 * (k1q[i] + 2.0 * k2q[i] + 2.0 * k3q[i] + k4q[i]);
            om[i] += h / 6.0 * (k1w[i] + 2.0 * k2w[i] + 2.0 * k3w[i] + k4w[i]);
        }
    }
    ++sample;
}
"""


def readme_loop() -> str:
    """The README's ```c block that starts with ``/* control_loop.c``."""
    blocks = re.findall(r"```c\n(.*?)```", README.read_text(), flags=re.S)
    loops = [b for b in blocks if b.startswith("/* control_loop.c")]
    assert len(loops) == 1, "README.md must hold one ```c block starting with /* control_loop.c"
    return loops[0]


@pytest.fixture(scope="module", params=["decentralized", "coupled"])
def exported(tmp_path_factory, request):
    """The fixture law exported (decentralized: no remainder; coupled: with the remainder
    feedforward, which the README loop calls under ``#ifdef ARM_REMAINDER``) and the plant."""
    d = tmp_path_factory.mktemp(f"readme_c_{request.param}")
    law = fixture_design(na=7) if request.param == "decentralized" else coupled_law(7)
    design = save_law(d / "design.json", law)
    assert main(["export", str(design), "--out", str(d / "ctl"), "--name", "arm"]) == 0
    assert ("#define ARM_REMAINDER 1" in (d / "ctl" / "arm.h").read_text()) == (request.param == "coupled")
    nums = ", ".join(repr(v) for v in THETA0)
    (d / "robot_io.c").write_text(PLANT % {"theta0": nums, "move": ", ".join(repr(v) for v in MOVE)})
    return d


def run_loop(d: Path, source: str, name: str) -> np.ndarray:
    """Compile ``source`` with the exported code and the plant (strict flags), run it; rows
    (k, tau_1, tau_2, theta_1, theta_2) per sample."""
    (d / f"{name}.c").write_text(source)
    exe = d / name
    cmd = [CC, *FLAGS, "-O2", f"-I{d / 'ctl'}", str(d / f"{name}.c"), str(d / "ctl" / "arm.c"),
           str(d / "robot_io.c"), "-o", str(exe), "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    out = subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout
    return np.array([[float(v) for v in line.split()] for line in out.splitlines()])


def holding_torque() -> np.ndarray:
    _, _, g = rigid_terms(assist_arm(), list(THETA0), [0.0, 0.0])
    return g


def test_issue32_readme_c_loop_compiles_and_starts_bumpless(exported):
    """Measured: first torque tau0 = (11.096, 1.8844) N m to rounding, max |tau| over the run
    (17.9, 1.99) N m; max tracking error after the move 1.4e-9 rad."""
    rows = run_loop(exported, readme_loop(), "control_loop")
    assert rows.shape == (1000, 5) and np.all(np.isfinite(rows))
    tau0 = holding_torque()
    np.testing.assert_allclose(tau0, (11.096, 1.8844), rtol=1e-4)
    first = rows[0, 1:3]
    assert np.all(np.abs(first) <= 2.0 * np.abs(tau0)), (first, tau0)
    np.testing.assert_allclose(first, tau0, rtol=1e-9)
    t = np.arange(1000) * 0.004
    settled = t >= 2.5
    target = np.asarray(THETA0) + np.asarray(MOVE)
    assert np.max(np.abs(rows[settled, 3:5] - target)) < 1e-6


def test_issue32_without_theta_prev_set_the_first_torque_is_far_off(exported):
    """The loop with ``theta_prev`` at zero instead of theta0: the first dtheta is theta0 / Ts and
    the first torque leaves the 2x bound (the check above can fail)."""
    source = readme_loop()
    line = "theta_prev[i] = theta[i];                 /* dtheta = 0 at the first sample */"
    assert line in source
    rows = run_loop(exported, source.replace(line, "theta_prev[i] = 0.0;"), "no_prev")
    first = rows[0, 1:3]
    assert np.any(np.abs(first) > 2.0 * np.abs(holding_torque())), first
    assert np.min(np.abs(first)) > 100.0  # measured (-331, -405) N m
