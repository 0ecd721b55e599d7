"""The compensated arm Sigma (plant + rigid compensator, Section II-C) and its linearization G(s).

Sigma has input ``u`` (rad/s^2) and output ``motor_angle`` (rad). Linearized about the
equilibrium theta_0 = q_0 + K^-1 tau_G(q_0), dq = dtheta = 0, with the input u_0 that holds it
there, it is the LTI model Theta(s) = G(s) U(s) of eq (5).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import Demultiplexer, Linearize

from systems.arm_parameters import ArmParameters
from systems.elastic_joint_plant import ElasticJointPlant
from systems.rigid_body import rigid_terms
from systems.rigid_compensator import RigidCompensator

if TYPE_CHECKING:  # python-control takes ~1 s to import; the identification workers never need it
    import control


def build_compensated_arm(plant_params: ArmParameters, estimate: ArmParameters | None = None,
                          arms: int = 1):
    """Diagram of Sigma: subsystems ``plant`` and ``compensator``.

    Exported inputs ``u`` and ``joint_disturbance_torque``; outputs ``motor_angle``,
    ``motor_velocity``, ``link_angle``, ``state``, ``tip_position``, ``motor_torque``. With
    ``arms`` = N > 1, a batch of N independent copies (every port stacked over the arms,
    :mod:`systems.arm_batch`); each arm's parameters are set in the plant's and compensator's
    Contexts.
    """
    estimate = plant_params if estimate is None else estimate
    if estimate.n != plant_params.n:
        raise ValueError(f"estimate has n={estimate.n} joints, plant_params has {plant_params.n}")
    builder = DiagramBuilder()
    plant = builder.AddNamedSystem("plant", ElasticJointPlant(plant_params, arms=arms))
    comp = builder.AddNamedSystem("compensator", RigidCompensator(estimate, arms=arms))
    builder.Connect(comp.GetOutputPort("motor_torque"), plant.GetInputPort("motor_torque"))
    # theta and dtheta reach the compensator through a C++ Demultiplexer of the plant state: two
    # Python callbacks fewer per derivative evaluation than the plant's motor_* ports (docs/model.md)
    m = plant_params.n * arms
    split = builder.AddNamedSystem("state_split", Demultiplexer([m, m, m, m]))
    builder.Connect(plant.GetOutputPort("state"), split.get_input_port(0))
    builder.Connect(split.get_output_port(1), comp.GetInputPort("motor_angle"))
    builder.Connect(split.get_output_port(3), comp.GetInputPort("motor_velocity"))
    builder.ExportInput(comp.GetInputPort("u"), "u")
    builder.ExportInput(plant.GetInputPort("joint_disturbance_torque"), "joint_disturbance_torque")
    for name, port in (("link_angle", 0), ("motor_angle", 1), ("motor_velocity", 3)):
        builder.ExportOutput(split.get_output_port(port), name)
    for name in ("state", "tip_position"):
        builder.ExportOutput(plant.GetOutputPort(name), name)
    builder.ExportOutput(comp.GetOutputPort("motor_torque"), "motor_torque")
    diagram = builder.Build()
    diagram.set_name("compensated_arm")
    return diagram


@dataclass(frozen=True)
class Equilibrium:
    """An equilibrium of Sigma: link and motor angles (rad) and the holding input u_0 (rad/s^2)."""

    q0: np.ndarray
    theta0: np.ndarray
    u0: np.ndarray
    tau0: np.ndarray


def holding_input(estimate: ArmParameters, theta0, tau) -> np.ndarray:
    """u (rad/s^2) for which eq (4) outputs the torque ``tau`` (N m) at rest at ``theta0`` (rad):
    u = (M_hat(theta0) + J)^-1 (tau - tau_G_hat(theta0)), the controller's output when it holds
    the arm (the one implementation: equilibria, loop start-up, linear predictions)."""
    theta0 = np.asarray(theta0, dtype=float)
    M_hat, _, tau_g_hat = rigid_terms(estimate, theta0, np.zeros(estimate.n))
    M_hat = M_hat + np.diag(estimate.rotor_inertias)
    return np.linalg.solve(M_hat, tau - tau_g_hat)


def equilibrium(plant_params: ArmParameters, q0, estimate: ArmParameters | None = None) -> Equilibrium:
    """theta_0 = q_0 + K^-1 tau_G(q_0) and u_0 = M_hat(theta_0)^-1 (tau_G(q_0) - tau_G_hat(theta_0)).

    At rest the spring carries gravity, K (theta_0 - q_0) = tau_G(q_0) = tau_0, and the compensator
    outputs tau_0 = M_hat(theta_0) u_0 + tau_G_hat(theta_0).
    """
    estimate = plant_params if estimate is None else estimate
    n = plant_params.n
    q0 = np.asarray(q0, dtype=float)
    if q0.shape != (n,) or not np.all(np.isfinite(q0)):
        raise ValueError(f"q0 must be {n} finite angles in rad, got {q0!r}")
    zero = np.zeros(n)
    _, _, tau_g = rigid_terms(plant_params, q0, zero)
    theta0 = q0 + tau_g / np.asarray(plant_params.stiffness)
    return Equilibrium(q0=q0, theta0=theta0, u0=holding_input(estimate, theta0, tau_g), tau0=tau_g)


def linearize_compensated_arm(
    plant_params: ArmParameters,
    q0,
    estimate: ArmParameters | None = None,
    *,
    equilibrium_tolerance: float = 1e-9,
) -> control.StateSpace:
    """G(s) of eq (5): Drake's ``Linearize`` of Sigma from ``u`` to ``motor_angle`` about q0.

    Parameters
    ----------
    plant_params : ArmParameters
        The true arm.
    q0 : array_like, shape (n,)
        Link configuration, rad.
    estimate : ArmParameters, optional
        The compensator's rigid model (defaults to ``plant_params``).
    equilibrium_tolerance : float
        Largest allowed |xdot| at the computed equilibrium (rad/s, rad/s^2); Drake raises if the
        computed point is not an equilibrium.

    Returns
    -------
    control.StateSpace
        n x n, 4n states ordered [q, theta, dq, dtheta], u in rad/s^2, theta in rad.
    """
    eq = equilibrium(plant_params, q0, estimate)
    diagram = build_compensated_arm(plant_params, estimate)
    context = diagram.CreateDefaultContext()
    n = plant_params.n
    context.SetContinuousState(np.concatenate([eq.q0, eq.theta0, np.zeros(2 * n)]))
    diagram.GetInputPort("u").FixValue(context, eq.u0)
    diagram.GetInputPort("joint_disturbance_torque").FixValue(context, np.zeros(n))
    try:
        lin = Linearize(
            diagram,
            context,
            input_port_index=diagram.GetInputPort("u").get_index(),
            output_port_index=diagram.GetOutputPort("motor_angle").get_index(),
            equilibrium_check_tolerance=equilibrium_tolerance,
        )
    except RuntimeError as err:
        # Drake's message names no parameter; the cause is the arm's values (measured: masses of
        # 1e300 kg make the computed rest state miss the equilibrium check)
        p = plant_params
        raise ValueError(f"cannot linearize the compensated arm at q0 = {np.asarray(q0).tolist()} rad: {err} "
                         f"(arm: masses {p.masses} kg, stiffness {p.stiffness} N m/rad, payload {p.payload} "
                         "kg)") from None
    import control

    return control.ss(lin.A(), lin.B(), lin.C(), lin.D())
