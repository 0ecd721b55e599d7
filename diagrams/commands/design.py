"""``elastic-hinf design MODEL.json --out design.json [--arm arm.json] [--spec spec.json] ...``.

Designs the preview H-infinity controllers (Section IV-A) from an identified model, writes the
controller file, prints Table I (ours beside the paper's) and the nominal tracking errors, and
writes them as CSV next to the controller file (``<out stem>_margins.csv``, ``_tracking.csv``).
The controller file records the rigid model the design used (``--arm``, else the one ``identify``
recorded in the model file, else the built-in arm) and the estimate (that arm with the identified
K, F_v, F_vm), which ``export``, ``simulate`` and ``replay`` then use (:mod:`diagrams.recorded_arm`),
what the design verified (the spec, the per-configuration margins, the poles of the nominal
discrete closed loop) and a digest of its matrices, which those commands check
(:mod:`diagrams.controller_proof`).

The controllers run at the model's ``sample_time`` (the rate of the identification data); a
``--config`` that sets another ``sample_time`` is refused (exit 2).

The feedback is, by default (``--feedback structured``), the fixed-structure H_fb of
:mod:`design.control.structured_feedback`, tuned against the spec on every identified configuration
(its parameters and the number of candidates evaluated are printed and written to
``<out stem>_tuning.json``), by the SLSQP stages of that module or, with ``--engine minimax``, by
the minimax engine of :mod:`design.control.structured.tune`; ``--feedback four-block`` is the
paper's four-block synthesis with the weights of :mod:`design.control.weights` (``--config``). The
design's independent pieces (the structured search's per-joint stage, the per-joint designs, the
coupled H_ff's order candidates) run on ``--workers`` processes (default: all cores), the same
files either way; a progress bar on a terminal counts the structured search's candidates
(``--quiet``: none).

The preview H_ff is, by default (``--structure coupled``), one n x n H_ff synthesized on the full
G_0 with its coupling (:mod:`design.control.coupled_preview`); ``--structure decentralized`` keeps the
paper's per-joint H_ff (Fig. 6). The nominal tracking errors are printed per joint on G~_0i (the
per-joint design's own model) and, for both structures, on the full n x n G_0 with every joint
moving (:func:`design.analysis.tracking.coupled_errors`), where the coupling shows.

It then verifies the discrete feedback against the design spec (:mod:`design.analysis.spec`, default: the
paper's Table I, disk margin 1 at every configuration, MIMO poles above 1 Hz decaying at 2 1/s,
step rejection in 0.5 s) on the sampled loop of every identified configuration (the grey-box
model fitted there, with the rigid model of ``--arm``) and on the decentralized MIMO loop, prints
Table I at the nominal configuration and the worst over configurations, and lists every target
missed (by how much, at which configuration). The controller file is written either way; the
exit status tells a script whether to ship it:

- 0: every target met (or ``--allow-missed-targets``);
- 3 (:data:`EXIT_TARGETS_MISSED`): targets missed;
- 2: bad input (unreadable model, spec or weights file, or a spec no sampled loop can meet at the
  model's sample time: :func:`check_spec_for_model`);
- 4: the design failed on valid input: the preview H_ff could not be synthesized on the H_fb the
  structured search found (:class:`~design.control.structured_feedback.PreviewSynthesisError`);
  no controller file is written.
"""

from __future__ import annotations

import csv
import json
import time
from pathlib import Path

from design import paper
from design.analysis.margins import PAPER_TABLE_I
from design.analysis.payload_tracking import TRACKING_BAND_HZ
from design.analysis.spec import DesignSpec
from design.analysis.verification import verify_feedback
from design.control.controller_file import from_design, save_controllers
from design.control.law import STRUCTURES
from design.control.pipeline import design_controllers
from design.control.weights import DesignConfig
from diagrams.inputs import load_input, load_json
from diagrams.outputs import add_force_option, check_output_file, staged_file

EXIT_TARGETS_MISSED = 3
"""Exit status of ``design`` when the controller misses targets of the spec."""

FEEDBACK_CHOICES = ("structured", "four-block")

ENGINES = ("search", "minimax")
"""The structured H_fb's tuning engines (``--engine``)."""

COLUMNS = (
    ("phase_margin_deg", "PM (deg)"),
    ("crossover_hz", "w_c (Hz)"),
    ("gain_margin_db", "GM (dB)"),
    ("delay_margin_samples", "M_tau (samples)"),
    ("max_sensitivity_db", "|S_y|max (dB)"),
    ("max_complementary_db", "|T_y|max (dB)"),
)


