"""The controller file: discrete per-joint H_fb and H_ff as JSON a real-time target can load.

Format::

    {"format": "elastic-hinf/controller", "version": 1, "sample_time": 0.004,
     "anticipation_samples": 7,
     "law": "u = H_fb (theta_ref - theta) + H_ff theta_ahead; theta_ref = theta_ahead delayed by
             anticipation_samples",
     "joints": [{"feedback": {"A": [[...]], "B": [[...]], "C": [[...]], "D": [[...]]},
                 "feedforward": {"A": ..., "B": ..., "C": ..., "D": ...},
                 "margins": {...}, "gamma": {...}, "weights": {...}}, ...]}

Matrices are SISO discrete state space (x[k+1] = A x[k] + B e[k], u[k] = C x[k] + D e[k]), u in
the compensator's acceleration units (rad/s^2), floats written with ``repr`` precision so loading
gives back the same systems exactly. :func:`load_controllers` is strict: unknown format or
version, missing keys, wrong shapes, non-finite entries or an unstable H_ff raise ``ValueError``
(H_fb may be unstable: only the closed loop must be stable).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import control
import numpy as np

FORMAT = "elastic-hinf/controller"
VERSION = 1
LAW = (
    "u = H_fb (theta_ref - theta) + H_ff theta_ahead; theta_ref = theta_ahead delayed by anticipation_samples"
)


@dataclass(frozen=True)
class JointControllers:
    """One joint's discrete controllers and their figures of merit (JSON-compatible dicts)."""

    feedback: control.StateSpace
    feedforward: control.StateSpace
    margins: dict = field(default_factory=dict)
    gamma: dict = field(default_factory=dict)
    weights: dict = field(default_factory=dict)


@dataclass(frozen=True)
class ControllerFile:
    """Contents of a controller file."""

    sample_time: float
    anticipation_samples: int
    joints: tuple


def _ss_to_dict(sys: control.StateSpace) -> dict:
    return {k: np.asarray(getattr(sys, k), dtype=float).tolist() for k in ("A", "B", "C", "D")}


def _jsonable(d, where: str):
    try:
        return json.loads(json.dumps(d, allow_nan=False))
    except (TypeError, ValueError) as err:
        raise ValueError(
            f"controller file: {where} is not JSON-compatible (finite numbers only): {err}"
        ) from err


def save_controllers(path, cf: ControllerFile) -> None:
    """Write ``cf`` to ``path`` (JSON, format/version as in the module docstring)."""
    doc = {
        "format": FORMAT,
        "version": VERSION,
        "sample_time": float(cf.sample_time),
        "anticipation_samples": int(cf.anticipation_samples),
        "law": LAW,
        "joints": [
            {
                "feedback": _ss_to_dict(j.feedback),
                "feedforward": _ss_to_dict(j.feedforward),
                "margins": _jsonable(j.margins, f"joint {i} margins"),
                "gamma": _jsonable(j.gamma, f"joint {i} gamma"),
                "weights": _jsonable(j.weights, f"joint {i} weights"),
            }
            for i, j in enumerate(cf.joints)
        ],
    }
    _check_doc(doc, "controllers being saved")
    text = json.dumps(doc, indent=1, allow_nan=False)
    Path(path).write_text(text)


def from_design(design) -> ControllerFile:
    """The file contents of a :class:`design.pipeline.ControllerDesign`."""
    joints = tuple(
        JointControllers(
            feedback=j.feedback,
            feedforward=j.feedforward,
            margins=j.margins.to_dict(),
            gamma=dict(j.gamma),
            weights=dict(j.weights),
        )
        for j in design.joints
    )
    return ControllerFile(design.sample_time, design.anticipation_samples, joints)


def _matrix(d: dict, key: str, where: str) -> np.ndarray:
    if key not in d:
        raise ValueError(f"{where}: missing matrix {key!r}")
    v = d[key]
    if not isinstance(v, list) or not all(isinstance(r, list) for r in v):
        raise ValueError(f"{where}.{key} must be a list of rows")
    widths = {len(r) for r in v}
    if len(widths) > 1:
        raise ValueError(f"{where}.{key} has rows of different lengths {sorted(widths)}")
    for r in v:
        for x in r:
            if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
                raise ValueError(f"{where}.{key} has a non-finite or non-numeric entry {x!r}")
    a = np.array(v, dtype=float)
    if a.size == 0:
        a = a.reshape(len(v), 0)
    return a


