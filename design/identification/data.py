"""The identification data folder: the same format for simulated and measured experiments.

A folder holds ``manifest.json`` and one CSV per experiment::

    {"format": "elastic-hinf/identification-data", "version": 1,
     "sample_time": 0.004, "period_samples": 4096, "n_joints": 2,
     "experiments": [{"file": "c0_j0_r0.csv", "configuration": [0.0, 0.0],
                      "excited_joint": 0, "realization": 0, "discard_periods": 1}, ...]}

Each measurement CSV has the header ``t,r_1..r_n,u_1..u_n,theta_1..theta_n`` (t in s, r the
reference offset in rad, u the compensator input in rad/s^2, theta the measured motor angles in
rad), then one row per sample, a whole number of periods. ``excited_joint`` is 0-based,
``configuration`` is q_0 in rad. A folder written by ``elastic-hinf excite`` has
``"content": "references"`` and CSVs with ``t,r_1..r_n`` only. The optional
``"pd_gains": {"kp": [...], "kd": [...]}`` records the PD F_ident of the experiments (K_p in 1/s^2,
K_d in 1/s per joint; ``experiment`` and ``excite`` write it); with it, ``identify`` checks that
every file is that loop's (:mod:`design.identification.checks`).

The reader is strict: any problem raises ``ValueError`` naming the file, the line (1-based, the
header is line 1) and the problem; nothing is silently dropped. Values are written in their
shortest round-trip form (Python's ``repr``: ``0.004``, not ``0.0040000000000000001``), so a
write/read round trip is exact.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from design.json_file import check_format, read_json
from design.sample_time import check_period

DATA_FORMAT = "elastic-hinf/identification-data"
DATA_VERSION = 1
MANIFEST = "manifest.json"
TIME_TOLERANCE = 1e-3  # allowed |t_k - t_0 - k Ts| as a fraction of Ts
_EXPERIMENT_KEYS = {"file", "configuration", "excited_joint", "realization", "discard_periods"}
_MANIFEST_KEYS = {"format", "version", "sample_time", "period_samples", "n_joints", "experiments"}
_OPTIONAL_KEYS = {"content", "pd_gains"}


def header(n: int, content: str = "measurements") -> list[str]:
    """Column names of a CSV for n joints."""
    cols = ["t"] + [f"r_{i + 1}" for i in range(n)]
    if content == "measurements":
        cols += [f"u_{i + 1}" for i in range(n)] + [f"theta_{i + 1}" for i in range(n)]
    return cols


@dataclass(frozen=True)
class ExperimentInfo:
    """One manifest entry (see the module docstring)."""

    file: str
    configuration: tuple
    excited_joint: int
    realization: int
    discard_periods: int

    def to_dict(self) -> dict:
        return {"file": self.file, "configuration": [float(v) for v in self.configuration],
                "excited_joint": int(self.excited_joint), "realization": int(self.realization),
                "discard_periods": int(self.discard_periods)}


@dataclass(frozen=True)
class Manifest:
    """The folder's ``manifest.json``."""

    sample_time: float
    period_samples: int
    n_joints: int
    experiments: tuple
    content: str = "measurements"
    pd_gains: tuple | None = None
    """(K_p, K_d) of the experiments' PD F_ident, n values each (1/s^2, 1/s), or None (not recorded)."""

    def to_dict(self) -> dict:
        d = {"format": DATA_FORMAT, "version": DATA_VERSION, "sample_time": float(self.sample_time),
             "period_samples": int(self.period_samples), "n_joints": int(self.n_joints),
             "experiments": [e.to_dict() for e in self.experiments]}
        if self.content != "measurements":
            d["content"] = self.content
        if self.pd_gains is not None:
            kp, kd = self.pd_gains
            d["pd_gains"] = {"kp": [float(v) for v in kp], "kd": [float(v) for v in kd]}
        return d


@dataclass(frozen=True)
class Experiment:
    """One experiment's samples (shape (N, n) arrays; N a whole number of periods)."""

    info: ExperimentInfo
    t: np.ndarray
    r: np.ndarray
    u: np.ndarray | None
    theta: np.ndarray | None


