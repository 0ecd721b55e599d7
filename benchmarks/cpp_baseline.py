"""The all-C++ Drake baseline of the preview loop (Fig. 4) for the throughput benchmark.

The same closed loop as :func:`diagrams.loops.preview.build_preview_loop` without one Python
callback per sample: the links are a continuous ``MultibodyPlant`` (two revolute joints about z,
gravity -g along y, joint damping F_v), the motors of eq (2) a ``LinearSystem`` with inputs
[tau, q] and outputs [K (theta - q), theta, dtheta] (the spring torque drives the links' actuators,
eq (1)), the rigid compensator of eq (4) Drake's ``InverseDynamics`` of a rigid copy of the links
whose actuators carry the rotor inertias J (so its mass matrix is M_L + J) fed with the measured
theta and the backward-difference velocity (a ``LinearSystem``), a ``ZeroOrderHold`` at Ts, and
the preview law as one discrete ``LinearSystem`` (the stacked matrices of
:class:`systems.preview_hinf_controller.PreviewHinfController`). theta_ahead and theta_ref are
``TrajectorySource`` s of theta_d (eq (1), nominal arm) sampled at the instants k Ts. It starts
at rest like :meth:`ClosedLoop.run`. Run ``python benchmarks/cpp_baseline.py`` for its RTF and
its deviation from the Python loop.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import FixedOffsetFrame, RevoluteJoint, RotationalInertia, SpatialInertia
from pydrake.systems.analysis import ResetIntegratorFromFlags, Simulator
from pydrake.systems.controllers import InverseDynamics
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import (
    Demultiplexer,
    LinearSystem,
    Multiplexer,
    TrajectorySource,
    VectorLogSink,
    ZeroOrderHold,
)
from pydrake.trajectories import PiecewisePolynomial

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from diagrams.loops.closed_loop import link_equilibrium  # noqa: E402
from diagrams.loops.compensated_arm import holding_input  # noqa: E402
from systems.arm_parameters import ArmParameters  # noqa: E402
from systems.inverse_elastic_model import link_angles_to_motor_angles  # noqa: E402
from systems.preview_hinf_controller import PreviewHinfController  # noqa: E402


def _links(p: ArmParameters, with_rotors: bool) -> MultibodyPlant:
    """The two links of eq (1) (continuous); ``with_rotors``: actuators with rotor inertia J and no
    joint damping (the compensator's rigid model), else damping F_v and plain actuators."""
    plant = MultibodyPlant(0.0)
    plant.mutable_gravity_field().set_gravity_vector([0.0, -p.gravity, 0.0])
    parent = plant.world_frame()
    for i in range(2):
        inertia = RotationalInertia(p.inertias[i], p.inertias[i], p.inertias[i])
        body = plant.AddRigidBody(f"link{i + 1}", SpatialInertia.MakeFromCentralInertia(
            p.masses[i], [p.centers_of_mass[i], 0.0, 0.0], inertia))
        joint = plant.AddJoint(RevoluteJoint(f"joint{i + 1}", parent, body.body_frame(), [0.0, 0.0, 1.0],
                                             0.0 if with_rotors else p.link_friction[i]))
        if i == 0:
            parent = plant.AddFrame(FixedOffsetFrame("elbow", body.body_frame(),
                                                     RigidTransform([p.link_lengths[0], 0.0, 0.0])))
        actuator = plant.AddJointActuator(f"actuator{i + 1}", joint)
        if with_rotors:
            actuator.set_default_rotor_inertia(p.rotor_inertias[i])
            actuator.set_default_gear_ratio(1.0)
    plant.Finalize()
    return plant


def build_cpp_preview_loop(law, motion, plant_params: ArmParameters, estimate: ArmParameters,
                           duration: float):
    """(diagram, links, motors, velocity, controller, hold, logger, theta_d(0), the law's stacked
    (A, B, C, D)) of the all-C++ loop."""
    n, ts = 2, law.sample_time
    na = law.anticipation_samples
    v = estimate.to_vector().tolist()
    t = np.arange(int(round(duration / ts)) + na + 2) * ts
    theta_d = np.array([link_angles_to_motor_angles(v, motion.derivatives(tk)) for tk in t]).T
    builder = DiagramBuilder()
    links = builder.AddNamedSystem("links", _links(plant_params, with_rotors=False))
    K, J, F = (np.diag(getattr(plant_params, f)) for f in ("stiffness", "rotor_inertias", "motor_friction"))
    Ji, z, eye = np.linalg.inv(J), np.zeros((n, n)), np.eye(n)
    motors = builder.AddNamedSystem("motors", LinearSystem(
        np.block([[z, eye], [-Ji @ K, -Ji @ F]]), np.block([[z, z], [Ji, Ji @ K]]),
        np.block([[K, z], [eye, z], [z, eye]]), np.block([[z, -K], [z, z], [z, z]])))
    split = builder.AddNamedSystem("links_state", Demultiplexer([n, n]))
    builder.Connect(links.get_state_output_port(), split.get_input_port())
    motor_in = builder.AddNamedSystem("motor_inputs", Multiplexer([n, n]))
    builder.Connect(motor_in.get_output_port(), motors.get_input_port())
    builder.Connect(split.get_output_port(0), motor_in.get_input_port(1))
    motor_out = builder.AddNamedSystem("motor_outputs", Demultiplexer([n, n, n]))
    builder.Connect(motors.get_output_port(), motor_out.get_input_port())
    builder.Connect(motor_out.get_output_port(0), links.get_actuation_input_port())
    theta = motor_out.get_output_port(1)
    velocity = builder.AddNamedSystem("velocity_estimate", LinearSystem(z, eye, -eye / ts, eye / ts, ts))
    builder.Connect(theta, velocity.get_input_port())
    rigid = _links(estimate, with_rotors=True)
    compensator = builder.AddNamedSystem("compensator", InverseDynamics(rigid))
    measured = builder.AddNamedSystem("measured_state", Multiplexer([n, n]))
    builder.Connect(theta, measured.get_input_port(0))
    builder.Connect(velocity.get_output_port(), measured.get_input_port(1))
    builder.Connect(measured.get_output_port(), compensator.get_input_port_estimated_state())
    hold = builder.AddNamedSystem("torque_hold", ZeroOrderHold(ts, n))
    builder.Connect(compensator.get_output_port_generalized_force(), hold.get_input_port())
    builder.Connect(hold.get_output_port(), motor_in.get_input_port(0))
    A, B, C, D = PreviewHinfController.from_law(law).stacked_matrices()
    controller = builder.AddNamedSystem("preview_controller", LinearSystem(A, B, C, D, ts))
    w = builder.AddNamedSystem("controller_inputs", Multiplexer([n, n, n]))
    for k, values in enumerate((theta_d[:, na:], theta_d)):
        m = t.size - na
        src = builder.AddSystem(TrajectorySource(PiecewisePolynomial.ZeroOrderHold(t[:m], values[:, :m])))
        builder.Connect(src.get_output_port(), w.get_input_port(k))
    builder.Connect(theta, w.get_input_port(2))
    builder.Connect(w.get_output_port(), controller.get_input_port())
    builder.Connect(controller.get_output_port(), compensator.get_input_port_desired_acceleration())
    logger = builder.AddNamedSystem("log_motor_angle", VectorLogSink(n, ts))
    builder.Connect(theta, logger.get_input_port())
    diagram = builder.Build()
    # InverseDynamics keeps a raw pointer to its plant: keep the rigid model alive with the diagram
    diagram.rigid_model = rigid
    return diagram, links, motors, velocity, controller, hold, logger, theta_d[:, 0], (A, B, C, D)


def run_cpp_preview_loop(law, motion, plant_params, estimate, duration):
    """Simulate the baseline from rest (RK3, fixed step Ts); (wall s, CPU s, times, theta log)."""
    diagram, links, motors, velocity, controller, hold, logger, theta0, (A, B, C, D) = build_cpp_preview_loop(
        law, motion, plant_params, estimate, duration)
    ts = law.sample_time
    context = diagram.CreateDefaultContext()
    q0 = link_equilibrium(plant_params, theta0)
    links.SetPositionsAndVelocities(links.GetMyMutableContextFromRoot(context),
                                    np.concatenate([q0, np.zeros(2)]))
    motors.GetMyMutableContextFromRoot(context).SetContinuousState(np.concatenate([theta0, np.zeros(2)]))
    velocity.GetMyMutableContextFromRoot(context).SetDiscreteState(theta0)
    tau = np.asarray(plant_params.stiffness) * (theta0 - q0)
    u = holding_input(estimate, theta0, tau)
    wv = np.concatenate([theta0, theta0, theta0])
    lhs = np.vstack([np.eye(A.shape[0]) - A, C])
    x = np.linalg.lstsq(lhs, np.concatenate([B @ wv, u - D @ wv]), rcond=None)[0]
    controller.GetMyMutableContextFromRoot(context).SetDiscreteState(x)
    hold.GetMyMutableContextFromRoot(context).SetDiscreteState(tau)
    simulator = Simulator(diagram, context)
    ResetIntegratorFromFlags(simulator, "runge_kutta3", ts)
    simulator.get_mutable_integrator().set_fixed_step_mode(True)
    simulator.Initialize()
    start, cpu = time.perf_counter(), time.process_time()
    simulator.AdvanceTo(duration)
    wall, cpu = time.perf_counter() - start, time.process_time() - cpu
    log = logger.FindLog(context)
    return wall, cpu, log.sample_times(), log.data().T


def main() -> int:
    from diagrams.experiments import build_tracking_loop
    from diagrams.scenario import Experiments

    experiment_1 = Experiments().tracking
    from systems.arm_parameters import assist_arm
    from tests.support.fixture_design import fixture_design

    arm = assist_arm()
    law = fixture_design().law
    wall, cpu, times, theta = run_cpp_preview_loop(law, Experiments().tracking_motion(), arm, arm,
                                                   experiment_1.duration)
    ref = build_tracking_loop(fixture_design(), arm).run(experiment_1.duration)
    dev = np.max(np.abs(theta - ref["motor_angle"][:theta.shape[0]]))
    err = np.max(np.abs(ref.motor_error()))
    print(f"all-C++ preview loop, experiment 1: RTF wall {experiment_1.duration / wall:.1f}, cpu "
          f"{experiment_1.duration / cpu:.1f}; max |theta - theta_python| = {dev:.2e} rad "
          f"(the Python loop's max |e| = {err:.2e} rad)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
