"""The scenario of a run: one typed, validated object holding every default of the 2-joint study.

:class:`Scenario` is what ``elastic-hinf reproduce`` runs: the sample time, the anticipation
horizon Na, the identification configurations, the campaign and Monte Carlo sizes, the seed, the
design structure and the three experiments (:class:`Experiments`). Its dataclass defaults are the
only home of these values; the builders (:mod:`diagrams.reproduce`, :mod:`diagrams.experiments`,
:mod:`diagrams.monte_carlo.studies`, the identification and model defaults) read them from here.
Numbers quoted from the paper stay in :mod:`design.paper` and are referenced, not copied.

``elastic-hinf scenario --out scenario.json`` writes the default scenario; ``elastic-hinf reproduce
--scenario scenario.json`` runs an edited one. :meth:`Scenario.load` / :meth:`Scenario.from_dict`
validate every value (one private validator per kind of value, each naming the value's key path in
its message) and refuse unknown keys; missing keys keep their defaults.

All quantities are SI: times in s, angles in rad, frequencies in Hz, masses in kg.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field, fields, is_dataclass, replace
from pathlib import Path

import numpy as np

from design import paper
from design.analysis.spec import DesignSpec
from design.control.law import STRUCTURES, check_anticipation
from design.identification.excitation import ExcitationPlan
from design.json_file import known_version, read_json
from design.sample_time import check_period
from systems.references import LinkMotion, SinusoidSegment, hold

FORMAT = "elastic-hinf/scenario"
VERSION = 2
VERSIONS = (1, 2)
"""Scenario file versions read: version 2 added ``spec``; a version 1 file (no ``spec``) runs the
default spec, as it did."""

_H = math.pi / 2


# ---------------------------------------------------------------------------------------------
# validators: one per kind of value, each taking the value's name (its key path in the file)


def _number(name: str, value) -> float:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)) \
            or not math.isfinite(value):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    return float(value)


def _positive(name: str, value) -> float:
    """A finite number > 0."""
    x = _number(name, value)
    if x <= 0:
        raise ValueError(f"{name} must be > 0, got {value!r}")
    return x


def _nonnegative(name: str, value) -> float:
    """A finite number >= 0."""
    x = _number(name, value)
    if x < 0:
        raise ValueError(f"{name} must be >= 0, got {value!r}")
    return x


def _count(name: str, value, minimum: int) -> int:
    """An integer >= ``minimum`` (a bool or a float is not one)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def _flag(name: str, value) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name} must be true or false, got {value!r}")
    return bool(value)


def _choice(name: str, value, choices) -> str:
    if value not in choices:
        raise ValueError(f"{name} must be one of {list(choices)}, got {value!r}")
    return value


def _vector(name: str, value, n: int | None) -> tuple[float, ...]:
    """A sequence of ``n`` finite numbers (any length >= 1 if ``n`` is None)."""
    if isinstance(value, (str, bytes, dict)) or not hasattr(value, "__len__"):
        raise ValueError(f"{name} must be a list of numbers, got {value!r}")
    if len(value) == 0 or (n is not None and len(value) != n):
        want = "at least 1" if n is None else str(n)
        raise ValueError(f"{name} must have {want} entries (one per joint), got {len(value)}")
    return tuple(_number(f"{name}[{i}]", v) for i, v in enumerate(value))


def _configurations(name: str, value, n: int | None) -> tuple[tuple[float, ...], ...]:
    """A non-empty list of configurations, each ``n`` angles (rad; ``n`` from the first row if None)."""
    if isinstance(value, (str, bytes, dict)) or not hasattr(value, "__len__") or len(value) == 0:
        raise ValueError(f"{name} must be a non-empty list of configurations (lists of angles, rad), "
                         f"got {value!r}")
    first = _vector(f"{name}[0]", value[0], n)
    return (first,) + tuple(_vector(f"{name}[{k}]", q, len(first)) for k, q in enumerate(value) if k > 0)


def _window(name: str, value) -> tuple[float, float]:
    """A time window (t0, t1), s, 0 <= t0 < t1."""
    t0, t1 = _vector(name, value, 2)
    if not 0 <= t0 < t1:
        raise ValueError(f"{name} must be a window [t0, t1] with 0 <= t0 < t1 s, got {list(value)}")
    return t0, t1


