"""``elastic-hinf simulate DESIGN.json --out DIR [--arm ARM.json] [--experiments 1,2,3] [--scenario FILE]``.

Checks a controller file on the nonlinear arm before it touches hardware: experiments
1 (tracking, with and without a 1 kg payload unknown to the controllers), 2 (load drop, nominal
and with a 1 kg payload that stays on) and 3 (Section V-C 0.1 rad output step on joint 2), with
the preview H-infinity controller of the file and, for comparison, the inversion-based controller
(PID tuned on the arm as :mod:`diagrams.pid_tuning` says; its margins are printed beside
Table I). The arm is the one the controller file records (:mod:`diagrams.recorded_arm`:
``--arm`` must equal it unless ``--arm-override``; a file that records none uses ``--arm`` or the
built-in arm, with a warning), with the identified K, F_v, F_vm the file records: the controllers'
estimate (eq (4), the motor reference, the remainder feedforward) and the simulated arm, the best
model of the robot the file knows. With ``--arm-override`` the simulated arm is the ``--arm``
file as it is and the estimate its rigid model with the identified K, F_v, F_vm. metrics.json
records both. The 1 kg is added to the payload the arm declares mounted (which the controllers
know): the nominal case keeps it. Writes DIR/metrics.json, DIR/figures/*.png and
DIR/diagrams/*.dot (Graphviz; PNG too when a renderer is installed; a renderer that fails is
one warning, the run goes on). The controller file is checked first
(:mod:`diagrams.controller_proof`; ``--allow-edited``).
"""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

from design import paper
from diagrams.controller_proof import add_allow_edited_option, check_controller_file
from diagrams.experiment_plots import (
    plot_load_drop,
    plot_motor_references,
    plot_output_step,
    plot_tracking_errors,
)
from diagrams.experiments import (
    build_load_drop_loop,
    build_output_step_loop,
    build_tracking_loop,
    payload_targets,
    run_load_drop,
    run_output_step,
    run_tracking,
)
from diagrams.graphviz import write_diagram_graphviz
from diagrams.inputs import load_input
from diagrams.outputs import add_force_option, check_output_folder, staged_folder
from diagrams.pid_tuning import pid_margins, tune_pid
from diagrams.recorded_arm import add_arm_options, controller_arm, controller_estimate
from diagrams.scenario import Experiments, Scenario

PAPER_TABLE_I = {f"Joint {i + 1}": tuple(row.values()) for i, row in enumerate(paper.TABLE_I)}
"""Table I of the paper per joint, in its column order (:data:`design.paper.TABLE_I`)."""


def register(sub) -> None:
    p = sub.add_parser("simulate", help="run experiments 1-3 with a controller file on the nonlinear arm")
    p.add_argument("design", type=Path, help="controller file (elastic-hinf design)")
    p.add_argument("--out", required=True, type=Path, help="output folder")
    add_arm_options(p, "the simulated arm and its compensator")
    add_allow_edited_option(p)
    p.add_argument("--experiments", default="1,2,3", help="comma-separated subset of 1,2,3 (default all)")
    p.add_argument("--scenario", type=Path, default=None,
                   help="scenario JSON whose experiments 1-3 are run (default: the built-in one; see "
                        "'elastic-hinf scenario'); its sample time must be the controller file's")
    add_force_option(p)
    p.set_defaults(func=run)


def _parse_experiments(text: str) -> list[int]:
    try:
        chosen = sorted({int(x) for x in text.split(",") if x.strip()})
    except ValueError as err:
        raise ValueError(f"--experiments must be a comma-separated subset of 1,2,3, got {text!r}") from err
    if not chosen or any(x not in (1, 2, 3) for x in chosen):
        raise ValueError(f"--experiments must be a comma-separated subset of 1,2,3, got {text!r}")
    return chosen


def run(args) -> int:
    from design.control.controller_file import load_controllers

    chosen = _parse_experiments(args.experiments)
    check_output_folder(args.out, inputs=[args.design, args.arm, args.scenario], force=args.force)
    design = load_input(load_controllers, args.design)
    experiments = _scenario_experiments(args.scenario, design.sample_time)
    horizon = design.anticipation_samples * design.sample_time
    shortest = experiments.shortest_duration
    if horizon >= shortest:
        raise ValueError(f"{args.design}: anticipation_samples {design.anticipation_samples} "
                         f"({horizon:g} s) is not shorter than the shortest experiment ({shortest:g} s)")
    arm, where = controller_arm(design, args.design, args.arm, args.arm_override)
    estimate = controller_estimate(design, args.design, arm)
    check_controller_file(design, args.design, estimate, where, args.allow_edited)
    plant = arm if args.arm_override else estimate
    print(f"arm: {where}" + ("" if estimate is arm else f", with the K, F_v, F_vm {args.design} records"))
    pid = tune_pid(estimate, sample_time=design.sample_time)
    if design.law.structure == "coupled":
        print("preview loop: coupled H_ff plus the nonlinear remainder feedforward "
              "(systems/residual_feedforward.py; exported by elastic-hinf export as PREFIX_remainder)")
    with staged_folder(args.out, last=("metrics.json",)) as out:
        _simulate(out, design, estimate, plant, pid, chosen, experiments)
    out = args.out
    print(f"wrote {out / 'metrics.json'}, {out / 'figures'}, {out / 'diagrams'}")
    return 0


