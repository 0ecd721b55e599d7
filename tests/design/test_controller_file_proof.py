"""A controller file proves itself (issue 34): for seeded random corruptions of a real
``elastic-hinf design`` file, ``export`` and ``replay`` either refuse it or the nominal closed
loop, recomputed here independently of the code under test, is stable.

The file: ``design --feedback four-block`` (the quickest design, ~10 s; the tests check the
consumers, not the spec: ``--allow-missed-targets``) on the identified model of exact
linearizations of the built-in arm (:func:`diagrams.design_inputs.exact_identified_model`), made
once per module. Its structure is coupled: one 60-state n x n H_ff, per-joint 8-state H_fb.

The independent closed loop: the arm the file records (``rigid_model`` with the identified K,
F_v, F_vm of ``estimated_arm``) linearized by Drake at the recorded nominal configuration
(:func:`diagrams.loops.compensated_arm.linearize_compensated_arm`), sampled with a zero-order hold
by scipy (:func:`scipy.signal.cont2discrete`), and closed by hand with the file's H_fb matrices
read from the JSON: the state matrix [[A_d - B_d D_k C, B_d C_k], [-B_k C, A_k]] (K the block
diagonal of the H_fb, e = -theta, the linearization's D is 0). Its spectral radius is the
reference; the valid file's is 0.99994 (a real pole, -ln|p| / Ts = 0.015 1/s, below the spec's
decay band above 1 Hz: the integrators' slow tail), below 1 by far more than the two routes'
difference (~1e-12).
"""

import hashlib
import json
import time

import numpy as np
import pytest
import scipy.linalg
import scipy.signal

from diagrams.cli import EXIT_BAD_INPUT, main

SEED = 3434
CASES = 40
"""Seeded corruptions (each runs ``export`` and ``replay``; measured 0.2 s a case)."""


@pytest.fixture(scope="module")
def design_file(tmp_path_factory):
    """(work folder, the controller file ``design`` wrote, a replay log of 50 samples)."""
    from diagrams.design_inputs import exact_identified_model

    d = tmp_path_factory.mktemp("proof")
    exact_identified_model().save(d / "model.json")
    assert main(["design", str(d / "model.json"), "--out", str(d / "design.json"), "--feedback", "four-block",
                 "--allow-missed-targets", "--workers", "1", "--quiet"]) == 0
    t = np.arange(50) * 0.004
    rows = "".join(f"{float(k)!r},{0.01 * float(k)!r},0.0,0.0,0.0\n" for k in t)
    (d / "log.csv").write_text("t,theta_ahead_1,theta_ahead_2,theta_1,theta_2\n" + rows)
    return d, d / "design.json", d / "log.csv"


def digest(doc: dict) -> str:
    """SHA-256 of the file's matrices, written here from the format's definition (sorted keys, no
    spaces, repr floats; the per-joint H_fb and H_ff, the coupled H_ff, the cross feedback)."""
    def floats(s):
        return {k: [[float(x) for x in row] for row in s[k]] for k in "ABCD"}

    joints = [{k: floats(j[k]) for k in ("feedback", "feedforward") if k in j} for j in doc["joints"]]
    mats = {"joints": joints, **{k: floats(doc[k]) for k in ("feedforward", "cross_feedback") if k in doc}}
    return hashlib.sha256(json.dumps(mats, sort_keys=True, separators=(",", ":")).encode()).hexdigest()


def nominal_arm(doc: dict):
    """The recorded rigid model with the recorded estimate's K, F_v, F_vm."""
    from systems.arm_parameters import ArmParameters

    rigid = ArmParameters.from_dict(doc["rigid_model"])
    est = ArmParameters.from_dict(doc["estimated_arm"])
    return rigid.replace(stiffness=est.stiffness, link_friction=est.link_friction,
                         motor_friction=est.motor_friction)


