"""``elastic-hinf identify DIR --out model.json [--arm arm.json]``: Section III from the files.

Reads only the data folder (simulated or measured), estimates the FRF with its variance per
configuration (eqs (13)-(14)), fits K, F_v, F_vm per configuration (eqs (15)-(16)) with the rigid
model of ``--arm`` held fixed (default: the built-in arm; its elastic values are the starting
point, scaled by ``--start-scale``), computes W_Delta (the bound of the per-configuration grey-box
models' spread, raised where the noise-subtracted FRF deviation exceeds it; the one every design
uses) and the Section III-D FRF-based bound as a diagnostic, and writes the identified model.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from design.identification.greybox import WEIGHTINGS
from design.identification.model import SE_WARNING_FRACTION
from diagrams.identification.model import elastic_vector
from diagrams.identification.options import arm_from_args
from diagrams.identification.pipeline import identify_from_folder
from diagrams.outputs import add_force_option, check_output_file, staged_file


def register(sub) -> None:
    p = sub.add_parser("identify", help="identify G0, K, Fv, Fvm and W_Delta from a data folder")
    p.add_argument("folder", type=Path, help="data folder (manifest.json + CSVs)")
    p.add_argument("--out", required=True, type=Path, help="identified-model JSON to write")
    p.add_argument("--arm", type=Path, default=None, help="rigid model as ArmParameters JSON")
    p.add_argument("--weighting", choices=WEIGHTINGS, default="inverse-sigma",
                   help="W_k of eq (16): the paper's 1/sigma or |G|^2/sigma^2")
    p.add_argument("--max-order", type=int, default=4,
                   help="largest order of the FRF-based W_Delta (diagnostic) and of the FRF raise factor")
    p.add_argument("--start-scale", type=float, default=1.0,
                   help="starting point of the fit = this x the arm's K, F_v, F_vm (in [1e-3, 1e3])")
    add_force_option(p)
    p.set_defaults(func=run)


START_SCALE_RANGE = (1e-3, 1e3)
"""Accepted ``--start-scale`` (the fit searches log(p) within a bounded span around the start):
inf once failed with "p0 must be 3n = 6 positive values", 1e300 with scipy's "Residuals are not
finite in the initial point", 1e-300 in the written model's standard errors."""


def run(args) -> int:
    folder = Path(args.folder)
    if not folder.exists():
        raise ValueError(f"{folder}: folder not found (give the data folder: manifest.json and the CSVs)")
    if not folder.is_dir():
        raise ValueError(f"{folder} is a file; give the data folder (manifest.json and the CSVs)")
    lo, hi = START_SCALE_RANGE
    if not lo <= args.start_scale <= hi:
        raise ValueError(f"--start-scale must lie in [{lo:g}, {hi:g}], got {args.start_scale}")
    inputs = [args.arm] + (list(folder.iterdir()) if folder.is_dir() else [])
    check_output_file(args.out, inputs=inputs, force=args.force)
    rigid = arm_from_args(args)
    model = identify_from_folder(args.folder, rigid, initial_guess=args.start_scale * elastic_vector(rigid),
                                 max_order=args.max_order, weighting=args.weighting)
    with staged_file(args.out) as tmp:
        model.save(tmp)
    with np.printoptions(precision=3, suppress=True):
        print(f"K = {model.stiffness} +/- {model.stiffness_se} N m/rad")
        print(f"F_v = {model.link_friction} +/- {model.link_friction_se} N m s/rad")
        print(f"F_vm = {model.motor_friction} +/- {model.motor_friction_se} N m s/rad")
        print(f"resonances (min, max) over {len(model.configurations)} configurations, Hz: "
              f"{model.resonance_range_hz.tolist()}")
    md = model.metadata
    print(f"fit residual (median log-magnitude misfit over its variance, 0.45 within the noise): max "
          f"{max(md['fit_residual']):.3g} over the configurations (at most {md['fit_residual_limit']:g})")
    print_w_delta_summary(model)
    for name, i, ratio in model.poorly_determined():
        print(f"warning: {name} of joint {i + 1}: standard error {ratio:.2f} x its estimate (more than "
              f"{SE_WARNING_FRACTION:g}): the data hardly determine it; check the excitation and the data")
    print(f"wrote {args.out}")
    return 0


def print_w_delta_summary(model) -> None:
    """The W_Delta route and, per joint and band, max Delta_FRF / Delta_par and / |W_par|."""
    md = model.metadata
    print(f"W_Delta ({md['w_delta_source']}): orders {md['w_delta_order']}, raised by the FRF "
          f"{md['w_delta_raised_by_frf']}; noise coverage c = "
          f"{', '.join(f'{c:.2f}' for c in sorted(set(md['noise_coverage'])))}")
    print("noise-subtracted FRF deviation / parametric spread (/ its bound |W_par|), max per band:")
    for j in range(model.n):
        cells = [f"{lo:.1f}-{hi:.1f} Hz {r[j][j]:.3g} ({q[j][j]:.3g})" for (lo, hi), r, q
                 in zip(md["frf_bands_hz"], md["frf_to_spread"], md["frf_to_w_parametric"], strict=True)]
        print(f"  joint {j + 1}: " + "; ".join(cells))
