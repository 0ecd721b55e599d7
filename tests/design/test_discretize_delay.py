"""Tustin and the preview delay D(s) (issue 4): Tustin(D) = z^-Na, exact integrator at z = 1."""

import control
import numpy as np
import pytest

from design.control.discretize import delay_allpass, discrete_delay, discretize_controller, tustin, zoh
from design.control.reduction import IsolatedController

TS = 0.004


def markov(sys, n):
    """h[0] = D, h[k] = C A^(k-1) B."""
    h = [float(sys.D[0, 0])]
    x = np.asarray(sys.B, dtype=float)
    for _ in range(1, n):
        h.append(float((sys.C @ x)[0, 0]))
        x = sys.A @ x
    return np.array(h)


@pytest.mark.parametrize("na", [0, 1, 2, 7, 15])
def test_tustin_of_allpass_cascade_is_exact_delay(na):
    d = tustin(delay_allpass(na, TS), TS)
    ref = np.zeros(40)
    ref[na] = 1.0
    assert np.abs(markov(d, 40) - ref).max() < 1e-12
    # the continuous cascade is all-pass: |D(j w)| = 1
    w = np.logspace(-2, 4, 50)
    assert np.allclose(np.abs(control.ss(delay_allpass(na, TS))(1j * w)).ravel(), 1.0, atol=1e-12)


def test_tustin_matches_python_control():
    sys = control.ss(control.tf([3.0, 1.0, 40.0], [1.0, 2.0, 30.0, 5.0]))
    a = control.tf(tustin(sys, TS))
    b = control.tf(control.c2d(sys, TS, "tustin"))
    z = np.exp(1j * np.linspace(0.01, 3.0, 20))
    assert np.allclose(a(z), b(z), rtol=1e-9)


def test_zoh_matches_python_control():
    sys = control.ss(control.tf([1.0, 4.0], [1.0, 9.0, 0.0]))
    z = np.exp(1j * np.linspace(0.01, 3.0, 20))
    assert np.allclose(control.tf(zoh(sys, TS))(z), control.tf(control.c2d(sys, TS, "zoh"))(z), rtol=1e-9)


def test_isolated_integrator_maps_to_pole_at_exactly_one():
    rest = control.ss(control.tf([2.0, 50.0], [1.0, 30.0]))
    h = IsolatedController(integral_gain=7.0, slow_pole=-0.01, rest=rest).system()
    hd = discretize_controller(h, TS)
    assert hd.A[0, 0] == 1.0
    assert np.all(hd.A[0, 1:] == 0) and np.all(hd.A[1:, 0] == 0)
    z = np.exp(1j * np.linspace(0.01, 3.0, 20))
    ref = control.tf(control.c2d(control.ss(h), TS, "tustin"))
    assert np.allclose(control.tf(hd)(z), ref(z), rtol=1e-9)


def test_discrete_delay_and_bad_na():
    assert np.abs(markov(discrete_delay(5, TS), 10) - np.eye(10)[5]).max() == 0
    with pytest.raises(ValueError, match="Na"):
        delay_allpass(-1, TS)
    with pytest.raises(ValueError, match="ts must be a finite number > 0 s"):
        delay_allpass(3, 0.0)
