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


def first_resonances_or_fail(batch: list) -> list:
    """:func:`first_resonance_or_fail` over a batch: each item's result or its exception (not
    raised); a batch holding an arm with a payload above 5 kg raises as a whole."""
    if any(p.payload > 5.0 for p in batch):
        raise ValueError(f"refusing a batch with a {max(p.payload for p in batch)} kg payload")
    outcomes = []
    for p in batch:
        try:
            outcomes.append(first_resonance_or_fail(p))
        except RuntimeError as err:
            outcomes.append(err)
    return outcomes


def warn_and_return(text: str, delay_s: float = 0.0) -> str:
    """Wait ``delay_s`` (s), raise a UserWarning saying ``text`` and return ``text`` (a job whose
    warning must reach the parent process)."""
    import time
    import warnings

    time.sleep(delay_s)
    warnings.warn(text, UserWarning, stacklevel=1)
    return text
