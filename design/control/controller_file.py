"""The controller file: the discrete law of Fig. 4 as JSON a real-time target can load.

Format (version 6)::

    {"format": "elastic-hinf/controller", "version": 6, "sample_time": 0.004,
     "anticipation_samples": 7, "nominal_configuration": [0.0, 0.0],   (optional)
     "feedback_pole_frequencies_hz": [[...], ...],                     (optional)
     "law": "u = H_fb (theta_ref - theta) + H_ff theta_ahead; theta_ref = theta_ahead delayed by
             anticipation_samples",
     "structure": "decentralized" or "coupled",
     "joints": [{"feedback": {"A": [[...]], "B": [[...]], "C": [[...]], "D": [[...]]},
                 "feedforward": {"A": ..., "B": ..., "C": ..., "D": ...},   (decentralized only)
                 "margins": {...}, "gamma": {...}, "weights": {...}}, ...],
     "feedforward": {"A": ..., "B": ..., "C": ..., "D": ...},             (coupled only)
     "cross_feedback": {"A": ..., "B": ..., "C": ..., "D": ...},         (optional)
     "rigid_model": {"format": "elastic-hinf/arm-parameters", ...},      (optional)
     "estimated_arm": {"format": "elastic-hinf/arm-parameters", ...},    (optional)
     "verified": {"spec": {...}, "configurations": [[...], ...],         (optional)
                  "margins": [[{...}, ...], ...], "nominal_closed_loop_poles": [[re, im], ...],
                  "met": true},
     "matrices_sha256": "..."}

Per joint, matrices are SISO discrete state space (x[k+1] = A x[k] + B e[k], u[k] = C x[k] +
D e[k]); the coupled H_ff is one n x n system from theta_ahead of every joint (inputs in joint
order) to u of every joint. u is in the compensator's acceleration units (rad/s^2); floats are
written with ``repr`` precision so loading gives back the same systems exactly.
``nominal_configuration`` (rad) is q_0, the configuration of the G_0 the H_ff inverts (the
identified model's first configuration); the coupled loop linearizes its remainder feedforward
there (:mod:`systems.residual_feedforward`), and a file without it means (0, ..., 0).
``feedback_pole_frequencies_hz`` (per joint, sorted) are |ln(p)| / (2 pi Ts) of H_fb's poles p
at the sample time the matrices were designed for; :func:`load_controllers` recomputes them with
the file's ``sample_time`` and refuses a file whose sample time was edited away from its
matrices' (a 4 ms design read at 2 ms would run every controller frequency twice as fast). A
file without them (every version 1 and 2 file, a version 3 file written before them) loads with a
``UserWarning`` naming it: its sample time is taken on trust, and re-running ``elastic-hinf
design`` writes a file that can be checked.
``cross_feedback`` is the n x n discrete system from e of every joint to u of every joint in
parallel with the per-joint H_fb (the link-mode terms of :mod:`design.control.cross_feedback`);
without it H_fb is diagonal.
``rigid_model`` is the arm the controllers were designed with (an ArmParameters JSON object,
``systems.arm_parameters``: SI units): the rigid model of the identified model file or of
``design --arm``, whose rigid fields and rotor inertias are the compensator of eq (4) the loop
was designed behind. This module checks only that it is a JSON object of that format; the
commands build the ArmParameters from it (:mod:`diagrams.recorded_arm`). ``estimated_arm`` (same
format) is the controllers' estimate of the arm: the rigid model with the identified K, F_v, F_vm
(the model's nominal parameters), the arm G_0 and so the H_ff stand for, which the coupled loop's
remainder feedforward linearizes (without it, the rigid model's own K, F_v, F_vm).
``verified`` is what ``elastic-hinf design`` checked before writing the file: the design spec (its
JSON object, :class:`design.analysis.spec.DesignSpec`), the identified configurations (rad), the
per-configuration, per-joint margins of the sampled loops (``margins[i][j]``: configuration i,
joint j, :class:`design.analysis.margins.Margins` as a dict), the poles of the nominal discrete
closed loop (:func:`nominal_closed_loop_poles`, as [real, imaginary] pairs) and whether every
target was met. ``matrices_sha256`` is the SHA-256 digest of every matrix entry of the file
(:func:`matrices_digest`): a consumer recomputes it and so tells a file whose matrices were edited
after design (:func:`check_digest`). Version 5 files (no ``matrices_sha256`` nor ``verified``)
load with a ``UserWarning`` naming the file: an edit of their matrices cannot be detected. Version
4 files (no ``rigid_model``), version 3 files (no ``cross_feedback``), version 2 files (no
``nominal_configuration``) and version 1 files (no ``structure``, per-joint H_ff) still
load. :func:`load_controllers` is strict: unknown format
or version, missing keys, wrong shapes, non-finite entries or an unstable H_ff raise
``ValueError`` (H_fb may be unstable: only the closed loop must be stable).
"""

