"""Linear discrete model of the sampled preview loop, and eq (29)'s error prediction.

The loop the diagrams simulate is sampled-data: the torque tau[k] = M_hat(theta[k]) u[k] +
H_hat(theta[k], dtheta_hat[k]) is computed from the *sampled* motor angles and held by a ZOH. Its
exact linearization about a rest point (theta_0, q_0, tau_0) is therefore

    theta(z) = P(z) tau(z),   P = ZOH discretization of the plant's torque -> motor angle,
    tau = J_u u + J_theta theta + J_v (1 - z^-1) / Ts theta,

with J_u = M_hat(theta_0), J_theta the compensator's sensitivity to the measured angle (gravity
and M_hat'(theta) u_0 terms) and J_v = 0 at rest (the Coriolis term is quadratic in velocity).
This gives G_sd(z) = (I - P K_theta)^-1 P J_u from u to theta. (The ZOH discretization of the
continuous G(s) of eq (5) differs slightly: there the gravity compensation acts continuously.)

Eq (29) in discrete time is then e = S_y (D - G_sd H_ff) theta_ahead with S_y = (I + G_sd H_fb)^-1,
D = z^-Na, H_fb, H_ff diagonal.
"""

from __future__ import annotations

import control
import numpy as np

from diagrams.loops.closed_loop import link_equilibrium
from diagrams.loops.compensated_arm import holding_input
from diagrams.pid_tuning import torque_to_motor_angle
from systems.arm_parameters import ArmParameters
from systems.rigid_compensator import RigidCompensator


def compensator_jacobians(estimate: ArmParameters, theta0, u0, h: float = 1e-6):
    """J_u, J_theta, J_v of eq (4)'s tau(u, theta, dtheta) at (u0, theta0, 0), central differences."""
    comp = RigidCompensator(estimate)
    ctx = comp.CreateDefaultContext()
    n = estimate.n
    base = {"u": np.asarray(u0, float), "motor_angle": np.asarray(theta0, float),
            "motor_velocity": np.zeros(n)}

    def tau(name, delta):
        for k, v in base.items():
            comp.GetInputPort(k).FixValue(ctx, v + (delta if k == name else 0.0))
        return comp.GetOutputPort("motor_torque").Eval(ctx)

    jac = {}
    for name in base:
        J = np.zeros((n, n))
        for j in range(n):
            d = np.zeros(n)
            d[j] = h
            J[:, j] = (tau(name, d) - tau(name, -d)) / (2 * h)
        jac[name] = J
    return jac["u"], jac["motor_angle"], jac["motor_velocity"]


def sampled_compensated_arm(plant_params: ArmParameters, estimate: ArmParameters, theta0,
                            sample_time: float) -> control.StateSpace:
    """G_sd(z): the sampled Sigma from u (rad/s^2) to theta (rad) about rest at ``theta0``."""
    theta0 = np.asarray(theta0, dtype=float)
    n = plant_params.n
    q0 = link_equilibrium(plant_params, theta0)
    tau0 = np.asarray(plant_params.stiffness) * (theta0 - q0)
    u0 = holding_input(estimate, theta0, tau0)
    J_u, J_th, J_v = compensator_jacobians(estimate, theta0, u0)
    P = control.c2d(torque_to_motor_angle(plant_params, q0), sample_time, method="zoh")
    ts = sample_time
    # K_theta(z) = J_th + J_v (1 - z^-1)/Ts as a discrete state space (state: theta[k-1])
    K = control.ss(np.zeros((n, n)), np.eye(n), -J_v / ts, J_th + J_v / ts, ts)
    return control.feedback(P, K, sign=+1) * control.ss([], [], [], J_u, ts)


def delay_samples(na: int, n: int, ts: float) -> control.StateSpace:
    """z^-Na I_n as a shift register (identity for Na = 0)."""
    if na == 0:
        return control.ss([], [], [], np.eye(n), ts)
    N = na * n
    A = np.zeros((N, N))
    A[n:, :-n] = np.eye(N - n)
    B = np.zeros((N, n))
    B[:n, :] = np.eye(n)
    C = np.zeros((n, N))
    C[:, -n:] = np.eye(n)
    return control.ss(A, B, C, np.zeros((n, n)), ts)


def preview_error_system(design, G_sd: control.StateSpace) -> control.StateSpace:
    """E(z) = (I + G H_fb)^-1 (z^-Na I - G H_ff), eq (29): theta_ahead -> e = theta_ref - theta.

    ``design`` is anything with a ``law`` (:class:`design.control.law.PreviewLaw`); H_ff may be
    the n x n coupled one."""
    law = design.law
    ts, n = law.sample_time, law.n
    S = control.feedback(control.ss([], [], [], np.eye(n), ts), G_sd * law.feedback_system(), sign=-1)
    return S * (delay_samples(law.anticipation_samples, n, ts) - G_sd * law.feedforward_system())


def predicted_error(design, G_sd: control.StateSpace, theta_ahead_deviation) -> np.ndarray:
    """e[k] predicted by eq (29) for samples of theta_ahead - theta_0 (shape (N, n))."""
    u = np.asarray(theta_ahead_deviation, dtype=float)
    E = preview_error_system(design, G_sd)
    resp = control.forced_response(E, T=np.arange(u.shape[0]) * design.law.sample_time, U=u.T)
    return np.atleast_2d(resp.outputs).T


def input_disturbance_residual(design, G_sd: control.StateSpace, horizon: float = 20.0) -> np.ndarray:
    """|e(horizon)| / max|e| per joint for a unit step on the input u of joint i (linear loop).

    Integral action in H_fb drives it to ~0; a value near 1 means a constant torque disturbance
    (experiment 2's load drop) leaves a permanent motor error.
    """
    law = design.law
    ts, n = law.sample_time, law.n
    SG = control.feedback(G_sd, law.feedback_system(), sign=-1)  # u-disturbance -> theta
    T = np.arange(int(round(horizon / ts)) + 1) * ts
    out = np.zeros(n)
    for i in range(n):
        y = np.atleast_2d(control.step_response(SG, T=T, input=i).outputs)
        y = y.reshape(n, -1)[i]
        out[i] = abs(y[-1]) / max(np.max(np.abs(y)), 1e-300)
    return out
