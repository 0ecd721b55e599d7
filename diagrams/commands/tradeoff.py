"""``elastic-hinf tradeoff MODEL.json --out DIR [--arm ARM.json] [--spec SPEC.json] [--bounds 2,2.5,3,4,5]``:
the load drop (Fig. 9) against the margins, one structured design per decay bound
(:mod:`diagrams.load_drop_tradeoff`).

The load drop is simulated on the nonlinear arm of the identified model: the rigid model of
``--arm`` (else the one ``identify`` recorded) with the identified K, F_v, F_vm. Writes
``DIR/tradeoff.csv`` and ``DIR/tradeoff.png`` and prints the table and its summary.
"""

from __future__ import annotations

import csv
from pathlib import Path

from design.analysis.spec import DesignSpec
from diagrams.inputs import load_input
from diagrams.outputs import add_force_option, check_output_folder, staged_folder


def _bounds(text: str) -> tuple[float, ...]:
    from diagrams.load_drop_tradeoff import check_bounds

    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise ValueError(f"--bounds must be comma-separated decay rates in 1/s, got {text!r}") from None
    return check_bounds(values, "--bounds")


def register(sub) -> None:
    from diagrams.load_drop_tradeoff import DECAY_BOUNDS

    p = sub.add_parser("tradeoff", help="load-drop settling against the margins, one design per decay bound")
    p.add_argument("model", type=Path, help="identified model JSON (elastic-hinf identify)")
    p.add_argument("--out", required=True, type=Path, help="output folder (tradeoff.csv, tradeoff.png)")
    p.add_argument("--arm", type=Path, default=None,
                   help="rigid model as ArmParameters JSON (default: the one identify recorded)")
    p.add_argument("--spec", type=Path, default=None, help="base design spec JSON (default: Table I)")
    p.add_argument("--bounds", type=str, default=",".join(f"{b:g}" for b in DECAY_BOUNDS),
                   help="decay bounds of the MIMO poles, 1/s, comma-separated (default %(default)s)")
    add_force_option(p)
    p.set_defaults(func=run)


def run(args) -> int:
    from design.identification.model import IdentifiedModel
    from diagrams.commands.design import check_designable, check_spec_for_model, design_config, rigid_model
    from diagrams.design_inputs import configuration_models, identified_spread_models
    from diagrams.load_drop_tradeoff import load_drop_tradeoff, plot_tradeoff, summary
    from diagrams.reproduce import estimated_arm

    bounds = _bounds(args.bounds)
    check_output_folder(args.out, inputs=[args.model, args.arm, args.spec], force=args.force)
    spec = DesignSpec() if args.spec is None else load_input(DesignSpec.load, args.spec, "--spec")
    model = load_input(IdentifiedModel.load, args.model)
    check_designable(model, args.model)
    check_spec_for_model(spec, model, f"--spec {args.spec}" if args.spec else "the default spec")
    rigid = rigid_model(model, args.arm, args.model)
    models = configuration_models(rigid, model.configurations, model.configuration_parameters)
    spread = identified_spread_models(rigid, model.configurations, model.configuration_parameters, spec)
    arm = estimated_arm(rigid, model)

    def show(p):
        r = p.row()
        print(f"decay bound {p.decay_bound:g} 1/s: " + ", ".join(f"{k} {v}" for k, v in r.items()
                                                               if k != "decay_bound_per_s"), flush=True)

    points = load_drop_tradeoff(model.G0, model.w_delta, model.resonance_range_hz, models, arm, arm,
                                spec=spec, bounds=bounds, progress=show, spread=spread,
                                config=design_config(model))
    rows = [p.row() for p in points]
    with staged_folder(args.out) as out:
        with open(out / "tradeoff.csv", "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)
        plot_tradeoff(points, out / "tradeoff.png")
    for line in summary(points):
        print(line)
    print(f"wrote {args.out / 'tradeoff.csv'}, {args.out / 'tradeoff.png'}")
    return 0