def independent_radius(doc: dict) -> float:
    """Spectral radius of the nominal discrete closed loop of ``doc`` (the module docstring)."""
    from diagrams.loops.compensated_arm import linearize_compensated_arm

    arm = nominal_arm(doc)
    g = linearize_compensated_arm(arm, doc["nominal_configuration"], estimate=arm)
    a, b, c, d = (np.asarray(getattr(g, k), dtype=float) for k in "ABCD")
    assert np.all(d == 0.0)  # from acceleration to angle: strictly proper
    ad, bd, *_ = scipy.signal.cont2discrete((a, b, c, d), doc["sample_time"], method="zoh")
    fb = [{k: np.array(j["feedback"][k], dtype=float) for k in "ABCD"} for j in doc["joints"]]
    ak = scipy.linalg.block_diag(*[h["A"] for h in fb])
    bk = scipy.linalg.block_diag(*[h["B"] for h in fb])
    ck = scipy.linalg.block_diag(*[h["C"] for h in fb])
    dk = scipy.linalg.block_diag(*[h["D"] for h in fb])
    assert "cross_feedback" not in doc  # a four-block design has none; it would add to K here
    acl = np.block([[ad - bd @ dk @ c, bd @ ck], [-bk @ c, ak]])
    return float(np.abs(np.linalg.eigvals(acl)).max())


def feedforward_radius(doc: dict) -> float:
    """Spectral radius of the coupled H_ff's A (the loader refuses an unstable H_ff)."""
    return float(np.abs(np.linalg.eigvals(np.array(doc["feedforward"]["A"], dtype=float))).max())


def corrupt(doc: dict, rng) -> tuple[dict, str]:
    """One matrix entry of a random H_fb (joint drawn) or of the coupled H_ff scaled by a factor
    drawn in [0.5, 2]; the digest left or updated (drawn). Returns (document, description)."""
    out = json.loads(json.dumps(doc))
    if rng.random() < 0.5:
        j = int(rng.integers(len(out["joints"])))
        system, name = out["joints"][j]["feedback"], f"joint {j + 1}'s H_fb"
    else:
        system, name = out["feedforward"], "the coupled H_ff"
    key = "ABCD"[int(rng.integers(4))]
    m = system[key]
    r, c = int(rng.integers(len(m))), int(rng.integers(len(m[0])))
    factor = float(rng.uniform(0.5, 2.0))
    m[r][c] *= factor
    update = bool(rng.random() < 0.5)
    if update:
        out["matrices_sha256"] = digest(out)
    return out, f"{name} {key}[{r}][{c}] x {factor:.3f}, digest {'updated' if update else 'left'}"


def _run(argv, capfd):
    status = main([str(a) for a in argv])
    err = [line for line in capfd.readouterr().err.splitlines() if line.strip()]
    return status, err


def test_the_digest_written_is_the_one_defined_here(design_file):
    _, path, _ = design_file
    doc = json.loads(path.read_text())
    assert doc["version"] == 6 and doc["matrices_sha256"] == digest(doc)
    # what design verified: the spec, 7 configurations' margins, the nominal closed loop's poles
    v = doc["verified"]
    assert v["spec"]["format"] == "elastic-hinf/design-spec" and len(v["margins"]) == 7
    assert all(len(row) == 2 for row in v["margins"])
    recorded = max(abs(complex(re, im)) for re, im in v["nominal_closed_loop_poles"])
    assert recorded == pytest.approx(independent_radius(doc), abs=1e-9)  # ZOH by two routes: ~1e-12
    assert 0.9999 < recorded < 1.0


def test_the_designed_gains_are_far_inside_the_physical_range(design_file):
    """The largest Markov parameter (D, C A^(k-1) B, k <= 2 n_states) of the file's H_fb and of
    its coupled H_ff, computed here, is at most 1e-5 of ``MAX_GAIN_PER_RAD`` (measured: 8.0e4 and
    1.2e5 (rad/s^2)/rad against 2.67e10): the bound refuses no design."""
    from diagrams.controller_proof import MAX_GAIN_PER_RAD

    _, path, _ = design_file
    doc = json.loads(path.read_text())

    def largest(system):
        a, b, c, d = (np.array(system[k], dtype=float) for k in "ABCD")
        x, most = b, float(np.abs(d).max())
        for _ in range(2 * a.shape[0]):
            most, x = max(most, float(np.abs(c @ x).max())), a @ x
        return most

    gains = [largest(j["feedback"]) for j in doc["joints"]] + [largest(doc["feedforward"])]
    assert max(gains) <= 1e-5 * MAX_GAIN_PER_RAD, gains
    assert MAX_GAIN_PER_RAD == pytest.approx(1e4 / (2 * np.pi / 2**24), rel=1e-15)