@dataclass(frozen=True)
class IdentificationData:
    """A read data folder: the manifest and its experiments, in manifest order."""

    folder: Path
    manifest: Manifest
    experiments: tuple

    def configurations(self) -> np.ndarray:
        """Distinct configurations in order of first appearance, shape (n_config, n), rad."""
        seen = []
        for e in self.experiments:
            if e.info.configuration not in seen:
                seen.append(e.info.configuration)
        return np.array(seen, dtype=float)


# ----- writing -------------------------------------------------------------------------------------

def write_manifest(folder, manifest: Manifest) -> Path:
    """Write ``manifest.json`` into ``folder`` (created if needed)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / MANIFEST
    path.write_text(json.dumps(manifest.to_dict(), indent=1))
    return path


def write_csv(path, t, r, u=None, theta=None) -> None:
    """Write one experiment CSV (references only when ``u`` and ``theta`` are None)."""
    t = np.asarray(t, dtype=float).reshape(-1, 1)
    r = np.atleast_2d(np.asarray(r, dtype=float))
    n = r.shape[1]
    cols = [t, r]
    content = "references"
    if u is not None or theta is not None:
        cols += [np.asarray(u, dtype=float), np.asarray(theta, dtype=float)]
        content = "measurements"
    data = np.hstack(cols)
    if not np.all(np.isfinite(data)):
        raise ValueError(f"{path}: refusing to write non-finite values")
    # every value in its shortest round-trip form (%r of a float is its repr: 0.004, not
    # 0.0040000000000000001), with one formatting operation (row by row: ~30 % slower)
    row = ",".join(["%r"] * data.shape[1]) + "\n"
    text = ",".join(header(n, content)) + "\n" + (row * data.shape[0]) % tuple(data.ravel().tolist())
    with open(path, "w", encoding="latin1", newline="\n") as fh:
        fh.write(text)


# ----- reading -------------------------------------------------------------------------------------

def _err(where, msg):
    return ValueError(f"{where}: {msg}")


def _int_field(where, d, key, minimum):
    v = d.get(key)
    if isinstance(v, bool) or not isinstance(v, int) or v < minimum:
        raise _err(where, f"'{key}' must be an integer >= {minimum}, got {v!r}")
    return v


def read_manifest(folder) -> Manifest:
    """Read and validate ``folder/manifest.json``."""
    path = Path(folder) / MANIFEST
    if not path.is_file():
        raise _err(path, "file not found (a data folder needs manifest.json)")
    if Path(folder).resolve() not in path.resolve().parents:
        # a symlink out of the folder: never read (or echo a field of) a file outside it
        raise _err(path, "points outside the data folder (a symbolic link?); copy the file into the folder")
    d = read_json(path, invalid="{where}: line {err.lineno}: not valid JSON ({err.msg})")
    if not isinstance(d, dict):
        raise _err(path, "expected a JSON object")
    check_format(d, str(path), DATA_FORMAT, (DATA_VERSION,))
    missing = _MANIFEST_KEYS - set(d)
    extra = set(d) - _MANIFEST_KEYS - _OPTIONAL_KEYS
    if missing or extra:
        raise _err(path, f"missing keys {sorted(missing)}, unknown keys {sorted(extra)}")
    content = d.get("content", "measurements")
    if content not in ("measurements", "references"):
        raise _err(path, f"'content' must be 'measurements' or 'references', got {content!r}")
    ts = check_period(f"{path}: 'sample_time'", d["sample_time"])
    n_p = _int_field(path, d, "period_samples", 4)
    if n_p % 2:
        raise _err(path, f"'period_samples' must be even (N_p of eq (7)), got {n_p}")
    n = _int_field(path, d, "n_joints", 1)
    exps = d["experiments"]
    if not isinstance(exps, list) or not exps:
        raise _err(path, "'experiments' must be a non-empty list")
    infos, files, keys = [], set(), set()
    for i, e in enumerate(exps):
        where = f"{path}: experiments[{i}]"
        if not isinstance(e, dict) or set(e) != _EXPERIMENT_KEYS:
            got = sorted(e) if isinstance(e, dict) else type(e).__name__
            raise _err(where, f"keys must be {sorted(_EXPERIMENT_KEYS)}, got {got}")
        f = e["file"]
        if not isinstance(f, str) or not f or Path(f).name != f:
            raise _err(where, f"'file' must be a plain file name inside the folder, got {f!r}")
        if f in files:
            raise _err(where, f"file {f!r} listed twice")
        files.add(f)
        cfg = e["configuration"]
        if (not isinstance(cfg, list) or len(cfg) != n
                or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                           for v in cfg)):
            raise _err(where, f"'configuration' must be {n} finite angles in rad, got {cfg!r}")
        joint = _int_field(where, e, "excited_joint", 0)
        if joint >= n:
            raise _err(where, f"'excited_joint' must be in 0..{n - 1} (0-based), got {joint}")
        real = _int_field(where, e, "realization", 0)
        disc = _int_field(where, e, "discard_periods", 0)
        key = (tuple(float(v) for v in cfg), joint, real)
        if key in keys:
            raise _err(where, f"configuration {cfg}, joint {joint}, realization {real} listed twice")
        keys.add(key)
        infos.append(ExperimentInfo(f, key[0], joint, real, disc))
    gains = _pd_gains(path, d["pd_gains"], n) if "pd_gains" in d else None
    return Manifest(float(ts), n_p, n, tuple(infos), content, gains)


def _pd_gains(where, value, n: int) -> tuple:
    """The manifest's ``pd_gains``: {"kp": n values > 0 (1/s^2), "kd": n values > 0 (1/s)}."""
    if not isinstance(value, dict) or set(value) != {"kp", "kd"}:
        got = sorted(value) if isinstance(value, dict) else type(value).__name__
        raise _err(where, f"'pd_gains' must be an object with the keys ['kd', 'kp'], got {got}")
    out = []
    for key, unit in (("kp", "1/s^2"), ("kd", "1/s")):
        v = value[key]
        if (not isinstance(v, list) or len(v) != n
                or not all(isinstance(x, (int, float)) and not isinstance(x, bool)
                           and math.isfinite(x) and x > 0 for x in v)):
            raise _err(where, f"'pd_gains.{key}' must be {n} finite gains > 0 {unit}, got {v!r}")
        out.append(tuple(float(x) for x in v))
    return tuple(out)


