"""The controller file carries the arm it was designed with: ``identify --arm`` ->
``design`` -> ``export`` / ``simulate`` / ``replay`` without ``--arm`` use that arm, a differing
``--arm`` is refused naming the field, older files warn naming the arm used.

The arm is drawn with the Section V-A sampler (:func:`tests.support.sampled_arms.draw_arm`, seed
3232, arm 0: m2 = 1.308 kg, c2 = 0.1312 m, 0.537 kg mounted at the tip), identified through the
user's commands on a short campaign (seven configurations, 2 realizations of 256 samples: ~25 s
with the design), declared to ``identify`` with its true rigid parameters and the catalogue K,
F_v, F_vm (:func:`tests.support.sampled_arms.declared_arm`). The four-block design is enough: the
tests check which arm goes in, not the spec (``--allow-missed-targets``).

Reference values: eq (4), tau = (M_L(theta) + J) u + C(theta, dtheta) dtheta + tau_G(theta), from
:func:`systems.rigid_body.rigid_terms` (the generic n-link form, not the 2-link closed form the C
code is written from) with the declared arm. Tolerance 1e-12 relative to the sum of the absolute
terms, the rounding of a sum of a dozen products in another order.
"""

import ctypes
import json
import shutil

import numpy as np
import pytest

from design.control.controller_file import VERSION
from diagrams.cli import main
from systems.arm_parameters import assist_arm
from systems.rigid_body import rigid_terms
from tests.support.sampled_arms import declared_arm, draw_arm

CC = shutil.which("cc")
SEED = 3232
SMALL = ["--configurations", "seven", "--realizations", "2", "--period-samples", "256", "--periods", "2"]


@pytest.fixture(scope="module")
def chain(tmp_path_factory):
    """(work folder, declared arm): experiment on the true arm, identify --arm declared, design."""
    d = tmp_path_factory.mktemp("own_arm")
    true = draw_arm(SEED, 0)
    declared = declared_arm(true)
    true.save(d / "true.json")
    declared.save(d / "declared.json")
    assert main(["experiment", "--arm", str(d / "true.json"), "--out", str(d / "data"), *SMALL,
                 "--workers", "1"]) == 0
    assert main(["identify", str(d / "data"), "--arm", str(d / "declared.json"),
                 "--out", str(d / "model.json")]) == 0
    assert main(["design", str(d / "model.json"), "--out", str(d / "design.json"), "--feedback", "four-block",
                 "--allow-missed-targets", "--workers", "1", "--quiet"]) == 0
    assert main(["arm", "--out", str(d / "built_in.json")]) == 0
    return d, declared


def eq4(arm, theta, dtheta, u):
    """tau of eq (4) with ``arm``'s rigid parameters (N m)."""
    M, h, g = rigid_terms(arm, list(theta), list(dtheta))
    J = np.diag(arm.rotor_inertias)
    terms = np.abs(M + J) @ np.abs(u) + np.abs(h) + np.abs(g)
    return (M + J) @ u + h + g, terms


def estimated(d, declared):
    """The declared arm with the K, F_v, F_vm identified in ``d / "model.json"``."""
    from design.identification.model import IdentifiedModel
    from diagrams.identification.model import with_flexible

    return with_flexible(declared, IdentifiedModel.load(d / "model.json").nominal_parameters)


def test_design_records_the_arm_identify_held_fixed(chain):
    """design.json records the declared arm and the estimate: its rigid model with the identified
    K, closer to the true arm's K than the declared catalogue K on both joints and within 15 % of it
    (measured on the short campaign: 12.9 %, 1.5 % off; the catalogue K 28.4 %, 21.6 %)."""
    d, declared = chain
    doc = json.loads((d / "design.json").read_text())
    assert doc["version"] == VERSION
    assert doc["rigid_model"] == declared.to_dict()
    assert json.loads((d / "model.json").read_text())["metadata"]["rigid_model"] == declared.to_dict()
    est = estimated(d, declared)
    assert doc["estimated_arm"] == est.to_dict()
    true_k = np.array(draw_arm(SEED, 0).stiffness)
    off, catalogue_off = (np.abs(np.array(a.stiffness) / true_k - 1) for a in (est, declared))
    assert np.all(off < catalogue_off) and np.all(off < 0.15), (off, catalogue_off)


