"""The checks a controller file passes before ``export``, ``replay`` or ``simulate`` use it.

A controller file (:mod:`design.control.controller_file`) is refused, with one line naming the
file, the joint or loop and the failing check, when

1. its matrices no longer match the digest ``design`` recorded (``--allow-edited`` accepts it with
   one warning; :func:`design.control.controller_file.check_digest`);
2. a controller's gain is out of the physical range (:func:`check_gains`): every Markov parameter
   (D, C B, C A B, ...) of every H_fb, H_ff and cross feedback, a gain from an angle in rad to u
   in rad/s^2 (the response at sample k to a unit impulse), must be finite and at most
   :data:`MAX_GAIN_PER_RAD` in magnitude. Those are what a realization's entries do to u: they do
   not change with a change of state coordinates, which can scale single entries of A, B, C at
   will;
3. its nominal closed loop, recomputed here, is unstable (:func:`check_nominal_closed_loop`): the
   arm the file records, with the identified K, F_v, F_vm (:func:`diagrams.recorded_arm.
   controller_estimate`), linearized by Drake at the recorded nominal configuration (G_0 as
   ``design`` builds it, :func:`diagrams.design_inputs.configuration_models`), sampled with a
   zero-order hold at the file's sample time and closed with its H_fb and cross feedback. An arm
   Drake cannot linearize there (a 1e6 kg payload) is refused as ``model`` refuses it.

Checks 2 and 3 hold with ``--allow-edited`` too.
"""

from __future__ import annotations

import math

import numpy as np

from diagrams.replay import MAX_U_RAD_S2

ENCODER_RESOLUTION_RAD = 2 * math.pi / 2**24
"""The finest angle a robot's motor encoder resolves, rad: one count of a 24-bit encoder per
motor turn (3.7e-7 rad; industrial absolute encoders have 17 to 23 bits)."""

MAX_GAIN_PER_RAD = MAX_U_RAD_S2 / ENCODER_RESOLUTION_RAD
"""Largest magnitude of a controller gain from an angle (rad) to u (rad/s^2), 2.67e10: a larger
one turns a one-count change of the finest encoder (:data:`ENCODER_RESOLUTION_RAD`) into more than
the whole physical range of u (:data:`diagrams.replay.MAX_U_RAD_S2`, 1e4 rad/s^2). Designed gains
are five orders below it: the largest Markov parameter of the four-block design of the built-in
arm at 4 ms is 8.0e4 (rad/s^2)/rad for H_fb and 1.2e5 for the coupled H_ff
(tests/design/test_controller_file_proof.py), the second difference 1/Ts^2 of a 4 ms file
6.25e4."""


def _place(name: str, row: int, col: int) -> str:
    """How a message names entry (row, col) of the controller ``name``."""
    if name.startswith("joint"):
        return name
    return f"{name} (joint {row + 1}'s u from joint {col + 1}'s input)"


def _check_system(system, name: str, source) -> None:
    """``ValueError`` naming ``source`` and ``name`` unless every Markov parameter of the discrete
    ``system`` (D, then C A^(k-1) B for k = 1 .. 2 n_states: they determine its transfer
    function) is finite and within :data:`MAX_GAIN_PER_RAD`."""
    A, B, C, D = (np.asarray(getattr(system, k), dtype=float) for k in "ABCD")
    x = B
    with np.errstate(all="ignore"):  # an overflow is reported below, not as a RuntimeWarning
        for k in range(2 * A.shape[0] + 1):
            h = D if k == 0 else C @ x
            if k:
                x = A @ x
            bad = np.argwhere(~(np.abs(h) <= MAX_GAIN_PER_RAD))
            if bad.size:
                r, c = (int(v) for v in bad[0])
                what = (f"D[{r}][{c}] = {h[r, c]:g}" if k == 0 else
                        f"the impulse response at sample {k} (C A^{k - 1} B)[{r}][{c}] = {h[r, c]:g}")
                finite = np.isfinite(h[r, c])
                bound = (f"(rad/s^2)/rad is outside the physical range of a gain, |gain| <= "
                         f"{MAX_GAIN_PER_RAD:.3g} (rad/s^2)/rad (u of {MAX_U_RAD_S2:g} rad/s^2 for one count "
                         "of a 24-bit encoder)")
                why = bound if finite else "is not a finite number (its matrices overflow a double)"
                raise ValueError(f"{source}: {_place(name, r, c)}: {what} {why}")


