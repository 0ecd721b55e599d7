"""Monte Carlo robustness comparison of Section V: Table II (frequency domain) and Figs 11-12 (time).

Both studies map a picklable callable over parameter sets from
:func:`systems.uncertain_parameters.sample_parameter_sets` with :func:`diagrams.campaign.run_campaign`,
so they run on a process pool, on threads or on a Dask cluster with identical results.

* :class:`~diagrams.monte_carlo.sensitivity.SensitivityStudy` (eqs (28)-(31)) evaluates one set in
  ~15 ms; :func:`table_ii` summarizes 100 of them as the paper's Table II.
* :class:`TimeDomainStudy` runs experiment 1 (tracking) and the Section V-C output step on the
  nonlinear arm for both controllers. Each worker process builds the four closed-loop diagrams
  once (a per-process memo keyed by the study's token) and then only changes the plant
  parameters in the Context for each set. :meth:`TimeDomainStudy.batch` runs a batch of sets in
  the four loops built for that many arms (:meth:`diagrams.loops.closed_loop.ClosedLoop.run_batch`);
  with :func:`diagrams.campaign.run_batched_campaign` a pool's (or Dask's) unit of work is a batch,
  and a set that diverges is reported as its own failure while its batch mates finish.
"""

from __future__ import annotations

import uuid
from dataclasses import dataclass

import numpy as np

from design import paper
from diagrams.experiments import (
    build_output_step_loop,
    build_tracking_loop,
    output_step_result,
    run_output_step,
    run_tracking,
    tracking_result,
)
from diagrams.scenario import Experiments
from systems.arm_parameters import ArmParameters

METHODS = ("inversion_based", "preview_hinf")
PAPER_TABLE_II = paper.TABLE_II
"""Table II of the paper (:data:`design.paper.TABLE_II`)."""

_LOOPS: dict[tuple, dict] = {}  # per-process memo of built diagrams, keyed by (token, arms)


@dataclass(frozen=True)
class TableII:
    """|S|max and |T|max (dB) per method over the sets: worst, median, best, spread (max - min)."""

    rows: dict
    sets: int
    failed: int

    @property
    def advantage_db(self) -> dict:
        """Worst-case |S|max and |T|max of the inversion-based minus those of the preview H-inf."""
        inv, pre = self.rows["inversion_based"], self.rows["preview_hinf"]
        return {"S": inv["S_max_db"]["worst"] - pre["S_max_db"]["worst"],
                "T": inv["T_max_db"]["worst"] - pre["T_max_db"]["worst"]}


BAND_HZ = 50.0
"""Upper end of the identification band (Section III-C): Table II is also reported below it."""


def _band_peak_db(r, attr: str, stable: bool, band_hz: float) -> float:
    if not stable:
        return np.inf
    sel = r.omega <= 2 * np.pi * band_hz
    return float(20 * np.log10(np.max(getattr(r, attr)[sel])))


def table_ii(results, failed: int = 0, band_hz: float = BAND_HZ) -> TableII:
    """Summarize :class:`~diagrams.monte_carlo.sensitivity.SensitivityResult` objects (Table II).

    Besides the peaks over the whole grid (to Nyquist), ``S_band_db`` and ``T_band_db`` are the
    peaks below ``band_hz`` (default: the 50 Hz identification band), where the references and
    the identified model live.
    """
    results = list(results)
    if not results:
        raise ValueError("table_ii needs at least one successful set")
    rows = {}
    columns = (("inversion_based", "s1_peak_db", "t1_peak_db"), ("preview_hinf", "s2_peak_db", "t2_peak_db"))
    for method, s, t in columns:
        row = {}
        for key, attr in (("S_max_db", s), ("T_max_db", t)):
            v = np.array([getattr(r, attr) for r in results])
            row[key] = {"worst": float(v.max()), "median": float(np.median(v)), "best": float(v.min()),
                        "spread": float(v.max() - v.min()), "unstable_sets": int(np.sum(~np.isfinite(v)))}
        stable_attr = "inversion_stable" if method == "inversion_based" else "preview_stable"
        for key, attr in (("S_band_db", "sigma_" + s[:2]), ("T_band_db", "sigma_" + t[:2])):
            v = np.array([_band_peak_db(r, attr, getattr(r, stable_attr), band_hz) for r in results])
            row[key] = {"worst": float(v.max()), "median": float(np.median(v)), "best": float(v.min()),
                        "spread": float(v.max() - v.min()), "unstable_sets": int(np.sum(~np.isfinite(v)))}
        rows[method] = row
    return TableII(rows, len(results), failed)


