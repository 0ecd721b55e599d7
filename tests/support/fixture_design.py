"""TEST-ONLY stand-in for a preview H-infinity design (not an H-infinity design).

H_fb,i: a Tustin PID with a lead-type derivative tuned on the ZOH-discretized compensated arm
G_ii (Sigma at q = (0, 0)) for a 10 Hz crossover; H_ff,i: the centred second difference of the
anticipated reference, z^-Na (z - 2 + z^-1) / Ts^2, i.e. the plain double-integrator inverse
(an FIR filter, causal for Na >= 1). It is a :class:`design.control.law.PreviewLaw`, the object
the closed loops consume.
"""

from __future__ import annotations

import math

import control
import numpy as np

from design.control.law import PreviewLaw
from diagrams.loops.compensated_arm import linearize_compensated_arm
from diagrams.pid_tuning import discrete_response
from systems.arm_parameters import assist_arm
from systems.pid import PidGains


def second_difference_feedforward(na: int, ts: float) -> control.StateSpace:
    """FIR z^-(Na-1) (1 - 2 z^-1 + z^-2) / Ts^2 as a discrete state space (shift register)."""
    if na < 1:
        raise ValueError("the fixture feedforward needs Na >= 1")
    taps = np.zeros(na + 2)
    taps[na - 1], taps[na], taps[na + 1] = 1.0 / ts**2, -2.0 / ts**2, 1.0 / ts**2
    order = na + 1
    A = np.eye(order, k=-1)
    B = np.zeros((order, 1))
    B[0, 0] = 1.0
    C = taps[1:].reshape(1, -1)
    D = np.array([[taps[0]]])
    return control.ss(A, B, C, D, ts)


def lead_pid(ts: float, crossover_hz: float, plant_d, b: float = 10.0, ri: float = 8.0):
    """Tustin PID with lead ratio b and k_i = k_p w_c / r_i, scaled to cross 0 dB at w_c."""
    wc = 2 * math.pi * crossover_hz
    sb = math.sqrt(b)

    def gains(kp):
        return PidGains(kp=kp, ki=kp * wc / ri, kd=kp * (sb - 1 / sb) / wc, tf=1 / (sb * wc))

    g1 = gains(1.0)
    Gc = discrete_response(plant_d, np.array([wc]), ts)[0]
    return gains(1.0 / abs(Gc * g1.frequency_response(np.array([wc]), ts)[0]))


def fixture_design(na: int = 7, ts: float = 0.004, crossover_hz: float = 10.0, params=None):
    """Fixture preview law: lead PID feedback, second-difference feedforward (TEST ONLY)."""
    params = assist_arm() if params is None else params
    G = control.c2d(linearize_compensated_arm(params, np.zeros(params.n)), ts, method="zoh")
    n = params.n
    feedback = tuple(control.ss(*lead_pid(ts, crossover_hz, G[i, i]).discrete(ts), ts) for i in range(n))
    return PreviewLaw(ts, na, feedback, tuple(second_difference_feedforward(na, ts) for _ in range(params.n)))


def coupled_law(na: int = 7, ts: float = 0.004) -> PreviewLaw:
    """The fixture's feedback with a 2 x 2 FIR H_ff that couples the joints (TEST ONLY): the
    loop builders treat it as a coupled design (the remainder feedforward is on by default)."""
    from dataclasses import replace

    import scipy.linalg

    base = fixture_design(na=na, ts=ts)
    f1, f2 = base.feedforward
    A = scipy.linalg.block_diag(f1.A, f2.A)
    B = scipy.linalg.block_diag(f1.B, f2.B)
    C = np.block([[f1.C, 0.1 * f2.C], [0.05 * f1.C, f2.C]])
    D = np.array([[f1.D[0, 0], 0.1 * f2.D[0, 0]], [0.05 * f1.D[0, 0], f2.D[0, 0]]])
    return replace(base, feedforward=control.ss(A, B, C, D, ts))
