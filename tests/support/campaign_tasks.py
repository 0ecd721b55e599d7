"""Module-level (picklable) tasks for campaign tests."""

import numpy as np

from systems.arm_parameters import ArmParameters


def first_resonance_or_fail(params: ArmParameters) -> float:
    """First resonance (Hz) of Sigma at (0, 0); raises for stiffness below 100 N m/rad."""
    from design.analysis.modal import resonances_hz
    from diagrams.loops.compensated_arm import linearize_compensated_arm

    if min(params.stiffness) < 100.0:
        raise RuntimeError(f"refusing a soft arm, K = {params.stiffness}")
    return float(resonances_hz(linearize_compensated_arm(params, np.zeros(params.n)))[0][0])


def noisy_sum(seed: int) -> float:
    """A seeded random result, so equality across executors is meaningful."""
    return float(np.random.default_rng(seed).normal(size=1000).sum())
