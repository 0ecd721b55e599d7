"""The written specification a feedback design is tuned and verified against.

The vocabulary is MATLAB ``systune``'s, since control engineers know it: requirements are
*tuning goals* enforced over an array of models, one per identified configuration.

- ``margins`` (``TuningGoal.Margins``): at the nominal configuration, Table I of the paper as
  lower/upper bounds (phase margin, crossover, gain margin, delay margin, max |S_y|, max |T_y|);
  at every configuration, a balanced disk margin (skew 0) ``alpha = 1 / max|S_y - 1/2|``. A disk
  margin of 1 tolerates gain changes of +/-9.5 dB and phase changes of +/-53 deg together.
- ``poles`` (``TuningGoal.Poles``): every pole of the decentralized MIMO loop whose frequency is
  above ``decay_above_hz`` decays at least at ``min_decay_rate`` (1/s), at every configuration;
  the MIMO loop must be stable. ``soft_decay_rate`` is a soft goal on the same poles (systune's
  soft requirements): once the search meets every hard goal, one more stage seeks the bound
  raised to it, and its design is kept when it meets every target there. The verification and
  the exit status know only ``min_decay_rate``.
- ``step_rejection`` (``TuningGoal.StepRejection``): the response of each motor angle to a step at
  its own plant input (the compensator's acceleration input, i.e. an input torque disturbance
  through M_hat^-1) settles within ``band`` of its peak in ``settling_time_s``, on the sampled
  nominal loop.
- ``spread`` (``TuningGoal.Sensitivity`` over a model array): the MIMO loop at the nominal
  configuration stays stable, with sigma_max(S) and sigma_max(T) of eqs (28)-(31)'s feedback part,
  S = (I + G H_fb)^-1, T = I - S, under their bounds, for the arm with an unknown tip payload up
  to ``payload_kg`` and its flexible parameters off by ``parameter_spread`` (Section V-A): the
  corner models of :func:`design.analysis.spread.spread_corners`, built from the arm by
  :func:`diagrams.design_inputs.spread_models`.
- the cross payload goal (soft, of a coupled H_fb only): the factor by which the link-mode cross
  terms raise each joint's tracking error, in experiment 1's band, on the arm carrying an
  unmodeled ``tracking_payload_kg`` (:mod:`design.analysis.payload_tracking`), at most
  ``soft_cross_payload_ratio``. The search seeks it by a descent from the coupled design that
  meets the hard goals, and stops where a step cannot keep them; the exit status does not know it.

The defaults are the paper's Table I (PM >= 65 deg, crossover >= 20 Hz, GM >= 8 dB, delay margin
>= 1.5 samples, max|S_y| <= 5 dB, max|T_y| <= 0.5 dB, rounded from the values of both joints), a
disk margin of 1, poles above 1 Hz decaying at 2 1/s (2.5 1/s sought as a soft goal: the link mode's
5 % settling ln(20) / 2.5 = 1.2 s against 1.5 s, which Fig. 9's load drop follows; docs/design.md,
"Soft decay goal"), a 0.5 s (5 %) step rejection, and the
spread item off (``payload_kg = 0`` and ``parameter_spread = 0``), with Table II's preview
H-infinity peaks, 7.02 dB and 8.46 dB, as its bounds. :meth:`DesignSpec.with_spread_item` (and
``elastic-hinf spec --spread``) turns it on at the Section V-A spread, 3 kg and +/-30 %. It is off
by default because of what it costs, measured in docs/design.md ("Spread item"): the load drop
with 1 kg kept on settles in 2.84 s instead of 1.98 s on the built-in arm, and sampled arms
take 2-4x longer to design (one of eight missed its settling time by 8 ms). A spec file is the
JSON of :meth:`DesignSpec.to_dict`; a file may give only the values it changes. The cross
payload goal is on by default, with the paper's unmodeled 1 kg (Section IV-B2;
``paper.UNMODELED_PAYLOAD_KG``) and a ratio of 1.5: on the fresh sampled arms of docs/design.md
("Payload tracking goal") it cut joint 1's experiment-1 error with that payload from a median
6.05x to 1.40x of the inversion-based loop's, every hard target kept, for 1.35x the design time
(1.76x on six acceptance arms of seed 2016). :meth:`DesignSpec.without_payload_goal` (and
``elastic-hinf spec --no-payload-goal``) turns it off: the design of the hard goals alone.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path

from design import paper
from design.json_file import known_version, read_json

FORMAT = "elastic-hinf/design-spec"

_BOUNDS = {
    # name: (kind, comparison, unit) ; ">=" means the measured value must be at least the bound
    "phase_margin_deg": ("nominal", ">=", "deg"),
    "crossover_hz": ("nominal", ">=", "Hz"),
    "gain_margin_db": ("nominal", ">=", "dB"),
    "delay_margin_samples": ("nominal", ">=", "samples"),
    "max_sensitivity_db": ("nominal", "<=", "dB"),
    "max_complementary_db": ("nominal", "<=", "dB"),
    "disk_margin": ("every configuration", ">=", ""),
    "min_decay_rate": ("every configuration", ">=", "1/s"),
    "settling_time_s": ("nominal", "<=", "s"),
    "max_sensitivity_spread_db": ("spread models", "<=", "dB"),
    "max_complementary_spread_db": ("spread models", "<=", "dB"),
}


def _finite(name: str, value, lower: float | None = None, strict: bool = False) -> float:
    """One validator for every number of the spec: finite, and above ``lower`` if given."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise TypeError(f"design spec: {name} must be a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise ValueError(f"design spec: {name} must be finite, got {value!r}")
    if lower is not None and (v <= lower if strict else v < lower):
        raise ValueError(f"design spec: {name} must be {'>' if strict else '>='} {lower}, got {value!r}")
    return v


