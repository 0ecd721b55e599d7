"""The arm a command runs a controller file with: the one the file records, ``--arm`` checked
against it.

A controller file (version 5 on, :mod:`design.control.controller_file`) records the rigid model
it was designed with (``rigid_model``: the ArmParameters of the identified model file or of
``design --arm``). ``export``, ``simulate`` and ``replay`` use that arm: its rigid fields and
rotor inertias are the compensator of eq (4), and ``simulate`` runs its nonlinear model. An
``--arm`` that differs from the recorded one in any field is refused with one line naming the
first differing field, unless ``--arm-override`` is given (then it is used, with a warning). A
file that records no arm (version 1-4) is run with ``--arm`` or the built-in arm, with a warning
naming the arm used.

The file also records the controllers' estimate (``estimated_arm``: that rigid model with the
identified K, F_v, F_vm). :func:`controller_estimate` is the arm in use with those elastic
parameters: the arm G_0, the H_ff and the coupled loop's remainder feedforward stand for, and the
arm ``simulate`` runs (the best model of the robot the file knows).
"""

from __future__ import annotations

import dataclasses
import warnings
from pathlib import Path

from diagrams.inputs import load_input
from systems.arm_parameters import ArmParameters, assist_arm

BUILT_IN = "the built-in arm (elastic-hinf arm)"
"""How messages name :func:`systems.arm_parameters.assist_arm`."""


def add_arm_options(parser, what: str) -> None:
    """``--arm`` and ``--arm-override`` of a command that runs a controller file; ``what`` says
    what the arm is used for (help text)."""
    parser.add_argument("--arm", type=Path, default=None,
                        help=f"ArmParameters JSON for {what} (default: the arm the controller file records; "
                             "refused if it differs from it, unless --arm-override)")
    parser.add_argument("--arm-override", action="store_true",
                        help="use --arm even though it differs from the arm the controller file records "
                             "(a warning is printed)")


def first_difference(recorded: ArmParameters, given: ArmParameters) -> str | None:
    """The first field of ``given`` that differs from ``recorded`` (``masses[1] = 1.3 (recorded
    1.4)``, values in the field's SI unit), in the dataclass's field order; None when every field
    is equal (exactly: the controller file stores ``repr`` floats)."""
    for f in dataclasses.fields(ArmParameters):
        a, b = getattr(recorded, f.name), getattr(given, f.name)
        if isinstance(a, tuple):
            if len(a) != len(b):
                return f"{f.name} has {len(b)} entries (recorded {len(a)})"
            for i, (x, y) in enumerate(zip(a, b, strict=True)):
                if x != y:
                    return f"{f.name}[{i}] = {y!r} (recorded {x!r})"
        elif a != b:
            return f"{f.name} = {b!r} (recorded {a!r})"
    return None


def recorded_arm(cf, design_path) -> ArmParameters | None:
    """The ArmParameters the controller file ``cf`` (read from ``design_path``) records, None if
    it records none; ``ValueError`` naming the file when the recorded object is not a valid arm."""
    if cf.rigid_model is None:
        return None
    return ArmParameters.from_dict(cf.rigid_model, source=f"{design_path}: rigid_model")


def controller_arm(cf, design_path, arm_path=None, override: bool = False) -> tuple[ArmParameters, str]:
    """(arm, where it came from) to run the controller file ``cf`` of ``design_path`` with.

    The recorded arm (:func:`recorded_arm`) unless ``arm_path`` (``--arm``) is given; a given arm
    that differs from the recorded one raises ``ValueError`` naming the first differing field
    (:func:`first_difference`) unless ``override`` (``--arm-override``), which warns instead. A
    file without a recorded arm runs with ``--arm`` or :data:`BUILT_IN`, with a ``UserWarning``
    naming it. ``ValueError`` too when the arm's joint count is not the controller's, or for
    ``override`` without ``arm_path``.
    """
    if override and arm_path is None:
        raise ValueError("--arm-override needs --arm (the arm to use instead of the recorded one)")
    recorded = recorded_arm(cf, design_path)
    given = None if arm_path is None else load_input(ArmParameters.load, arm_path, "--arm")
    if recorded is None:
        arm, where = (assist_arm(), BUILT_IN) if given is None else (given, f"--arm {arm_path}")
        warnings.warn(f"{design_path} records no arm (a controller file written before the arm was "
                      f"recorded): using {where}; re-running `elastic-hinf design` records it",
                      UserWarning, stacklevel=2)
    elif given is None:
        arm, where = recorded, f"the arm recorded in {design_path}"
    else:
        diff = first_difference(recorded, given)
        if diff is not None and not override:
            raise ValueError(f"--arm {arm_path} differs from the arm {design_path} was designed with: "
                             f"{diff}; omit --arm to use the recorded arm, or add --arm-override")
        if diff is not None:
            warnings.warn(f"--arm-override: using --arm {arm_path}, which differs from the arm {design_path} "
                          f"was designed with: {diff}", UserWarning, stacklevel=2)
        arm, where = given, f"--arm {arm_path}"
    n = len(cf.joints)
    if arm.n != n:
        raise ValueError(f"{where} has {arm.n} joints, the controller file {design_path} {n}")
    return arm, where


def controller_estimate(cf, design_path, arm: ArmParameters) -> ArmParameters:
    """``arm`` (from :func:`controller_arm`) with the K, F_v, F_vm of the estimate the controller
    file ``cf`` records (``estimated_arm``: the identified ones); ``arm`` itself when the file
    records none. ``ValueError`` naming the file when the recorded object is not a valid arm of
    ``arm``'s joint count."""
    if cf.estimated_arm is None:
        return arm
    est = ArmParameters.from_dict(cf.estimated_arm, source=f"{design_path}: estimated_arm")
    if est.n != arm.n:
        raise ValueError(f"{design_path}: estimated_arm has {est.n} joints, the arm {arm.n}")
    return arm.replace(stiffness=est.stiffness, link_friction=est.link_friction,
                       motor_friction=est.motor_friction)
