"""``elastic-hinf export DESIGN.json --out DIR [--name PREFIX] [--arm ARM.json [--arm-override]] ...``.

Writes ``PREFIX.h`` and ``PREFIX.c`` (default prefix ``elastic_hinf``): the discrete preview
H-infinity law of the controller file and the rigid compensator of eq (4) with the rigid
parameters of the arm the controller file records (:mod:`diagrams.recorded_arm`: ``--arm`` must
equal it unless ``--arm-override``; a file that records none uses ``--arm`` or the built-in arm,
with a warning), dependency-free C99 for a real-time target (:mod:`diagrams.c_export`; the
calling sequence is in the README). For a coupled design it also writes the nonlinear remainder
feedforward that ``simulate`` and ``reproduce`` add to the coupled loop (``PREFIX_remainder``,
with the file's estimate: that arm with the identified K, F_v, F_vm; it takes the desired link
motion's derivatives up to the 4th at mid-sample), so the exported loop is the simulated one;
``--no-remainder`` leaves it out. The controller file is checked first
(:mod:`diagrams.controller_proof`: its digest, ``--allow-edited`` accepting edited matrices with a
warning, its gains and its nominal closed loop).
"""

from __future__ import annotations

import re
from pathlib import Path

from diagrams.controller_proof import add_allow_edited_option, check_controller_file
from diagrams.inputs import load_input
from diagrams.outputs import add_force_option, check_output_folder, staged_folder
from diagrams.recorded_arm import add_arm_options, controller_arm, controller_estimate


def register(sub) -> None:
    p = sub.add_parser("export", help="write the controller and the compensator as C99 code")
    p.add_argument("design", type=Path, help="controller file (elastic-hinf design)")
    p.add_argument("--out", required=True, type=Path, help="output folder")
    p.add_argument("--name", default="elastic_hinf",
                   help="prefix of the files and symbols (default elastic_hinf)")
    add_arm_options(p, "the compensator of eq (4)")
    add_allow_edited_option(p)
    p.add_argument("--no-remainder", action="store_true",
                   help="leave out the nonlinear remainder feedforward of a coupled design (the exported "
                        "loop is then Fig. 4 alone, not the loop simulate runs)")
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

    args.name = _c_prefix("--name", args.name)
    check_output_folder(args.out, inputs=[args.design, args.arm], force=args.force)
    cf = load_input(load_controllers, args.design)
    law = cf.law
    arm, where = controller_arm(cf, args.design, args.arm, args.arm_override)
    estimate = controller_estimate(cf, args.design, arm)  # the remainder's: identified K, F_v, F_vm
    check_controller_file(cf, args.design, estimate, where, args.allow_edited)
    with staged_folder(args.out) as out:
        remainder = law.structure == "coupled" and not args.no_remainder
        h, c = (args.out / p.name for p in export_c(law, arm, out, args.name, remainder=remainder,
                                                            estimate=estimate))
    print(f"wrote {h} and {c}: {law.n} joints, Na = {law.anticipation_samples}, structure {law.structure}, "
          f"Ts = {law.sample_time:g} s, compensator of eq (4) from {where}")
    if remainder:
        print(f"the coupled loop's nonlinear remainder feedforward is exported ({args.name}_remainder: the "
              "link motion's derivatives up to the 4th at mid-sample in, u_res out; docs/export.md)")
    elif law.structure == "coupled":
        print("note: --no-remainder: the nonlinear remainder feedforward that `simulate` and `reproduce` add "
              "to the coupled loop is not exported; the exported loop is Fig. 4 (docs/export.md)")
    return 0
