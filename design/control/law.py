"""The discrete Fig. 4 law every consumer runs: one typed object for designs and controller files.

    u = H_fb (theta_ref - theta) + H_ff theta_ahead,   theta_ref = z^-Na theta_ahead,

with H_fb = diag(H_fb,1, ..., H_fb,n) (decentralized feedback, as in the paper), plus, when the
law has one, an n x n cross feedback with a zero diagonal in parallel (the link-mode terms of
:mod:`design.control.cross_feedback`), and H_ff either diagonal (the paper's per-joint preview
feedforward, structure ``"decentralized"``) or one n x n system reading theta_ahead of every
joint (the coupling-aware design, structure ``"coupled"``).
All systems are discrete with dt = Ts (s); u is in the compensator's units (rad/s^2), theta in rad.
The closed loops (:mod:`diagrams.loops.preview`), the linear predictions and the controller file
read this object, and nothing else.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control
import numpy as np

from design import paper
from design.sample_time import check_period

STRUCTURES = ("decentralized", "coupled")
"""Feedforward structures: per-joint SISO H_ff (the paper's), or one n x n H_ff."""


def check_anticipation(value, name: str = "anticipation") -> int:
    """Na as an int: an integer in [0, :data:`design.paper.MAX_ANTICIPATION`] samples, else
    ``ValueError`` naming ``name`` (the one validator of Na)."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
        raise ValueError(f"{name} must be an integer >= 0 samples, got {value!r}")
    if value > paper.MAX_ANTICIPATION:
        raise ValueError(f"{name} {value} samples exceeds the largest accepted, {paper.MAX_ANTICIPATION} "
                         "(design.paper.MAX_ANTICIPATION)")
    return int(value)


def check_configuration(value, name: str, n: int) -> tuple:
    """A configuration as a tuple of ``n`` finite angles (rad), else ``ValueError`` naming
    ``name``."""
    try:
        q = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as err:
        raise ValueError(f"{name} must be {n} finite angles (rad), got {value!r}") from err
    if q.shape != (n,) or not np.all(np.isfinite(q)):
        raise ValueError(f"{name} must be {n} finite angles (rad), got {value!r}")
    return tuple(float(v) for v in q)


def check_discrete(system, name: str, ts: float, size: int) -> control.StateSpace:
    """``system`` if it is a finite discrete ``size`` x ``size`` control.StateSpace with dt =
    ``ts`` (s), else TypeError / ValueError naming ``name``."""
    if not isinstance(system, control.StateSpace):
        raise TypeError(f"{name} must be a control.StateSpace, got {type(system).__name__}")
    if system.ninputs != size or system.noutputs != size:
        raise ValueError(f"{name} must be {size} x {size}, got {system.noutputs} x {system.ninputs}")
    if not system.dt or system.dt is True or not math.isclose(float(system.dt), ts, rel_tol=1e-9):
        raise ValueError(f"{name} must be discrete with dt = {ts} s, got dt = {system.dt!r}")
    for k in "ABCD":
        if not np.all(np.isfinite(np.asarray(getattr(system, k), dtype=float))):
            raise ValueError(f"{name}.{k} has non-finite entries")
    return system


def block_diagonal(systems, ts: float) -> control.StateSpace:
    """diag(S_1, ..., S_n) of SISO discrete systems as one n x n system (dt = ``ts``)."""
    blocks = [control.ss(s.A, s.B, s.C, s.D, ts) for s in systems]
    return control.append(*blocks) if len(blocks) > 1 else blocks[0]


@dataclass(frozen=True)
class PreviewLaw:
    """Fig. 4's discrete controller (module docstring).

    Attributes
    ----------
    sample_time : float
        Ts, s.
    anticipation_samples : int
        Na, samples.
    feedback : tuple of control.StateSpace
        H_fb,i per joint, discrete SISO.
    feedforward : tuple of control.StateSpace or control.StateSpace
        H_ff,i per joint (discrete SISO) or one n x n discrete H_ff.
    nominal_configuration : tuple of float or None
        q_0 (rad), the configuration of G_0 the H_ff inverts (row 0 of the identified
        configurations); None when unknown, which the closed loops read as (0, ..., 0).
    cross_feedback : control.StateSpace or None
        The discrete n x n cross feedback from e to u (rad to rad/s^2) in parallel with the
        diagonal H_fb, or None (H_fb diagonal).
    """

    sample_time: float
    anticipation_samples: int
    feedback: tuple
    feedforward: object
    nominal_configuration: tuple | None = None
    cross_feedback: control.StateSpace | None = None

    def __post_init__(self):
        ts = check_period("PreviewLaw.sample_time", self.sample_time)
        check_anticipation(self.anticipation_samples, "PreviewLaw.anticipation_samples")
        fb = tuple(self.feedback)
        if not fb:
            raise ValueError("PreviewLaw.feedback needs one H_fb per joint, got none")
        for i, h in enumerate(fb):
            check_discrete(h, f"PreviewLaw.feedback[{i}]", ts, 1)
        if isinstance(self.feedforward, control.StateSpace):
            check_discrete(self.feedforward, "PreviewLaw.feedforward", ts, len(fb))
        else:
            ff = tuple(self.feedforward)
            if len(ff) != len(fb):
                raise ValueError(f"PreviewLaw: {len(fb)} H_fb but {len(ff)} H_ff")
            for i, h in enumerate(ff):
                check_discrete(h, f"PreviewLaw.feedforward[{i}]", ts, 1)
            object.__setattr__(self, "feedforward", ff)
        object.__setattr__(self, "feedback", fb)
        if self.nominal_configuration is not None:
            object.__setattr__(self, "nominal_configuration", check_configuration(
                self.nominal_configuration, "PreviewLaw.nominal_configuration", len(fb)))
        if self.cross_feedback is not None:
            check_discrete(self.cross_feedback, "PreviewLaw.cross_feedback", ts, len(fb))

    @classmethod
    def from_parts(cls, sample_time, anticipation_samples, joints, coupled=None,
                   nominal_configuration=None, cross_feedback=None) -> PreviewLaw:
        """The law of per-joint records with ``.feedback`` and ``.feedforward`` (a design's or a
        controller file's joints); ``coupled``, the n x n H_ff, replaces the per-joint ones;
        ``cross_feedback`` is the discrete n x n cross feedback or None."""
        ff = tuple(j.feedforward for j in joints) if coupled is None else coupled
        return cls(sample_time, anticipation_samples, tuple(j.feedback for j in joints), ff,
                   nominal_configuration, cross_feedback)

    @property
    def law(self) -> PreviewLaw:
        """The law itself: designs, controller files and laws all answer ``.law``."""
        return self

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.feedback)

    @property
    def structure(self) -> str:
        """``"decentralized"`` (per-joint H_ff) or ``"coupled"`` (one n x n H_ff)."""
        return "coupled" if isinstance(self.feedforward, control.StateSpace) else "decentralized"

    def feedback_system(self) -> control.StateSpace:
        """diag(H_fb,1, ..., H_fb,n), n x n, plus the cross feedback in parallel when there is one."""
        diag = block_diagonal(self.feedback, self.sample_time)
        return diag if self.cross_feedback is None else control.parallel(diag, self.cross_feedback)

    def feedforward_system(self) -> control.StateSpace:
        """H_ff as one n x n system (block diagonal for the decentralized structure)."""
        if self.structure == "coupled":
            return self.feedforward
        return block_diagonal(self.feedforward, self.sample_time)

    def feedforward_order(self) -> int:
        """Total number of H_ff states."""
        return self.feedforward_system().nstates

    def __reduce__(self):
        # python-control 0.10's StateSpace holds a lambda and does not pickle; worker processes
        # of the campaigns receive the matrices and rebuild the law
        ff, coupled = self.feedforward, self.structure == "coupled"
        fb = tuple(_arrays(h) for h in self.feedback)
        ff = _arrays(ff) if coupled else tuple(_arrays(h) for h in ff)
        cross = None if self.cross_feedback is None else _arrays(self.cross_feedback)
        return (_rebuild, (self.sample_time, self.anticipation_samples, fb, ff, coupled,
                           self.nominal_configuration, cross))


def _arrays(system: control.StateSpace) -> tuple:
    return tuple(np.array(getattr(system, k), dtype=float) for k in "ABCD")


def _rebuild(ts, na, feedback, feedforward, coupled, nominal_configuration, cross=None) -> PreviewLaw:
    ff = control.ss(*feedforward, ts) if coupled else tuple(control.ss(*m, ts) for m in feedforward)
    cross = None if cross is None else control.ss(*cross, ts)
    return PreviewLaw(ts, na, tuple(control.ss(*m, ts) for m in feedback), ff, nominal_configuration, cross)