from __future__ import annotations

import hashlib
import json
import math
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import control
import numpy as np

from design.control.law import STRUCTURES, PreviewLaw, check_anticipation, check_configuration
from design.json_file import known_version, read_json
from design.sample_time import check_period

FORMAT = "elastic-hinf/controller"
VERSION = 6
READABLE_VERSIONS = (1, 2, 3, 4, 5, 6)
ARM_FORMAT = "elastic-hinf/arm-parameters"
"""The ``format`` field of the recorded ``rigid_model`` (``systems.arm_parameters.ARM_FORMAT``)."""
LAW = (
    "u = H_fb (theta_ref - theta) + H_ff theta_ahead; theta_ref = theta_ahead delayed by anticipation_samples"
)


@dataclass(frozen=True)
class JointControllers:
    """One joint's discrete controllers and their figures of merit (JSON-compatible dicts);
    ``feedforward`` is None in a coupled design (the file's n x n H_ff)."""

    feedback: control.StateSpace
    feedforward: control.StateSpace | None
    margins: dict = field(default_factory=dict)
    gamma: dict = field(default_factory=dict)
    weights: dict = field(default_factory=dict)


@dataclass(frozen=True)
class ControllerFile:
    """Contents of a controller file; ``feedforward`` is the n x n H_ff of a coupled design,
    ``rigid_model`` the ArmParameters JSON object of the arm it was designed with and
    ``estimated_arm`` that arm with the identified K, F_v, F_vm (None: not recorded);
    ``verified`` what the design verified (JSON object, the module docstring; None: not
    recorded). A loaded file also carries ``recorded_digest``, the ``matrices_sha256`` it records
    (None for a file older than version 6), and ``digest``, the one of the matrices it holds
    (:func:`matrices_digest`)."""

    sample_time: float
    anticipation_samples: int
    joints: tuple
    feedforward: control.StateSpace | None = None
    nominal_configuration: tuple | None = None
    cross_feedback: control.StateSpace | None = None
    rigid_model: dict | None = None
    estimated_arm: dict | None = None
    verified: dict | None = None
    recorded_digest: str | None = None
    digest: str | None = None

    def __post_init__(self):
        for name in ("rigid_model", "estimated_arm"):
            if getattr(self, name) is not None:
                object.__setattr__(self, name, _check_rigid_model(
                    getattr(self, name), f"ControllerFile.{name}", len(self.joints)))
        if self.nominal_configuration is not None:
            object.__setattr__(self, "nominal_configuration", check_configuration(
                self.nominal_configuration, "ControllerFile.nominal_configuration", len(self.joints)))
        if self.verified is not None:
            object.__setattr__(self, "verified", _check_verified(self.verified, "ControllerFile.verified"))

    @property
    def structure(self) -> str:
        return "decentralized" if self.feedforward is None else "coupled"

    @property
    def law(self) -> PreviewLaw:
        """The discrete Fig. 4 law the closed loops run."""
        return PreviewLaw.from_parts(self.sample_time, self.anticipation_samples, self.joints,
                                     self.feedforward, self.nominal_configuration, self.cross_feedback)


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
    coupled = cf.feedforward is not None
    doc = {
        "format": FORMAT,
        "version": VERSION,
        "sample_time": float(cf.sample_time),
        "anticipation_samples": int(cf.anticipation_samples),
        **({} if cf.nominal_configuration is None
           else {"nominal_configuration": list(cf.nominal_configuration)}),
        "feedback_pole_frequencies_hz": [pole_frequencies_hz(j.feedback, cf.sample_time) for j in cf.joints],
        "law": LAW,
        "structure": cf.structure,
        "joints": [
            {
                "feedback": _ss_to_dict(j.feedback),
                **({} if coupled else {"feedforward": _ss_to_dict(j.feedforward)}),
                "margins": _jsonable(j.margins, f"joint {i} margins"),
                "gamma": _jsonable(j.gamma, f"joint {i} gamma"),
                "weights": _jsonable(j.weights, f"joint {i} weights"),
            }
            for i, j in enumerate(cf.joints)
        ],
        **({"feedforward": _ss_to_dict(cf.feedforward)} if coupled else {}),
        **({} if cf.cross_feedback is None else {"cross_feedback": _ss_to_dict(cf.cross_feedback)}),
        **({} if cf.rigid_model is None else {"rigid_model": cf.rigid_model}),
        **({} if cf.estimated_arm is None else {"estimated_arm": cf.estimated_arm}),
        **({} if cf.verified is None else {"verified": cf.verified}),
    }
    doc["matrices_sha256"] = matrices_digest(doc)
    _check_doc(doc, "controllers being saved")
    text = json.dumps(doc, indent=1, allow_nan=False)
    Path(path).write_text(text)