@dataclass(frozen=True)
class TimeDomainOutcome:
    """One set's time-domain results for both methods.

    Attributes
    ----------
    payload : float
        The set's tip payload, kg.
    tracking : dict
        method -> part (``low``, ``high``, ``all``) -> list per joint of (max |e|, RMS e) in rad.
    step_settling_s, step_overshoot_percent : dict
        method -> 5 % settling time (s) and overshoot of the Section V-C output step.
    tracking_times, step_times : ndarray
        Sample times (s) of the stored, decimated series.
    tracking_error, step_motor_deviation : dict
        method -> (N, n) motor tracking error (rad) and measured motor deviation after the step (rad).
    """

    payload: float
    tracking: dict
    step_settling_s: dict
    step_overshoot_percent: dict
    tracking_times: np.ndarray
    step_times: np.ndarray
    tracking_error: dict
    step_motor_deviation: dict


class TimeDomainStudy:
    """Experiment 1 and the Section V-C output step for one parameter set, both controllers.

    Parameters
    ----------
    design : design.control.pipeline.ControllerDesign
        Preview H-infinity controllers.
    pid : diagrams.pid_tuning.PidDesign
        Inversion-based controller.
    nominal : ArmParameters
        The estimated arm (controllers, compensator, inverse model).
    decimate : int
        Keep every ``decimate``-th sample of the stored series (figures only; metrics use all).
    experiments : Experiments, optional
        The experiments' motions and output step (default ``Experiments()``).
    methods : sequence of str, optional
        The controllers simulated, a subset of :data:`METHODS` (default: both); the other
        controller's argument may then be None. :func:`join_outcomes` puts the outcomes of
        studies over complementary methods together, equal to those of one study over both.
    """

    def __init__(self, design, pid, nominal: ArmParameters, decimate: int = 5,
                 experiments: Experiments | None = None, methods=METHODS):
        if int(decimate) < 1:
            raise ValueError(f"decimate must be >= 1, got {decimate}")
        methods = tuple(methods)
        if not methods or len(set(methods)) != len(methods) or any(m not in METHODS for m in methods):
            raise ValueError(f"methods must be distinct entries of {METHODS}, got {methods!r}")
        self.methods = tuple(m for m in METHODS if m in methods)
        # the PreviewLaw, which pickles (control.StateSpace does not): the study goes to workers
        self.design = design.law if "preview_hinf" in self.methods else None
        self.pid = pid if "inversion_based" in self.methods else None
        self.nominal, self.decimate = nominal, int(decimate)
        self.experiments = Experiments() if experiments is None else experiments
        self.token = uuid.uuid4().hex

    def loops(self, arms: int = 1) -> dict:
        """The closed loops (two per method) for ``arms`` arms, built once per process."""
        key = (self.token, arms)
        if key not in _LOOPS:
            ctl = {"inversion_based": self.pid, "preview_hinf": self.design}
            ex = self.experiments
            _LOOPS[key] = {
                m: (build_tracking_loop(ctl[m], self.nominal, self.nominal, arms=arms, experiments=ex),
                    build_output_step_loop(ctl[m], self.nominal, self.nominal, arms=arms, experiments=ex))
                for m in self.methods
            }
        return _LOOPS[key]

    def __call__(self, plant_params: ArmParameters) -> TimeDomainOutcome:
        results = {}
        for method, (track_loop, step_loop) in self.loops().items():
            results[method] = (run_tracking(track_loop, plant_params, experiments=self.experiments),
                               run_output_step(step_loop, plant_params, experiments=self.experiments))
        return self._outcome(plant_params, results)

    def batch(self, sets) -> list:
        """Both experiments for every set of ``sets`` in one batched simulation per loop.

        Returns
        -------
        list
            Per set, its :class:`TimeDomainOutcome` (equal to ``self(set)``), or the exception
            (not raised) that ``self(set)`` would raise first: a
            :class:`~diagrams.loops.closed_loop.SimulationDivergedError` of the first of its runs
            (methods in :data:`METHODS` order, tracking before the step) that diverged.
        """
        sets = list(sets)
        if not sets:
            raise ValueError("batch needs at least one parameter set")
        runs: list[dict] = [{} for _ in sets]
        errors: list = [None] * len(sets)
        ex = self.experiments
        for method, (track_loop, step_loop) in self.loops(len(sets)).items():
            tracks = track_loop.run_batch(ex.tracking.duration, sets)
            steps = step_loop.run_batch(ex.output_step.duration, sets,
                                        output_step=ex.output_step.step(step_loop.n))
            for a, (tr, st) in enumerate(zip(tracks, steps, strict=True)):
                if errors[a] is None:
                    errors[a] = next((r for r in (tr, st) if isinstance(r, Exception)), None)
                if errors[a] is None:
                    runs[a][method] = (tracking_result(method, tr, experiments=ex),
                                       output_step_result(method, st, experiments=ex))
        return [errors[a] if errors[a] is not None else self._outcome(p, runs[a]) for a, p in enumerate(sets)]

    def _outcome(self, plant_params: ArmParameters, results: dict) -> TimeDomainOutcome:
        """The stored outcome from method -> (TrackingResult, OutputStepResult)."""
        tracking, settle, over, err, dev = {}, {}, {}, {}, {}
        t_track = t_step = None
        k = self.decimate
        for method, (tr, st) in results.items():
            tracking[method] = {part: [(m.max_abs_error, m.rms_error) for m in tr.metrics[part]]
                                for part in self.experiments.tracking.windows}
            err[method] = tr.log.motor_error()[::k]
            t_track = tr.log.times[::k]
            settle[method] = st.settling_time
            over[method] = st.overshoot_percent
            dev[method] = st.deviation[::k]
            t_step = st.times[::k]
        return TimeDomainOutcome(plant_params.payload, tracking, settle, over, t_track, t_step, err, dev)


