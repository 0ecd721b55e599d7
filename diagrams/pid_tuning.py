"""Gains and margins of the inversion-based controller's PID R(z) (Fig. 10, Section V-A).

Section V-A selects R's gains "so as to approach similar robust stability and bandwidth
properties of the feedback controller H_fb presented in Table I". Per joint we therefore take
the nominal arm's linearized torque-to-motor-angle element G'_0,ii (Sigma' at q_0 = (0, 0)),
ZOH-discretize it at Ts, and choose a PID with a lead-type derivative,

    R(s) = k_p (1 + (sqrt(b) - 1/sqrt(b)) (s / w_c) / (1 + s / (sqrt(b) w_c))) + k_i / s,
    k_i = k_p w_c / r_i,

whose derivative zero and filter pole sit a factor sqrt(b) below and above the target crossover
w_c, with k_p scaled so that |L(e^{j w_c Ts})| = 1 exactly. The lead ratio b and the integral
ratio r_i are picked on a grid to maximize the phase margin with a gain margin of at least 6 dB,
each candidate screened from its sampled L by :func:`design.analysis.margins.grid_margins`.
:func:`pid_margins` reports Table I's quantities with :func:`design.analysis.margins.loop_margins`, the
calculator of the H_fb rows (the *last* 0 dB crossing, as the loop can cross 0 dB several times
around the antiresonance).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control
import numpy as np
from pydrake.systems.primitives import Linearize

from design import paper
from design.analysis.margins import Margins, grid_margins, loop_margins
from diagrams.loops.compensated_arm import equilibrium
from systems.arm_parameters import ArmParameters
from systems.elastic_joint_plant import ElasticJointPlant
from systems.pid import PidGains

DEFAULT_CROSSOVER_HZ = (26.7, 31.7)
"""Target crossovers per joint: Table I's H_fb crossover frequencies."""


@dataclass(frozen=True)
class PidDesign:
    """R_i per joint and the sample time Ts (s): what :func:`build_inversion_loop` needs."""

    gains: tuple[PidGains, ...]
    sample_time: float


def torque_to_motor_angle(params: ArmParameters, q0=(0.0, 0.0)) -> control.StateSpace:
    """G'(s) of Section V-B: the plant alone (Sigma') linearized from motor torque to motor angle
    about the equilibrium theta_0 = q_0 + K^-1 tau_G(q_0)."""
    plant = ElasticJointPlant(params)
    ctx = plant.CreateDefaultContext()
    n = params.n
    eq = equilibrium(params, q0)
    plant.set_state(ctx, eq.q0, eq.theta0)
    plant.GetInputPort("motor_torque").FixValue(ctx, eq.tau0)
    plant.GetInputPort("joint_disturbance_torque").FixValue(ctx, np.zeros(n))
    lin = Linearize(
        plant, ctx,
        input_port_index=plant.GetInputPort("motor_torque").get_index(),
        output_port_index=plant.GetOutputPort("motor_angle").get_index(),
        equilibrium_check_tolerance=1e-8,
    )
    return control.ss(lin.A(), lin.B(), lin.C(), lin.D())


def frequency_grid(sample_time: float, points: int = 6000) -> np.ndarray:
    """Angular frequencies (rad/s) from 1e-4 Hz to just below Nyquist, log-spaced."""
    return np.logspace(np.log10(2 * np.pi * 1e-4), np.log10(0.999 * np.pi / sample_time), points)


def discrete_response(sys_d, omega, sample_time: float) -> np.ndarray:
    """SISO frequency response of a discrete system at e^{j omega Ts}."""
    return np.asarray(control.frequency_response(sys_d, omega).complex).ravel()


def _gains(kp, wc, b, ri, scale):
    sb = math.sqrt(b)
    return PidGains(kp=kp * scale, ki=kp * scale * wc / ri, kd=kp * scale * (sb - 1 / sb) / wc,
                    tf=1.0 / (sb * wc))


def tune_pid(
    estimate: ArmParameters,
    sample_time: float = paper.SAMPLE_TIME,
    crossover_hz=DEFAULT_CROSSOVER_HZ,
    q0=(0.0, 0.0),
    min_gain_margin_db: float = 6.0,
) -> PidDesign:
    """PID gains per joint on the nominal arm (module docstring).

    Parameters
    ----------
    estimate : ArmParameters
        Nominal arm.
    sample_time : float
        Ts, s.
    crossover_hz : sequence of float
        Target crossover per joint, Hz (below Nyquist / 2).
    q0 : sequence of float
        Linearization configuration, rad.
    min_gain_margin_db : float
        Smallest acceptable gain margin.
    """
    crossover_hz = tuple(float(c) for c in crossover_hz)
    if len(crossover_hz) != estimate.n:
        raise ValueError(f"crossover_hz needs {estimate.n} values, got {crossover_hz!r}")
    for c in crossover_hz:
        if not (0.0 < c < 0.25 / sample_time):
            raise ValueError(f"crossover_hz must be in (0, {0.25 / sample_time}) Hz, got {c}")
    G = control.c2d(torque_to_motor_angle(estimate, q0), sample_time, method="zoh")
    omega = frequency_grid(sample_time, 3000)
    gains = []
    for i, fc in enumerate(crossover_hz):
        Gi = discrete_response(G[i, i], omega, sample_time)
        wc = 2 * math.pi * fc
        Gc = discrete_response(G[i, i], np.array([wc]), sample_time)[0]
        best = None
        for b in np.linspace(2.0, 40.0, 39):
            for ri in (4.0, 6.0, 8.0, 12.0, 20.0):
                g1 = _gains(1.0, wc, b, ri, 1.0)
                scale = 1.0 / abs(Gc * g1.frequency_response(np.array([wc]), sample_time)[0])
                g = _gains(1.0, wc, b, ri, scale)
                L = Gi * g.frequency_response(omega, sample_time)
                try:
                    pm, gm = grid_margins(L, omega)
                except ValueError:
                    continue
                if gm < min_gain_margin_db:
                    continue
                if best is None or pm > best[0]:
                    best = (pm, g)
        if best is None:
            raise ValueError(
                f"no PID reaches a {min_gain_margin_db} dB gain margin at crossover_hz[{i}] = {fc} Hz"
            )
        gains.append(best[1])
    return PidDesign(gains=tuple(gains), sample_time=float(sample_time))


def pid_margins(design: PidDesign, plant_params: ArmParameters, q0=(0.0, 0.0)) -> list[Margins]:
    """Table I's margins of each joint's R_i(z) G'_ii(z) on ``plant_params`` (ZOH G'), computed by
    :func:`design.analysis.margins.loop_margins` exactly as for H_fb."""
    ts = design.sample_time
    G = control.c2d(torque_to_motor_angle(plant_params, q0), ts, method="zoh")
    # minreal: the SISO element keeps the other joint's rigid pole at z = 1, which no input of this
    # loop reaches; left in, it reads as a marginally unstable closed loop
    return [loop_margins(control.minreal(G[i, i], verbose=False) * control.ss(*g.discrete(ts), ts))
            for i, g in enumerate(design.gains)]
