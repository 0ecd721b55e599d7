"""``elastic-hinf design MODEL.json --out design.json [--anticipation 7] [--config weights.json]``.

Designs the preview H-infinity controllers (Section IV-A) from an identified model, writes the
controller file, prints Table I (ours beside the paper's) and the nominal tracking errors, and
writes them as CSV next to the controller file (``<out stem>_margins.csv``, ``_tracking.csv``).
"""

from __future__ import annotations

import csv
import time
from pathlib import Path

from design.controller_file import from_design, save_controllers
from design.margins import PAPER_TABLE_I, TARGETS
from design.pipeline import design_controllers
from design.weights import DesignConfig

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
    p.add_argument("--anticipation", type=int, default=7, help="preview horizon Na in samples (default 7)")
    p.add_argument("--config", type=Path, help="JSON overrides of the default weights")
    p.set_defaults(func=run)


def table_rows(design) -> list[dict]:
    """Table I rows (ours and the paper's) as dicts."""
    rows = []
    for i, j in enumerate(design.joints):
        m = j.margins.to_dict()
        row = {"joint": i + 1, "source": "ours"}
        row.update({k: m[k] for k, _ in COLUMNS})
        row["gamma_continuous"] = j.gamma["feedback_continuous"]
        row["gamma_discrete"] = j.gamma["feedback_discrete"]
        row["stable"] = m["stable"]
        rows.append(row)
        if i < len(PAPER_TABLE_I):
            p = PAPER_TABLE_I[i].to_dict()
            prow = {"joint": i + 1, "source": "paper"}
            prow.update({k: p[k] for k, _ in COLUMNS})
            prow["gamma_continuous"] = None  # not given in the paper
            prow["gamma_discrete"] = (2.25, 2.79)[i]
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


def run(args) -> int:
    from design.identified_model import IdentifiedModel

    model = IdentifiedModel.load(args.model)
    config = DesignConfig.load(args.config, n=model.n) if args.config else None
    t0 = time.perf_counter()
    design = design_controllers(model.G0, model.w_delta, model.resonance_range_hz, config, args.anticipation)
    elapsed = time.perf_counter() - t0
    args.out.parent.mkdir(parents=True, exist_ok=True)
    save_controllers(args.out, from_design(design))
    rows = table_rows(design)
    head = ["joint", "source"] + [c for _, c in COLUMNS] + ["gamma (cont.)", "gamma (disc.)", "stable"]
    keys = ["joint", "source"] + [k for k, _ in COLUMNS] + ["gamma_continuous", "gamma_discrete", "stable"]
    print(f"Table I (discrete H_fb on the nominal model), designed in {elapsed:.2f} s")
    print(" | ".join(head))
    for r in rows:
        print(" | ".join(_fmt(r[k]) for k in keys))
    print("targets: " + ", ".join(f"{k} {op} {v}" for k, (op, v) in TARGETS.items()))
    stem = args.out.with_suffix("")
    with open(f"{stem}_margins.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)
    with open(f"{stem}_tracking.csv", "w", newline="") as fh:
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
                    f"  joint {i + 1}: {a} rad at {f} Hz: preview {pv:.3e}, feedback alone {fb:.3e}, "
                    f"ZOH inverse model {zi:.3e}"
                )
    print(f"wrote {args.out}, {stem}_margins.csv, {stem}_tracking.csv")
    return 0