@pytest.mark.skipif(CC is None, reason="no C compiler 'cc': the exported compensator is not checked")
def test_issue32_export_without_arm_compiles_eq_4_of_the_recorded_arm(chain, capsys):
    """The exported ``PREFIX_compensate`` equals eq (4) of the sampled arm to 1e-12 at 200 seeded
    random states (theta in +/-pi rad, dtheta +/-5 rad/s, u +/-50 rad/s^2); the built-in arm's
    eq (4) differs there by far more (its coupling m2 l1 c2 is 0.0882 kg m^2 against this arm's
    m2 l1 c2 + m_p l1 l2 = 0.1619 kg m^2)."""
    from diagrams.c_export import compile_library

    d, declared = chain
    assert main(["export", str(d / "design.json"), "--out", str(d / "ctl"), "--name", "own"]) == 0
    assert "compensator of eq (4) from the arm recorded in" in capsys.readouterr().out
    dll = compile_library(d / "ctl" / "own.c", d / "libown.so", CC)

    def ptr(a):
        return a.ctypes.data_as(ctypes.POINTER(ctypes.c_double))

    rng = np.random.default_rng(SEED)
    built_in = assist_arm()
    worst, apart = 0.0, np.inf
    for _ in range(200):
        theta, dtheta, u = rng.uniform(-np.pi, np.pi, 2), rng.uniform(-5, 5, 2), rng.uniform(-50, 50, 2)
        tau = np.zeros(2)
        dll.own_compensate(ptr(theta), ptr(dtheta), ptr(u), ptr(tau))
        ref, terms = eq4(declared, theta, dtheta, u)
        worst = max(worst, float(np.max(np.abs(tau - ref) / terms)))
        other, _ = eq4(built_in, theta, dtheta, u)
        apart = min(apart, float(np.max(np.abs(tau - other) / terms)))
    assert worst <= 1e-12
    assert apart > 1e-3
    (l1, l2), c2 = declared.link_lengths, declared.centers_of_mass[1]
    b = declared.masses[1] * l1 * c2 + declared.payload * l1 * l2
    assert f"b = {b!r}" in (d / "ctl" / "own.c").read_text()
    assert b == pytest.approx(0.16187505228143567, rel=1e-15)
    # the coupled design's remainder feedforward is exported with the estimate: the identified K
    est = estimated(d, declared)
    code = (d / "ctl" / "own.c").read_text()
    assert "own_remainder(" in code
    assert f"k1 = {est.stiffness[0]!r}, k2 = {est.stiffness[1]!r}" in code


def test_issue32_export_refuses_another_arm_naming_the_field(chain, capsys):
    d, _ = chain
    args = ["export", str(d / "design.json"), "--out", str(d / "refused"), "--arm", str(d / "built_in.json")]
    assert main(args) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert "differs from the arm" in err and "masses[0] = 2.2 (recorded 2.0749018130862793)" in err
    assert not (d / "refused").exists()
    with pytest.warns(UserWarning, match=r"--arm-override: using --arm .*masses\[0\] = 2.2"):
        assert main([*args[:3], str(d / "overridden"), *args[4:], "--arm-override"]) == 0
    assert "from --arm" in capsys.readouterr().out
    same = ["--arm", str(d / "declared.json")]
    assert main(["export", str(d / "design.json"), "--out", str(d / "same"), *same]) == 0
    assert main(["export", str(d / "design.json"), "--out", str(d / "no"), "--arm-override"]) == 2
    assert "--arm-override needs --arm" in capsys.readouterr().err