def register(sub) -> None:
    p = sub.add_parser("design", help="design the preview H-infinity controllers from an identified model")
    p.add_argument("model", type=Path, help="identified model JSON (elastic-hinf identify)")
    p.add_argument("--out", required=True, type=Path, help="controller file to write (JSON)")
    p.add_argument("--anticipation", type=int, default=paper.ANTICIPATION,
                   help=f"preview horizon Na in samples (default {paper.ANTICIPATION})")
    p.add_argument("--config", type=Path, help="JSON overrides of the default weights")
    p.add_argument("--feedback", choices=FEEDBACK_CHOICES, default="structured",
                   help="H_fb: 'structured' (tuned against the spec on every configuration, default) or "
                        "'four-block' (the paper's synthesis with the --config weights)")
    p.add_argument("--engine", choices=ENGINES, default="search",
                   help="the structured H_fb's tuning: 'search' (SLSQP stages, the default) or 'minimax' "
                        "(every goal a peak or pole with analytic gradients, its largest minimized to a "
                        "stationary point; no soft goals: the cross payload goal and the soft decay)")
    p.add_argument("--structure", choices=STRUCTURES, default="coupled",
                   help="H_ff: 'coupled' (one n x n H_ff on the full G_0, default) or 'decentralized' "
                        "(the paper's per-joint H_ff)")
    p.add_argument("--arm", type=Path, default=None,
                   help="rigid model as ArmParameters JSON (default: the one identify recorded in the "
                        "model file, else the built-in arm)")
    p.add_argument("--spec", type=Path, default=None,
                   help="design spec JSON (default: Table I; 'elastic-hinf spec' writes one)")
    p.add_argument("--allow-missed-targets", action="store_true",
                   help=f"exit 0 even if targets are missed (default: exit {EXIT_TARGETS_MISSED})")
    p.add_argument("--workers", type=int, default=None,
                   help="processes for the design's independent pieces (default: all cores; 1: this one; "
                        "the same file either way)")
    p.add_argument("--quiet", action="store_true", help="no progress bar of the structured search")
    add_force_option(p)
    p.set_defaults(func=run)


def table_rows(design) -> list[dict]:
    """Table I rows (ours and the paper's) as dicts."""
    rows = []
    for i, j in enumerate(design.joints):
        m = j.margins.to_dict()
        row = {"joint": i + 1, "source": "ours"}
        row.update({k: m[k] for k, _ in COLUMNS})
        row["gamma_continuous"] = j.gamma.get("feedback_continuous")
        row["gamma_discrete"] = j.gamma["feedback_discrete"]
        row["stable"] = m["stable"]
        rows.append(row)
        if i < len(PAPER_TABLE_I):
            p = PAPER_TABLE_I[i].to_dict()
            prow = {"joint": i + 1, "source": "paper"}
            prow.update({k: p[k] for k, _ in COLUMNS})
            prow["gamma_continuous"] = None  # not given in the paper
            prow["gamma_discrete"] = paper.GAMMA_DISCRETE[i]
            prow["stable"] = True
            rows.append(prow)
    return rows


def _fmt(v) -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "NO"
    if isinstance(v, float):
        return f"{v:.3g}" if abs(v) < 1e4 else f"{v:.3e}"
    return str(v)


def print_coupled_tracking(design, G0) -> None:
    """Nominal tracking errors on the full G_0 (every joint moving) for both H_ff structures."""
    from dataclasses import replace

    import control

    from design.analysis.tracking import EXPERIMENT_1, coupled_errors
    from design.control.discretize import zoh

    Gd = zoh(control.ss(G0), design.sample_time)
    laws = [("decentralized", replace(design, coupled=None).law)]
    if design.coupled is not None:
        laws.insert(0, ("coupled", design.law))
        c = design.coupled
        print(f"coupled H_ff: {c.full.nstates} states reduced to {c.discrete.nstates}, "
              f"gamma {c.synthesis.gamma_verified:.3g}")
    print("nominal steady-state tracking error amplitude on the full G_0, every joint moving (rad):")
    for name, law in laws:
        for (a, f), e in zip(EXPERIMENT_1, coupled_errors(Gd, law), strict=True):
            print(f"  {name} H_ff: {a} rad at {f} Hz: " + ", ".join(
                f"joint {i + 1} {x:.3e}" for i, x in enumerate(e)))