def _rows(name: str, value, n_rows: int | None) -> tuple[int, ...] | None:
    """Distinct row indices into a table of ``n_rows`` rows (any if None), row 0 first; None keeps
    every row."""
    if value is None:
        return None
    if isinstance(value, (str, bytes, dict)) or not hasattr(value, "__len__") or len(value) == 0:
        raise ValueError(f"{name} must be null (every row) or a non-empty list of row indices, got {value!r}")
    rows = tuple(_count(f"{name}[{i}]", r, 0) for i, r in enumerate(value))
    if n_rows is not None and max(rows) >= n_rows:
        raise ValueError(f"{name} refers to row {max(rows)}, there are {n_rows} configurations")
    if len(set(rows)) != len(rows) or rows[0] != 0:
        raise ValueError(f"{name} must be distinct rows starting with the nominal row 0, got {list(rows)}")
    return rows


def _segment(name: str, value, n: int) -> SinusoidSegment:
    """A :class:`~systems.references.SinusoidSegment` from itself or its JSON object."""
    if isinstance(value, SinusoidSegment):
        value = _plain(value)
    _known_keys(name, value, SinusoidSegment)
    missing = sorted({f.name for f in fields(SinusoidSegment)} - set(value))
    if missing:
        raise ValueError(f"{name}: missing keys {missing}")
    duration = _positive(f"{name}.duration", value["duration"])
    ramp = _positive(f"{name}.ramp", value["ramp"])
    if 2 * ramp > duration:
        raise ValueError(f"{name}.ramp must be at most {name}.duration / 2 = {duration / 2} s, got {ramp}")
    return SinusoidSegment(_vector(f"{name}.amplitudes", value["amplitudes"], n),
                           _positive(f"{name}.frequency_hz", value["frequency_hz"]),
                           _nonnegative(f"{name}.start", value["start"]), duration, ramp)


def _known_keys(name: str, d, cls) -> None:
    """``TypeError`` unless ``d`` is a JSON object, ``ValueError`` naming an unknown key of ``cls``."""
    if not isinstance(d, dict):
        raise TypeError(f"{name} must be a JSON object, got {type(d).__name__}")
    names = [f.name for f in fields(cls)]
    for key in d:
        if key not in names:
            where = f"{name}: " if name else ""
            raise ValueError(f"{where}unknown key {key!r}; valid keys are {names}")


def _plain(value):
    """JSON-ready copy: dataclasses as dicts, tuples as lists."""
    if is_dataclass(value):
        return {f.name: _plain(getattr(value, f.name)) for f in fields(value)}
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, tuple | list):
        return [_plain(v) for v in value]
    return value



def _spec(name: str, value) -> DesignSpec:
    """A :class:`~design.analysis.spec.DesignSpec` from itself or its JSON object (a spec file's,
    its ``format`` and ``version`` optional); errors name ``name``."""
    if isinstance(value, DesignSpec):
        return value
    if not isinstance(value, dict):
        raise TypeError(f"{name} must be a design spec JSON object, got {type(value).__name__}")
    return DesignSpec.from_dict(value, source=name)


def _set(obj, name: str, value) -> None:
    object.__setattr__(obj, name, value)


def _build(cls, d, name: str, base=None):
    """``cls`` from a JSON object ``d``: unknown keys refused, missing keys taken from ``base`` (by
    default ``cls()``), nested objects (:data:`_NESTED`) built the same way on ``base``'s."""
    if isinstance(d, cls):
        return d
    _known_keys(name, d, cls)
    base = cls() if base is None else base
    kwargs = {f.name: getattr(base, f.name) for f in fields(cls)}
    for key, value in d.items():
        nested = _NESTED.get((cls.__name__, key))
        child = key if cls is Scenario else f"{name}.{key}"
        kwargs[key] = _build(nested, value, child, kwargs[key]) if nested is not None else value
    try:
        return cls(**kwargs)
    except ValueError as err:
        if cls is Sizes and name != "sizes":  # its checks name the full study's sizes
            raise ValueError(str(err).replace("sizes.", f"{name}.", 1)) from None
        raise


# ---------------------------------------------------------------------------------------------
# the experiments


