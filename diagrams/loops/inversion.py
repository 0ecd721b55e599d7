"""Fig. 10 as a Drake diagram: the inversion-based loop on the nonlinear arm (Sigma': no rigid
compensator).

    link_reference_source --[q_d..d4q_d]--> inversion_controller --tau--> torque_hold --> plant
                                                  ^                                        |
                                                  +------ encoder (theta + output_step) ---+

The controller computes theta_d (eq (1)) and tau_d (eq (2)) with the *nominal* arm and adds the
PID R(z) on theta_d - theta; the torque is computed at the sample instants and held by the ZOH.
With ``arms`` = N > 1 the loop is a batch of N independent arms sharing the motion, the estimate
and [theta_d, tau_d] (one PID per arm, true parameters per arm in the Context).
"""

from __future__ import annotations

from pydrake.systems.framework import DiagramBuilder

from diagrams.loops.closed_loop import ClosedLoop
from diagrams.loops.parts import add_logger, add_plant_loggers, add_plant_side
from systems.arm_parameters import ArmParameters
from systems.inversion_based_controller import InversionBasedController
from systems.reference_sources import LinkReferenceSource
from systems.references import LinkMotion


def build_inversion_loop(
    pid,
    motion: LinkMotion,
    plant_params: ArmParameters,
    estimate: ArmParameters | None = None,
    *,
    tip_load: bool = False,
    output_step: bool = False,
    arms: int = 1,
) -> ClosedLoop:
    """Build Fig. 10.

    Parameters
    ----------
    pid
        ``gains`` (one :class:`~systems.pid.PidGains` per joint) and ``sample_time`` (s), e.g. a
        :class:`diagrams.pid_tuning.PidDesign`.
    motion, plant_params, estimate, tip_load, output_step, arms
        As :func:`diagrams.loops.preview.build_preview_loop`.
    """
    estimate = plant_params if estimate is None else estimate
    if motion.n != plant_params.n or estimate.n != plant_params.n:
        raise ValueError(
            f"motion ({motion.n}), plant_params ({plant_params.n}) and estimate ({estimate.n}) "
            "must have the same number of joints"
        )
    for attr in ("gains", "sample_time"):
        if not hasattr(pid, attr):
            raise TypeError(f"pid must have a '{attr}' attribute, got {type(pid).__name__}")
    ts = float(pid.sample_time)
    builder = DiagramBuilder()
    parts = add_plant_side(builder, plant_params, ts, tip_load, output_step, arms)
    ref = builder.AddNamedSystem("link_reference_source", LinkReferenceSource(motion))
    ctrl = builder.AddNamedSystem(
        "inversion_controller", InversionBasedController(estimate, pid.gains, ts, arms=arms))
    builder.Connect(ref.GetOutputPort("link_reference"), ctrl.GetInputPort("link_reference"))
    builder.Connect(parts["measured"], ctrl.GetInputPort("motor_angle"))
    builder.Connect(ctrl.GetOutputPort("motor_torque"), parts["torque_hold"].get_input_port())
    builder.ExportOutput(ctrl.GetOutputPort("feedforward"), "feedforward")
    loggers = add_plant_loggers(builder, parts, ctrl.GetOutputPort("motor_torque"), ts)
    loggers["feedforward"] = add_logger(builder, "feedforward", ctrl.GetOutputPort("feedforward"), ts)
    diagram = builder.Build()
    diagram.set_name("inversion_based_loop")
    return ClosedLoop(
        kind="inversion_based", diagram=diagram, plant=parts["plant"], reference=ref,
        controller=ctrl, sample_time=ts, loggers=loggers, parts=parts, arms=arms,
        shared_signals=frozenset({"feedforward"}),
    )