def test_issue32_simulate_without_arm_simulates_the_recorded_arm(chain, capsys):
    """``simulate`` (experiment 3) without ``--arm``: metrics.json records the estimate (the
    declared arm with the identified K, F_v, F_vm) as the simulated arm and the controllers'
    estimate, and the output step's peak on the other joint is that of the same loop run here on
    that arm (equal to rounding), not that of the built-in arm."""
    from design.control.controller_file import load_controllers
    from diagrams.experiments import build_output_step_loop, run_output_step

    d, declared = chain
    assert main(["simulate", str(d / "design.json"), "--out", str(d / "sim"), "--experiments", "3"]) == 0
    assert "arm: the arm recorded in" in capsys.readouterr().out
    metrics = json.loads((d / "sim" / "metrics.json").read_text())
    est = estimated(d, declared)
    assert metrics["arm"] == est.to_dict() and metrics["estimate"] == est.to_dict()
    law = load_controllers(d / "design.json").law
    row = next(r for r in metrics["experiment_3"] if r["controller"] != "inversion_based")
    ref = run_output_step(build_output_step_loop(law, est), est)
    assert row["peak_other_joint"] == pytest.approx(ref.peak_other_joint, rel=1e-9)
    other = run_output_step(build_output_step_loop(law, assist_arm()), assist_arm())
    assert abs(other.peak_other_joint - ref.peak_other_joint) > 1e-3 * abs(ref.peak_other_joint)


def test_issue32_a_file_without_an_arm_loads_with_a_warning_naming_the_arm_used(chain):
    """A version-4 controller file (no ``rigid_model``) still exports, with one warning naming the
    built-in arm (or the ``--arm`` given), and its compensator is that arm's."""
    d, declared = chain
    doc = json.loads((d / "design.json").read_text())
    doc["version"] = 4
    del doc["rigid_model"], doc["estimated_arm"], doc["matrices_sha256"], doc["verified"]
    old = d / "old.json"
    old.write_text(json.dumps(doc))
    with pytest.warns(UserWarning, match="old.json records no arm .*: using the built-in arm"):
        assert main(["export", str(old), "--out", str(d / "old_ctl")]) == 0
    with pytest.warns(UserWarning, match="old.json records no arm .*: using --arm .*declared.json"):
        assert main(["export", str(old), "--out", str(d / "old_ctl2"),
                     "--arm", str(d / "declared.json")]) == 0
    b = declared.masses[1] * declared.link_lengths[0] * declared.centers_of_mass[1] \
        + declared.payload * declared.link_lengths[0] * declared.link_lengths[1]
    assert f"b = {b!r}" in (d / "old_ctl2" / "elastic_hinf.c").read_text()


def test_issue32_replay_writes_the_torque_of_the_recorded_arm(chain, tmp_path):
    """``replay`` writes tau.csv: eq (4) of the recorded arm on the log's theta, its backward
    difference and the replayed u (1e-12 of the term sums, as above)."""
    from design.control.controller_file import load_controllers
    from diagrams.loops.preview import build_preview_loop
    from diagrams.replay import log_header
    from systems.references import LinkMotion, SinusoidSegment

    d, declared = chain
    law = load_controllers(d / "design.json").law
    motion = LinkMotion((0.0, 0.0), (SinusoidSegment((0.05, 0.03), 1.5, 0.1, 0.8, 0.2),))
    log = build_preview_loop(law, motion, declared).run(0.4)
    rows = np.column_stack([log.times, log["theta_ahead"], log["measured_motor_angle"]])
    text = ",".join(log_header(2)) + "\n" + "\n".join(",".join(repr(float(v)) for v in r) for r in rows)
    (tmp_path / "log.csv").write_text(text + "\n")
    out = tmp_path / "out"
    log_file = str(tmp_path / "log.csv")
    assert main(["replay", str(d / "design.json"), log_file, "--out", str(out), "--python"]) == 0
    u = np.loadtxt(out / "u.csv", delimiter=",", skiprows=1)[:, 1:]
    tau = np.loadtxt(out / "tau.csv", delimiter=",", skiprows=1)[:, 1:]
    theta = rows[:, 3:]
    ts = law.sample_time
    for k in (0, 1, len(theta) // 2, len(theta) - 1):
        dtheta = (theta[k] - theta[max(k - 1, 0)]) / ts
        ref, terms = eq4(declared, theta[k], dtheta, u[k])
        assert np.max(np.abs(tau[k] - ref) / terms) <= 1e-12