def join_outcomes(parts) -> TimeDomainOutcome:
    """One set's :class:`TimeDomainOutcome` from the outcomes of studies over complementary
    methods (``methods`` of :class:`TimeDomainStudy`), in :data:`METHODS` order: what one study over
    all of them returns (per method, the same runs; the series' times are the last method's)."""
    parts = list(parts)
    if not parts:
        raise ValueError("join_outcomes needs at least one outcome")
    first, last = parts[0], parts[-1]

    def joined(name):
        out = {}
        for p in parts:
            out.update(getattr(p, name))
        return out

    return TimeDomainOutcome(first.payload, joined("tracking"), joined("step_settling_s"),
                             joined("step_overshoot_percent"), last.tracking_times, last.step_times,
                             joined("tracking_error"), joined("step_motor_deviation"))


def time_domain_summary(outcomes) -> dict:
    """Median and worst over sets of max |e| and RMS e per method, part and joint; settling stats."""
    outcomes = list(outcomes)
    if not outcomes:
        raise ValueError("time_domain_summary needs at least one successful set")
    out = {}
    for method in METHODS:
        parts = {}
        for part in outcomes[0].tracking[method]:
            a = np.array([o.tracking[method][part] for o in outcomes])  # sets x joints x (max, rms)
            parts[part] = {
                "max_abs_error_median": np.median(a[:, :, 0], axis=0).tolist(),
                "max_abs_error_worst": a[:, :, 0].max(axis=0).tolist(),
                "rms_error_median": np.median(a[:, :, 1], axis=0).tolist(),
                "rms_error_worst": a[:, :, 1].max(axis=0).tolist(),
            }
        s = np.array([o.step_settling_s[method] for o in outcomes])
        ov = np.array([o.step_overshoot_percent[method] for o in outcomes])
        out[method] = {"tracking": parts,
                       "step_settling_s": {"median": float(np.median(s)), "worst": float(s.max()),
                                           "within_1s": int(np.sum(s <= 1.0)), "sets": int(s.size)},
                       "step_overshoot_percent": {"median": float(np.median(ov)), "worst": float(ov.max())}}
    return out