def print_verification(v, spec: DesignSpec, configurations, corners=()) -> None:
    """Table I at the nominal configuration and the worst over configurations, MIMO figures, the
    spread models' peaks (``corners``: their :class:`~design.analysis.spread.SpreadCorner`), every
    miss."""
    print(f"verification on the sampled loops of {len(v.margins)} identified configurations "
          "(nominal first):")
    head = ["joint", "where"] + [c for _, c in COLUMNS] + ["disk margin", "crossings (Hz)"]
    print(" | ".join(head))
    for j in range(len(v.margins[0])):
        m = v.margins[0][j]
        nom = [getattr(m, k) for k, _ in COLUMNS] + [v.disk_margin[0][j]]
        crossings = ", ".join(f"{c:.3g}" for c in m.crossings_hz)
        print(" | ".join([str(j + 1), "nominal"] + [_fmt(float(x)) for x in nom] + [crossings]))
        w = v.worst(j)
        worst = [_fmt(w[k]) for k, _ in COLUMNS] + [_fmt(w["disk_margin"]), ""]
        print(" | ".join([str(j + 1), "worst"] + worst))
    print("MIMO loop per configuration: stable " + ", ".join(_fmt(s) for s in v.mimo_stable)
          + "; disk margin " + ", ".join(f"{d:.3g}" for d in v.mimo_disk_margin)
          + "; slowest decay above " + f"{spec.decay_above_hz:g} Hz (1/s) "
          + ", ".join(f"{d:.3g}" for d in v.min_decay_rate))
    print("loop at a time (broken at each plant input, the other loops closed), worst disk margin per joint: "
          + ", ".join(f"{min(d[j] for d in v.loop_disk_margin):.3g}" for j in range(len(v.margins[0]))))
    print("step input-disturbance settling (s): " + ", ".join(f"{t:.3g}" for t in v.settling_time_s))
    if v.spread_sensitivity_db:
        print(f"spread item (payload up to {spec.payload_kg:g} kg, K, F_v, F_vm spread "
              f"{spec.parameter_spread:g}), MIMO loop at the nominal configuration, sigma_max(S) / "
              "sigma_max(T) (dB) per spread model:")
        peaks = zip(v.spread_sensitivity_db, v.spread_complementary_db, strict=True)
        for k, (s_db, t_db) in enumerate(peaks):
            what = f" ({corners[k].label()})" if len(corners) == len(v.spread_sensitivity_db) else ""
            print(f"  spread model {k + 1}{what}: {s_db:.3g} / {t_db:.3g}")
    if v.cross_payload_ratio:
        ratios = ", ".join(f"{r:.3g}" for r in v.cross_payload_ratio)
        print(f"cross payload goal (soft; {spec.tracking_payload_kg:g} kg unmodeled, "
              f"{TRACKING_BAND_HZ[0]:g}-{TRACKING_BAND_HZ[1]:g} Hz): the cross terms raise the payload's "
              f"tracking error per joint by {ratios} (sought <= {spec.soft_cross_payload_ratio:g}: "
              f"{'met' if v.payload_goal_met(spec) else 'not met'})")
    targets = ", ".join(f"{k} {DesignSpec.goal(k)[1]} {getattr(spec, k):g}" for k in DesignSpec.bound_names())
    print(f"targets: {targets}")
    if v.met:
        print("every target met")
    else:
        print(f"{len(v.misses)} target(s) missed:")
        for miss in v.misses:
            print("  " + miss.describe(configurations))


def rigid_model(model, arm_path=None, model_source="the model file"):
    """The rigid model the verification linearizes with: ``--arm`` if given, else the one
    ``identify`` held fixed (``metadata["rigid_model"]`` of ``model_source``), else the built-in
    arm."""
    from systems.arm_parameters import ArmParameters, assist_arm

    if arm_path is not None:
        rigid = load_input(ArmParameters.load, arm_path, "--arm")
        where = f"--arm {arm_path}"
    elif model.metadata.get("rigid_model") is not None:
        where = f"{model_source}: metadata.rigid_model"
        rigid = ArmParameters.from_dict(model.metadata["rigid_model"], source=where)
    else:
        rigid, where = assist_arm(), "the built-in arm"
    if rigid.n != model.n:  # was "p_flex must be 3n = 9 finite values" from the fit's parameter vector
        raise ValueError(f"{where} has {rigid.n} joints, the model {model_source} {model.n}")
    return rigid