@dataclass(frozen=True)
class DesignSpec:
    """Tuning goals of one joint's feedback (the same for every joint); see the module docstring.

    Attributes
    ----------
    phase_margin_deg, crossover_hz, gain_margin_db, delay_margin_samples : float
        Lower bounds at the nominal configuration (deg, Hz, dB, samples of Ts). The phase and
        delay margins are minima over every gain crossover; the crossover is the last one.
    max_sensitivity_db, max_complementary_db : float
        Upper bounds of max|S_y| and max|T_y| at the nominal configuration, dB.
    disk_margin : float
        Lower bound of the balanced disk margin of each joint's loop at every configuration.
    min_decay_rate : float
        Lower bound (1/s) of -Re(s) of every MIMO closed-loop pole above ``decay_above_hz``, at
        every configuration (s = ln(z)/Ts).
    soft_decay_rate : float
        Decay rate (1/s) the search seeks for the same poles once every hard goal is met; a
        value at or below ``min_decay_rate`` turns the soft goal off.
    decay_above_hz : float
        Poles slower than this (rad/s / 2 pi, Hz) are exempt (integral action, rigid modes).
    settling_time_s : float
        Step input-disturbance settling time bound, s.
    settling_band : float
        Relative band of the settling time (0.05 = 5 % of the peak).
    payload_kg : float
        Heaviest tip payload the spread item covers, kg: the whole payload, from the arm's own up
        (as the Section V-A sampler's).
    parameter_spread : float
        Relative spread of the flexible parameters K, F_v, F_vm the spread item covers.
    max_sensitivity_spread_db, max_complementary_spread_db : float
        Upper bounds of sigma_max(S) and sigma_max(T) of the MIMO loop on every spread model, dB.
    tracking_payload_kg : float
        Unmodeled tip payload of the cross payload goal, kg, added to the arm's own; 0 turns the
        goal off.
    soft_cross_payload_ratio : float
        The cross payload goal's bound on r_i (dimensionless, > 0): how much the cross terms of a
        coupled H_fb may raise joint i's payload error (:mod:`design.analysis.payload_tracking`).
    """

    phase_margin_deg: float = 65.0
    crossover_hz: float = 20.0
    gain_margin_db: float = 8.0
    delay_margin_samples: float = 1.5
    max_sensitivity_db: float = 5.0
    max_complementary_db: float = 0.5
    disk_margin: float = 1.0
    min_decay_rate: float = 2.0
    soft_decay_rate: float = 2.5
    decay_above_hz: float = 1.0
    settling_time_s: float = 0.5
    settling_band: float = 0.05
    payload_kg: float = 0.0
    parameter_spread: float = 0.0
    max_sensitivity_spread_db: float = paper.TABLE_II["preview_hinf"]["S_max_db"]
    max_complementary_spread_db: float = paper.TABLE_II["preview_hinf"]["T_max_db"]
    tracking_payload_kg: float = paper.UNMODELED_PAYLOAD_KG
    soft_cross_payload_ratio: float = 1.5

    def __post_init__(self):
        for f in fields(self):
            name = f.name
            if name in ("max_sensitivity_db", "max_complementary_db", "gain_margin_db",
                        "max_sensitivity_spread_db", "max_complementary_spread_db"):
                _finite(name, getattr(self, name))
            elif name == "soft_cross_payload_ratio":
                _finite(name, getattr(self, name), 0.0, strict=True)
            elif name in ("settling_band", "parameter_spread"):
                v = _finite(name, getattr(self, name), 0.0, strict=name == "settling_band")
                if v >= 1:
                    raise ValueError(f"design spec: {name} must be < 1, got {v}")
            else:
                _finite(name, getattr(self, name), 0.0)
        if not self.phase_margin_deg < 180:
            raise ValueError(f"design spec: phase_margin_deg must be < 180, got {self.phase_margin_deg}")
        if not self.disk_margin < 2:
            raise ValueError(f"design spec: disk_margin must be < 2 (alpha >= 2 is unreachable), "
                             f"got {self.disk_margin}")

    @property
    def has_soft_decay(self) -> bool:
        """The search seeks ``soft_decay_rate`` first (it is above ``min_decay_rate``)."""
        return self.soft_decay_rate > self.min_decay_rate

    @property
    def has_cross_payload_goal(self) -> bool:
        """The cross payload goal is on (``tracking_payload_kg`` above 0)."""
        return self.tracking_payload_kg > 0

    def with_payload_goal(self) -> DesignSpec:
        """This spec with the cross payload goal on for the paper's unmodeled payload of Section
        IV-B2 (``paper.UNMODELED_PAYLOAD_KG``, 1 kg; the default)."""
        return replace(self, tracking_payload_kg=float(paper.UNMODELED_PAYLOAD_KG))

    def without_payload_goal(self) -> DesignSpec:
        """This spec with the cross payload goal off (``tracking_payload_kg = 0``)."""
        return replace(self, tracking_payload_kg=0.0)

    def with_spread_item(self) -> DesignSpec:
        """This spec with the spread item on at the Section V-A spread: the whole tip payload up to
        3 kg and K, F_v, F_vm within +/-30 % (``paper.UNCERTAINTY``)."""
        return replace(self, payload_kg=float(paper.UNCERTAINTY["payload_kg"][1]),
                       parameter_spread=float(paper.UNCERTAINTY["flexible"]))

    @property
    def has_spread(self) -> bool:
        """The spread item is on: a payload or a parameter spread to cover."""
        return self.payload_kg > 0 or self.parameter_spread > 0

    @staticmethod
    def goal(name: str) -> tuple[str, str, str]:
        """(where it applies, comparison, unit) of bound ``name``."""
        return _BOUNDS[name]

    @staticmethod
    def bound_names() -> tuple[str, ...]:
        """Names of the bounds, in report order."""
        return tuple(_BOUNDS)

    def to_dict(self) -> dict:
        """The spec file's JSON object."""
        return {"format": FORMAT, "version": 1, **asdict(self)}

    @classmethod
    def from_dict(cls, d: dict, source: str = "design spec") -> DesignSpec:
        """Spec from a JSON object; missing values keep their defaults, unknown keys raise."""
        if not isinstance(d, dict):
            raise TypeError(f"{source}: must be a JSON object, got {type(d).__name__}")
        d = dict(d)
        fmt = d.pop("format", FORMAT)
        version = d.pop("version", 1)
        if fmt != FORMAT or not known_version(version, (1,)):
            raise ValueError(f"{source}: expected format {FORMAT!r} version 1, "
                             f"got {fmt!r} version {version!r}")
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(d) - names)
        if unknown:
            raise ValueError(f"{source}: unknown keys {unknown}; valid keys are {sorted(names)}")
        return cls(**d)

    def save(self, path) -> None:
        """Write the spec file (JSON)."""
        Path(path).write_text(json.dumps(self.to_dict(), indent=2) + "\n")

    @classmethod
    def load(cls, path) -> DesignSpec:
        """Read a spec file written by :meth:`save` or by hand."""
        path = Path(path)
        return cls.from_dict(read_json(path, invalid="{where}: not valid JSON: {err}"), source=str(path))