def _scenario_experiments(path, sample_time: float) -> Experiments:
    """The experiments of the ``--scenario`` file (the built-in ones without it); ``ValueError``
    when the file's sample time is not the controller file's ``sample_time`` (s)."""
    from diagrams.loops.closed_loop import check_duration

    if path is None:
        return Experiments()
    scenario = load_input(Scenario.load, path, "--scenario")
    if abs(scenario.sample_time - sample_time) > 1e-12 * sample_time:
        raise ValueError(f"--scenario {path}: sample_time {scenario.sample_time:g} s differs from the "
                         f"controller file's {sample_time:g} s")
    ex = scenario.experiments
    for name in ("tracking", "load_drop", "output_step"):  # before any work, naming the field
        check_duration(getattr(ex, name).duration, sample_time,
                       f"--scenario {path}: experiments.{name}.duration")
    return ex


def _simulate(out: Path, design, arm, plant, pid, chosen, experiments: Experiments) -> None:
    """Experiments ``chosen`` (of 1, 2, 3) as ``experiments`` defines them into the folder ``out``:
    figures, diagrams, metrics.json; ``arm`` is the controllers' estimate, ``plant`` the simulated
    arm."""
    (out / "figures").mkdir(parents=True, exist_ok=True)
    metrics: dict = {"arm": plant.to_dict(), "estimate": arm.to_dict(),
                     "pid_gains": [asdict(g) for g in pid.gains]}
    payload_case = experiments.payload
    ex = {"experiments": experiments}
    print("inversion-based PID R(z) margins beside Table I (ours | paper's H_fb):")
    print(f"{'':8} {'PM deg':>8} {'wc Hz':>7} {'GM dB':>7} {'Mtau':>6} {'|S|dB':>6} {'|T|dB':>6}")
    margins = pid_margins(pid, arm)
    for i, m in enumerate(margins):
        name = f"Joint {i + 1}"
        ours = (m.phase_margin_deg, m.crossover_hz, m.gain_margin_db, m.delay_margin_samples,
                m.max_sensitivity_db, m.max_complementary_db)
        print(f"{name:8} " + " ".join(f"{v:7.2f}" for v in ours)
              + "  | " + " ".join(f"{v:.2f}" for v in PAPER_TABLE_I.get(name, ())))
    metrics["pid_margins"] = [m.to_dict() for m in margins]
    controllers = {"preview_hinf": design, "inversion_based": pid}
    for kind, ctrl in controllers.items():
        loop = build_tracking_loop(ctrl, arm, **ex)
        write_diagram_graphviz(loop.diagram, out / "diagrams" / f"{kind}_loop")
    if 1 in chosen:
        results = {}
        for kind, ctrl in controllers.items():
            loop = build_tracking_loop(ctrl, arm, **ex)
            for payload in (0.0, payload_case):
                # the experiment's payload is added to the one the arm carries (mounted, known)
                r = run_tracking(loop, plant.with_payload(plant.payload + payload), **ex)
                results[(kind, payload)] = r
                for part, rows in r.metrics.items():
                    for i, m in enumerate(rows):
                        print(f"exp 1 {kind:16} extra payload {payload:g} kg {part:4} j{i + 1}: max|e| "
                              f"{m.max_abs_error:.3e} rad, RMS {m.rms_error:.3e} rad, max|tau| "
                              f"{m.max_abs_torque:.1f} N m")
        metrics["experiment_1"] = {f"{k}_{p:g}kg": {part: [asdict(m) for m in rows]
                                                    for part, rows in r.metrics.items()}
                                   for (k, p), r in results.items()}
        targets = payload_targets(results[("preview_hinf", 0.0)], results[("preview_hinf", payload_case)],
                                  results[("inversion_based", payload_case)])
        print("targets:", targets.summary())
        metrics["experiment_1_targets"] = {**asdict(targets), "met": targets.met}
        plot_motor_references(results[("preview_hinf", 0.0)], out / "figures" / "fig7_motor_references.png")
        plot_tracking_errors([results[("preview_hinf", 0.0)], results[("preview_hinf", payload_case)]],
                             out / "figures" / "fig8_tracking_error_preview.png", **ex)
        plot_tracking_errors(list(results.values()), out / "figures" / "fig11_tracking_error_both.png", **ex)
    if 2 in chosen:
        drops = []
        for kind, ctrl in controllers.items():
            loop = build_load_drop_loop(ctrl, arm, **ex)
            for payload in (0.0, payload_case):
                r = run_load_drop(loop, plant.with_payload(plant.payload + payload), **ex)
                drops.append(r)
                print(f"exp 2 {kind:16} extra payload {payload:g} kg: 5 % settling {r.settling_time:.3f} s, "
                      f"final tip displacement {r.final_displacement * 1e3:.2f} mm")
        metrics["experiment_2"] = [{"controller": r.controller, "payload": r.payload,
                                    "settling_time": r.settling_time,
                                    "final_displacement": r.final_displacement} for r in drops]
        plot_load_drop(drops, out / "figures" / "fig9_load_drop.png", **ex)
    if 3 in chosen:
        steps = []
        for kind, ctrl in controllers.items():
            r = run_output_step(build_output_step_loop(ctrl, arm, **ex), plant, **ex)
            steps.append(r)
            print(f"exp 3 {kind:16}: 5 % settling {r.settling_time:.3f} s, overshoot "
                  f"{r.overshoot_percent:.1f} %, peak on joint 1 {r.peak_other_joint:.2e} rad")
        metrics["experiment_3"] = [{"controller": r.controller, "settling_time": r.settling_time,
                                    "overshoot_percent": r.overshoot_percent,
                                    "peak_other_joint": r.peak_other_joint} for r in steps]
        plot_output_step(steps, out / "figures" / "fig12_output_step.png")
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2, default=float))