def design_config(model, config_path=None) -> DesignConfig:
    """The weights (``--config`` overrides of the defaults) at the model's sample time.

    The controllers run at the sample time the identification data were taken at
    (``model.sample_time``, s). A ``--config`` file that sets another ``sample_time`` is refused
    (``ValueError``): the design would not fit the identified discrete plant.
    """
    from dataclasses import replace

    from design.control.weights import default_config

    if config_path is None:
        return replace(default_config(model.n), sample_time=model.sample_time)
    doc = load_json(config_path, "--config")
    asked = doc.get("sample_time") if isinstance(doc, dict) else None
    # DesignConfig.from_dict checks a given sample_time (design.sample_time.check_period)
    config = load_input(lambda p: DesignConfig.from_dict(doc, n=model.n), config_path, "--config")
    if asked is not None and float(asked) != model.sample_time:
        raise ValueError(f"--config {config_path}: sample_time {float(asked):g} s differs from the model's "
                         f"sample time {model.sample_time:g} s (the controllers run at the rate the "
                         "identification data were taken at)")
    return replace(config, sample_time=model.sample_time)


def check_designable(model, source) -> None:
    """Refuse (``ValueError`` naming ``source``) a model the design cannot use: fewer than two
    identified configurations (the notch, W_Delta and the verification come from their spread;
    one configuration gives a zero-width resonance range and W_Delta = 0), or a first resonance
    range not below the Nyquist frequency 1 / (2 Ts): the notch and the first biquad are built
    on it, and no sampled controller acts at or above Nyquist. Higher modes may lie beyond
    Nyquist (at Ts = 20 ms the second mode, 20-28 Hz, straddles 25 Hz; that design runs and
    reports the targets it misses)."""
    k = len(model.configurations)
    if k < 2:
        raise ValueError(f"{source}: {k} identified configuration; the design needs at least 2 (the notch, "
                         "W_Delta and the verification come from the spread over configurations)")
    from design.analysis.verification import SETTLING_HORIZON_S

    shortest = SETTLING_HORIZON_S / MAX_STEP_TEST_SAMPLES
    if model.sample_time < shortest:
        raise ValueError(f"{source}: sample_time {model.sample_time:g} s is below the shortest the design "
                         f"accepts, {shortest:g} s (its step-rejection test simulates "
                         f"{SETTLING_HORIZON_S:g} s in at most {MAX_STEP_TEST_SAMPLES} samples)")
    nyquist = 0.5 / model.sample_time
    lo, hi = model.resonance_range_hz[0]
    if not 0.0 < lo <= hi < nyquist:
        raise ValueError(f"{source}: resonance range 1 ({lo:g}, {hi:g}) Hz must lie in (0, {nyquist:g}) Hz, "
                         f"below the Nyquist frequency of the sample time {model.sample_time:g} s")


MAX_STEP_TEST_SAMPLES = 100_000
"""Most samples of the step-rejection test the design simulates for every candidate H_fb
(max(``SETTLING_HORIZON_S``, 4 x the spec's ``settling_time_s``) / Ts; 750 at the default 3 s and
4 ms): more makes a design of hours (a settling_time_s of 1e300 s once failed after 19 s of work
with "Maximum allowed dimension exceeded", a model sample_time of 1e-300 s ran without end)."""


def check_spec_for_model(spec: DesignSpec, model, spec_source) -> None:
    """Refuse (``ValueError`` naming ``spec_source``, the field, its value and the bound) a spec
    the design cannot meet at the model's sample time Ts, before the search spends its budget on
    it: a crossover not below Nyquist, a delay margin no crossing at the required crossover can
    have, a settling time shorter than a sampled loop can settle, a step-rejection test longer
    than :data:`MAX_STEP_TEST_SAMPLES` samples. Each bound is proved in its validator's docstring
    from the definitions of :mod:`design.analysis.margins` and :mod:`design.analysis.verification`;
    nothing feasible is refused.

    ``min_decay_rate`` has no such bound: a pole at z = 0 decays infinitely fast (-ln|z| / Ts)
    and the sampled configuration models are minimal (no mode that feedback cannot move), so a
    deadbeat loop reaches any rate in principle; a rate the search cannot reach is a missed
    target (exit 3), not a refused input."""
    ts = model.sample_time
    _check_crossover(spec, ts, spec_source)
    _check_delay_margin(spec, ts, spec_source)
    _check_settling_time(spec, ts, spec_source)
    _check_sensitivity_peaks(spec, spec_source)


