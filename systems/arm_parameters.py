"""Physical parameters of an n-link planar elastic-joint arm, eqs (1)-(2) of the paper.

All quantities are SI: lengths in m, masses in kg, inertias in kg m^2, stiffness in N m/rad,
viscous friction in N m s/rad, gravity in m/s^2. Angles are in rad; joint 1 is measured from the
horizontal, joint i > 1 relative to link i - 1, and the arm moves in the vertical plane (gravity
along -y).

The arm file (JSON, :meth:`ArmParameters.save` / :meth:`ArmParameters.load`) is the one JSON file
systems/ reads, and this is systems/' only home of reading one: systems/ and design/ never import
each other, so it cannot use :mod:`design.json_file` (the home of every other loader's reading),
and it refuses a file with the same messages ("FILE: not valid JSON (...)", "FILE: not a
text/JSON file (not UTF-8)", "unknown format/version").
"""

from __future__ import annotations

import dataclasses
import json
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ARM_FORMAT = "elastic-hinf/arm-parameters"
ARM_VERSION = 1

_VECTOR_FIELDS = (
    "link_lengths",
    "masses",
    "centers_of_mass",
    "inertias",
    "rotor_inertias",
    "stiffness",
    "link_friction",
    "motor_friction",
)
_POSITIVE_FIELDS = ("link_lengths", "masses", "inertias", "rotor_inertias", "stiffness")
_NONNEGATIVE_FIELDS = ("centers_of_mass", "link_friction", "motor_friction")