def test_property_a_corrupted_file_is_refused_or_its_closed_loop_is_stable(design_file, tmp_path, capfd):
    d, path, log = design_file
    doc = json.loads(path.read_text())
    rng = np.random.default_rng(SEED)
    outcomes = []
    t0 = time.perf_counter()
    for case in range(CASES):
        bad, what = corrupt(doc, rng)
        x = tmp_path / f"x{case}.json"
        x.write_text(json.dumps(bad))
        radius = independent_radius(bad)
        for command in (["export", x, "--out", tmp_path / f"e{case}"],
                        ["replay", x, log, "--out", tmp_path / f"r{case}", "--python"]):
            status, err = _run(command, capfd)
            assert status in (0, EXIT_BAD_INPUT), (what, command[0], err)
            if status == 0:  # accepted: the independent closed loop is stable
                assert radius < 1.0, (what, command[0], radius)
                assert bad["matrices_sha256"] == digest(bad), (what, "an edited file was accepted")
            else:
                assert len(err) == 1 and str(x) in err[0], (what, err)
                # no false alarm: every refusal has a cause found here too
                edited = bad["matrices_sha256"] != digest(bad)
                assert edited or radius >= 1.0 or feedforward_radius(bad) >= 1.0 \
                    or "disagrees with the matrices" in err[0], (what, err, radius)
            outcomes.append((what, command[0], status, radius, err[0] if err else ""))
    elapsed = time.perf_counter() - t0
    kinds = {"edited": 0, "unstable": 0, "other refusal": 0, "accepted": 0}
    for _, _, status, _, err in outcomes:
        kind = ("accepted" if status == 0 else "edited" if "edited after design" in err else
                "unstable" if "is unstable: spectral radius" in err else "other refusal")
        kinds[kind] += 1
    unstable = sum(o[3] >= 1.0 for o in outcomes) // 2
    others = [o[4][:160] for o in outcomes
              if o[2] and "edited after" not in o[4] and "is unstable: spectral" not in o[4]]
    print(f"\n{CASES} corruptions x (export, replay): {kinds}; {unstable} cases with an unstable closed "
          f"loop; {elapsed:.1f} s; other refusals: {others}")
    assert elapsed < 60.0


def test_issue34_c_of_h_fb_joint_1_times_3_is_refused_edited_then_unstable(design_file, tmp_path, capfd):
    """The issue's case on a real design: H_fb's C of joint 1 x 3 (poles unchanged) was exported
    (exit 0) and diverged in ``simulate`` at 0.3 s. The closed loop computed here has spectral
    radius 2.02 (1.7 for x 2)."""
    d, path, log = design_file
    doc = json.loads(path.read_text())
    doc["joints"][0]["feedback"]["C"] = [[3 * v for v in doc["joints"][0]["feedback"]["C"][0]]]
    x = tmp_path / "x.json"
    x.write_text(json.dumps(doc))
    radius = independent_radius(doc)
    assert radius > 1.5
    status, err = _run(["export", x, "--out", tmp_path / "e"], capfd)
    assert status == EXIT_BAD_INPUT and len(err) == 1, err
    edited = f"{x}: its matrices were edited after design (their SHA-256 digest is {digest(doc)[:12]}..."
    assert edited in err[0], err
    status, err = _run(["export", x, "--out", tmp_path / "e", "--allow-edited"], capfd)
    assert status == EXIT_BAD_INPUT and len(err) == 1, err
    assert (f"{x}: the nominal closed loop (H_fb on the arm recorded in {x} linearized at q0 = [0.0, 0.0] "
            f"rad, sampled at 0.004 s) is unstable: spectral radius {radius:.6g} >= 1") in err[0], err
    assert not (tmp_path / "e").exists()


def test_issue34_an_edited_pole_with_the_digest_left_is_named_an_edit(design_file, tmp_path, capfd):
    """An H_fb A entry scaled (its poles move): the recorded pole frequencies disagree, and the
    message says the matrices were edited, not that the sample time was."""
    d, path, _ = design_file
    doc = json.loads(path.read_text())
    a = doc["joints"][1]["feedback"]["A"]
    r = next(i for i, row in enumerate(a) if 0.0 < abs(row[i]) < 1.0)  # a pole other than the integrator
    a[r][r] *= 0.9
    x = tmp_path / "x.json"
    x.write_text(json.dumps(doc))
    argv = ["replay", x, d / "log.csv", "--out", tmp_path / "r", "--python", "--allow-edited"]
    status, err = _run(argv, capfd)
    assert status == EXIT_BAD_INPUT and len(err) == 1, err
    assert f"{x}: joint 2's H_fb pole recorded at" in err[0], err
    assert "its matrices were edited after design" in err[0], err