def _check_crossover(spec: DesignSpec, ts: float, source) -> None:
    """``crossover_hz`` in (0, Nyquist = 1 / (2 Ts)): the last gain crossing of a sampled loop
    lies below Nyquist, where its frequency response ends (0 once gave
    "FeedbackShape.crossover_hz must be finite and > 0", 1e300 "Array must not contain infs or
    NaNs")."""
    nyquist = 0.5 / ts
    if not 0.0 < spec.crossover_hz < nyquist:
        raise ValueError(f"{source}: crossover_hz {spec.crossover_hz:g} Hz must lie in (0, {nyquist:g}) "
                         f"Hz, below the Nyquist frequency of the model's sample time {ts:g} s")


def _check_sensitivity_peaks(spec: DesignSpec, source) -> None:
    """``max_sensitivity_db`` above 0 dB and ``max_complementary_db`` (and the spread item's two
    bounds, when it is on) at least 0 dB.

    |S|: the sampled loop L = G_d H is strictly proper (G_d, the zero-order hold of the
    compensated arm, has D = 0), so for a stable closed loop Bode's discrete-time sensitivity
    integral holds (Sung and Hara 1988; Mohtadi 1990): (1/pi) int_0^pi ln|S(e^{j theta})| d theta
    = sum of ln|p| over the open-loop poles |p| > 1, >= 0. The mean of ln|S| is >= 0, so
    max|S| >= 1 (0 dB), and max|S| <= 1 would make |S| = 1 everywhere, S = 1 and L = 0, which has
    no crossover at ``crossover_hz`` > 0. For the MIMO loop the same integral holds for ln|det S|,
    and sigma_max(S)^n >= |det S|, so its peak is >= 0 dB as well.

    |T|: every H_fb this command designs has a pole at z = 1 (the structured shape's integrator,
    the four-block design's isolated integral; checked on both routes' controllers), so L(1) is
    infinite and T(1) = L / (1 + L) = 1: max|T| >= 0 dB, and sigma_max(T(1)) = 1 for the MIMO
    loop. (Measured before the refusal: ``max_sensitivity_db`` -1 ran 439 s of search and exited
    3.)"""
    checks = [("max_sensitivity_db", spec.max_sensitivity_db, True),
              ("max_complementary_db", spec.max_complementary_db, False)]
    if spec.has_spread:
        checks += [("max_sensitivity_spread_db", spec.max_sensitivity_spread_db, False),
                   ("max_complementary_spread_db", spec.max_complementary_spread_db, False)]
    for name, value, strict in checks:
        if value < 0.0 or (strict and value == 0.0):
            why = ("Bode's sensitivity integral of a sampled loop makes max|S| exceed 0 dB"
                   if "sensitivity" in name else
                   "the integrator of every H_fb this command designs makes |T| 0 dB at DC")
            bound = "> 0 dB" if strict else ">= 0 dB"
            raise ValueError(f"{source}: {name} {value:g} dB is infeasible: it must be {bound} ({why})")


def delay_margin_bound(spec: DesignSpec, ts: float) -> float:
    """The largest delay margin (samples) a loop meeting ``crossover_hz`` and
    ``phase_margin_deg`` can have at the sample time ``ts`` (s):
    (1 - phase_margin_deg / 360) / (crossover_hz Ts).

    Derivation (:mod:`design.analysis.margins`): the loop's delay margin is the minimum over its
    gain crossings of lag_k / (w_k Ts), lag_k = (pi + arg L) mod 2 pi, so it is at most the last
    crossing's. There w_last >= 2 pi crossover_hz (the crossover is the last crossing) and
    PM_last = pi - |arg L| >= phase_margin_deg (the phase margin is the minimum over the
    crossings). A lagging crossing (arg L <= 0) has lag = PM_last <= pi, a leading one
    lag = 2 pi - PM_last; both are <= 2 pi - PM_last <= 2 pi - phase_margin_deg, hence
    delay margin <= (2 pi - phase_margin_deg) / (2 pi crossover_hz Ts). It is reached by a
    leading crossing at exactly crossover_hz with exactly that phase margin, so only larger values
    are infeasible (default spec at 4 ms: 10.2 samples against the 1.5 asked)."""
    return (1.0 - spec.phase_margin_deg / 360.0) / (spec.crossover_hz * ts)


