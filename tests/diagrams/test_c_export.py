"""The C99 export (issue 14): strict compilation, and the compiled step and compensator against
the Drake loop sample for sample (u and tau logged from simulations of the closed loop).

Reference values: the Drake ``PreviewHinfController`` and ``RigidCompensator`` outputs logged at
every sample. Tolerance: 1e-12 relative to the sums of absolute products, max_k (|C| |x_k| +
|D| |w_k|), the floating-point error bound of the dot products (the C code sums the same products
in another order than numpy's BLAS). Relative to max |u| the differences are larger: the balanced
realizations sum terms ~1e4 times larger than u (measured 1.7e5 against |u| <= 17 on the default
design), so u agrees to 3-4e-12 of max |u| there, and a numpy replay of the same matrices differs
from the Drake log by as much (3.6e-11 absolute).
"""

import ctypes
import shutil
import subprocess
from dataclasses import replace

import numpy as np
import pytest

from diagrams.c_export import compile_library, export_c, state_bytes
from diagrams.experiments import run_tracking
from diagrams.loops.preview import build_preview_loop
from diagrams.scenario import Experiments
from systems.arm_parameters import assist_arm
from systems.preview_hinf_controller import PreviewHinfController
from systems.references import LinkMotion, SinusoidSegment
from tests.support.fixture_design import coupled_law, fixture_design

CC = shutil.which("cc")
pytestmark = pytest.mark.skipif(CC is None, reason="no C compiler 'cc' on this machine: export not checked")
FLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic"]
TS = 0.004
SHORT = LinkMotion((0.0, 0.0), (SinusoidSegment((0.05, 0.03), 1.5, 0.1, 0.8, 0.2),))


def build(tmp_path, law, name="ctl"):
    """Export, compile with the strict flags (a warning fails the test) and load."""
    _, c = export_c(law, assist_arm(), tmp_path, name)
    dll = compile_library(c, tmp_path / f"lib{name}.so", CC, (*FLAGS, "-O2"))
    N = PreviewHinfController.from_law(law).stacked_matrices()[0].shape[0]
    return dll, state_bytes(law), N


def _ptr(a):
    return np.ascontiguousarray(a, dtype=float).ctypes.data_as(ctypes.POINTER(ctypes.c_double))


def save_law(path, law):
    """A controller file holding ``law`` (no figures of merit)."""
    from design.control.controller_file import ControllerFile, JointControllers, save_controllers

    ff = law.feedforward if law.structure == "coupled" else None
    per_joint = law.feedforward if ff is None else (None,) * law.n
    joints = tuple(JointControllers(fb, h) for fb, h in zip(law.feedback, per_joint, strict=True))
    save_controllers(path, ControllerFile(law.sample_time, law.anticipation_samples, joints, ff,
                                          rigid_model=assist_arm().to_dict()))
    return path


def term_scale(law, log) -> float:
    """max_k (|C| |x_k| + |D| |w_k|) along the logged run (numpy replay of the stacked law)."""
    ctrl = PreviewHinfController.from_law(law)
    A, B, C, D = ctrl.stacked_matrices()
    th0 = log["theta_ahead"][0]
    x = ctrl.rest_state(th0, th0, th0, u=log["u"][0])
    scale = 0.0
    for w in np.hstack([log["theta_ahead"], log["theta_ref"], log["measured_motor_angle"]]):
        scale = max(scale, float((np.abs(C) @ np.abs(x) + np.abs(D) @ np.abs(w)).max()))
        x = A @ x + B @ w
    return scale


def replay(dll, size, name, theta_ahead, theta, u0):
    s = ctypes.create_string_buffer(size)
    getattr(dll, f"{name}_hold")(s, _ptr(theta_ahead[0]), _ptr(u0))
    step = getattr(dll, f"{name}_step")
    out = np.zeros_like(theta_ahead)
    u = np.zeros(theta_ahead.shape[1])
    for k in range(theta_ahead.shape[0]):
        step(s, _ptr(theta_ahead[k]), _ptr(theta[k]), _ptr(u))
        out[k] = u
    return out, s


