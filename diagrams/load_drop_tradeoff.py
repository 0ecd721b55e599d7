"""The load drop (Fig. 9) against the margins: what a faster link mode costs.

With motor encoders only, the link mode of the stiff motor loops tends to the transmission zeros
of the n x n G(s): the link-side dynamics with the motors held, damped by link friction alone
(5.08 Hz at 1.25 1/s on the built-in arm). The load drop's tip displacement settles with that
closed-loop mode: a single mode e^{-sigma t} is within 5 % after ln(20) / sigma s, so 1 s needs
sigma ~ 3.0 1/s. The spec's bound on the MIMO poles' decay rate (``min_decay_rate``) is therefore
the design knob of the load drop.

:func:`load_drop_tradeoff` runs the structured search of :mod:`design.control.structured_feedback` once
per bound of :data:`DECAY_BOUNDS`, every other goal as in the spec, verifies each result at every
configuration against the spec (:func:`design.analysis.verification.verify_feedback`), and simulates the
load drop on the nonlinear arm, nominal and with a payload kept on. Each point is what the search
found for that bound, not an optimum: the table shows the load drop beside the phase margin,
|T_y| and step settling it costs.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np

from design.analysis.spec import DesignSpec
from diagrams.scenario import Experiments

DECAY_BOUNDS = (2.0, 2.5, 3.0, 4.0, 5.0)
"""Bounds on the decay rate of every MIMO pole above 1 Hz (1/s) the study designs for: the
default spec's 2 1/s, up to 5 1/s (ln 20 / 5 = 0.6 s for a single mode)."""

@dataclass(frozen=True)
class TradeoffPoint:
    """One design of the study.

    Attributes
    ----------
    decay_bound : float
        The spec's ``min_decay_rate`` the search ran with, 1/s.
    crossover_hz, phase_margin_deg, max_complementary_db : tuple of float
        Table I at the nominal configuration per joint (last crossing, Hz; smallest PM over every
        crossing, deg; max |T_y|, dB).
    min_disk_margin : float
        Smallest balanced disk margin over joints and configurations.
    min_decay_rate : float
        Slowest decay of a MIMO pole above 1 Hz over the configurations, 1/s.
    step_settling_s : tuple of float
        Step input-disturbance settling per joint (5 %), s.
    load_drop_s, load_drop_payload_s : float
        Load-drop settling (5 %) on the nonlinear arm, nominal and with ``payload_kg`` kept on, s.
    misses : tuple of str
        The targets of the *base* spec (decay bound as given) this design misses.
    evaluations : int
        Candidates the search evaluated.
    design_time_s : float
        Wall time of the design, s.
    feedback : tuple of control.StateSpace
        The discrete H_fb per joint the point was measured with.
    payload_kg : float
        Payload kept on in the second load drop, kg (default: the experiments', Fig. 9's 1 kg,
        :attr:`diagrams.scenario.Experiments.payload`).
    """

    decay_bound: float
    crossover_hz: tuple
    phase_margin_deg: tuple
    max_complementary_db: tuple
    min_disk_margin: float
    min_decay_rate: float
    step_settling_s: tuple
    load_drop_s: float
    load_drop_payload_s: float
    misses: tuple
    evaluations: int
    design_time_s: float
    feedback: tuple = ()
    payload_kg: float = field(default_factory=lambda: Experiments().payload)

    @property
    def single_mode_settling_s(self) -> float:
        """ln(20) / min_decay_rate: the 5 % settling of the slowest pole alone, s."""
        return float(np.log(20.0) / self.min_decay_rate)

    def row(self) -> dict:
        """CSV-ready values (per-joint values as ``a / b``)."""
        def j(v, f):
            return " / ".join(f.format(x) for x in v)
        return {
            "decay_bound_per_s": self.decay_bound,
            "crossover_hz": j(self.crossover_hz, "{:.1f}"),
            "phase_margin_deg": j(self.phase_margin_deg, "{:.1f}"),
            "max_complementary_db": j(self.max_complementary_db, "{:.2f}"),
            "min_disk_margin": round(self.min_disk_margin, 3),
            "min_decay_rate_per_s": round(self.min_decay_rate, 3),
            "step_settling_s": j(self.step_settling_s, "{:.3f}"),
            "load_drop_s": round(self.load_drop_s, 3),
            f"load_drop_{self.payload_kg:g}kg_s": round(self.load_drop_payload_s, 3),
            "ln20_over_decay_s": round(self.single_mode_settling_s, 3),
            "misses_of_spec": "; ".join(self.misses) if self.misses else "none",
            "candidates": self.evaluations,
            "design_time_s": round(self.design_time_s, 1),
        }


def check_bounds(bounds, name: str = "bounds") -> tuple[float, ...]:
    """The decay bounds (1/s) sorted without duplicates; ``ValueError`` naming ``name`` unless
    there is at least one and each is finite and > 0."""
    b = tuple(float(x) for x in bounds)
    if not b or any(not (np.isfinite(x) and x > 0) for x in b):
        raise ValueError(f"{name}: decay bounds must be finite and > 0 (1/s), got {list(bounds)!r}")
    return tuple(sorted(set(b)))


