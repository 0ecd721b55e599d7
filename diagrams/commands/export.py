"""``elastic-hinf export DESIGN.json --out DIR [--name PREFIX] [--arm ARM.json]``: C99 code.

Writes ``PREFIX.h`` and ``PREFIX.c`` (default prefix ``elastic_hinf``): the discrete preview
H-infinity law of the controller file and the rigid compensator of eq (4) with the rigid
parameters of ``--arm`` (default: the built-in arm), dependency-free C99 for a real-time target
(:mod:`diagrams.c_export`; the calling sequence is in the README).
"""

from __future__ import annotations

import re
from pathlib import Path

from diagrams.inputs import load_input
from diagrams.outputs import add_force_option, check_output_folder, staged_folder


def register(sub) -> None:
    p = sub.add_parser("export", help="write the controller and the compensator as C99 code")
    p.add_argument("design", type=Path, help="controller file (elastic-hinf design)")
    p.add_argument("--out", required=True, type=Path, help="output folder")
    p.add_argument("--name", default="elastic_hinf",
                   help="prefix of the files and symbols (default elastic_hinf)")
    p.add_argument("--arm", type=Path, default=None,
                   help="ArmParameters JSON of the compensator (default: the built-in arm)")
    add_force_option(p)
    p.set_defaults(func=run)


C_STANDARD_HEADERS = frozenset({
    "assert", "complex", "ctype", "errno", "fenv", "float", "inttypes", "iso646", "limits", "locale", "math",
    "setjmp", "signal", "stdalign", "stdarg", "stdatomic", "stdbool", "stddef", "stdint", "stdio", "stdlib",
    "stdnoreturn", "string", "tgmath", "threads", "time", "uchar", "wchar", "wctype"})
"""The headers of the C standard library (C11): an exported ``NAME.h`` of one of these names
shadows it for every file compiled with ``-I.`` (``--name math`` wrote a ``math.h``)."""

MAX_NAME = 63
"""Longest ``--name``: the significant initial characters of an identifier that C99 guarantees
(5.2.4.1)."""


def _c_prefix(name: str, value: str) -> str:
    """``value`` of option ``name`` as the prefix of the exported files and symbols: a C identifier
    of at most :data:`MAX_NAME` characters that names no C standard header (``ValueError`` with the
    true reason)."""
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", value):
        return value  # not an identifier: the export's own message says so
    if len(value) > MAX_NAME:
        raise ValueError(f"{name}: {len(value)} characters, more than the {MAX_NAME} significant initial "
                         f"characters of an identifier C99 guarantees (5.2.4.1); give a shorter prefix")
    if value.lower() in C_STANDARD_HEADERS:
        raise ValueError(f"{name} {value}: the export would write {value}.h, which shadows the C standard "
                         f"header <{value.lower()}.h> for every file compiled with -I.; give another prefix")
    return value


def run(args) -> int:
    from design.control.controller_file import load_controllers
    from diagrams.c_export import export_c
    from systems.arm_parameters import ArmParameters, assist_arm

    args.name = _c_prefix("--name", args.name)
    check_output_folder(args.out, inputs=[args.design, args.arm], force=args.force)
    law = load_input(load_controllers, args.design).law
    arm = load_input(ArmParameters.load, args.arm, "--arm") if args.arm else assist_arm()
    with staged_folder(args.out) as out:
        h, c = (args.out / p.name for p in export_c(law, arm, out, args.name))
    print(f"wrote {h} and {c}: {law.n} joints, Na = {law.anticipation_samples}, structure {law.structure}, "
          f"Ts = {law.sample_time:g} s")
    if law.structure == "coupled":
        print("note: the nonlinear remainder feedforward that `simulate` and `reproduce` add to the coupled "
              "loop is not exported; the exported loop is Fig. 4 (docs/export.md)")
    return 0
