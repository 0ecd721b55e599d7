"""Replay a recorded robot log through a controller file: the u it would have sent.

Log format (a CSV beside the identification data format of :mod:`design.identification.data`,
read by the same validator): header ``t,theta_ahead_1..theta_ahead_n,theta_1..theta_n``, one row
per sample at the controller file's sample time, t in s, angles in rad; theta_ahead is the motor
reference Na samples ahead, theta the measured motor angle, as the controller received them.

The controller starts at rest at theta_ahead[0] (``name_hold`` of the C export with ``u0``, zero
effort by default) and runs u[k] = H_fb (theta_ahead[k - Na] - theta[k]) + H_ff theta_ahead[k]
(the delay line filled with theta_ahead[0]). With a C compiler the exported C step function
(:mod:`diagrams.c_export`) runs the log; without one the same stacked matrices run in numpy.

The torque the rigid compensator of eq (4) would have sent with that u (:func:`compensated_torque`,
``replay``'s ``tau.csv``) uses the arm of the controller file (:mod:`diagrams.recorded_arm`) and
the loop's backward difference dtheta[k] = (theta[k] - theta[k-1]) / Ts, theta[-1] = theta[0].
"""

from __future__ import annotations

import ctypes
import tempfile
from pathlib import Path

import numpy as np

from design.identification.data import read_samples
from systems.preview_hinf_controller import PreviewHinfController

MAX_ANGLE_RAD = 8 * np.pi
"""Largest |theta_ahead| and |theta| of a replay log, rad: four turns of a revolute joint either
way (the arm's links move within +/- pi/2 rad in every scenario of the package). A corrupted line
of theta_1 = 1e300 passed and gave a u.csv with |u| up to 1.2e305 rad/s^2."""

MAX_U_RAD_S2 = 1e4
"""Largest |u| of ``--u0``, rad/s^2: 2500 x the identification's 4 rad/s^2 RMS input, 10^3 g at
the built-in arm's 0.25 m link tips; 1e300 was accepted."""


def check_angles(name: str, values, where: str, columns) -> None:
    """``ValueError`` ``"WHERE: line L, column 'C': NAME ... outside ..."`` for the first angle of
    ``values`` (rows = log lines from line 2) beyond :data:`MAX_ANGLE_RAD`."""
    bad = np.argwhere(~(np.abs(values) <= MAX_ANGLE_RAD))
    if bad.size:
        row, col = (int(v) for v in bad[0])
        raise ValueError(f"{where}: line {row + 2}, column '{columns[col]}': {name} {values[row, col]:g} rad "
                         f"is outside the physical range of a motor angle, |angle| <= "
                         f"{MAX_ANGLE_RAD:.4g} rad (four turns)")


def parse_u0(name: str, text: str, n: int) -> np.ndarray:
    """The holding u of option ``name``: n comma-separated finite numbers within
    +/- :data:`MAX_U_RAD_S2` rad/s^2 (``ValueError`` naming the option and the value's position)."""
    try:
        u0 = np.array([float(v) for v in text.split(",")])
    except ValueError:
        raise ValueError(f"{name} must be {n} comma-separated numbers, got {text!r}") from None
    if u0.size != n or not np.all(np.isfinite(u0)):
        raise ValueError(f"{name} must be {n} finite numbers, got {text!r}")
    bad = np.flatnonzero(~(np.abs(u0) <= MAX_U_RAD_S2))
    if bad.size:
        i = int(bad[0])
        raise ValueError(f"{name}: value {i + 1} (u_{i + 1}) {u0[i]:g} rad/s^2 is outside the physical range "
                         f"|u| <= {MAX_U_RAD_S2:g} rad/s^2")
    return u0


class ReplayDivergedError(RuntimeError):
    """The controller's u on a log is not finite (an unstable or overflowing controller file)."""


def check_finite_u(t, u, where: str) -> None:
    """:class:`ReplayDivergedError` naming the first log line (header = line 1) where ``u`` is not
    finite: a u.csv of inf / nan would look like a result."""
    bad = np.flatnonzero(~np.all(np.isfinite(u), axis=1))
    if bad.size:
        k = int(bad[0])
        raise ReplayDivergedError(f"{where}: u is not finite from line {k + 2} (t = {float(t[k]):g} s) on; "
                                  "the controller diverges on this log")


