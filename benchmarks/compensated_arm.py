"""Benchmark: real-time factor of the compensated arm under a discrete motor-side PD.

Simulates 10 s of Sigma (ElasticJointPlant + RigidCompensator, separate Python LeafSystems) in
closed loop with the discrete PD F_ident at Ts = 4 ms, a 0.2 rad / 1 Hz reference on both joints,
with each integrator configuration below, and prints the real-time factor (simulated seconds per
wall second and per CPU second of this process, median of 5 runs) and the number of derivative evaluations.

Target on the 2-core CI machine: RTF >= 40 (fixed-step RK3 at Ts), the README's "Benchmarks"
list; what sets the speed: docs/model.md "Performance of the float path". Run:

    .venv/bin/python benchmarks/compensated_arm.py
"""

from __future__ import annotations

import statistics
import time

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig

from diagrams.identification.experiments import build_identification_loop
from diagrams.loops.compensated_arm import equilibrium
from systems.arm_parameters import assist_arm

TS = 0.004
DURATION = 10.0


def run_once(scheme: str, use_error_control: bool, accuracy: float) -> tuple[float, float, int]:
    p = assist_arm()
    n_samples = int(round(DURATION / TS)) + 1
    diagram, ctl, arm, _ = build_identification_loop(p, TS, n_samples)
    sim = Simulator(diagram)
    ApplySimulatorConfig(SimulatorConfig(integration_scheme=scheme, max_step_size=TS, accuracy=accuracy,
                                         use_error_control=use_error_control), sim)
    ctx = sim.get_mutable_context()
    eq = equilibrium(p, [0.0, 0.0])
    t = np.arange(n_samples) * TS
    ref = 0.2 * np.column_stack([np.sin(2 * np.pi * t), np.sin(2 * np.pi * t)])
    ctl.configure(diagram.GetMutableSubsystemContext(ctl, ctx), theta0=eq.theta0, u0=eq.u0,
                  kp=[400.0, 400.0], kd=[40.0, 40.0], quantum=0.0, reference=ref, noise=np.zeros_like(ref))
    arm_ctx = diagram.GetMutableSubsystemContext(arm, ctx)
    arm_ctx.SetContinuousState(np.concatenate([eq.q0, eq.theta0, np.zeros(4)]))
    arm.GetInputPort("joint_disturbance_torque").FixValue(arm_ctx, np.zeros(2))
    sim.Initialize()
    start, cpu = time.perf_counter(), time.process_time()
    sim.AdvanceTo(DURATION)
    wall, cpu = time.perf_counter() - start, time.process_time() - cpu
    x = arm_ctx.get_continuous_state_vector().CopyToVector()
    assert np.all(np.isfinite(x)) and np.max(np.abs(x[:4])) < 1.0, "the benchmark loop diverged"
    return DURATION / wall, DURATION / cpu, sim.get_integrator().get_num_derivative_evaluations()


def main() -> None:
    print(f"compensated arm + discrete PD, {DURATION:.0f} s simulated, Ts = {TS * 1e3:.0f} ms, median of 5")
    print(f"{'integrator':<34} {'RTF wall':>9} {'RTF cpu':>8} {'derivative evals':>17}")
    for scheme, ec, acc in [("runge_kutta3", False, 1e-3), ("runge_kutta3", True, 1e-6),
                            ("runge_kutta5", False, 1e-3)]:
        runs = [run_once(scheme, ec, acc) for _ in range(5)]
        label = f"{scheme} " + (f"error control {acc:g}" if ec else "fixed step Ts")
        print(f"{label:<34} {statistics.median(r[0] for r in runs):9.1f} "
              f"{statistics.median(r[1] for r in runs):8.1f} {runs[0][2]:17d}")
    print("target: RTF >= 40 with fixed-step RK3 at Ts (README, Benchmarks); 'RTF cpu' uses this")
    print("process's CPU time, which other load on the machine disturbs less than wall time")


if __name__ == "__main__":
    main()
