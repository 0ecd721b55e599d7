"""The identified model of Section III: fitted elastic parameters, FRF data, Delta_G and W_Delta.

This is the artifact the H-infinity design (Section IV) consumes: every design takes
``w_delta`` as it is. It bounds the spread of the per-configuration grey-box models and the
noise-subtracted FRF deviation (see :mod:`design.identification.uncertainty`; ``metadata["w_delta_source"]``
names the route). The FRF-based Delta_G of Section III-D and its own bound are kept as
diagnostics (``delta_g_frf``, ``w_delta_frf``).

It is saved as JSON with a ``format`` and ``version`` field; floats are written with ``repr``
precision, so :meth:`IdentifiedModel.load` gives back identical numbers (complex arrays are
stored as real and imaginary parts, state-space and transfer-function objects as their
matrices / coefficients). Version 1 files (written before the parametric route) still load: their
only bound is the Section III-D one, so ``w_delta`` and ``w_delta_frf`` are both that bound,
the parametric fields are None, ``metadata["w_delta_source"]`` is ``LEGACY_W_DELTA_SOURCE`` and
a warning tells the user to re-run ``elastic-hinf identify``.
"""

from __future__ import annotations

import json
import math
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import control
import numpy as np

from design.json_file import check_format, read_json
from design.sample_time import check_period

MODEL_FORMAT = "elastic-hinf/identified-model"
MODEL_VERSION = 2
W_DELTA_SOURCE = "parametric spread + noise-subtracted FRF deviation"
LEGACY_W_DELTA_SOURCE = "FRF-based Delta_G of Section III-D (model file version 1)"


def _not_a_number(value):
    """The first entry of the nested lists ``value`` that is not a JSON number (a bool, a string,
    null, an object), else None; ``np.array(.., dtype=float)`` would turn ``true`` and ``"1"`` into
    1.0."""
    stack = [value]
    while stack:
        v = stack.pop()
        if isinstance(v, (list, tuple)):
            stack.extend(v)
        elif isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, float, np.integer, np.floating)):
            return v
    return None


