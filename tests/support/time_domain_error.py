"""Time-domain reference of the preview loop's steady-state error (TEST ONLY): the sampled SISO
loop of eq (29) simulated with python-control, against which the frequency-domain predictions of
:mod:`design.analysis.tracking` are checked."""

import control
import numpy as np


def simulate_error(
    Gd, h_fb, h_ff, anticipation: int, f_hz: float, amplitude: float, periods: int = 30
) -> float:
    """Time-domain check: steady-state max |e| over the last period of a simulated sampled loop."""
    ts = float(Gd.dt)
    n = int(round(periods / f_hz / ts))
    k = np.arange(n + anticipation)
    ahead = amplitude * np.sin(2 * np.pi * f_hz * (k * ts))
    # loop: u = Hfb (ref - y) + Hff ahead ; y = Gd u ; ref = ahead delayed
    from design.control.discretize import discrete_delay

    Dz = discrete_delay(anticipation, ts)
    sys_ff = h_ff if h_ff is not None else control.ss([], [], [], [[0.0]], ts)
    # e = S (D - G Hff) ahead
    S = control.feedback(control.ss([], [], [], [[1.0]], ts), Gd * h_fb)
    E = S * (Dz - Gd * sys_ff)
    _, e = control.forced_response(E, T=k * ts, U=ahead)
    last = int(round(1 / f_hz / ts))
    return float(np.abs(e[-last:]).max())