def _with_cross(law):
    """``law`` with a small link-mode cross feedback (a few percent of H_fb at 5 Hz)."""
    from design.control.cross_feedback import CrossFeedback

    cross = CrossFeedback(2, 5.0, (100.0, 100.0), ((0, 1, -0.3, 0.1), (1, 0, 0.2, 0.2)))
    return replace(law, cross_feedback=cross.discrete(law.sample_time))


@pytest.mark.parametrize("structure", ["decentralized", "coupled", "coupled with cross feedback"])
def test_step_reproduces_the_drake_controller_over_experiment_1(tmp_path, structure):
    law = {"decentralized": lambda: fixture_design(na=7), "coupled": lambda: coupled_law(7),
           "coupled with cross feedback": lambda: _with_cross(coupled_law(7))}[structure]()
    dll, size, _ = build(tmp_path, law)
    # Fig. 4 alone (H_fb, H_ff, eq (4)): the reference loop runs without the remainder feedforward,
    # whose export is checked by test_issue32_exported_loop_with_the_remainder_is_the_drake_coupled_loop
    arm = assist_arm()
    loop = build_preview_loop(law, Experiments().tracking_motion(), arm, residual_feedforward=False)
    log = run_tracking(loop, arm).log
    u_drake = log["u"]
    u_c, _ = replay(dll, size, "ctl", log["theta_ahead"], log["measured_motor_angle"], u_drake[0])
    assert np.abs(u_drake).max() > 1.0
    assert np.max(np.abs(u_c - u_drake)) <= 1e-12 * term_scale(law, log)
    # the compensator of eq (4) against the Drake RigidCompensator's logged torque: dtheta is the
    # loop's backward difference (theta[-1] = theta[0], the loop starts at rest)
    th = log["measured_motor_angle"]
    prev = np.vstack([th[:1], th[:-1]])
    dth = th / TS - prev / TS
    tau = np.zeros(2)
    comp = dll.ctl_compensate
    worst = 0.0
    for k in range(th.shape[0]):
        comp(_ptr(th[k]), _ptr(dth[k]), _ptr(u_drake[k]), _ptr(tau))
        worst = max(worst, float(np.max(np.abs(tau - log["torque"][k]))))
    assert worst <= 1e-12 * np.abs(log["torque"]).max()


@pytest.mark.parametrize("na", [0, 1, 7])
def test_delay_line_and_state_layout(tmp_path, na):
    """Na = 0, 1, 7: the rest state written by ``hold`` is the LeafSystem's ``rest_state``, and the
    compiled loop reproduces the Drake loop (its delay line included) on a short motion."""
    law = fixture_design(na=max(na, 1))
    if na == 0:
        law = replace(law, anticipation_samples=0, feedforward=tuple(h * 0.0 for h in law.feedforward))
    dll, size, N = build(tmp_path, law, f"na{na}")
    log = build_preview_loop(law, SHORT, assist_arm()).run(1.2)
    u_drake = log["u"]
    u_c, s = replay(dll, size, f"na{na}", log["theta_ahead"], log["measured_motor_angle"], u_drake[0])
    assert np.max(np.abs(u_c - u_drake)) <= 1e-12 * term_scale(law, log)
    ctrl = PreviewHinfController.from_law(law)
    th0 = log["theta_ahead"][0]
    x_rest = ctrl.rest_state(th0, th0, th0, u=u_drake[0])
    s2 = ctypes.create_string_buffer(size)
    getattr(dll, f"na{na}_hold")(s2, _ptr(th0), _ptr(u_drake[0]))
    x_c = np.frombuffer(s2.raw[:8 * N], dtype=float)
    np.testing.assert_allclose(x_c, x_rest, rtol=0, atol=1e-12 * max(1.0, np.abs(x_rest).max()))
    delay = np.frombuffer(s2.raw[8 * N:8 * (N + max(na * 2, 1))], dtype=float)
    if na:
        np.testing.assert_array_equal(delay.reshape(na, 2), np.tile(th0, (na, 1)))


