"""Fig. 4 as a Drake diagram: the preview H-infinity loop on the nonlinear arm.

    theta_ahead_source --theta_ahead--> preview_controller --u--> compensator --tau--> torque_hold
           |                                 ^      ^                  ^  ^               |
           +--> preview_delay --theta_ref----+      |                  |  |             plant
                                                    +----- encoder ----+--+-- velocity_estimate
                                                          (theta + output_step)

* ``theta_ahead_source``: theta_d(t + Na Ts) from eq (1) with the nominal (estimated) arm.
* ``preview_delay``: Drake ``DiscreteTimeDelay(Ts, Na - 1, n)``. Drake evaluates all events of an
  instant against the pre-update state, so at t = k Ts the controller reads the delay's output
  *before* the buffer shifts: a buffer of Na - 1 steps is exactly z^-Na at the sample instants,
  theta_ref[k] = theta_ahead[k - Na] = theta_d(k Ts) (a buffer of Na steps would delay Na + 1).
  For Na = 0 the two ports are wired together.
* ``compensator``: eq (4) with the *estimated* parameters, fed with the measured motor angle and
  the backward-difference velocity estimate; ``torque_hold``: ZOH at Ts after it, so the torque
  is computed at the sample instants and held (docs/closed_loops.md).
* ``plant``: the *true* parameters.
* ``residual_feedforward`` (coupled H_ff, by default): the nonlinear remainder of the inverse,
  u* - u_lin from the motion and the estimated arm (:mod:`systems.residual_feedforward`), added
  to the controller's u by ``u_total`` before the compensator. The logged ``u`` is the H-inf
  controller's output alone.

With ``arms`` = N > 1 the loop is a batch of N independent arms (true parameters per arm in the
Context) that share the motion and the estimate: ``theta_ahead_source``, ``preview_delay`` and
``residual_feedforward`` stay single, and C++ ``MatrixGain`` fan-outs feed their n values to
every arm.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import Adder, DiscreteTimeDelay, MatrixGain

from diagrams.loops.closed_loop import ClosedLoop
from diagrams.loops.parts import add_logger, add_plant_loggers, add_plant_side
from systems.arm_parameters import ArmParameters
from systems.preview_hinf_controller import PreviewHinfController
from systems.reference_sources import MotorReferenceSource
from systems.references import LinkMotion
from systems.residual_feedforward import NonlinearResidualFeedforward
from systems.rigid_compensator import RigidCompensator
from systems.velocity_estimate import BackwardDifferenceVelocity


def build_preview_loop(
    design,
    motion: LinkMotion,
    plant_params: ArmParameters,
    estimate: ArmParameters | None = None,
    *,
    tip_load: bool = False,
    output_step: bool = False,
    residual_feedforward: bool | None = None,
    arms: int = 1,
) -> ClosedLoop:
    """Build Fig. 4.

    Parameters
    ----------
    design
        A ``ControllerDesign`` or a loaded controller file: its ``law``
        (:class:`design.control.law.PreviewLaw`) is what the loop runs.
    motion : LinkMotion
        Desired link motion q_d; theta_d follows from eq (1) with ``estimate``.
    plant_params : ArmParameters
        True arm (changeable per run in the Context).
    estimate : ArmParameters, optional
        Arm known to the compensator and the reference (default ``plant_params``).
    tip_load : bool
        Include the ``tip_load`` source (experiment 2).
    output_step : bool
        Include the ``output_step`` source added to the measured motor angles (Section V-C).
    residual_feedforward : bool, optional
        Add the nonlinear remainder of the inverse (:mod:`systems.residual_feedforward`) to u.
        Default: on for the coupled n x n H_ff (the project's design), off for the paper's
        per-joint H_ff, so that ``--structure decentralized`` stays Fig. 4 as published. It is
        linearized at the law's ``nominal_configuration`` (a controller file's q_0), (0, ..., 0)
        when the law has none.
    arms : int
        Number of independent arms N simulated together (default 1).
    """
    estimate = plant_params if estimate is None else estimate
    if motion.n != plant_params.n or estimate.n != plant_params.n:
        raise ValueError(
            f"motion ({motion.n}), plant_params ({plant_params.n}) and estimate ({estimate.n}) "
            "must have the same number of joints"
        )
    law = design.law
    na = law.anticipation_samples
    controller = PreviewHinfController.from_law(law, arms=arms)
    if controller.n != plant_params.n:
        raise ValueError(f"design has {controller.n} joints, plant_params has {plant_params.n}")
    ts = controller.sample_time
    n = plant_params.n
    builder = DiagramBuilder()
    parts = add_plant_side(builder, plant_params, ts, tip_load, output_step, arms)
    plant, encoder = parts["plant"], parts["measured"]
    ahead = builder.AddNamedSystem(
        "theta_ahead_source", MotorReferenceSource(motion, estimate, lookahead=na * ts))
    ctrl = builder.AddNamedSystem("preview_controller", controller)
    vel = builder.AddNamedSystem("velocity_estimate", BackwardDifferenceVelocity(n, ts, arms=arms))
    comp = builder.AddNamedSystem("compensator", RigidCompensator(estimate, arms=arms))
    ref_port = _add_preview_delay(builder, ahead, ctrl, parts, na, ts, n, arms)
    builder.Connect(encoder, ctrl.GetInputPort("motor_angle"))
    builder.Connect(encoder, vel.GetInputPort("motor_angle"))
    remainder = law.structure == "coupled" if residual_feedforward is None else residual_feedforward
    _connect_compensator(builder, ctrl, comp, vel, parts, remainder, motion, estimate, ts, arms,
                         law.nominal_configuration)
    loggers = _export_and_log(builder, parts, ahead, ctrl, comp, ref_port, ts)
    diagram = builder.Build()
    diagram.set_name("preview_hinf_loop")
    parts.update(velocity_estimate=vel, compensator=comp)
    return ClosedLoop(
        kind="preview_hinf", diagram=diagram, plant=plant, reference=ahead, controller=ctrl,
        sample_time=ts, loggers=loggers, parts=parts, arms=arms,
        shared_signals=frozenset({"theta_ref", "theta_ahead"}),
    )


def _add_preview_delay(builder, ahead, ctrl, parts: dict, na: int, ts: float, n: int, arms: int):
    """theta_ref = z^-Na theta_ahead (``parts["delay"]`` for Na >= 1), both wired into the
    controller; returns the theta_ref port."""
    if na >= 1:
        delay = builder.AddNamedSystem("preview_delay", DiscreteTimeDelay(ts, na - 1, n))
        builder.Connect(ahead.GetOutputPort("theta_d"), delay.get_input_port())
        ref_port = delay.get_output_port()
        parts["delay"] = delay
    else:
        ref_port = ahead.GetOutputPort("theta_d")
    for port, name in ((ahead.GetOutputPort("theta_d"), "theta_ahead"), (ref_port, "theta_ref")):
        builder.Connect(_fan_out(builder, port, name, n, arms), ctrl.GetInputPort(name))
    return ref_port


def _connect_compensator(builder, ctrl, comp, vel, parts: dict, remainder: bool, motion, estimate,
                         ts: float, arms: int, configuration) -> None:
    """u (plus the remainder feedforward if ``remainder``, linearized at ``configuration``: the
    law's q_0, None for (0, ..., 0)), the measured angle and the velocity estimate into the
    compensator, its torque into the hold."""
    encoder = parts["measured"]
    if remainder:
        parts["residual_feedforward"] = _add_remainder(
            builder, ctrl.GetOutputPort("u"), comp.GetInputPort("u"), motion, estimate, ts, arms,
            configuration)
    else:
        builder.Connect(ctrl.GetOutputPort("u"), comp.GetInputPort("u"))
    builder.Connect(encoder, comp.GetInputPort("motor_angle"))
    builder.Connect(vel.GetOutputPort("motor_velocity"), comp.GetInputPort("motor_velocity"))
    builder.Connect(comp.GetOutputPort("motor_torque"), parts["torque_hold"].get_input_port())


def _export_and_log(builder, parts: dict, ahead, ctrl, comp, ref_port, ts: float) -> dict:
    """Export theta_ref, theta_ahead and u; returns the loggers (the plant's, then those three)."""
    builder.ExportOutput(ref_port, "theta_ref")
    builder.ExportOutput(ahead.GetOutputPort("theta_d"), "theta_ahead")
    builder.ExportOutput(ctrl.GetOutputPort("u"), "u")
    loggers = add_plant_loggers(builder, parts, comp.GetOutputPort("motor_torque"), ts)
    loggers["theta_ref"] = add_logger(builder, "theta_ref", ref_port, ts)
    loggers["theta_ahead"] = add_logger(builder, "theta_ahead", ahead.GetOutputPort("theta_d"), ts)
    loggers["u"] = add_logger(builder, "u", ctrl.GetOutputPort("u"), ts)
    return loggers


def _fan_out(builder, port, name: str, n: int, arms: int):
    """``port`` (n values shared by a batch) as N n values, one copy per arm, by a C++
    ``MatrixGain`` (the port itself for a single arm)."""
    if arms == 1:
        return port
    fan = builder.AddNamedSystem(f"{name}_fan_out", MatrixGain(np.tile(np.eye(n), (arms, 1))))
    builder.Connect(port, fan.get_input_port())
    return fan.get_output_port()


def _add_remainder(builder, u_port, compensator_u, motion, estimate, ts: float, arms: int, configuration):
    """u_total = u + u_res into the compensator; u_res from one remainder system shared by the
    batch (the motion and the estimate are), linearized at ``configuration``. Returns the
    remainder system."""
    n = estimate.n
    res = builder.AddNamedSystem("residual_feedforward",
                                 NonlinearResidualFeedforward(motion, estimate, ts, configuration))
    total = builder.AddNamedSystem("u_total", Adder(2, arms * n))
    builder.Connect(u_port, total.get_input_port(0))
    builder.Connect(_fan_out(builder, res.GetOutputPort("u_residual"), "u_residual", n, arms),
                    total.get_input_port(1))
    builder.Connect(total.get_output_port(), compensator_u)
    return res