def _system(d, where: str, ts: float) -> control.StateSpace:
    if not isinstance(d, dict):
        raise ValueError(f"{where} must be an object with A, B, C, D")
    unknown = set(d) - {"A", "B", "C", "D"}
    if unknown:
        raise ValueError(f"{where}: unknown keys {sorted(unknown)}")
    A, B, C, D = (_matrix(d, k, where) for k in ("A", "B", "C", "D"))
    n = A.shape[0]
    if A.shape != (n, n) or B.shape != (n, 1) or C.shape != (1, n) or D.shape != (1, 1):
        raise ValueError(
            f"{where}: SISO shapes must be A ({n}, {n}), B ({n}, 1), C (1, {n}), D (1, 1); got "
            f"{A.shape}, {B.shape}, {C.shape}, {D.shape}"
        )
    if n == 0:
        return control.ss([], [], [], D, ts)
    return control.ss(A, B, C, D, ts)


def _check_doc(doc, source: str) -> None:
    if not isinstance(doc, dict):
        raise ValueError(f"{source}: not a JSON object")
    if doc.get("format") != FORMAT:
        raise ValueError(f"{source}: unknown format {doc.get('format')!r}, expected {FORMAT!r}")
    if doc.get("version") != VERSION:
        raise ValueError(f"{source}: unsupported version {doc.get('version')!r}, expected {VERSION}")
    required = {"format", "version", "sample_time", "anticipation_samples", "law", "joints"}
    missing = required - set(doc)
    if missing:
        raise ValueError(f"{source}: missing keys {sorted(missing)}")
    unknown = set(doc) - required
    if unknown:
        raise ValueError(f"{source}: unknown keys {sorted(unknown)}")
    ts = doc["sample_time"]
    if isinstance(ts, bool) or not isinstance(ts, (int, float)) or not math.isfinite(ts) or ts <= 0:
        raise ValueError(f"{source}: sample_time must be a finite number > 0 s, got {ts!r}")
    na = doc["anticipation_samples"]
    if isinstance(na, bool) or not isinstance(na, int) or na < 0:
        raise ValueError(f"{source}: anticipation_samples must be an integer >= 0, got {na!r}")
    if not isinstance(doc["joints"], list) or not doc["joints"]:
        raise ValueError(f"{source}: joints must be a non-empty list")


def load_controllers(path) -> ControllerFile:
    """Read and validate a controller file; the systems are discrete with dt = sample_time."""
    path = Path(path)
    try:
        doc = json.loads(path.read_text())
    except json.JSONDecodeError as err:
        raise ValueError(f"{path}: not valid JSON ({err})") from err
    _check_doc(doc, str(path))
    ts = float(doc["sample_time"])
    joints = []
    for i, j in enumerate(doc["joints"]):
        where = f"{path}: joints[{i}]"
        if not isinstance(j, dict):
            raise ValueError(f"{where} must be an object")
        need = {"feedback", "feedforward", "margins", "gamma", "weights"}
        if need - set(j):
            raise ValueError(f"{where}: missing keys {sorted(need - set(j))}")
        if set(j) - need:
            raise ValueError(f"{where}: unknown keys {sorted(set(j) - need)}")
        fb = _system(j["feedback"], f"{where}.feedback", ts)
        ff = _system(j["feedforward"], f"{where}.feedforward", ts)
        if ff.nstates and np.abs(np.linalg.eigvals(ff.A)).max() >= 1:
            raise ValueError(
                f"{where}.feedforward is unstable (|pole| = {np.abs(np.linalg.eigvals(ff.A)).max():.6g} >= 1)"
            )
        # H_fb may itself be unstable (an H-infinity controller only needs a stable closed loop)
        for k in ("margins", "gamma", "weights"):
            if not isinstance(j[k], dict):
                raise ValueError(f"{where}.{k} must be an object")
        joints.append(JointControllers(fb, ff, j["margins"], j["gamma"], j["weights"]))
    return ControllerFile(ts, int(doc["anticipation_samples"]), tuple(joints))