def from_design(design, nominal_configuration=None, rigid_model: dict | None = None,
                estimated_arm: dict | None = None, verified: dict | None = None) -> ControllerFile:
    """The file contents of a :class:`design.control.pipeline.ControllerDesign`;
    ``nominal_configuration`` (rad) is where its G_0 was identified (None: not recorded),
    ``rigid_model`` the ArmParameters JSON object (``ArmParameters.to_dict()``) of the arm it was
    designed with, ``estimated_arm`` that arm with the identified K, F_v, F_vm, ``verified`` what
    the design verified (:func:`verified_record`; None: not recorded)."""
    coupled = design.coupled is not None
    joints = tuple(
        JointControllers(
            feedback=j.feedback,
            feedforward=None if coupled else j.feedforward,
            margins=j.margins.to_dict(),
            gamma=dict(j.gamma),
            weights=dict(j.weights),
        )
        for j in design.joints
    )
    return ControllerFile(design.sample_time, design.anticipation_samples, joints,
                          design.coupled.discrete if coupled else None, nominal_configuration,
                          design.law.cross_feedback, rigid_model, estimated_arm, verified)


def _check_rigid_model(value, where: str, n: int) -> dict:
    """``value`` as a JSON-compatible dict; ``ValueError`` naming ``where`` unless it is an object
    of the ArmParameters format (:data:`ARM_FORMAT`) whose ``link_lengths`` has ``n`` entries (the
    fields themselves are checked where the ArmParameters is built)."""
    if not isinstance(value, dict):
        raise ValueError(f"{where} must be an ArmParameters object, got {type(value).__name__}")
    if value.get("format") != ARM_FORMAT:
        raise ValueError(f"{where}: unknown format {value.get('format')!r}, expected {ARM_FORMAT!r}")
    lengths = value.get("link_lengths")
    if not isinstance(lengths, list) or len(lengths) != n:
        raise ValueError(f"{where}.link_lengths must list {n} link lengths (one per joint of the controller)")
    return _jsonable(value, where)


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


