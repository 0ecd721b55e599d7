"""Wiring shared by both closed loops: plant, encoder (with the output step), torque hold, tip
load and the loggers."""

from __future__ import annotations

from pydrake.systems.primitives import Adder, Demultiplexer, VectorLogSink, ZeroOrderHold

from systems.arm_parameters import ArmParameters
from systems.disturbances import StepSignal, TipLoadTorque
from systems.elastic_joint_plant import ElasticJointPlant


def add_plant_side(builder, plant_params: ArmParameters, sample_time: float, tip_load: bool,
                   output_step: bool, arms: int = 1):
    """Add ``plant``, ``torque_hold`` (ZOH, Ts), and optionally ``tip_load`` and ``output_step`` +
    ``encoder`` (measured angle = theta + output step). Returns a dict of the systems, with
    ``measured`` the port every controller reads as the encoder (the plant's ``motor_angle``
    when there is no output step: no Python callback for an always-zero signal). With ``arms`` =
    N > 1 every signal is stacked over N independent arms (:mod:`systems.arm_batch`); the tip load
    is single-arm."""
    if tip_load and arms > 1:
        raise ValueError(f"tip_load is implemented for one arm, got arms = {arms}")
    n = plant_params.n * arms
    plant = builder.AddNamedSystem("plant", ElasticJointPlant(plant_params, arms=arms))
    hold = builder.AddNamedSystem("torque_hold", ZeroOrderHold(sample_time, n))
    builder.Connect(hold.get_output_port(), plant.GetInputPort("motor_torque"))
    # q and theta through a C++ Demultiplexer of the plant's C++ state port: no Python callback
    # (the plant's motor_angle / link_angle ports cost ~10 us per evaluation, docs/model.md)
    split = builder.AddNamedSystem("state_split", Demultiplexer([n, n, n, n]))
    builder.Connect(plant.GetOutputPort("state"), split.get_input_port(0))
    link_angle, motor_angle = split.get_output_port(0), split.get_output_port(1)
    parts = {"plant": plant, "torque_hold": hold, "measured": motor_angle, "motor_angle": motor_angle,
             "link_angle": link_angle}
    if output_step:
        step = builder.AddNamedSystem("output_step", StepSignal(n))
        encoder = builder.AddNamedSystem("encoder", Adder(2, n))
        builder.Connect(motor_angle, encoder.get_input_port(0))
        builder.Connect(step.GetOutputPort("y"), encoder.get_input_port(1))
        parts.update(output_step=step, encoder=encoder, measured=encoder.get_output_port())
    if tip_load:
        load = builder.AddNamedSystem("tip_load", TipLoadTorque(plant_params))
        builder.Connect(link_angle, load.GetInputPort("link_angle"))
        builder.Connect(load.GetOutputPort("joint_disturbance_torque"),
                        plant.GetInputPort("joint_disturbance_torque"))
        parts["tip_load"] = load
    else:
        builder.ExportInput(plant.GetInputPort("joint_disturbance_torque"), "joint_disturbance_torque")
    builder.ExportOutput(motor_angle, "motor_angle")
    builder.ExportOutput(parts["measured"], "measured_motor_angle")
    builder.ExportOutput(link_angle, "link_angle")
    builder.ExportOutput(plant.GetOutputPort("tip_position"), "tip_position")
    builder.ExportOutput(hold.get_output_port(), "motor_torque")
    return parts


def add_logger(builder, name: str, port, sample_time: float):
    """A ``VectorLogSink`` named ``log_<name>`` sampling ``port`` every Ts."""
    logger = builder.AddNamedSystem(f"log_{name}", VectorLogSink(port.size(), sample_time))
    builder.Connect(port, logger.get_input_port())
    return logger


def add_plant_loggers(builder, parts: dict, torque_port, sample_time: float):
    """Loggers on the true and measured motor angles, link angles and the torque computed at each
    sample (``torque_port``, before the hold). The tip position is derived from the link angles
    after the run (:class:`~diagrams.loops.closed_loop.SimulationLog`)."""
    loggers = {
        "motor_angle": add_logger(builder, "motor_angle", parts["motor_angle"], sample_time),
        "measured_motor_angle": add_logger(builder, "measured_motor_angle", parts["measured"], sample_time),
        "link_angle": add_logger(builder, "link_angle", parts["link_angle"], sample_time),
        "torque": add_logger(builder, "torque", torque_port, sample_time),
    }
    return loggers