def _check_delay_margin(spec: DesignSpec, ts: float, source) -> None:
    """``delay_margin_samples`` at most :func:`delay_margin_bound` (measured: 20 samples, above
    the 10.2 possible, ran the structured search's whole budget, 116 s, and missed 15 targets)."""
    bound = delay_margin_bound(spec, ts)
    if spec.delay_margin_samples > bound:
        raise ValueError(f"{source}: delay_margin_samples {spec.delay_margin_samples:g} exceeds {bound:.4g}, "
                         f"the most a loop crossing 0 dB at crossover_hz {spec.crossover_hz:g} Hz or above "
                         f"with phase_margin_deg {spec.phase_margin_deg:g} can have at the sample time "
                         f"{ts:g} s ((1 - phase_margin_deg / 360) / (crossover_hz x sample_time))")


def _check_settling_time(spec: DesignSpec, ts: float, source) -> None:
    """``settling_time_s`` of at least two samples, and a step-rejection test of at most
    :data:`MAX_STEP_TEST_SAMPLES` samples.

    The lower bound (:func:`design.analysis.verification.settling_time`): the settling time is
    (k + 1) Ts for the last sample k at which |y| exceeds ``settling_band`` times its peak, and
    the peak sample itself exceeds it (band < 1). The sampled plant is strictly proper (the
    linearized compensated arm has D = 0, from acceleration to angle, and the zero-order hold
    keeps it), so the step response is 0 at sample 0 and its peak is at k >= 1: no loop settles
    in less than 2 Ts, and a loop that meets the peak at sample 1 and the band from sample 2 on
    settles in exactly 2 Ts. (Measured: 1 ms at 4 ms missed the target after 38 s of design.)"""
    from design.analysis.verification import SETTLING_HORIZON_S

    if spec.settling_time_s < 2 * ts:
        raise ValueError(f"{source}: settling_time_s {spec.settling_time_s:g} s is below {2 * ts:g} s, two "
                         f"samples of {ts:g} s: a sampled loop's step response is 0 at the first sample and "
                         "outside the band at its peak, so it cannot settle sooner")
    horizon = max(SETTLING_HORIZON_S, 4 * spec.settling_time_s)
    if horizon / ts > MAX_STEP_TEST_SAMPLES:
        raise ValueError(f"{source}: the step-rejection test of settling_time_s "
                         f"{spec.settling_time_s:g} s simulates {horizon:g} s = {horizon / ts:.3g} samples "
                         f"of {ts:g} s, more than the {MAX_STEP_TEST_SAMPLES} the design accepts "
                         f"(max({SETTLING_HORIZON_S:g} s, 4 x settling_time_s) / sample_time)")