def check_gains(cf, source) -> None:
    """Refuse (``ValueError``, one line naming ``source``, the joint and the gain) the controller
    file ``cf`` one of whose controllers has a gain outside the physical range
    (:func:`_check_system`)."""
    for i, j in enumerate(cf.joints):
        _check_system(j.feedback, f"joint {i + 1}'s H_fb", source)
        if j.feedforward is not None:
            _check_system(j.feedforward, f"joint {i + 1}'s H_ff", source)
    if cf.feedforward is not None:
        _check_system(cf.feedforward, "the coupled H_ff", source)
    if cf.cross_feedback is not None:
        _check_system(cf.cross_feedback, "the cross feedback", source)


def closed_loop_radius(feedback, model, ts: float, cross=None) -> float:
    """Spectral radius of the nominal discrete closed loop
    (:func:`design.control.controller_file.nominal_closed_loop_poles`)."""
    from design.control.controller_file import nominal_closed_loop_poles

    return float(np.abs(nominal_closed_loop_poles(feedback, model, ts, cross)).max())


def nominal_model(estimate, configuration, where: str, source):
    """The continuous G_0 the closed loop is recomputed with: ``estimate`` (the arm in use with the
    identified K, F_v, F_vm) linearized by Drake at ``configuration`` (rad) under its own
    compensator, as ``design`` builds it; ``ValueError`` naming ``source`` and ``where`` (the
    arm's origin) when Drake cannot linearize it there."""
    from diagrams.loops.compensated_arm import linearize_compensated_arm

    try:
        return linearize_compensated_arm(estimate, configuration, estimate=estimate)
    except ValueError as err:
        raise ValueError(f"{source}: the nominal closed loop cannot be recomputed with {where}: "
                         f"{err}") from None


def check_nominal_closed_loop(cf, source, estimate, where: str) -> float:
    """Refuse (``ValueError``, one line naming ``source``, the loop and its spectral radius) the
    controller file ``cf`` whose nominal closed loop (the module docstring) has a spectral radius
    >= 1 with ``estimate`` (the arm in use with the identified K, F_v, F_vm; ``where`` names the
    arm); the joints whose loop alone (H_fb,j on G_0,jj) is unstable are named. Returns the
    radius."""
    import control

    n = len(cf.joints)
    q0 = np.zeros(n) if cf.nominal_configuration is None else np.asarray(cf.nominal_configuration, float)
    g0 = nominal_model(estimate, q0, where, source)
    feedback = [j.feedback for j in cf.joints]
    ts = cf.sample_time
    with np.errstate(all="ignore"):
        radius = closed_loop_radius(feedback, g0, ts, cf.cross_feedback)
        if radius < 1.0:
            return radius
        alone = [closed_loop_radius([feedback[j]], control.ss(g0.A, g0.B[:, [j]], g0.C[[j], :],
                                                              g0.D[[j]][:, [j]]), ts) for j in range(n)]
    loops = "H_fb" + ("" if cf.cross_feedback is None else " and the cross feedback")
    bad = [f"joint {j + 1}'s loop alone (H_fb,{j + 1} on G_{j + 1}{j + 1}) {r:.6g}"
           for j, r in enumerate(alone) if not r < 1.0]
    which = "; ".join(bad) if bad else "every joint's loop alone is stable: the coupling destabilizes it"
    raise ValueError(f"{source}: the nominal closed loop ({loops} on {where} linearized at q0 = "
                     f"{q0.tolist()} rad, sampled at {ts:g} s) is unstable: spectral radius {radius:.6g} "
                     f">= 1; {which}")


def add_allow_edited_option(parser) -> None:
    """``--allow-edited`` of a command that runs a controller file."""
    parser.add_argument("--allow-edited", action="store_true",
                        help="use a controller file whose matrices no longer match the digest design "
                             "recorded (a warning is printed; its closed loop and gains are still checked)")


def check_controller_file(cf, source, estimate, where: str, allow_edited: bool = False) -> None:
    """The checks of the module docstring, in its order, on the loaded controller file ``cf`` read
    from ``source``, with ``estimate`` the arm in use with the identified K, F_v, F_vm
    (:func:`diagrams.recorded_arm.controller_estimate`; ``where`` names it) and
    ``allow_edited`` from ``--allow-edited``."""
    from design.control.controller_file import check_digest

    check_digest(cf, source, allow_edited)
    check_gains(cf, source)
    check_nominal_closed_loop(cf, source, estimate, where)