def test_export_refuses_bad_names_and_arms(tmp_path):
    law = fixture_design(na=7)
    with pytest.raises(ValueError, match="C identifier"):
        export_c(law, assist_arm(), tmp_path, "1bad-name")
    with pytest.raises(ValueError, match="joints"):
        export_c(replace(law, feedback=law.feedback[:1], feedforward=law.feedforward[:1]), assist_arm(),
                 tmp_path)


def test_export_command_writes_code_that_compiles(tmp_path, capsys):
    from diagrams.cli import main

    law = coupled_law(7)
    path = save_law(tmp_path / "design.json", law)
    assert main(["export", str(path), "--out", str(tmp_path / "ctl"), "--name", "arm"]) == 0
    assert "structure coupled" in capsys.readouterr().out
    c = tmp_path / "ctl" / "arm.c"
    proc = subprocess.run([CC, *FLAGS, "-c", str(c), "-o", str(tmp_path / "arm.o")], capture_output=True,
                          text=True)
    assert proc.returncode == 0, proc.stderr
    header = (tmp_path / "ctl" / "arm.h").read_text()
    for symbol in ("arm_state", "arm_init", "arm_reset", "arm_hold", "arm_step", "arm_compensate",
                   "ARM_NA 7"):
        assert symbol in header
    assert main(["export", str(path), "--out", str(tmp_path / "bad"), "--name", "9x"]) == 2
    assert "C identifier" in capsys.readouterr().err


def test_replay_of_a_logged_run_gives_the_drake_u(tmp_path, capsys):
    """``replay`` on a log written from a Drake run (t, theta_ahead, theta): the C path and the
    numpy path both give the logged u (1e-12 of the term scale, as above), and bad logs get the
    identification files' errors (file, line, column)."""
    from diagrams.cli import main
    from diagrams.replay import log_header, replay_python

    law = coupled_law(7)
    log = build_preview_loop(law, SHORT, assist_arm()).run(1.2)
    design = save_law(tmp_path / "design.json", law)
    rows = np.column_stack([log.times, log["theta_ahead"], log["measured_motor_angle"]])
    text = ",".join(log_header(2)) + "\n" + "\n".join(",".join(repr(float(v)) for v in r) for r in rows)
    text += "\n"
    (tmp_path / "log.csv").write_text(text)
    u0 = ",".join(repr(float(v)) for v in log["u"][0])
    bound = 1e-12 * term_scale(law, log)
    for extra in ([], ["--python"]):
        out = tmp_path / f"out{len(extra)}"
        args = ["replay", str(design), str(tmp_path / "log.csv"), "--out", str(out), "--u0", u0, *extra]
        assert main(args) == 0
        u = np.loadtxt(out / "u.csv", delimiter=",", skiprows=1)[:, 1:]
        assert np.max(np.abs(u - log["u"])) <= bound
    assert "C step function" in capsys.readouterr().out
    assert np.max(np.abs(replay_python(law, log["theta_ahead"], log["measured_motor_angle"], log["u"][0])
                         - log["u"])) <= bound
    bad = text.replace("theta_ahead_2", "theta_ahead_3", 1)
    (tmp_path / "bad.csv").write_text(bad)
    assert main(["replay", str(design), str(tmp_path / "bad.csv"), "--out", str(tmp_path / "b")]) == 2
    assert "bad.csv: line 1: header" in capsys.readouterr().err
    lines = text.splitlines()
    lines[5] = lines[5].replace(lines[5].split(",")[0], "9.0", 1)
    (tmp_path / "late.csv").write_text("\n".join(lines) + "\n")
    assert main(["replay", str(design), str(tmp_path / "late.csv"), "--out", str(tmp_path / "c")]) == 2
    err = capsys.readouterr().err
    assert "line 6: t = 9.0 s disagrees with the controller file's sample_time 0.004 s" in err