def run(args) -> int:
    from design.analysis.spread import spread_corners
    from design.identification.model import IdentifiedModel
    from diagrams.design_inputs import (
        configuration_models,
        identified_spread_models,
        identified_tracking_payload_model,
    )

    if args.workers is not None and args.workers < 1:
        raise ValueError(f"--workers must be >= 1, got {args.workers}")
    stem = args.out.with_suffix("")
    side = {k: Path(f"{stem}_{k}") for k in ("margins.csv", "tracking.csv", "tuning.json")}
    for path in (args.out, *side.values()):
        check_output_file(path, inputs=[args.model, args.arm, args.config, args.spec], force=args.force)
    spec = DesignSpec() if args.spec is None else load_input(DesignSpec.load, args.spec, "--spec")
    model = load_input(IdentifiedModel.load, args.model)
    check_designable(model, args.model)
    check_spec_for_model(spec, model, spec_source(args))
    rigid = rigid_model(model, args.arm, args.model)
    config = design_config(model, args.config)
    models = configuration_models(rigid, model.configurations, model.configuration_parameters)
    try:
        payload = identified_tracking_payload_model(rigid, model.configurations,
                                                    model.configuration_parameters, spec)
    except ValueError as err:  # a payload Drake cannot linearize (measured: tracking_payload_kg 1e6 kg)
        raise ValueError(f"{spec_source(args)}: the cross payload goal's model (tracking_payload_kg "
                         f"{spec.tracking_payload_kg:g} kg more at the tip): {err}") from err
    try:
        spread = identified_spread_models(rigid, model.configurations, model.configuration_parameters, spec)
    except ValueError as err:  # a corner Drake cannot linearize (measured: payload_kg 1e6 kg)
        raise ValueError(f"{spec_source(args)}: the spread item's corner models (payload_kg "
                         f"{spec.payload_kg:g} kg, parameter_spread {spec.parameter_spread:g}): "
                         f"{err}") from err
    t0 = time.perf_counter()
    design, tuning = _design(args, model, models, spec, config, spread, payload)
    elapsed = time.perf_counter() - t0
    # what can still fail comes before the first file: a crash in the verification left a
    # complete-looking controller file behind an exit status of 1
    from diagrams.identification.model import with_flexible

    v = verify_feedback([j.feedback for j in design.joints], models, spec, cross=design.law.cross_feedback,
                        spread=spread, payload=payload)
    controllers = from_design(design, nominal_configuration=model.configurations[0],
                              rigid_model=rigid.to_dict(),
                              estimated_arm=with_flexible(rigid, model.nominal_parameters).to_dict(),
                              verified=verified(design, models[0], spec, model.configurations, v))
    if tuning is not None:
        _write_tuning(tuning, side["tuning.json"], spec)
    _write_table_one(design, elapsed, side["margins.csv"])
    _write_tracking(design, side["tracking.csv"])
    print_coupled_tracking(design, model.G0)
    with staged_file(args.out) as tmp:  # the controller file last: its side files are complete
        save_controllers(tmp, controllers)
    if tuning is None:  # --feedback four-block: the tuning file of an earlier structured run is stale
        side["tuning.json"].unlink(missing_ok=True)  # (it exists only with --force: checked above)
    print(f"wrote {args.out}, {side['margins.csv']}, {side['tracking.csv']}")
    print_verification(v, spec, model.configurations, spread_corners(spec, rigid.payload))
    if not v.met and not args.allow_missed_targets:
        print(f"design: {len(v.misses)} target(s) of the spec missed; the controller file was written but "
              f"should not be shipped (exit status {EXIT_TARGETS_MISSED}; --allow-missed-targets accepts it)")
        return EXIT_TARGETS_MISSED
    return 0


def verified(design, nominal_model, spec: DesignSpec, configurations, v) -> dict:
    """What the controller file records as verified (:func:`design.control.controller_file.
    verified_record`): ``spec``, the identified ``configurations`` (rad), the per-configuration
    margins of the verification ``v``, whether it met every target, and the poles of the nominal
    discrete closed loop: ``nominal_model`` (the continuous G_0 of the verification, u in rad/s^2
    to theta in rad) sampled at the design's sample time, closed with its H_fb and cross
    feedback."""
    from design.control.controller_file import nominal_closed_loop_poles, verified_record

    poles = nominal_closed_loop_poles([j.feedback for j in design.joints], nominal_model, design.sample_time,
                                      design.law.cross_feedback)
    return verified_record(spec.to_dict(), configurations, v.margins, v.met, poles)


def spec_source(args) -> str:
    """Where the spec came from, for a message: ``--spec FILE`` or ``the default spec``."""
    return f"--spec {args.spec}" if args.spec else "the default spec"


def _design(args, model, models, spec: DesignSpec, config: DesignConfig, spread=(), payload=None):
    """The design of ``--feedback`` and ``--structure``, its independent pieces on ``--workers``
    processes, with a progress bar of the structured search unless ``--quiet``; returns (design,
    tuning or None). The structured search pursues the spec's spread item on the ``spread``
    models and its cross payload goal on the ``payload`` model (None: off)."""
    from diagrams.parallel import Jobs, local_first_map
    from diagrams.search_progress import search_progress

    with Jobs(args.workers) as jobs:
        parallel_map = local_first_map(jobs.executor)
        if args.feedback == "four-block":
            return design_controllers(model.G0, model.w_delta, model.resonance_range_hz, config,
                                      args.anticipation, structure=args.structure,
                                      parallel_map=parallel_map), None
        from design.control.structured_feedback import design_structured_controllers

        tuning = None
        if args.engine == "minimax":
            from design.control.structured.tune import structured_tuning

            tuning = structured_tuning(model.G0, model.resonance_range_hz, models, spec, config.sample_time,
                                       spread, cross_feedback=args.structure == "coupled",
                                       parallel_map=parallel_map)
        with search_progress(False if args.quiet or tuning is not None else None) as bar:
            return design_structured_controllers(
                model.G0, model.w_delta, model.resonance_range_hz, models, spec, config, args.anticipation,
                structure=args.structure, spread=spread, payload=payload, parallel_map=parallel_map,
                progress=bar, tuning=tuning)