def log_header(n: int) -> list[str]:
    """Column names of a replay log for n joints."""
    return ["t"] + [f"theta_ahead_{i + 1}" for i in range(n)] + [f"theta_{i + 1}" for i in range(n)]


def read_log(path, n: int, sample_time: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t, theta_ahead, theta) of a replay log (module docstring), strictly validated, every angle
    within :data:`MAX_ANGLE_RAD`."""
    names = log_header(n)
    data = read_samples(path, names, sample_time, whose="controller file's ")
    check_angles("angle", data[:, 1:], str(path), names[1:])
    return data[:, 0], data[:, 1:1 + n], data[:, 1 + n:]


def replay_python(law, theta_ahead, theta, u0=None) -> np.ndarray:
    """u per sample from the stacked matrices of :class:`PreviewHinfController` (numpy)."""
    n, na = law.n, law.anticipation_samples
    ctrl = PreviewHinfController.from_law(law)
    A, B, C, D = ctrl.stacked_matrices()
    th0 = theta_ahead[0]
    x = ctrl.rest_state(th0, th0, th0, u=np.zeros(n) if u0 is None else u0)
    ref = np.vstack([np.tile(th0, (na, 1)), theta_ahead])[:theta_ahead.shape[0]]
    u = np.empty_like(theta_ahead)
    for k, w in enumerate(np.hstack([theta_ahead, ref, theta])):
        u[k] = C @ x + D @ w
        x = A @ x + B @ w
    return u


def replay_c(law, theta_ahead, theta, u0=None, cc: str | None = None) -> np.ndarray:
    """u per sample from the exported C step function, compiled with ``cc`` (-O2)."""
    from diagrams.c_export import compile_library, export_c, state_bytes

    n = law.n
    with tempfile.TemporaryDirectory() as tmp:
        _, c = export_c(law, None, tmp, "replay")  # the step function only
        dll = compile_library(c, Path(tmp) / "libreplay.so", cc)

        def ptr(a):
            return np.ascontiguousarray(a, dtype=float).ctypes.data_as(ctypes.POINTER(ctypes.c_double))

        s = ctypes.create_string_buffer(state_bytes(law))
        dll.replay_hold(s, ptr(theta_ahead[0]), ptr(np.zeros(n) if u0 is None else u0))
        out = np.empty_like(theta_ahead)
        u = np.zeros(n)
        for k in range(theta_ahead.shape[0]):
            dll.replay_step(s, ptr(theta_ahead[k]), ptr(theta[k]), ptr(u))
            out[k] = u
    return out


def compensated_torque(arm, theta, u, sample_time: float) -> np.ndarray:
    """tau[k] = (M_L(theta[k]) + J) u[k] + C(theta[k], dtheta[k]) dtheta[k] + tau_G(theta[k]) (eq (4),
    N m) with the rigid parameters of ``arm`` (ArmParameters), motor angles ``theta`` (rad),
    ``u`` (rad/s^2) and dtheta the backward difference at ``sample_time`` (s), zero at k = 0."""
    from systems.rigid_body import rigid_terms

    dtheta = np.vstack([np.zeros((1, theta.shape[1])), np.diff(theta, axis=0) / sample_time])
    J = np.diag(arm.rotor_inertias)
    tau = np.empty_like(u)
    for k in range(theta.shape[0]):
        M, h, g = rigid_terms(arm, [float(v) for v in theta[k]], [float(v) for v in dtheta[k]])
        tau[k] = (M + J) @ u[k] + h + g
    return tau


def write_u(path, t, u, name: str = "u") -> Path:
    """``t,u_1..u_n`` CSV (u in rad/s^2; ``name`` ``tau``: N m), floats with repr precision."""
    n = u.shape[1]
    lines = [",".join(["t"] + [f"{name}_{i + 1}" for i in range(n)])]
    lines += [",".join(repr(float(v)) for v in row) for row in np.column_stack([t, u])]
    Path(path).write_text("\n".join(lines) + "\n")
    return Path(path)