def _scan(path, lines, ncols, names):
    """Slow line-by-line diagnosis of a CSV the fast parser rejected; raises the first problem."""
    for i, line in enumerate(lines[1:], start=2):
        fields = line.split(",")
        if len(fields) != ncols:
            raise _err(path, f"line {i}: {len(fields)} values, expected {ncols} ({','.join(names)})")
        for name, s in zip(names, fields, strict=True):
            try:
                v = float(s)
            except ValueError:
                raise _err(path, f"line {i}, column '{name}': {s.strip()!r} is not a number") from None
            if not math.isfinite(v):
                raise _err(path, f"line {i}, column '{name}': value {s.strip()} is not finite")
    raise _err(path, "could not be parsed")  # pragma: no cover - the scan finds what loadtxt found


def read_csv(path, manifest: Manifest) -> np.ndarray:
    """Read one experiment CSV against the manifest; returns the (N, columns) array."""
    path = Path(path)
    if path.is_dir():
        raise _err(path, "is a folder, expected a CSV file (listed in manifest.json)")
    if not path.is_file():
        raise _err(path, "file not found (listed in manifest.json)")
    names = header(manifest.n_joints, manifest.content)
    return read_samples(path, names, manifest.sample_time, manifest.period_samples, "manifest's ")


def read_samples(path, names, sample_time: float, period_samples: int | None = None,
                 whose: str = "") -> np.ndarray:
    """Read a sampled CSV with the header ``names`` (first column t, s) at ``sample_time`` (s).

    The one validator of the project's sampled CSV files (identification experiments, replay
    logs): header, one finite number per field, a whole number of periods of ``period_samples``
    (if given), and t = t_0 + k Ts within :data:`TIME_TOLERANCE` x Ts. Every error names the
    file, the line and the column. Returns the (N, len(names)) array.
    """
    path = Path(path)
    if not path.is_file():
        raise _err(path, "file not found")
    try:
        text = path.read_text()
    except UnicodeDecodeError:
        raise _err(path, "not a text file (not UTF-8)") from None
    lines = text.splitlines()
    if not lines:
        raise _err(path, "line 1: empty file, expected the header " + ",".join(names))
    got = [c.strip() for c in lines[0].split(",")]
    if got != names:
        missing = [c for c in names if c not in got]
        extra = [c for c in got if c not in names]
        raise _err(path, f"line 1: header {','.join(got)!r} does not match {','.join(names)!r} "
                         f"(missing columns {missing}, extra columns {extra})")
    for i, line in enumerate(lines[1:], start=2):
        if not line.strip():
            raise _err(path, f"line {i}: empty line")
    if len(lines) < 2:
        raise _err(path, "line 2: no samples")
    try:
        data = np.loadtxt(lines[1:], delimiter=",", ndmin=2)
    except ValueError:
        _scan(path, lines, len(names), names)
    if data.shape[1] != len(names):
        _scan(path, lines, len(names), names)
    bad = np.argwhere(~np.isfinite(data))
    if bad.size:
        row, col = bad[0]
        raise _err(path, f"line {row + 2}, column '{names[col]}': value {data[row, col]} is not finite")
    N = data.shape[0]
    if period_samples is not None and N % period_samples:
        raise _err(path, f"line {N + 1}: {N} samples is not a whole number of periods of "
                         f"{period_samples} samples ({N / period_samples:.3f} periods)")
    ts = sample_time
    t = data[:, 0]
    dev = np.abs(t - t[0] - ts * np.arange(N))
    late = np.flatnonzero(dev > TIME_TOLERANCE * ts)
    if late.size:
        k = int(late[0])
        raise _err(path, f"line {k + 2}: t = {float(t[k])!r} s disagrees with the {whose}"
                         f"sample_time {ts} s (expected {float(t[0] + k * ts):.9g} s, "
                         f"tolerance {TIME_TOLERANCE * ts:g} s)")
    return data