@dataclass(frozen=True)
class TrackingExperiment:
    """Experiment 1 (Figs 7-8): q_d(t) = q_0 + windowed sinusoids, both joints at once.

    Attributes
    ----------
    segments : tuple of SinusoidSegment
        The sinusoids (amplitudes rad per joint, frequency Hz, start s, duration s, window edge s):
        the low-frequency part (1.0, 0.5) rad at 0.2 Hz on [1, 11] s with 1.5 s edges (2 periods;
        1 rad on j1 moves the tip 1.35 m vertically), and the high-frequency part (0.05, 0.05) rad
        at 2 Hz on [11.5, 14.5] s with 0.5 s edges. In a file, a list of objects with the keys of
        :class:`~systems.references.SinusoidSegment`.
    parts : dict
        Part name -> time window (t0, t1) of the metrics, s; ``"all"`` (first start to last end)
        is added by :attr:`windows`.
    duration : float
        Simulated time, s.
    """

    segments: tuple = (
        SinusoidSegment((1.0, 0.5), 0.2, start=1.0, duration=10.0, ramp=1.5),
        SinusoidSegment((0.05, 0.05), 2.0, start=11.5, duration=3.0, ramp=0.5),
    )
    parts: dict = field(default_factory=lambda: {"low": (1.0, 11.0), "high": (11.5, 14.5)})
    duration: float = 15.0

    def __post_init__(self):
        name = "experiments.tracking"
        segs = self.segments
        if isinstance(segs, (str, bytes, dict)) or not hasattr(segs, "__len__"):
            raise ValueError(f"{name}.segments must be a list of sinusoid segments, got {segs!r}")
        _set(self, "segments", tuple(_segment(f"{name}.segments[{k}]", s, None) for k, s in enumerate(segs)))
        _set(self, "duration", _positive(f"{name}.duration", self.duration))
        parts = self.parts
        if not isinstance(parts, dict) or not parts or "all" in parts:
            raise ValueError(f"{name}.parts must be a non-empty object of named windows (not 'all', "
                             f"which spans them), got {parts!r}")
        parts = {str(k): _window(f"{name}.parts.{k}", w) for k, w in parts.items()}
        for k, (_, t1) in parts.items():
            if t1 > self.duration:
                raise ValueError(f"{name}.parts.{k} ends at {t1} s, after {name}.duration {self.duration} s")
        _set(self, "parts", parts)

    @property
    def windows(self) -> dict:
        """The metrics' windows: :attr:`parts` and ``"all"``, s."""
        w = list(self.parts.values())
        return dict(self.parts, all=(w[0][0], w[-1][1]))


@dataclass(frozen=True)
class LoadDropExperiment:
    """Experiment 2 (Fig. 9): hold q_0 with a load at the tip, released during the run.

    Attributes
    ----------
    mass : float
        The released tip load, kg (> 0).
    release_time : float
        Release instant, s.
    duration : float
        Simulated time, s.
    final_window : float
        The final displacement is the mean over the last ``final_window`` s of the record.
    """

    mass: float = 1.0
    release_time: float = 1.0
    duration: float = 5.0
    final_window: float = 0.2

    def __post_init__(self):
        name = "experiments.load_drop"
        _set(self, "mass", _positive(f"{name}.mass", self.mass))
        _set(self, "release_time", _nonnegative(f"{name}.release_time", self.release_time))
        _set(self, "duration", _positive(f"{name}.duration", self.duration))
        _set(self, "final_window", _positive(f"{name}.final_window", self.final_window))
        if self.release_time + self.final_window >= self.duration:
            raise ValueError(f"{name}: release_time + final_window must be below duration, got "
                             f"{self.release_time} + {self.final_window} >= {self.duration} s")


@dataclass(frozen=True)
class OutputStepExperiment:
    """Section V-C (Fig. 12): a step added to one *measured* motor angle while holding q_0.

    Attributes
    ----------
    time : float
        Step instant, s.
    amplitude : float
        Step height, rad (> 0).
    joint : int
        Index of the stepped joint, 0-based (1: joint 2).
    duration : float
        Simulated time, s.
    """

    time: float = 0.5
    amplitude: float = 0.1
    joint: int = 1
    duration: float = 2.5

    def __post_init__(self):
        name = "experiments.output_step"
        _set(self, "time", _nonnegative(f"{name}.time", self.time))
        _set(self, "amplitude", _positive(f"{name}.amplitude", self.amplitude))
        _set(self, "joint", _count(f"{name}.joint", self.joint, 0))
        _set(self, "duration", _positive(f"{name}.duration", self.duration))
        if self.time >= self.duration:
            raise ValueError(f"{name}.time {self.time} s must be below {name}.duration {self.duration} s")

    def step(self, n: int) -> tuple[float, np.ndarray]:
        """(time s, amplitude per joint rad) for an n-joint arm."""
        amp = np.zeros(n)
        amp[self.joint] = self.amplitude
        return self.time, amp