def _system(d, where: str, ts: float, size: int = 1) -> control.StateSpace:
    if not isinstance(d, dict):
        raise ValueError(f"{where} must be an object with A, B, C, D")
    unknown = set(d) - {"A", "B", "C", "D"}
    if unknown:
        raise ValueError(f"{where}: unknown keys {sorted(unknown)}")
    A, B, C, D = (_matrix(d, k, where) for k in ("A", "B", "C", "D"))
    n, m = A.shape[0], size
    if A.shape != (n, n) or B.shape != (n, m) or C.shape != (m, n) or D.shape != (m, m):
        kind = "SISO shapes" if m == 1 else f"{m} x {m} shapes"
        raise ValueError(
            f"{where}: {kind} must be A ({n}, {n}), B ({n}, {m}), C ({m}, {n}), D ({m}, {m}); got "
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
    version = doc.get("version")
    if not known_version(version, READABLE_VERSIONS):
        raise ValueError(f"{source}: unsupported version {version!r}, expected one of {READABLE_VERSIONS}")
    required = {"format", "version", "sample_time", "anticipation_samples", "law", "joints"}
    if version >= 2:
        required.add("structure")
        if doc.get("structure") not in STRUCTURES:
            raise ValueError(f"{source}: structure must be one of {STRUCTURES}, got {doc.get('structure')!r}")
        if doc["structure"] == "coupled":
            required.add("feedforward")
    if version >= 6:  # the pole frequencies and the digest are what makes a file checkable
        required |= {"feedback_pole_frequencies_hz", "matrices_sha256"}
    missing = required - set(doc)
    per_joint = isinstance(doc.get("joints"), list) and all(isinstance(j, dict) and "feedforward" in j
                                                            for j in doc["joints"])
    if missing == {"feedforward"} and per_joint:  # "coupled" over a file with per-joint H_ff
        raise ValueError(f"{source}: structure 'coupled' needs the n x n 'feedforward' of a coupled design, "
                         "and the file has none (its H_ff are per joint: was 'structure' edited?)")
    if missing:
        raise ValueError(f"{source}: missing keys {sorted(missing)}")
    optional = {"nominal_configuration", "feedback_pole_frequencies_hz"} if version >= 3 else set()
    if version >= 4:
        optional.add("cross_feedback")
    if version >= 5:
        optional |= {"rigid_model", "estimated_arm"}
    if version >= 6:
        optional.add("verified")
    unknown = set(doc) - required - optional
    if "feedforward" in unknown and doc.get("structure") == "decentralized":
        raise ValueError(f"{source}: structure 'decentralized' does not match the file: it holds a coupled "
                         "design's n x n 'feedforward' (was 'structure' edited?)")
    if unknown:
        raise ValueError(f"{source}: unknown keys {sorted(unknown)}")
    check_period(f"{source}: sample_time", doc["sample_time"])
    check_anticipation(doc["anticipation_samples"], f"{source}: anticipation_samples")
    if not isinstance(doc["joints"], list) or not doc["joints"]:
        raise ValueError(f"{source}: joints must be a non-empty list")


def load_controllers(path) -> ControllerFile:
    """Read and validate a controller file; the systems are discrete with dt = sample_time."""
    path = Path(path)
    doc = read_json(path)
    _check_doc(doc, str(path))
    ts = float(doc["sample_time"])
    coupled = doc.get("structure") == "coupled"
    joints = []
    for i, j in enumerate(doc["joints"]):
        where = f"{path}: joints[{i}]"
        if not isinstance(j, dict):
            raise ValueError(f"{where} must be an object")
        need = {"feedback", "margins", "gamma", "weights"} | (set() if coupled else {"feedforward"})
        if need - set(j):
            raise ValueError(f"{where}: missing keys {sorted(need - set(j))}")
        if set(j) - need:
            raise ValueError(f"{where}: unknown keys {sorted(set(j) - need)}")
        fb = _system(j["feedback"], f"{where}.feedback", ts)
        ff = None if coupled else _stable(_system(j["feedforward"], f"{where}.feedforward", ts),
                                          f"{where}.feedforward")
        # H_fb may itself be unstable (an H-infinity controller only needs a stable closed loop)
        for k in ("margins", "gamma", "weights"):
            if not isinstance(j[k], dict):
                raise ValueError(f"{where}.{k} must be an object")
        joints.append(JointControllers(fb, ff, j["margins"], j["gamma"], j["weights"]))
    n = len(joints)
    ff = None
    if coupled:
        ff = _stable(_system(doc["feedforward"], f"{path}: feedforward", ts, n), f"{path}: feedforward")
    recorded = None
    if "matrices_sha256" in doc:
        recorded = _check_digest_text(doc["matrices_sha256"], f"{path}: matrices_sha256")
    digest = matrices_digest(doc)
    if "feedback_pole_frequencies_hz" in doc:
        _check_pole_frequencies(doc["feedback_pole_frequencies_hz"], joints, ts, str(path),
                                edited=recorded is not None and recorded != digest)
    if doc["version"] < 6:
        _warn_older_version(doc["version"], ts, "feedback_pole_frequencies_hz" in doc, str(path))
    verified = None if "verified" not in doc else _check_verified(doc["verified"], f"{path}: verified")
    q0 = doc.get("nominal_configuration")
    if q0 is not None:
        q0 = check_configuration(q0, f"{path}: nominal_configuration", n)
    # the cross feedback may be unstable on its own, as H_fb: only the closed loop must be stable
    cross = None
    if "cross_feedback" in doc:
        cross = _system(doc["cross_feedback"], f"{path}: cross_feedback", ts, n)
    arms = {name: None if name not in doc else _check_rigid_model(doc[name], f"{path}: {name}", n)
            for name in ("rigid_model", "estimated_arm")}
    return ControllerFile(ts, int(doc["anticipation_samples"]), tuple(joints), ff, q0, cross, **arms,
                          verified=verified, recorded_digest=recorded, digest=digest)


def _stable(ff: control.StateSpace, where: str) -> control.StateSpace:
    if ff.nstates and np.abs(np.linalg.eigvals(ff.A)).max() >= 1:
        raise ValueError(f"{where} is unstable (|pole| = {np.abs(np.linalg.eigvals(ff.A)).max():.6g} >= 1)")
    return ff


POLE_FREQUENCY_TOLERANCE = 1e-6
"""Relative agreement required between the recorded and the recomputed H_fb pole frequencies:
the file stores ``repr`` floats, so an unedited file agrees to rounding (~1e-15)."""


def pole_frequencies_hz(system: control.StateSpace, ts: float) -> list:
    """|ln(p)| / (2 pi ts) of every pole p of the discrete ``system`` with |p| > 1e-9, sorted (Hz):
    the continuous-time frequencies the poles stand for at the sample time ``ts`` (s)."""
    p = np.linalg.eigvals(np.asarray(system.A, dtype=float)) if system.nstates else np.array([])
    p = p[np.abs(p) > 1e-9].astype(complex)
    return sorted(float(v) for v in np.abs(np.log(p)) / (2 * np.pi * ts))


def _warn_older_version(version: int, ts: float, has_poles: bool, source: str) -> None:
    """Warn, in one line, that the file ``source`` (format ``version`` < 6) records no digest of
    its matrices (an edit after design cannot be detected) and, unless ``has_poles``, no H_fb
    pole frequencies (its sample time ``ts``, s, cannot be checked against its matrices)."""
    what = ("no matrices_sha256, so an edit of its matrices after design cannot be detected" if has_poles else
            f"no feedback_pole_frequencies_hz, so its sample_time {ts:g} s cannot be checked against its "
            "matrices, and no matrices_sha256, so an edit of its matrices after design cannot be detected")
    warnings.warn(f"{source}: controller file version {version} records {what} (re-running "
                  "`elastic-hinf design` writes a file that can be checked)", UserWarning, stacklevel=3)


MATRIX_KEYS = ("A", "B", "C", "D")


def _matrices_of(doc: dict) -> dict:
    """Every matrix of the controller-file document ``doc``, entries as floats, by place: per joint
    ``feedback`` and ``feedforward`` (when present), then the file's ``feedforward`` and
    ``cross_feedback`` (when present)."""
    def floats(system):
        return {k: [[float(x) for x in row] for row in system[k]] for k in MATRIX_KEYS}

    joints = [{name: floats(j[name]) for name in ("feedback", "feedforward") if name in j}
              for j in doc["joints"]]
    return {"joints": joints, **{name: floats(doc[name]) for name in ("feedforward", "cross_feedback")
                                 if name in doc}}


def matrices_digest(doc: dict) -> str:
    """The SHA-256 digest (hexadecimal) of every matrix entry of the controller-file document
    ``doc`` (a dict as :func:`save_controllers` writes it, its matrices already checked).

    The digest is over a canonical serialization: the JSON text of the matrices (:func:`_matrices_of`)
    with sorted keys, no spaces and every entry as a float written by ``repr`` (the shortest string
    that reads back as the same double), so a file that was read and written again, or whose
    integers were written as such (``1`` for ``1.0``), has the same digest, and a change of any entry
    by one unit in the last place changes it."""
    text = json.dumps(_matrices_of(doc), sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode("ascii")).hexdigest()


def _check_digest_text(value, where: str) -> str:
    """``value`` as a SHA-256 digest: 64 lowercase hexadecimal digits (``ValueError`` naming
    ``where`` otherwise)."""
    if not isinstance(value, str) or len(value) != 64 or set(value) - set("0123456789abcdef"):
        raise ValueError(f"{where} must be a SHA-256 digest (64 lowercase hexadecimal digits), got {value!r}")
    return value


def check_digest(cf: ControllerFile, source, allow_edited: bool = False) -> None:
    """Refuse (``ValueError``, one line naming ``source``) the loaded controller file ``cf`` whose
    matrices no longer match the digest it records, unless ``allow_edited`` (``--allow-edited``),
    which warns instead (``UserWarning``, one line). A file that records no digest (older than
    version 6) warned when it was loaded and passes."""
    if cf.recorded_digest is None or cf.recorded_digest == cf.digest:
        return
    what = (f"{source}: its matrices were edited after design (their SHA-256 digest is {cf.digest[:12]}..., "
            f"the file records {cf.recorded_digest[:12]}...)")
    if not allow_edited:
        raise ValueError(f"{what}; re-run `elastic-hinf design`, or add --allow-edited to use the edited "
                         "matrices (the closed loop and the physical ranges are still checked)")
    warnings.warn(f"--allow-edited: {what}; what design verified does not hold for them (the closed loop "
                  "and the physical ranges were checked)", UserWarning, stacklevel=2)


def nominal_closed_loop_poles(feedback, model: control.StateSpace, ts: float, cross=None) -> np.ndarray:
    """The poles of the nominal discrete closed loop: the continuous n x n ``model`` (the
    compensated arm linearized at the nominal configuration, u in rad/s^2 to theta in rad) sampled
    with a zero-order hold at ``ts`` (s), in negative feedback with K = diag(``feedback``) (the
    discrete SISO H_fb,j) plus the discrete n x n ``cross`` feedback (None: none)."""
    from design.control.discretize import zoh

    n = len(feedback)
    k = control.append(*[control.ss(h) for h in feedback])
    if cross is not None:
        k = control.parallel(k, control.ss(cross))
    gd = zoh(control.ss(model), ts)
    return np.linalg.eigvals(np.asarray(control.feedback(gd * k, np.eye(n)).A, dtype=float))


def verified_record(spec: dict, configurations, margins, met: bool, poles) -> dict:
    """The ``verified`` object of a controller file: the design spec ``spec`` (its JSON object),
    the identified ``configurations`` (rad, one row per configuration), ``margins`` (per
    configuration, per joint: a :class:`design.analysis.margins.Margins` or its dict), whether
    every target was ``met`` and the nominal closed-loop ``poles`` (complex, as [real, imaginary]
    pairs)."""
    rows = [[m if isinstance(m, dict) else m.to_dict() for m in row] for row in margins]
    return _check_verified({
        "spec": spec,
        "configurations": np.asarray(configurations, dtype=float).tolist(),
        "margins": rows,
        "nominal_closed_loop_poles": [[float(p.real), float(p.imag)] for p in np.asarray(poles, complex)],
        "met": bool(met),
    }, "verified record")


VERIFIED_KEYS = ("spec", "configurations", "margins", "nominal_closed_loop_poles", "met")


def _check_verified(value, where: str) -> dict:
    """``value`` as the JSON-compatible ``verified`` object (``ValueError`` naming ``where`` unless
    it has exactly the keys :data:`VERIFIED_KEYS`, a spec object, lists of configurations and of
    margin rows, [real, imaginary] pole pairs and a boolean ``met``)."""
    if not isinstance(value, dict) or set(value) != set(VERIFIED_KEYS):
        got = sorted(value) if isinstance(value, dict) else type(value).__name__
        raise ValueError(f"{where} must be an object with the keys {list(VERIFIED_KEYS)}, got {got}")
    poles = value["nominal_closed_loop_poles"]
    if not isinstance(poles, list) or not all(
            isinstance(p, list) and len(p) == 2 and all(
                not isinstance(x, bool) and isinstance(x, (int, float)) and math.isfinite(x) for x in p)
            for p in poles):
        raise ValueError(f"{where}.nominal_closed_loop_poles must list [real, imaginary] pairs of finite "
                         "numbers")
    if not isinstance(value["spec"], dict):
        raise ValueError(f"{where}.spec must be an object (a design spec)")
    for name in ("configurations", "margins"):
        if not isinstance(value[name], list):
            raise ValueError(f"{where}.{name} must be a list")
    if not isinstance(value["met"], bool):
        raise ValueError(f"{where}.met must be true or false, got {value['met']!r}")
    return _jsonable(value, where)


def _check_pole_frequencies(recorded, joints, ts: float, source: str, edited: bool = False) -> None:
    """``ValueError`` naming ``source`` unless the ``recorded`` H_fb pole frequencies (Hz, per
    joint) are those of ``joints``' H_fb at the sample time ``ts`` (s): the sample time was edited
    away from the matrices', or, when ``edited`` (the matrices no longer match the digest), the
    poles of the matrices were edited, which no flag accepts (their sample time could not be
    checked)."""
    where = f"{source}: feedback_pole_frequencies_hz"
    if not isinstance(recorded, list) or len(recorded) != len(joints):
        raise ValueError(f"{where} must be a list of {len(joints)} lists (one per joint)")
    for i, (rec, j) in enumerate(zip(recorded, joints, strict=True)):
        ours = pole_frequencies_hz(j.feedback, ts)
        ok_type = isinstance(rec, list) and all(
            not isinstance(v, bool) and isinstance(v, (int, float)) and math.isfinite(v) for v in rec)
        if not ok_type or len(rec) != len(ours):
            raise ValueError(f"{where}[{i}] must list the {len(ours)} pole frequencies of joint {i}'s "
                             "H_fb (Hz)")
        if not np.allclose(ours, rec, rtol=POLE_FREQUENCY_TOLERANCE, atol=0.0):
            k = int(np.argmax(np.abs(np.subtract(ours, rec)) / np.maximum(np.abs(rec), 1e-300)))
            if edited:
                raise ValueError(
                    f"{source}: joint {i + 1}'s H_fb pole recorded at {rec[k]:.6g} Hz is at "
                    f"{ours[k]:.6g} Hz: its matrices were edited after design (they no longer match "
                    "matrices_sha256), and an H_fb whose poles moved leaves its sample time unchecked; "
                    "re-run `elastic-hinf design`")
            raise ValueError(
                f"{source}: sample_time {ts:g} s disagrees with the matrices: joint {i}'s H_fb pole "
                f"recorded at {rec[k]:.6g} Hz is at {ours[k]:.6g} Hz with this sample time (was the "
                "sample time edited? the matrices were designed for another one)")