OUTLIER_RATIO = 10.0
"""A sample whose distance from its column's median exceeds this many times the column's 99th
percentile distance (the second largest in columns under 200 samples) is an outlier. Measured on
valid data (the simulated default campaign of seed 0 and a sampled arm, 84 files each): at most
1.61 for u, 1.38 for theta."""

ODD_ENERGY_FRACTION = 0.9
"""Least fraction of the excited reference's energy (one period's DFT) at odd lines: an odd
random-phase multisine has all of it there (measured 1.0 to 1e-15); a manifest whose
``period_samples`` is a multiple of the true period puts it at even lines."""

PERIODICITY_TOLERANCE = 1e-6
"""Largest |r(k + N_p) - r(k)| relative to max|r| of the excited reference (exact periodic
references give 0): a ``period_samples`` that is not the reference's period fails it."""


def _check_signals(path, info: ExperimentInfo, data: np.ndarray, manifest: Manifest) -> None:
    """Cross-check one experiment's samples against its manifest entry (``ValueError`` naming the
    file, line and column): the excited reference is periodic with ``period_samples`` and odd
    (:data:`PERIODICITY_TOLERANCE`, :data:`ODD_ENERGY_FRACTION`); no measured channel is constant
    (a dead sensor or actuator); no sample is an outlier (:data:`OUTLIER_RATIO`)."""
    n, n_p = manifest.n_joints, manifest.period_samples
    names = header(n, manifest.content)
    j = info.excited_joint
    r = data[:, 1 + j]
    peak = float(np.abs(r).max())
    if peak == 0.0:
        raise _err(path, f"column 'r_{j + 1}': the excited joint's reference is zero everywhere")
    jump = np.abs(r[n_p:] - r[:-n_p])
    if jump.size and jump.max() > PERIODICITY_TOLERANCE * peak:
        k = int(np.argmax(jump))
        raise _err(path, f"line {k + n_p + 2}, column 'r_{j + 1}': the reference is not periodic with the "
                         f"manifest's period_samples {n_p} (r differs from one period earlier by "
                         f"{jump[k]:.3g} rad): period_samples disagrees with the reference")
    power = np.abs(np.fft.rfft(r[:n_p])) ** 2
    odd = float(power[1::2].sum() / power.sum())
    if odd < ODD_ENERGY_FRACTION:
        raise _err(path, f"column 'r_{j + 1}': {100 * odd:.1f} % of the reference's energy is at odd lines "
                         f"of period_samples {n_p} (an odd multisine has 100 %): period_samples disagrees "
                         "with the reference")
    if manifest.content != "measurements":
        return
    for c in range(1 + n, 1 + 3 * n):
        x = data[:, c]
        if np.ptp(x) == 0.0:
            raise _err(path, f"column '{names[c]}': constant value {float(x[0])!r} on every line (a dead "
                             "channel)")
        dev = np.abs(x - np.median(x))
        rank = max(2, math.ceil(0.01 * dev.size))  # the 99th percentile, or the second largest
        scale = float(np.partition(dev, dev.size - rank)[dev.size - rank])
        k = int(np.argmax(dev))
        if dev[k] > OUTLIER_RATIO * scale:
            ratio = dev[k] / scale if scale else np.inf
            raise _err(path, f"line {k + 2}, column '{names[c]}': value {float(x[k])!r} is an outlier "
                             f"({dev[k]:.3g} from the median, {ratio:.3g} x the 99th percentile distance)")