def test_issue32_header_documents_every_function_and_writes_shortest_constants(tmp_path):
    """Every prototype of ``PREFIX.h`` follows its own comment (inputs, units), the files do not
    send the reader to each other ("see PREFIX.c" / "see PREFIX.h"), and every floating constant
    of both files is in its shortest round-trip form (``repr(float(token)) == token``; the
    sample time prints 0.004, not 0.0040000000000000001)."""
    import re

    h, c = export_c(coupled_law(7), assist_arm(), tmp_path, "arm")
    header, code = h.read_text(), c.read_text()
    assert "#define ARM_SAMPLE_TIME 0.004 " in header
    for text in (header, code):
        assert "see arm.c" not in text and "see arm.h" not in text
    names = re.findall(r"^void (arm_\w+)\(", header, flags=re.M)
    assert set(names) == {"arm_init", "arm_reset", "arm_hold", "arm_step", "arm_compensate",
                          "arm_rest_input"}
    for name in names:
        before = header[:header.index(f"void {name}(")].rstrip()
        assert before.endswith("*/"), name
        comment = before[before.rindex("/*"):]
        assert "rad" in comment or name == "arm_init", (name, comment)
    floats = re.findall(r"(?<![\w.])-?(?:\d+\.\d+(?:e[-+]?\d+)?|\d+e[-+]?\d+)(?![\w.])", header + code)
    assert len(floats) > 300
    assert [t for t in floats if repr(float(t)) != t] == []


def test_issue32_rest_input_inverts_eq_4_at_rest(tmp_path):
    """``PREFIX_rest_input(theta0, tau0, u0)`` then ``PREFIX_compensate(theta0, 0, u0)`` gives back
    tau0 (1e-12 of |tau0| + |tau_G|), and u0 is (M_L(theta0) + J)^-1 (tau0 - tau_G(theta0)) of
    the generic n-link eq (4) (:func:`systems.rigid_body.rigid_terms`, 1e-12 relative), at 100
    seeded random rest poses and torques."""
    from systems.rigid_body import rigid_terms

    arm = assist_arm().with_payload(0.5)
    _, c = export_c(fixture_design(na=7), arm, tmp_path, "rest")
    dll = compile_library(c, tmp_path / "librest.so", CC, (*FLAGS, "-O2"))
    rng = np.random.default_rng(32)
    J = np.diag(arm.rotor_inertias)
    for _ in range(100):
        theta0, tau0 = rng.uniform(-np.pi, np.pi, 2), rng.uniform(-40, 40, 2)
        u0, tau = np.zeros(2), np.zeros(2)
        dll.rest_rest_input(_ptr(theta0), _ptr(tau0), _ptr(u0))
        dll.rest_compensate(_ptr(theta0), _ptr(np.zeros(2)), _ptr(u0), _ptr(tau))
        M, _, g = rigid_terms(arm, list(theta0), [0.0, 0.0])
        assert np.max(np.abs(tau - tau0)) <= 1e-12 * (np.max(np.abs(tau0)) + np.max(np.abs(g)))
        ref = np.linalg.solve(M + J, tau0 - g)
        np.testing.assert_allclose(u0, ref, rtol=1e-12, atol=1e-12 * np.max(np.abs(ref)))


def _remainder_replay(dll, name, law, log, motion):
    """The exported loop with the remainder on a logged run: per sample ``name_step``, then
    ``name_remainder`` on the link motion's jet at t_k + Ts/2, then ``name_compensate`` on
    u + u_res with the loop's backward difference; returns (u, u_res at rest, tau)."""
    ts = law.sample_time
    s = ctypes.create_string_buffer(state_bytes(law))
    rs = ctypes.create_string_buffer(4 * 8)
    th, ahead = log["measured_motor_angle"], log["theta_ahead"]
    getattr(dll, f"{name}_hold")(s, _ptr(ahead[0]), _ptr(log["u"][0]))
    rest = np.zeros(2)
    getattr(dll, f"{name}_remainder_rest")(rs, _ptr(np.array(motion.flat(0.5 * ts))), _ptr(rest))
    u_out, tau_out = np.zeros_like(th), np.zeros_like(th)
    u, u_res, tau = np.zeros(2), np.zeros(2), np.zeros(2)
    prev = th[0]
    for k in range(th.shape[0]):
        thk = np.ascontiguousarray(th[k])
        dth = thk / ts - prev / ts
        prev = thk
        getattr(dll, f"{name}_step")(s, _ptr(ahead[k]), _ptr(thk), _ptr(u))
        jet = np.array(motion.flat(log.times[k] + 0.5 * ts))
        getattr(dll, f"{name}_remainder")(rs, _ptr(jet), _ptr(u_res))
        total = u + u_res
        getattr(dll, f"{name}_compensate")(_ptr(thk), _ptr(dth), _ptr(total), _ptr(tau))
        u_out[k], tau_out[k] = u, tau
    return u_out, rest, tau_out