@dataclass(frozen=True)
class Experiments:
    """The closed-loop experiments of Sections IV-B2 and V-C, all from rest.

    Attributes
    ----------
    configuration : tuple of float
        q_0 of the three experiments, rad: the tracking motion's offset and the held pose.
    tracking : TrackingExperiment
        Experiment 1.
    load_drop : LoadDropExperiment
        Experiment 2.
    output_step : OutputStepExperiment
        The Section V-C output step.
    payload : float
        Tip payload of the perturbed case of experiments 1-2, kg, unknown to the controllers (the
        nominal case has none).
    settling_band : float
        Settling band of the load drop (fraction of the final displacement) and of the output step
        (fraction of the step), in (0, 1).
    """

    configuration: tuple = (0.0, 0.0)
    tracking: TrackingExperiment = field(default_factory=TrackingExperiment)
    load_drop: LoadDropExperiment = field(default_factory=LoadDropExperiment)
    output_step: OutputStepExperiment = field(default_factory=OutputStepExperiment)
    payload: float = paper.UNMODELED_PAYLOAD_KG
    settling_band: float = 0.05

    def __post_init__(self):
        name = "experiments"
        q0 = _vector(f"{name}.configuration", self.configuration, None)
        _set(self, "configuration", q0)
        for key, cls in (("tracking", TrackingExperiment), ("load_drop", LoadDropExperiment),
                         ("output_step", OutputStepExperiment)):
            _set(self, key, _build(cls, getattr(self, key), f"{name}.{key}"))
        counts = {len(seg.amplitudes) for seg in self.tracking.segments}
        if len(self.tracking.segments) > 1 and len(counts) == 1 and counts != {len(q0)}:
            # two segments or more agree with each other: the configuration is the odd one
            raise ValueError(f"{name}.configuration has {len(q0)} angles, but every "
                             f"{name}.tracking.segments[k].amplitudes has {counts.pop()} (one per joint): "
                             "the configuration must have one angle per joint")
        for k, seg in enumerate(self.tracking.segments):
            if len(seg.amplitudes) != len(q0):
                raise ValueError(f"{name}.tracking.segments[{k}].amplitudes must have {len(q0)} entries "
                                 f"(one per joint), got {len(seg.amplitudes)}")
        if self.output_step.joint >= len(q0):
            raise ValueError(f"{name}.output_step.joint must be below the {len(q0)} joints, "
                             f"got {self.output_step.joint}")
        _set(self, "payload", _nonnegative(f"{name}.payload", self.payload))
        band = _positive(f"{name}.settling_band", self.settling_band)
        if band >= 1:
            raise ValueError(f"{name}.settling_band must be below 1 (a fraction), got {band}")
        _set(self, "settling_band", band)

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.configuration)

    def tracking_motion(self) -> LinkMotion:
        """Experiment 1's desired link motion."""
        return LinkMotion(offset=self.configuration, segments=self.tracking.segments)

    def hold_motion(self) -> LinkMotion:
        """The held pose of experiments 2 and 3."""
        return hold(self.configuration)

    @property
    def shortest_duration(self) -> float:
        """The shortest simulated time of the three experiments, s."""
        return min(self.output_step.duration, self.tracking.duration, self.load_drop.duration)


# ---------------------------------------------------------------------------------------------
# the scenario


@dataclass(frozen=True)
class Sizes:
    """How much of the study runs.

    Attributes
    ----------
    configurations : tuple of int or None
        Rows of :attr:`Scenario.configurations` identified, the nominal row 0 first (None: all).
    realizations : int
        Multisine realizations per joint and configuration (>= 2).
    frequency_sets : int
        Monte Carlo parameter sets of Table II (frequency domain, >= 1).
    time_sets : int
        Monte Carlo parameter sets of Figs 11-12 (nonlinear simulations, >= 1).
    """

    configurations: tuple | None
    realizations: int
    frequency_sets: int
    time_sets: int

    def __post_init__(self):
        name = "sizes"
        if self.configurations is not None:
            _set(self, "configurations", _rows(f"{name}.configurations", self.configurations, None))
        _set(self, "realizations", _count(f"{name}.realizations", self.realizations, 2))
        _set(self, "frequency_sets", _count(f"{name}.frequency_sets", self.frequency_sets, 1))
        _set(self, "time_sets", _count(f"{name}.time_sets", self.time_sets, 1))