def read_data_folder(folder, min_realizations: int = 2) -> IdentificationData:
    """Read and validate a data folder (manifest, every CSV, completeness).

    Parameters
    ----------
    folder : path
        The data folder.
    min_realizations : int
        Complete realizations needed per configuration (every joint excited once in each);
        eq (14) needs at least 2.

    Raises
    ------
    ValueError
        Naming the file, the line and the problem (see the module docstring).
    """
    folder = Path(folder)
    manifest = read_manifest(folder)
    n, n_p = manifest.n_joints, manifest.period_samples
    exps = []
    root = folder.resolve()
    for info in manifest.experiments:
        path = folder / info.file
        if root not in path.resolve().parents:
            # a symlink out of the folder: never read (or echo in an error) a file outside it
            raise _err(path, "points outside the data folder (a symbolic link?); copy the file into "
                             "the folder")
        data = read_csv(path, manifest)
        _check_signals(path, info, data, manifest)
        periods = data.shape[0] // n_p
        if manifest.content == "measurements" and info.discard_periods >= periods:
            raise _err(path, f"discard_periods = {info.discard_periods} leaves no period of the "
                             f"{periods} in the file (manifest entry for {info.file})")
        u = data[:, 1 + n:1 + 2 * n] if manifest.content == "measurements" else None
        th = data[:, 1 + 2 * n:1 + 3 * n] if manifest.content == "measurements" else None
        exps.append(Experiment(info, data[:, 0], data[:, 1:1 + n], u, th))
    result = IdentificationData(folder, manifest, tuple(exps))
    if manifest.content == "measurements":
        _check_complete(folder / MANIFEST, result, min_realizations)
    return result


def complete_realizations(data: IdentificationData, configuration) -> list[int]:
    """Realizations of ``configuration`` in which every joint was excited."""
    n = data.manifest.n_joints
    cfg = tuple(float(v) for v in configuration)
    joints = {}
    for e in data.experiments:
        if e.info.configuration == cfg:
            joints.setdefault(e.info.realization, set()).add(e.info.excited_joint)
    return sorted(m for m, js in joints.items() if js == set(range(n)))


def _check_complete(path, data, min_realizations):
    n = data.manifest.n_joints
    for cfg in data.configurations():
        complete = complete_realizations(data, cfg)
        incomplete = sorted({e.info.realization for e in data.experiments
                             if e.info.configuration == tuple(cfg)} - set(complete))
        if incomplete:
            raise _err(path, f"configuration {cfg.tolist()}: realizations {incomplete} do not excite every "
                             f"joint 0..{n - 1} (one experiment per joint per realization is needed)")
        if len(complete) < min_realizations:
            raise _err(path, f"configuration {cfg.tolist()}: {len(complete)} realization(s), need at "
                             f"least {min_realizations} for the FRF variance of eq (14)")