def _real_array(value, name, shape=None, ndim=None) -> np.ndarray:
    """``value`` as a read-only finite float array (of ``ndim`` dimensions / of ``shape`` when
    given); ``TypeError`` / ``ValueError`` naming the field ``IdentifiedModel.<name>``."""
    if isinstance(value, (list, tuple)):
        bad = _not_a_number(value)
        if bad is not None:
            raise TypeError(f"IdentifiedModel.{name} must hold numbers only, got {bad!r}")
    try:
        a = np.array(value, dtype=float)
    except (TypeError, ValueError) as err:
        raise TypeError(f"IdentifiedModel.{name} must be a real array, got {type(value).__name__}") from err
    if ndim is not None and a.ndim != ndim:
        raise ValueError(f"IdentifiedModel.{name} must have {ndim} dimensions, got shape {a.shape}")
    if shape is not None and a.shape != shape:
        raise ValueError(f"IdentifiedModel.{name} must have shape {shape}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"IdentifiedModel.{name} must be finite, got non-finite entries")
    a.setflags(write=False)
    return a


def _configurations(value, name) -> np.ndarray:
    """The (n_config, n) configurations, at least one of at least one joint."""
    cfg = _real_array(value, name, ndim=2)
    if cfg.shape[0] < 1 or cfg.shape[1] < 1:
        raise ValueError(f"IdentifiedModel.{name} must be (n_config >= 1, n >= 1), got {cfg.shape}")
    return cfg


_PARAMETER_VECTORS = ("stiffness", "link_friction", "motor_friction",
                      "stiffness_se", "link_friction_se", "motor_friction_se")
"""The per-joint parameter vectors (length n) and their standard errors."""


def _parameter_vector(value, name, n, positive=False) -> np.ndarray:
    """A per-joint parameter vector of length ``n``: > 0 (a stiffness, N m/rad) when
    ``positive``, else >= 0."""
    a = _real_array(value, name, shape=(n,))
    if positive and np.any(a <= 0):
        raise ValueError(f"IdentifiedModel.{name} must be > 0 (N m/rad), got {a.tolist()}")
    if np.any(a < 0):
        raise ValueError(f"IdentifiedModel.{name} must be >= 0, got {a.tolist()}")
    return a


def _frequency_grid(value, name, min_size) -> np.ndarray:
    """A grid of at least ``min_size`` positive, strictly increasing frequencies (Hz)."""
    f = _real_array(value, name, ndim=1)
    if f.size < min_size or np.any(f <= 0) or np.any(np.diff(f) <= 0):
        raise ValueError(f"IdentifiedModel.{name} must be positive and strictly increasing (Hz)")
    return f


def _complex_frf(value, name, shape) -> np.ndarray:
    """A finite complex FRF array of ``shape``, read-only."""
    frf = np.array(value, dtype=complex)
    if frf.shape != shape or not np.all(np.isfinite(frf)):
        raise ValueError(f"IdentifiedModel.{name} must be finite with shape {shape}, got {frf.shape}")
    frf.setflags(write=False)
    return frf


def _nonnegative_array(value, name, shape) -> np.ndarray:
    """A real array of ``shape`` with no negative entry (standard deviations, standard errors)."""
    a = _real_array(value, name, shape=shape)
    if np.any(a < 0):
        raise ValueError(f"IdentifiedModel.{name} must be >= 0")
    return a


def _configuration_parameters(value, name, shape) -> np.ndarray:
    """The (n_config, 3, n) [K, F_v, F_vm] per configuration: K > 0, frictions >= 0."""
    p = _real_array(value, name, shape=shape)
    for c, row in enumerate(p):
        if np.any(row[0] <= 0) or np.any(row[1:] < 0):
            raise ValueError(f"IdentifiedModel.{name}[{c}] = [K, F_v, F_vm] "
                             f"{row.tolist()} must have K > 0 and frictions >= 0")
    return p


def _frf_parts(real, imag, configurations, frequencies) -> np.ndarray:
    """frf_real + j frf_imag of a model file; ``ValueError`` naming the part whose shape is not
    (configurations, frequencies_hz, n, n) when the two differ (numpy's broadcast error named
    neither)."""
    parts = {"frf_real": _real_array(real, "frf_real"), "frf_imag": _real_array(imag, "frf_imag")}
    shapes = {name: a.shape for name, a in parts.items()}
    if shapes["frf_real"] != shapes["frf_imag"]:
        try:
            lead = (len(configurations), len(frequencies))
        except TypeError:
            lead = None
        bad = next((name for name, shape in shapes.items() if shape[:2] != lead), "frf_imag")
        other = "frf_real" if bad == "frf_imag" else "frf_imag"
        expected = "" if lead is None else f" = {lead[0]} x {lead[1]} x n x n"
        raise ValueError(f"IdentifiedModel.{bad} has shape {shapes[bad]}, {other} {shapes[other]} "
                         f"(configurations x frequencies_hz x n x n{expected}): {bad} was edited")
    return parts["frf_real"] + 1j * parts["frf_imag"]


def _count_agrees(name, count: int, unit: str, fields: dict) -> None:
    """``ValueError`` blaming ``name`` when every array of ``fields`` ({field: (value, axis)}) has
    the same length along its axis and that length is not ``count`` (the ``unit`` of ``name``):
    ``name`` was edited, not the arrays; arrays that disagree among themselves are left to their
    own validators."""
    lengths = {}
    for field_name, (value, axis) in fields.items():
        if value is None:
            continue
        try:
            shape = np.shape(value)
        except ValueError:  # a ragged nested list: its own validator names it
            return
        if len(shape) <= axis:
            return
        lengths[field_name] = shape[axis]
    if len(set(lengths.values())) == 1 and count not in lengths.values():
        (held,) = set(lengths.values())
        raise ValueError(f"IdentifiedModel.{name} has {count} {unit}, but {', '.join(lengths)} hold {held}: "
                         f"{name} was edited (entries cut or added) or the file mixes two models")


def _continuous_system(G, name, n) -> None:
    """``G`` must be a continuous n x n ``control.StateSpace``."""
    if not isinstance(G, control.StateSpace):
        raise TypeError(f"IdentifiedModel.{name} must be a control.StateSpace, got {type(G).__name__}")
    if G.ninputs != n or G.noutputs != n or not G.isctime(strict=True):
        raise ValueError(f"IdentifiedModel.{name} must be a continuous {n}x{n} system, got {G!r}")


def _stable_bounds(w, name, n) -> list:
    """An n x n nested list of stable continuous SISO transfer functions (bounds of Delta_G), as
    a new list of lists."""
    if len(w) != n or any(len(row) != n for row in w):
        raise ValueError(f"IdentifiedModel.{name} must be an {n}x{n} nested list")
    for row in w:
        for tf in row:
            if not (isinstance(tf, control.TransferFunction) and tf.issiso() and tf.isctime(strict=True)):
                raise TypeError(f"IdentifiedModel.{name} entries must be continuous SISO TransferFunctions")
            poles = np.roots(np.atleast_1d(np.asarray(tf.den[0][0], dtype=float)))
            if np.any(poles.real >= 0):
                raise ValueError(f"IdentifiedModel.{name} must be stable (a bound of Delta_G), an "
                                 f"entry has the poles {np.round(poles, 6).tolist()}")
    return [list(row) for row in w]


def _tfs_from(rows, name: str = "w_delta") -> list:
    """n x n continuous SISO transfer functions from ``[[{"num": [..], "den": [..]}, ..], ..]``;
    ``ValueError`` naming the entry (``w_delta[0][1].den``) otherwise."""
    if not isinstance(rows, list) or not all(isinstance(row, list) for row in rows):
        raise ValueError(f"{name} must be a list of rows of {{\"num\": [...], \"den\": [...]}} objects")
    out = []
    for a, row in enumerate(rows):
        out.append([])
        for b, e in enumerate(row):
            where = f"{name}[{a}][{b}]"
            if not isinstance(e, dict) or set(e) != {"num", "den"}:
                raise ValueError(f"{where} must be an object with the keys num and den, got {repr(e)[:200]}")
            for key in ("num", "den"):
                v = e[key]
                if (not isinstance(v, list) or not v or _not_a_number(v) is not None
                        or any(isinstance(x, list) for x in v) or not all(math.isfinite(x) for x in v)):
                    got = repr(v)[:200]
                    raise ValueError(f"{where}.{key} must be a non-empty list of finite numbers, got {got}")
            if not any(e["den"]):
                raise ValueError(f"{where}.den is zero")
            # dt = 0: a static gain (order 0) is continuous too; without it python-control leaves dt unset
            out[-1].append(control.tf(e["num"], e["den"], 0))
    return out


SE_WARNING_FRACTION = 0.5
"""``identify`` warns about a parameter whose standard error exceeds this fraction of its estimate.
Measured standard errors over estimate on the simulated default campaign (seed 0) and a sampled
arm: K 0.8-2.2 %, F_v 9-35 %, F_vm 4-10 %, while the estimates were within 0.3 % of the truth:
the standard errors are conservative, so the bound is set well above them."""


@dataclass(frozen=True, eq=False)
class IdentifiedModel:
    """Result of the closed-loop frequency-domain identification (Section III).

    Parameters
    ----------
    sample_time : float
        Sampling time Ts of the experiments, s (> 0).
    configurations : ndarray, shape (n_config, n)
        Link configurations q_0 of the experiments, rad; row 0 is the nominal one (G_0).
    stiffness, link_friction, motor_friction : ndarray, shape (n,)
        Fitted K (N m/rad), F_v and F_vm (N m s/rad) in the nominal configuration, eqs (15)-(16).
    stiffness_se, link_friction_se, motor_friction_se : ndarray, shape (n,)
        Their standard errors from the Jacobian of the weighted log-LS residual.
    frequencies : ndarray, shape (n_freq,)
        Excited lines f_k = omega_k / (2 pi), Hz.
    frf : complex ndarray, shape (n_config, n_freq, n, n)
        Nonparametric FRF G_hat_i(omega_k) of eq (13), rad per rad/s^2, element [.., a, b] from
        u_b to theta_a.
    sigma : ndarray, same shape as ``frf``
        Sample standard deviation of the mean, eq (14).
    delta_g_frf : ndarray, shape (n_freq, n, n)
        Diagnostic: Delta_G(omega_k) = max_i |G_0(omega_k) - G_hat_i(omega_k)| per element
        (Section III-D, G_0 ZOH-discretized like the data), rad per rad/s^2.
    w_delta_frf : list of list of control.TransferFunction
        Diagnostic: n x n stable, minimum-phase bounds of ``delta_g_frf`` at every excited line
        (:func:`design.identification.uncertainty.fit_w_delta`). FRF noise inflates it above ~30 Hz; no design
        uses it.
    G0 : control.StateSpace
        Nominal continuous model G_0(s), n x n, linearized at configuration 0 with the fitted
        parameters (not discretized).
    w_delta : list of list of control.TransferFunction
        n x n continuous SISO bounds W_Delta,ab(s) the design uses: stable, minimum phase, with
        |W_Delta,ab| >= ``delta_g_spread`` on ``spread_frequencies`` and >=
        ``delta_g_frf_noise_subtracted`` / hold gain at every excited line.
    resonance_range_hz : ndarray, shape (n, 2)
        Row r: (min, max) over the configurations of the r-th resonance (r = 0 first, 1 second,
        ...) of the fitted parametric models, Hz; used for the notch weight.
    configuration_parameters : ndarray, shape (n_config, 3, n)
        Fitted [K, F_v, F_vm] per configuration (row 0 equals the nominal fit).
    configuration_standard_errors : ndarray, shape (n_config, 3, n)
        Their standard errors.
    metadata : dict
        JSON-compatible provenance (seeds, noise levels, data folder, fit cost, ``w_delta_source``,
        the FRF/parametric ratios per band ...).
    spread_frequencies : ndarray, shape (n_grid,), optional
        Dense grid of the parametric spread, Hz (None in version 1 files).
    delta_g_spread : ndarray, shape (n_grid, n, n), optional
        Parametric spread max_i |G_i(j omega) - G_0(j omega)| of the continuous grey-box models
        fitted per configuration, rad per rad/s^2.
    delta_g_frf_noise_subtracted : ndarray, shape (n_freq, n, n), optional
        Delta_FRF(omega_k) = max_i max(0, |G_0 - G_hat_i| - c sigma_i), eq (14)'s sigma, c in
        ``metadata["noise_coverage"]``, G_0 ZOH-discretized, rad per rad/s^2.
    """

    sample_time: float
    configurations: np.ndarray
    stiffness: np.ndarray
    link_friction: np.ndarray
    motor_friction: np.ndarray
    stiffness_se: np.ndarray
    link_friction_se: np.ndarray
    motor_friction_se: np.ndarray
    frequencies: np.ndarray
    frf: np.ndarray
    sigma: np.ndarray
    delta_g_frf: np.ndarray
    w_delta_frf: list
    G0: control.StateSpace
    w_delta: list
    resonance_range_hz: np.ndarray
    configuration_parameters: np.ndarray
    configuration_standard_errors: np.ndarray
    metadata: dict = field(default_factory=dict)
    spread_frequencies: np.ndarray | None = None
    delta_g_spread: np.ndarray | None = None
    delta_g_frf_noise_subtracted: np.ndarray | None = None

    def __post_init__(self):
        """Check every field with the validator of its kind (each names the field) and store the
        arrays read-only; the first bad field raises."""
        setf = object.__setattr__  # frozen dataclass
        setf(self, "sample_time", check_period("IdentifiedModel.sample_time", self.sample_time))
        cfg = _configurations(self.configurations, "configurations")
        setf(self, "configurations", cfg)
        n_config, n = cfg.shape
        for name in _PARAMETER_VECTORS:
            setf(self, name, _parameter_vector(getattr(self, name), name, n, positive=name == "stiffness"))
        freqs = _frequency_grid(self.frequencies, "frequencies", min_size=1)
        setf(self, "frequencies", freqs)
        _count_agrees("configurations", n_config, "rows (configurations)", {
            "frf": (self.frf, 0), "sigma": (self.sigma, 0),
            "configuration_parameters": (self.configuration_parameters, 0),
            "configuration_standard_errors": (self.configuration_standard_errors, 0)})
        _count_agrees("frequencies", freqs.size, "lines", {
            "frf": (self.frf, 1), "sigma": (self.sigma, 1), "delta_g_frf": (self.delta_g_frf, 0),
            "delta_g_frf_noise_subtracted": (self.delta_g_frf_noise_subtracted, 0)})
        per_line = (n_config, freqs.size, n, n)
        setf(self, "frf", _complex_frf(self.frf, "frf", per_line))
        setf(self, "sigma", _nonnegative_array(self.sigma, "sigma", per_line))
        setf(self, "delta_g_frf", _real_array(self.delta_g_frf, "delta_g_frf", shape=(freqs.size, n, n)))
        if (self.spread_frequencies is None) != (self.delta_g_spread is None):
            raise ValueError("IdentifiedModel.spread_frequencies and delta_g_spread must be given together")
        if self.spread_frequencies is not None:
            grid = _frequency_grid(self.spread_frequencies, "spread_frequencies", min_size=2)
            setf(self, "spread_frequencies", grid)
            setf(self, "delta_g_spread", _real_array(self.delta_g_spread, "delta_g_spread",
                                                     shape=(grid.size, n, n)))
        if self.delta_g_frf_noise_subtracted is not None:
            setf(self, "delta_g_frf_noise_subtracted",
                 _real_array(self.delta_g_frf_noise_subtracted, "delta_g_frf_noise_subtracted",
                             shape=(freqs.size, n, n)))
        setf(self, "resonance_range_hz", _real_array(self.resonance_range_hz, "resonance_range_hz",
                                                     shape=(n, 2)))
        per_configuration = (n_config, 3, n)
        setf(self, "configuration_parameters", _configuration_parameters(
            self.configuration_parameters, "configuration_parameters", per_configuration))
        setf(self, "configuration_standard_errors", _nonnegative_array(
            self.configuration_standard_errors, "configuration_standard_errors", per_configuration))
        _continuous_system(self.G0, "G0", n)
        for name in ("w_delta", "w_delta_frf"):
            setf(self, name, _stable_bounds(getattr(self, name), name, n))
        if not isinstance(self.metadata, dict):
            raise TypeError(f"IdentifiedModel.metadata must be a dict, got {type(self.metadata).__name__}")

    # ----- convenience -----
    @property
    def n(self) -> int:
        """Number of joints."""
        return self.configurations.shape[1]

    def poorly_determined(self, fraction: float = SE_WARNING_FRACTION) -> list[tuple[str, int, float]]:
        """(name, joint 0-based, standard error / |estimate|) of every nominal parameter whose
        standard error exceeds ``fraction`` of its estimate: the data hardly determine it."""
        out = []
        for name in ("stiffness", "link_friction", "motor_friction"):
            est, se = np.asarray(getattr(self, name)), np.asarray(getattr(self, f"{name}_se"))
            for i, (e, s) in enumerate(zip(est, se, strict=True)):
                ratio = float(s / abs(e)) if e else float("inf")
                if ratio > fraction:
                    out.append((name, i, ratio))
        return out

    @property
    def nominal_parameters(self) -> np.ndarray:
        """The nominal fit as one vector p_flex = [K, F_v, F_vm] (length 3n)."""
        return np.concatenate([self.stiffness, self.link_friction, self.motor_friction])

    def w_delta_element(self, i: int, j: int) -> control.TransferFunction:
        """W_Delta for element (i, j) (from u_j to theta_i), 0-based."""
        n = self.n
        if not (0 <= i < n and 0 <= j < n):
            raise ValueError(f"element ({i}, {j}) out of range 0..{n - 1}")
        return self.w_delta[i][j]

    # ----- JSON -----
    def to_dict(self) -> dict:
        """JSON-ready dictionary (format + version)."""
        G0 = self.G0

        def tfs(w):
            return [[{"num": np.asarray(tf.num[0][0], dtype=float).tolist(),
                      "den": np.asarray(tf.den[0][0], dtype=float).tolist()} for tf in row] for row in w]

        def opt(a):
            return None if a is None else a.tolist()

        return {
            "format": MODEL_FORMAT,
            "version": MODEL_VERSION,
            "sample_time": self.sample_time,
            "configurations": self.configurations.tolist(),
            "stiffness": self.stiffness.tolist(),
            "link_friction": self.link_friction.tolist(),
            "motor_friction": self.motor_friction.tolist(),
            "stiffness_se": self.stiffness_se.tolist(),
            "link_friction_se": self.link_friction_se.tolist(),
            "motor_friction_se": self.motor_friction_se.tolist(),
            "frequencies_hz": self.frequencies.tolist(),
            "frf_real": self.frf.real.tolist(),
            "frf_imag": self.frf.imag.tolist(),
            "sigma": self.sigma.tolist(),
            "delta_g_frf": self.delta_g_frf.tolist(),
            "w_delta_frf": tfs(self.w_delta_frf),
            "G0": {"A": np.asarray(G0.A).tolist(), "B": np.asarray(G0.B).tolist(),
                   "C": np.asarray(G0.C).tolist(), "D": np.asarray(G0.D).tolist()},
            "w_delta": tfs(self.w_delta),
            "spread_frequencies_hz": opt(self.spread_frequencies),
            "delta_g_spread": opt(self.delta_g_spread),
            "delta_g_frf_noise_subtracted": opt(self.delta_g_frf_noise_subtracted),
            "resonance_range_hz": self.resonance_range_hz.tolist(),
            "configuration_parameters": self.configuration_parameters.tolist(),
            "configuration_standard_errors": self.configuration_standard_errors.tolist(),
            "metadata": self.metadata,
        }

    @classmethod
    def from_dict(cls, d: dict, source: str = "identified model") -> IdentifiedModel:
        """Inverse of :meth:`to_dict`; raises ``ValueError`` naming ``source`` on bad input."""
        if not isinstance(d, dict):
            raise ValueError(f"{source}: expected a JSON object, got {type(d).__name__}")
        version = check_format(d, source, MODEL_FORMAT, (1, MODEL_VERSION),
                               expected=f"{MODEL_VERSION} (or the older 1)")
        try:
            g = d["G0"]
            if not isinstance(g, dict) or set(g) != set("ABCD"):
                raise ValueError(f"G0 must be an object with the matrices A, B, C, D, got {type(g).__name__}")
            abcd = [_real_array(g[k], f"G0.{k}", ndim=2) for k in "ABCD"]
            try:
                G0 = control.ss(*abcd)
            except ValueError as err:
                raise ValueError(f"G0: {err}") from None
            w = _tfs_from(d["w_delta"])
            metadata = dict(d.get("metadata", {}))
            if version == 1:
                warnings.warn(
                    f"{source}: model file version 1: its W_Delta is the FRF-based bound of Section "
                    "III-D (inflated by FRF noise above ~30 Hz), not the parametric-spread bound the "
                    "designs are tuned for; re-run `elastic-hinf identify DATA --out MODEL.json` "
                    "(with the same --arm) to rebuild it", UserWarning, stacklevel=3)
                metadata["w_delta_source"] = LEGACY_W_DELTA_SOURCE
                extra = {"delta_g_frf": d["delta_g"], "w_delta_frf": [list(row) for row in w]}
            else:
                extra = {
                    "delta_g_frf": d["delta_g_frf"],
                    "w_delta_frf": _tfs_from(d["w_delta_frf"], "w_delta_frf"),
                    "spread_frequencies": d["spread_frequencies_hz"],
                    "delta_g_spread": d["delta_g_spread"],
                    "delta_g_frf_noise_subtracted": d["delta_g_frf_noise_subtracted"],
                }
            return cls(
                sample_time=d["sample_time"],
                configurations=d["configurations"],
                stiffness=d["stiffness"],
                link_friction=d["link_friction"],
                motor_friction=d["motor_friction"],
                stiffness_se=d["stiffness_se"],
                link_friction_se=d["link_friction_se"],
                motor_friction_se=d["motor_friction_se"],
                frequencies=d["frequencies_hz"],
                frf=_frf_parts(d["frf_real"], d["frf_imag"], d["configurations"], d["frequencies_hz"]),
                sigma=d["sigma"],
                G0=G0,
                w_delta=w,
                resonance_range_hz=d["resonance_range_hz"],
                configuration_parameters=d["configuration_parameters"],
                configuration_standard_errors=d["configuration_standard_errors"],
                metadata=metadata,
                **extra,
            )
        except KeyError as err:
            raise ValueError(f"{source}: missing field {err}") from err
        except (TypeError, ValueError) as err:
            raise ValueError(f"{source}: {err}") from err

    def save(self, path) -> None:
        """Write as JSON (exact round trip through :meth:`load`)."""
        Path(path).write_text(json.dumps(self.to_dict()))

    @classmethod
    def load(cls, path) -> IdentifiedModel:
        """Read a JSON file written by :meth:`save` (validates format, version and shapes)."""
        path = Path(path)
        return cls.from_dict(read_json(path), source=str(path))