@dataclass(frozen=True)
class Scenario:
    """Everything a run of the study depends on; the single home of the 2-joint defaults.

    Attributes
    ----------
    sample_time : float
        Ts of the identification and the controllers, s (> 0; default
        :data:`design.paper.SAMPLE_TIME`, 4 ms).
    anticipation : int
        Na, samples (0 to :data:`design.paper.MAX_ANTICIPATION`; default
        :data:`design.paper.ANTICIPATION`, 7).
    configurations : tuple of tuple of float
        Identification configurations q_0, rad, one row of n angles each (Section III-C-2). Row 0
        is the nominal configuration (G_0 of the identification and the design); the default is
        (0, 0), the four single-joint extremes (+/- pi/2) and the two both-extreme configurations
        with equal signs.
    periods : int
        Simulated multisine periods per identification experiment, the first discarded as
        transient (>= 2).
    seed : int
        Seed of the measurement noise, the multisine phases and the Monte Carlo sets (>= 0).
    quick : bool
        Run :attr:`quick_sizes` instead of :attr:`sizes` (CI, first looks); the report says so.
    sizes : Sizes
        The full study: every configuration, 6 realizations (the default ``n_realizations`` of
        :class:`~design.identification.excitation.ExcitationPlan`, read from there: its one home),
        100 frequency-domain and 20 time-domain Monte Carlo sets.
    quick_sizes : Sizes
        The quick study: configurations 0, 3, 4; 3 realizations; 20 + 4 sets.
    structure : {"coupled", "decentralized"}
        The preview H_ff of the design (``elastic-hinf design --structure``). With ``"coupled"``
        experiment 1 also runs the paper's per-joint H_ff on the same H_fb, for comparison.
    tradeoff : bool
        Also run the load drop against the margins (:mod:`diagrams.load_drop_tradeoff`): one more
        structured design per decay bound, 10-100 s each.
    spec : DesignSpec
        The spec the structured H_fb is tuned and verified against (``elastic-hinf design --spec``'s;
        default :class:`~design.analysis.spec.DesignSpec()`; in a file, the JSON object of a spec
        file, with only the values it changes if wished). With its spread item on
        (``elastic-hinf spec --spread``) the run designs for and verifies on the Section V-A corner
        models as well.
    experiments : Experiments
        Experiments 1-3: motions, load drop, output step, payload, settling band.
    """

    sample_time: float = paper.SAMPLE_TIME
    anticipation: int = paper.ANTICIPATION
    configurations: tuple = ((0.0, 0.0), (-_H, 0.0), (_H, 0.0), (0.0, -_H), (0.0, _H), (-_H, -_H), (_H, _H))
    periods: int = 2
    seed: int = 0
    quick: bool = False
    sizes: Sizes = field(default_factory=lambda: Sizes(None, ExcitationPlan.n_realizations, 100, 20))
    quick_sizes: Sizes = field(default_factory=lambda: Sizes((0, 3, 4), 3, 20, 4))
    structure: str = "coupled"
    tradeoff: bool = False
    spec: DesignSpec = field(default_factory=DesignSpec)
    experiments: Experiments = field(default_factory=Experiments)

    def __post_init__(self):
        _set(self, "sample_time", check_period("sample_time", self.sample_time))
        _set(self, "anticipation", check_anticipation(self.anticipation, "anticipation"))
        configurations = _configurations("configurations", self.configurations, None)
        _set(self, "configurations", configurations)
        _set(self, "periods", _count("periods", self.periods, 2))
        _set(self, "seed", _count("seed", self.seed, 0))
        _set(self, "quick", _flag("quick", self.quick))
        for key in ("sizes", "quick_sizes"):
            default = next(f for f in fields(self) if f.name == key).default_factory()
            sizes = _build(Sizes, getattr(self, key), key, default)
            _rows(f"{key}.configurations", sizes.configurations, len(configurations))
            _set(self, key, sizes)
        _set(self, "structure", _choice("structure", self.structure, STRUCTURES))
        _set(self, "tradeoff", _flag("tradeoff", self.tradeoff))
        _set(self, "spec", _spec("spec", self.spec))
        _set(self, "experiments", _build(Experiments, self.experiments, "experiments"))
        if self.experiments.n != self.n:
            raise ValueError(f"experiments.configuration has {self.experiments.n} joints, "
                             f"configurations {self.n}")

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.configurations[0])

    @property
    def active_sizes(self) -> Sizes:
        """:attr:`quick_sizes` if :attr:`quick`, else :attr:`sizes`."""
        return self.quick_sizes if self.quick else self.sizes

    @property
    def nominal_configuration(self) -> np.ndarray:
        """Row 0 of :attr:`configurations`, rad: G_0 of the identification and the design."""
        return np.array(self.configurations[0])

    @property
    def configuration_array(self) -> np.ndarray:
        """:attr:`configurations` as an array, configurations x n, rad."""
        return np.array(self.configurations)

    @property
    def identification_configurations(self) -> np.ndarray:
        """The configurations identified (the rows of :attr:`active_sizes`), configurations x n, rad."""
        rows = self.active_sizes.configurations
        c = self.configuration_array
        return c if rows is None else c[list(rows)]

    @property
    def realizations(self) -> int:
        return self.active_sizes.realizations

    @property
    def frequency_sets(self) -> int:
        return self.active_sizes.frequency_sets

    @property
    def time_sets(self) -> int:
        return self.active_sizes.time_sets

    def excitation_plan(self) -> ExcitationPlan:
        """The identification's multisine plan: Ts, the :attr:`active_sizes` realizations and the
        seed of this scenario, the rest (N_p, the band, the input RMS, F_ident, the priors)
        :class:`~design.identification.excitation.ExcitationPlan`'s defaults. ``reproduce`` runs it
        and its report describes it."""
        return ExcitationPlan(n_joints=self.n, sample_time=self.sample_time, n_realizations=self.realizations,
                              seed=self.seed)

    def with_time_sets(self, sets: int) -> Scenario:
        """The scenario with ``sets`` time-domain Monte Carlo sets in :attr:`active_sizes`."""
        key = "quick_sizes" if self.quick else "sizes"
        return replace(self, **{key: replace(self.active_sizes, time_sets=sets)})

    def to_dict(self) -> dict:
        """The scenario file's JSON object."""
        return {"format": FORMAT, "version": VERSION, **_plain(self)}

    @classmethod
    def from_dict(cls, d: dict, source: str = "scenario") -> Scenario:
        """Validated scenario from a JSON object: missing keys keep their defaults; an unknown key
        or a bad value raises ``ValueError`` naming its key path, prefixed by ``source``."""
        if not isinstance(d, dict):
            raise TypeError(f"{source}: must be a JSON object, got {type(d).__name__}")
        d = dict(d)
        fmt, version = d.pop("format", FORMAT), d.pop("version", VERSION)
        if fmt != FORMAT or not known_version(version, VERSIONS):
            versions = " or ".join(map(str, VERSIONS))
            raise ValueError(f"{source}: expected format {FORMAT!r} version {versions}, got {fmt!r} "
                             f"version {version!r}")
        if version == 1 and "spec" in d:
            raise ValueError(f"{source}: a version 1 scenario has no 'spec' (version 2 added it)")
        try:
            return _build(cls, d, "")
        except (ValueError, TypeError) as err:
            raise type(err)(f"{source}: {err}") from None

    def save(self, path) -> None:
        """Write the scenario file (JSON)."""
        Path(path).write_text(json.dumps(self.to_dict(), indent=2) + "\n")

    @classmethod
    def load(cls, path) -> Scenario:
        """Read and validate a scenario file written by :meth:`save` or by hand."""
        path = Path(path)
        return cls.from_dict(read_json(path, invalid="{where}: not valid JSON: {err}"), source=str(path))


_NESTED = {
    ("Scenario", "sizes"): Sizes,
    ("Scenario", "quick_sizes"): Sizes,
    ("Scenario", "experiments"): Experiments,
    ("Experiments", "tracking"): TrackingExperiment,
    ("Experiments", "load_drop"): LoadDropExperiment,
    ("Experiments", "output_step"): OutputStepExperiment,
}
"""(class, key) -> dataclass of the nested objects of a scenario file."""