def _number(name: str, value) -> float:
    """``value`` as a float; ``ValueError`` naming ``name`` unless it is a real number (a bool or a
    string is not, even if ``float()`` would take it: ``true`` as a mass is an error in the file)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name} must be a number, got {value!r}")
    return float(value)


MAX_GRAVITY = 100.0
"""Largest gravity an arm may declare, m/s^2: about 10 g (9.81 on Earth, 0 for an arm moving in a
horizontal plane); 1e300 reached the linearization, whose message blamed the inertias."""

MAX_JSON_BYTES = 256 * 2**20
"""Largest arm file read, bytes (the limit of every JSON reader of the package, design/json_file.py)."""

MAX_JSON_DEPTH = 64
"""Deepest nesting of arrays and objects read (the same limit; an arm file nests 2 deep)."""


def _json_depth(text: str) -> int:
    """The deepest nesting of ``[`` / ``{`` in the JSON text ``text`` (strings left out)."""
    b = np.frombuffer(re.sub(r'"(?:[^"\\]|\\.)*"', "", text).encode("utf-8"), dtype=np.uint8)
    step = (b == ord("[")).astype(np.int64) + (b == ord("{")) - (b == ord("]")) - (b == ord("}"))
    return int(np.cumsum(step).max(initial=0))

@dataclass(frozen=True)
class ArmParameters:
    """Rigid-body and elastic parameters of a planar n-link elastic-joint arm.

    Parameters
    ----------
    link_lengths : tuple of float
        Joint-to-joint link lengths l_i, m (> 0).
    masses : tuple of float
        Link masses m_i, kg (> 0).
    centers_of_mass : tuple of float
        Distance c_i of link i's centre of mass from joint i along the link, m (>= 0).
    inertias : tuple of float
        Link inertias about their centre of mass, kg m^2 (> 0).
    rotor_inertias : tuple of float
        Diagonal of J in eq (2): rotor inertias reflected through the reduction, kg m^2 (> 0).
    stiffness : tuple of float
        Diagonal of K in eqs (1)-(2), N m/rad (> 0).
    link_friction : tuple of float
        Diagonal of F_v, joint-side viscous friction tau_fa = F_v dq, N m s/rad (>= 0).
    motor_friction : tuple of float
        Diagonal of F_vm, motor-side viscous friction tau_fm = F_vm dtheta, N m s/rad (>= 0).
    payload : float
        Point mass at the tip of the last link, kg (>= 0).
    gravity : float
        Gravitational acceleration, m/s^2 (>= 0), acting along -y.
    """

    link_lengths: tuple[float, ...]
    masses: tuple[float, ...]
    centers_of_mass: tuple[float, ...]
    inertias: tuple[float, ...]
    rotor_inertias: tuple[float, ...]
    stiffness: tuple[float, ...]
    link_friction: tuple[float, ...]
    motor_friction: tuple[float, ...]
    payload: float = 0.0
    gravity: float = 9.81

    def __post_init__(self):
        n = None
        for name in _VECTOR_FIELDS:
            raw = getattr(self, name)
            if np.ndim(raw) != 1:
                raise ValueError(f"ArmParameters.{name} must be one-dimensional, got {raw!r}")
            values = tuple(_number(f"ArmParameters.{name}[{i}]", v) for i, v in enumerate(raw))
            if n is None:
                n = len(values)
                if n < 1:
                    raise ValueError(f"ArmParameters.{name} must have at least one entry, got {raw!r}")
            elif len(values) != n:
                raise ValueError(
                    f"ArmParameters.{name} has {len(values)} entries, "
                    f"expected {n} (the length of link_lengths)"
                )
            for i, v in enumerate(values):
                if not math.isfinite(v):
                    raise ValueError(f"ArmParameters.{name}[{i}] must be finite, got {v}")
                if name in _POSITIVE_FIELDS and v <= 0.0:
                    raise ValueError(f"ArmParameters.{name}[{i}] must be > 0, got {v}")
                if name in _NONNEGATIVE_FIELDS and v < 0.0:
                    raise ValueError(f"ArmParameters.{name}[{i}] must be >= 0, got {v}")
            object.__setattr__(self, name, values)
        for i, (c, length) in enumerate(zip(self.centers_of_mass, self.link_lengths, strict=True)):
            if c > length:
                raise ValueError(f"ArmParameters.centers_of_mass[{i}] = {c} m lies outside its link "
                                 f"(link_lengths[{i}] = {length} m)")
        for name in ("payload", "gravity"):
            v = _number(f"ArmParameters.{name}", getattr(self, name))
            if not math.isfinite(v) or v < 0.0:
                raise ValueError(f"ArmParameters.{name} must be finite and >= 0, got {v}")
            object.__setattr__(self, name, v)
        if self.gravity > MAX_GRAVITY:
            raise ValueError(f"ArmParameters.gravity {self.gravity:g} m/s^2 is outside the physical range "
                             f"[0, {MAX_GRAVITY:g}] m/s^2 (9.81 on Earth)")

    @property
    def n(self) -> int:
        """Number of links and joints."""
        return len(self.link_lengths)

    def with_payload(self, kg: float) -> ArmParameters:
        """Return a copy with a tip payload of ``kg`` kilograms (replacing the current one)."""
        return dataclasses.replace(self, payload=kg)

    def replace(self, **changes) -> ArmParameters:
        """Return a validated copy with the named fields changed."""
        return dataclasses.replace(self, **changes)

    # ----- flat vector, as stored in a Drake Context (numeric parameter) -----
    def to_vector(self) -> np.ndarray:
        """Flatten to the numeric-parameter layout: the eight n-vectors, then payload, gravity."""
        parts = [np.asarray(getattr(self, f), dtype=float) for f in _VECTOR_FIELDS]
        return np.concatenate(parts + [np.array([self.payload, self.gravity])])

    @staticmethod
    def vector_size(n: int) -> int:
        """Length of the flat vector for an n-link arm."""
        return 8 * n + 2

    @classmethod
    def from_vector(cls, vector, n: int) -> ArmParameters:
        """Inverse of :meth:`to_vector` (validates)."""
        v = np.asarray(vector, dtype=float).ravel()
        if v.size != cls.vector_size(n):
            raise ValueError(
                f"parameter vector has {v.size} entries, expected {cls.vector_size(n)} for n={n}"
            )
        fields = {f: tuple(v[i * n:(i + 1) * n]) for i, f in enumerate(_VECTOR_FIELDS)}
        return cls(**fields, payload=float(v[8 * n]), gravity=float(v[8 * n + 1]))

    # ----- JSON -----
    def to_dict(self) -> dict:
        """JSON-ready dictionary with format and version fields."""
        d = {"format": ARM_FORMAT, "version": ARM_VERSION}
        d.update({f: list(getattr(self, f)) for f in _VECTOR_FIELDS})
        d.update(payload=self.payload, gravity=self.gravity)
        return d

    @classmethod
    def from_dict(cls, d: dict, source: str = "arm parameters") -> ArmParameters:
        """Build from :meth:`to_dict` output; raises ``ValueError`` naming ``source`` on bad input."""
        if not isinstance(d, dict):
            raise ValueError(f"{source}: expected a JSON object, got {type(d).__name__}")
        version = d.get("version")
        if d.get("format") != ARM_FORMAT or version != ARM_VERSION or isinstance(version, bool):
            raise ValueError(
                f"{source}: unknown format/version {d.get('format')!r}/{d.get('version')!r}, "
                f"expected {ARM_FORMAT!r}/{ARM_VERSION}"
            )
        missing = [f for f in _VECTOR_FIELDS if f not in d]
        if missing:
            raise ValueError(f"{source}: missing fields {missing}")
        extra = set(d) - set(_VECTOR_FIELDS) - {"format", "version", "payload", "gravity"}
        if extra:
            raise ValueError(f"{source}: unknown fields {sorted(extra)}")
        try:
            return cls(**{f: d[f] for f in _VECTOR_FIELDS}, payload=d.get("payload", 0.0),
                       gravity=d.get("gravity", 9.81))
        except ValueError as err:
            raise ValueError(f"{source}: {err}") from err

    def save(self, path) -> None:
        """Write as JSON."""
        Path(path).write_text(json.dumps(self.to_dict(), indent=2))

    @classmethod
    def load(cls, path) -> ArmParameters:
        """Read and validate a JSON file written by :meth:`save`."""
        path = Path(path)
        if path.is_file() and path.stat().st_size > MAX_JSON_BYTES:
            raise ValueError(f"{path}: larger than {MAX_JSON_BYTES // 2**20} MiB; not a JSON file of this "
                             "package")
        try:
            text = path.read_text()
        except UnicodeDecodeError:
            raise ValueError(f"{path}: not a text/JSON file (not UTF-8)") from None
        depth = _json_depth(text)
        if depth > MAX_JSON_DEPTH:
            raise ValueError(f"{path}: arrays/objects nested {depth} deep, more than the {MAX_JSON_DEPTH} a "
                             "JSON file of this package may have")
        try:
            d = json.loads(text)
        except json.JSONDecodeError as err:
            raise ValueError(f"{path}: not valid JSON ({err})") from err
        return cls.from_dict(d, source=str(path))


def assist_arm() -> ArmParameters:
    """The built-in ASSIST-like two-link arm (shoulder j1, elbow j2) in a vertical plane.

    Elastic parameters are the paper's identified values (Section III-C): K = diag(699.7, 645.0)
    N m/rad, F_v = diag(1.79, 0.42), F_vm = diag(41.44, 5.41) N m s/rad.

    The rigid parameters are not published; they are chosen so that the compensated arm Sigma
    reproduces what Section III-C reports, and are checked by ``tests/systems`` and printed by
    ``elastic-hinf model``:

    * reach l1 + l2 = 0.8 m: +/-1 rad on j1 moves the tip 2 * 0.8 * sin(1) = 1.35 m vertically;
    * the first resonance of G_11 at q = (0, 0) near 6 Hz. For joint 1 the resonance is about
      sqrt(K1 (1/J1 + 1/M_L11)) and the antiresonance sqrt(K1/M_L11). With F_vm1 = 41.44 the mode
      stays lightly damped only if the motor moves little in it, i.e. J1 is large against the link
      inertia about joint 1 (the paper mentions extra reduction gears on motor 1): J1 = 4.0 kg m^2
      against M_L11(0) = 0.65 kg m^2;
    * the first resonance spreads over the seven identification configurations (the default
      ``Scenario.configurations`` of :mod:`diagrams.scenario`) through the cos(q2) term of
      M_L11, and the second (mostly j2) lies within 13-30 Hz with J2 = 0.2 kg m^2 and M_L22 = 0.057 kg m^2.

    The resulting frequencies are tabulated by ``elastic-hinf model`` (see README).
    """
    return ArmParameters(
        link_lengths=(0.45, 0.35),
        masses=(2.2, 1.4),
        centers_of_mass=(0.20, 0.14),
        inertias=(0.045, 0.03),
        rotor_inertias=(4.0, 0.2),
        stiffness=(699.7, 645.0),
        link_friction=(1.79, 0.42),
        motor_friction=(41.44, 5.41),
        payload=0.0,
        gravity=9.81,
    )