def load_drop_tradeoff(G0, w_delta, resonance_ranges, models, plant_params, estimate, *,
                       spec: DesignSpec | None = None, bounds=DECAY_BOUNDS,
                       progress=None, experiments: Experiments | None = None,
                       spread=(), config=None) -> list[TradeoffPoint]:
    """Design, verify and load-drop test one structured H_fb per decay bound (module docstring).

    Parameters
    ----------
    G0, w_delta, resonance_ranges, models
        As :func:`design.control.structured_feedback.design_structured_controllers` takes them.
    plant_params : ArmParameters
        The nonlinear arm the load drop is simulated on.
    estimate : ArmParameters
        The controllers' model of it (eq (4)'s rigid compensator).
    spec : DesignSpec, optional
        Base spec; each design replaces its ``min_decay_rate`` by the bound.
    bounds : sequence of float
        Decay bounds, 1/s (sorted, duplicates dropped).
    progress : callable, optional
        Called with each finished point.
    experiments : Experiments, optional
        The load drop and the payload kept on (default ``Experiments()``).
    spread : sequence of control.StateSpace
        The spec's spread models (:func:`diagrams.design_inputs.spread_models`), designed for and
        verified on; empty leaves the spread item out of both.
    config : design.control.weights.DesignConfig, optional
        The weights and sample time of every design (default: the default config, Ts = 4 ms);
        the identified model's sample time for a model identified at another rate.
    """
    from design.analysis.verification import verify_feedback
    from design.control.structured_feedback import design_structured_controllers
    from diagrams.experiments import load_drop_experiment

    spec = DesignSpec() if spec is None else spec
    experiments = Experiments() if experiments is None else experiments
    points = []
    for b in check_bounds(bounds):
        t0 = time.perf_counter()
        # each point is tuned to its bound alone: the spec's soft decay goal off
        design, tuning = design_structured_controllers(
            G0, w_delta, resonance_ranges, models, replace(spec, min_decay_rate=b, soft_decay_rate=b), config,
            structure="decentralized", spread=spread)
        elapsed = time.perf_counter() - t0
        v = verify_feedback([j.feedback for j in design.joints], models, spec, spread=spread or None)
        nominal = v.margins[0]
        drop = [load_drop_experiment(design, payload=p, plant_params=plant_params, estimate=estimate,
                                     experiments=experiments)
                for p in (0.0, experiments.payload)]
        point = TradeoffPoint(
            decay_bound=b,
            crossover_hz=tuple(float(m.crossover_hz) for m in nominal),
            phase_margin_deg=tuple(float(m.phase_margin_deg) for m in nominal),
            max_complementary_db=tuple(float(m.max_complementary_db) for m in nominal),
            min_disk_margin=float(min(min(d) for d in v.disk_margin)),
            min_decay_rate=float(min(v.min_decay_rate)),
            step_settling_s=tuple(float(t) for t in v.settling_time_s),
            load_drop_s=float(drop[0].settling_time),
            load_drop_payload_s=float(drop[1].settling_time),
            misses=tuple(sorted({m.name for m in v.misses})),
            evaluations=int(tuning.evaluations),
            design_time_s=float(elapsed),
            feedback=tuple(j.feedback for j in design.joints),
            payload_kg=experiments.payload,
        )
        points.append(point)
        if progress is not None:
            progress(point)
    return points


def summary(points, limit_s: float = 1.0) -> list[str]:
    """Sentences for the report: the fastest load drop meeting every target of the spec, and the
    first design whose load drop settles within ``limit_s`` with what it misses."""
    out = []
    met = [p for p in points if not p.misses]
    if met:
        best = min(met, key=lambda p: p.load_drop_s)
        out.append(f"fastest load drop meeting every target of the spec: {best.load_drop_s:.2f} s "
                   f"(decay bound {best.decay_bound:g} 1/s, slowest pole {best.min_decay_rate:.2f} 1/s)")
    else:
        out.append("no design of the study meets every target of the spec")
    fast = [p for p in points if p.load_drop_s <= limit_s]
    if fast:
        p = min(fast, key=lambda p: p.decay_bound)
        cost = ", ".join(p.misses) if p.misses else "nothing"
        out.append(f"the load drop settles within {limit_s:g} s from decay bound {p.decay_bound:g} 1/s on "
                   f"({p.load_drop_s:.2f} s); it costs {cost}: PM "
                   + " / ".join(f"{x:.1f}" for x in p.phase_margin_deg) + " deg, |T_y| "
                   + " / ".join(f"{x:.2f}" for x in p.max_complementary_db) + " dB, step settling "
                   + " / ".join(f"{x:.2f}" for x in p.step_settling_s) + " s")
    else:
        out.append(f"no design of the study settles the load drop within {limit_s:g} s")
    return out


def plot_tradeoff(points, path) -> None:
    """Load-drop settling (nominal and with the payload) against the slowest pole's decay, each
    point labelled with its worst PM and |T_y|; the single-mode ln(20)/sigma curve beside."""
    from diagrams.plotting import plt, save_figure

    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    d = np.array([p.min_decay_rate for p in points])
    ax.plot(d, [p.load_drop_s for p in points], "o-", label="load drop, nominal")
    ax.plot(d, [p.load_drop_payload_s for p in points], "s--",
            label=f"load drop, {points[0].payload_kg:g} kg kept on")
    grid = np.linspace(max(0.5, 0.8 * d.min()), 1.1 * d.max(), 100)
    ax.plot(grid, np.log(20.0) / grid, "k:", label="ln(20) / decay (one mode)")
    for p in points:
        ax.annotate(f"PM {min(p.phase_margin_deg):.0f} deg, T {max(p.max_complementary_db):.2f} dB",
                    (p.min_decay_rate, p.load_drop_s), textcoords="offset points", xytext=(4, 6), fontsize=7)
    ax.axhline(1.0, color="grey", lw=0.8)
    ax.set_xlabel("slowest MIMO pole above 1 Hz, decay rate (1/s)")
    ax.set_ylabel("5 % settling (s)")
    ax.legend(fontsize=8)
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    save_figure(fig, path)