@pytest.mark.parametrize("na", [0, 1, 7])
def test_issue32_exported_loop_with_the_remainder_is_the_drake_coupled_loop(tmp_path, na):
    """The coupled law exported with its nonlinear remainder feedforward (``remainder=True``, as
    ``export`` does for a coupled file), linearized at q_0 = (0.1, -0.2) rad away from the motion's
    start (so the remainder at rest is not zero): driven by the Drake loop's theta (remainder on,
    its default), the compiled u is the logged u (1e-12 of the term scale, as above) and the
    compiled tau = eq (4) of u + u_res is the logged torque within that bound carried through
    eq (4) (times max row sum of |M_L + J|, plus 1e-12 of max |tau|); at rest, u_res plus the
    held u is the holding input of the loop's start. Na = 7 runs experiment 1, Na = 0 and 1 a
    1.2 s motion. Without u_res the torque is off by more than 1e-4 of max |tau|: the remainder
    is in the compared torque. Measured: 4.3e-14, 6.4e-10, 1.5e-10 N m (Na = 0, 1, 7) of max |tau|
    86.5, 85.4, 92.7 N m."""
    from diagrams.loops.compensated_arm import holding_input
    from systems.rigid_body import rigid_terms

    law = replace(coupled_law(max(na, 1)), nominal_configuration=(0.1, -0.2))
    if na == 0:
        law = replace(law, anticipation_samples=0, feedforward=law.feedforward * 0.0)
    arm = assist_arm()
    motion = Experiments().tracking_motion() if na == 7 else SHORT
    loop = build_preview_loop(law, motion, arm)
    log = run_tracking(loop, arm).log if na == 7 else loop.run(1.2)
    _, c = export_c(law, arm, tmp_path, "rem", remainder=True)
    dll = compile_library(c, tmp_path / "librem.so", CC, (*FLAGS, "-O2"))
    u, rest, tau = _remainder_replay(dll, "rem", law, log, motion)
    scale = term_scale(law, log)
    assert np.max(np.abs(u - log["u"])) <= 1e-12 * scale
    M, _, _ = rigid_terms(arm, [0.0, 0.0], [0.0, 0.0])
    gain = np.abs(M + np.diag(arm.rotor_inertias)).sum(axis=1).max()
    bound = 1e-12 * scale * gain + 1e-12 * np.abs(log["torque"]).max()
    assert np.max(np.abs(tau - log["torque"])) <= bound
    assert np.abs(rest).max() > 1e-5  # measured (-6.0e-5, 2.8e-4) rad/s^2: second order in q_0's offset
    th0 = log["measured_motor_angle"][0]
    q_start = np.asarray(motion.derivatives(0.0)[0])
    held = holding_input(arm, th0, np.asarray(arm.stiffness) * (th0 - q_start))
    np.testing.assert_allclose(log["u"][0] + rest, held, rtol=1e-9, atol=1e-12)
    # the remainder matters in the compared torque
    th = log["measured_motor_angle"]
    prev = np.vstack([th[:1], th[:-1]])
    plain = np.zeros_like(tau)
    for k in range(th.shape[0]):
        dll.rem_compensate(_ptr(th[k]), _ptr(th[k] / TS - prev[k] / TS), _ptr(log["u"][k]), _ptr(plain[k]))
    assert np.max(np.abs(plain - log["torque"])) > 1e-4 * np.abs(log["torque"]).max()