def _write_tuning(tuning, path: Path, spec: DesignSpec) -> None:
    """Print the structured H_fb's search and parameters, and write them to ``path`` (JSON)."""
    if "engine" in tuning.report:
        r = tuning.report
        print(f"structured H_fb tuned against the spec by the minimax engine: {tuning.evaluations} "
              f"evaluations, largest normalized goal {r['worst_goal']:.4f} (<= 1: every goal met on the "
              f"search grid); at it: {', '.join(r['active_goals'][:6])}")
    else:
        print(f"structured H_fb tuned against the spec: {tuning.evaluations} candidates evaluated, "
              f"search score {tuning.score:.3g} (0: every goal met with the search slack)")
    if tuning.decay_bound is not None:
        print(f"  tuned with the MIMO poles' decay bound {tuning.decay_bound:g} 1/s (the spec's soft "
              f"decay goal {spec.soft_decay_rate:g} 1/s, its hard bound {spec.min_decay_rate:g} 1/s)")
    for j, shape in enumerate(tuning.shapes):
        print(f"  joint {j + 1}: " + ", ".join(f"{k} {_fmt(v) if not isinstance(v, list) else v}"
                                                for k, v in shape.to_dict().items()))
    if tuning.cross is None:
        print("  H_fb diagonal (the decentralized H_fb met the spec, or the cross terms did no better)")
    else:
        c = tuning.cross
        terms = [f"u{i + 1} <- e{j + 1}: in-phase {a:.3g}, quadrature {b:.3g} (x {c.scales[i]:.4g})"
                 for i, j, a, b in c.terms]
        print(f"  link-mode cross feedback at {c.frequency_hz:.3g} Hz (the decentralized H_fb missed the "
              "spec): " + ", ".join(terms))
        if spec.has_cross_payload_goal:
            goal = spec.soft_cross_payload_ratio
            if not tuning.payload_goal:
                print("  tuned without the cross payload goal (its first step could not keep the hard goals)")
            elif tuning.payload_bound <= goal:
                print(f"  tuned with the cross payload goal (r_i <= {goal:g})")
            else:
                print(f"  tuned toward the cross payload goal (r_i <= {goal:g}): its descent stopped at "
                      f"r_i <= {tuning.payload_bound:.3g}, its next step could not keep the hard goals")
    with staged_file(path) as tmp:
        tmp.write_text(json.dumps(tuning.to_dict(), indent=2))


def _write_table_one(design, elapsed: float, path: Path) -> None:
    """Print Table I (ours beside the paper's) and write it to ``path`` (CSV)."""
    rows = table_rows(design)
    head = ["joint", "source"] + [c for _, c in COLUMNS] + ["gamma (cont.)", "gamma (disc.)", "stable"]
    keys = ["joint", "source"] + [k for k, _ in COLUMNS] + ["gamma_continuous", "gamma_discrete", "stable"]
    print(f"Table I (discrete H_fb on the nominal model), designed in {elapsed:.2f} s")
    print(" | ".join(head))
    for r in rows:
        print(" | ".join(_fmt(r[k]) for k in keys))
    with staged_file(path) as tmp, open(tmp, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)


def _write_tracking(design, path: Path) -> None:
    """Print the per-joint nominal tracking errors and write them to ``path`` (CSV)."""
    with staged_file(path) as tmp, open(tmp, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(
            [
                "joint",
                "amplitude_rad",
                "frequency_hz",
                "preview",
                "feedback_only",
                "zoh_inverse",
                "anticipation_samples",
                "feedforward_order",
            ]
        )
        print(f"nominal steady-state tracking error amplitude (rad), Na = {design.anticipation_samples}:")
        for i, j in enumerate(design.joints):
            t = j.tracking
            for (a, f), pv, fb, zi in zip(
                t.components, t.preview, t.feedback_only, t.zoh_inverse, strict=True
            ):
                w.writerow([i + 1, a, f, pv, fb, zi, design.anticipation_samples, j.feedforward.nstates])
                print(
                    f"  joint {i + 1} (per-joint H_ff on G~_0{i + 1}): {a} rad at {f} Hz: preview {pv:.3e}, "
                    f"feedback alone {fb:.3e}, ZOH inverse model {zi:.3e}"
                )
