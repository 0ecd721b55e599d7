"""Seeded sampler of uncertain arm parameter sets, Section V-A.

Around a nominal arm: rigid-body parameters (link masses, centres of mass, link inertias, rotor
inertias) uniformly within +/-10 %, flexible parameters (stiffness K, link friction F_v, motor
friction F_vm) within +/-30 %, and a tip payload uniform in [0, 3] kg (which raises the mass
parameters of the last link by over 100 % on the lightweight arm). Link lengths are geometry
(known from CAD) and gravity is physics: both stay nominal.

Set k depends only on (seed, k), through ``numpy.random.default_rng([seed, k])``: the same seed
gives the same sets whatever the number of worker processes or the order they are drawn in.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from systems.arm_parameters import ArmParameters

RIGID_FIELDS = ("masses", "centers_of_mass", "inertias", "rotor_inertias")
FLEXIBLE_FIELDS = ("stiffness", "link_friction", "motor_friction")


@dataclass(frozen=True)
class UncertaintyRanges:
    """Relative half-ranges and the payload range of the sampler.

    Attributes
    ----------
    rigid : float
        Relative half-range of the rigid-body parameters (0.10 in the paper).
    flexible : float
        Relative half-range of K, F_v, F_vm (0.30 in the paper).
    payload_kg : tuple of float
        (min, max) tip payload, kg ((0, 3) in the paper).
    """

    rigid: float = 0.10
    flexible: float = 0.30
    payload_kg: tuple[float, float] = (0.0, 3.0)

    def __post_init__(self):
        for name in ("rigid", "flexible"):
            v = getattr(self, name)
            if not (0.0 <= v < 1.0):
                raise ValueError(f"UncertaintyRanges.{name} must be in [0, 1), got {v}")
        lo, hi = self.payload_kg
        if not (0.0 <= lo <= hi) or not np.isfinite(hi):
            raise ValueError(
                f"UncertaintyRanges.payload_kg must satisfy 0 <= min <= max < inf, got {self.payload_kg}"
            )


def sample_parameter_set(nominal: ArmParameters, seed: int, index: int,
                         ranges: UncertaintyRanges = UncertaintyRanges()) -> ArmParameters:
    """Parameter set number ``index`` of the campaign seeded with ``seed``."""
    seed, index = _count("seed", seed, 0), _count("index", index, 0)
    rng = np.random.default_rng([seed, index])
    changes = {}
    for fields, half in ((RIGID_FIELDS, ranges.rigid), (FLEXIBLE_FIELDS, ranges.flexible)):
        for f in fields:
            nom = np.asarray(getattr(nominal, f))
            changes[f] = tuple(nom * rng.uniform(1.0 - half, 1.0 + half, nom.size))
    changes["payload"] = float(rng.uniform(*ranges.payload_kg))
    return nominal.replace(**changes)


def sample_parameter_sets(nominal: ArmParameters, count: int, seed: int,
                          ranges: UncertaintyRanges = UncertaintyRanges()) -> list[ArmParameters]:
    """Sets 0 .. count - 1 of :func:`sample_parameter_set`."""
    count = _count("count", count, 1)
    return [sample_parameter_set(nominal, seed, k, ranges) for k in range(count)]


def _count(name: str, value, minimum: int) -> int:
    """``value`` as an int >= ``minimum``; ``ValueError`` naming ``name`` for anything else (2.7,
    1.9 and True are refused, not truncated)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)
