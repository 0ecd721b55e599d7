"""Bad inputs through the real command line: one line on standard error, the documented exit
status, the option / file / field / value named, nothing written (docs/bad_inputs.md).

Every case here was tried through ``elastic-hinf`` and, before its fix, ended in a Python
message that named no file (``'utf-8' codec can't decode byte 0x89``), a wrong file
(``.../arm.json/manifest.json: file not found``), numpy's "inhomogeneous shape", scipy's "Residuals
are not finite in the initial point", a run of minutes or without end, several lines of
RuntimeWarnings before the error, a u.csv of inf, a replaced /dev/null, or a result that looked
valid. The cases are tables, so their number is what ``pytest --collect-only`` counts
(:func:`test_docs_state_the_number_of_bad_inputs`).
"""

import json
import os
import re
import warnings
from pathlib import Path

import numpy as np
import pytest

from diagrams.cli import EXIT_BAD_INPUT, EXIT_INTERNAL_ERROR, EXIT_RUN_FAILED, main

SMALL_PLAN = ["--period-samples", "256", "--configurations", "nominal", "--realizations", "2",
              "--periods", "2"]


# ----- the work folder: one valid file of each kind, and files that are not what they claim ------

def _controller_doc(version: int = 1, pole_frequencies: bool = False, arm: dict | None = None) -> dict:
    """The TEST-ONLY fixture design as a controller file of ``version`` (loads without a design
    run), with the H_fb pole frequencies that let its sample time be checked if asked, the
    recorded arm ``arm`` (an ArmParameters dict, version 5) if given and, from version 6, the
    digest of its matrices."""
    from design.control.controller_file import matrices_digest, pole_frequencies_hz
    from tests.support.fixture_design import fixture_design

    des = fixture_design()

    def mats(s):
        return {k: np.asarray(getattr(s, k), dtype=float).tolist() for k in "ABCD"}

    poles = [pole_frequencies_hz(fb, des.sample_time) for fb in des.feedback]
    doc = {"format": "elastic-hinf/controller", "version": version, "sample_time": des.sample_time,
            "anticipation_samples": des.anticipation_samples,
            **({"structure": "decentralized"} if version >= 2 else {}),
            **({"feedback_pole_frequencies_hz": poles} if pole_frequencies else {}),
            "law": "u = H_fb (theta_ref - theta) + H_ff theta_ahead; theta_ref = theta_ahead delayed by "
                   "anticipation_samples",
            "joints": [{"feedback": mats(fb), "feedforward": mats(ff), "margins": {}, "gamma": {},
                        "weights": {}} for fb, ff in zip(des.feedback, des.feedforward, strict=True)],
            **({} if arm is None else {"rigid_model": arm})}
    if version >= 6:
        doc["matrices_sha256"] = matrices_digest(doc)
    return doc


@pytest.fixture(scope="module")
def originals(tmp_path_factory):
    """Valid inputs, made once: arm, spec, scenario, identified model (exact linearizations),
    controller file, a replay log."""
    from design.analysis.spec import DesignSpec
    from diagrams.design_inputs import exact_identified_model
    from diagrams.scenario import Scenario
    from systems.arm_parameters import assist_arm

    d = tmp_path_factory.mktemp("originals")
    arm = assist_arm()
    arm.save(d / "arm.json")
    vectors = ("link_lengths", "masses", "centers_of_mass", "inertias", "rotor_inertias", "stiffness",
               "link_friction", "motor_friction")
    three = {f: getattr(arm, f) + getattr(arm, f)[-1:] for f in vectors}
    arm.replace(**three).save(d / "arm3.json")  # a 3-joint arm
    from tests.support.urdf_arms import planar_arm_urdf

    (d / "arm.urdf").write_text(planar_arm_urdf(arm))
    DesignSpec().save(d / "spec.json")
    Scenario().save(d / "scenario.json")
    exact_identified_model().save(d / "model.json")
    (d / "design.json").write_text(json.dumps(_controller_doc()))
    (d / "design3.json").write_text(json.dumps(_controller_doc(3)))  # version 3 without the optional key
    (d / "design4.json").write_text(json.dumps(_controller_doc(4, pole_frequencies=True)))
    (d / "design5.json").write_text(json.dumps(_controller_doc(5, pole_frequencies=True, arm=arm.to_dict())))
    (d / "design6.json").write_text(json.dumps(_controller_doc(6, pole_frequencies=True, arm=arm.to_dict())))
    t = np.arange(50) * 0.004
    rows = "".join(f"{float(k)!r},{0.01 * float(k)!r},0.0,0.0,0.0\n" for k in t)
    (d / "log.csv").write_text("t,theta_ahead_1,theta_ahead_2,theta_1,theta_2\n" + rows)
    return {p.name: p.read_bytes() for p in d.iterdir()}


@pytest.fixture
def work(tmp_path, originals):
    for name, data in originals.items():
        (tmp_path / name).write_bytes(data)
    (tmp_path / "binary.json").write_bytes(b"\x89PNG\r\n\x1a\n\x00\x00\xff\xfe")
    (tmp_path / "latin1.json").write_bytes('{"format": "caf\xe9"}'.encode("latin-1"))
    (tmp_path / "folder.json").mkdir()
    return tmp_path


def _run(argv, work, capfd):
    """Exit status and the standard-error lines (file-descriptor level: worker processes too)."""
    status = main([str(a).format(d=work) for a in argv])
    err = [line for line in capfd.readouterr().err.splitlines() if line.strip()]
    return status, err


# ----- every option that reads a file, given a file that is not one ------------------------------

FILE_OPTIONS = {
    "model --arm": ["model", "--out", "{d}/out", "--arm", "{x}"],
    "excite --arm": ["excite", "--out", "{d}/out", "--arm", "{x}", *SMALL_PLAN],
    "experiment --arm": ["experiment", "--out", "{d}/out", "--arm", "{x}", *SMALL_PLAN, "--workers", "1"],
    "identify --arm": ["identify", "{d}", "--out", "{d}/out.json", "--arm", "{x}"],
    "identify DATA": ["identify", "{x}", "--out", "{d}/out.json"],
    "design MODEL": ["design", "{x}", "--out", "{d}/out.json"],
    "design --arm": ["design", "{d}/model.json", "--out", "{d}/out.json", "--arm", "{x}"],
    "design --spec": ["design", "{d}/model.json", "--out", "{d}/out.json", "--spec", "{x}"],
    "design --config": ["design", "{d}/model.json", "--out", "{d}/out.json", "--config", "{x}"],
    "simulate DESIGN": ["simulate", "{x}", "--out", "{d}/out"],
    "simulate --arm": ["simulate", "{d}/design.json", "--out", "{d}/out", "--arm", "{x}"],
    "simulate --scenario": ["simulate", "{d}/design.json", "--out", "{d}/out", "--scenario", "{x}"],
    "export DESIGN": ["export", "{x}", "--out", "{d}/out"],
    "export --arm": ["export", "{d}/design.json", "--out", "{d}/out", "--arm", "{x}"],
    "replay DESIGN": ["replay", "{x}", "{d}/log.csv", "--out", "{d}/out"],
    "replay LOG": ["replay", "{d}/design.json", "{x}", "--out", "{d}/out"],
    "reproduce --scenario": ["reproduce", "--out", "{d}/out", "--scenario", "{x}"],
    "tradeoff MODEL": ["tradeoff", "{x}", "--out", "{d}/out"],
    "tradeoff --arm": ["tradeoff", "{d}/model.json", "--out", "{d}/out", "--arm", "{x}"],
    "tradeoff --spec": ["tradeoff", "{d}/model.json", "--out", "{d}/out", "--spec", "{x}"],
    "arm --urdf": ["arm", "--out", "{d}/out.json", "--urdf", "{x}"],
    "arm --elastic": ["arm", "--out", "{d}/out.json", "--urdf", "{d}/arm.urdf", "--elastic", "{x}"],
}

FILE_KINDS = {  # file given, message (identify DATA wants a folder: its own messages)
    "binary": ("binary.json", "not a text/JSON file", "is a file; give the data folder"),
    "not UTF-8": ("latin1.json", "not a text/JSON file", "is a file; give the data folder"),
    "a folder": ("folder.json", "is a folder, expected a file", "manifest.json: file not found"),
    "missing": ("missing.json", "file not found", "folder not found"),
}

FILE_CASES = [(option, kind) for option in FILE_OPTIONS for kind in FILE_KINDS]

DEEP_JSON = "[" * 100000 + "]" * 100000
"""A JSON document nested 100000 deep (it gave Python's RecursionError, exit 1)."""

NOT_JSON = ("identify DATA", "replay LOG", "arm --urdf")
DEEP_OPTIONS = [option for option in FILE_OPTIONS if option not in NOT_JSON]
"""The options that read a JSON file (every reader: read_json and ArmParameters.load); ``arm --urdf``
reads a URDF, and a file not named .urdf is refused before any parsing."""


@pytest.mark.parametrize("option", DEEP_OPTIONS)
def test_a_json_nested_100000_deep_is_refused_in_one_line(work, capfd, option):
    (work / "deep.json").write_text(DEEP_JSON)
    argv = [a.replace("{x}", str(work / "deep.json")) for a in FILE_OPTIONS[option]]
    status, err = _run(argv, work, capfd)
    assert status == EXIT_BAD_INPUT and len(err) == 1, err
    assert ("deep.json: arrays/objects nested 100000 deep, more than the 64 a JSON file of this package "
            "may have") in err[0], err
    assert not (work / "out").exists() and not (work / "out.json").exists()


def test_a_manifest_nested_100000_deep_is_refused_in_one_line(work, capfd):
    data = work / "data"
    data.mkdir()
    (data / "manifest.json").write_text(DEEP_JSON)
    status, err = _run(["identify", data, "--out", "{d}/out.json"], work, capfd)
    assert status == EXIT_BAD_INPUT and len(err) == 1, err
    assert f"{data}/manifest.json: arrays/objects nested 100000 deep" in err[0], err


@pytest.mark.parametrize("option, kind", FILE_CASES, ids=[f"{o} {k}" for o, k in FILE_CASES])
def test_a_file_that_is_not_one_is_refused_naming_it(work, capfd, option, kind):
    name, message, folder_message = FILE_KINDS[kind]
    argv = [a.replace("{x}", str(work / name)) for a in FILE_OPTIONS[option]]
    status, err = _run(argv, work, capfd)
    assert status == EXIT_BAD_INPUT and len(err) == 1, err
    assert (folder_message if option == "identify DATA" else message) in err[0], err
    assert name in err[0], err  # the file is named
    if option.split()[-1].startswith("--"):
        assert f"{option.split()[-1]} {work / name}" in err[0], err  # and the option
    assert not (work / "out").exists() and not (work / "out.json").exists()


# ----- bad values: (command line, files to write {name: (original, key path, value)}, status, message) -----

def _edited(work, original, path, value) -> str:
    """The JSON text of ``original`` with the value at key ``path`` set to ``value``: a value, the
    last line of every row dropped (``"@drop-last-line"``), or a callable of the old value giving
    the new one; with an empty ``path`` ``value`` is called with the whole document to change."""
    doc = json.loads((work / original).read_text())
    if not path:
        value(doc)
        return json.dumps(doc)
    d = doc
    for k in path[:-1]:
        d = d[k]
    if callable(value):
        d[path[-1]] = value(d[path[-1]])
    else:
        d[path[-1]] = [rows[:-1] for rows in d[path[-1]]] if value == "@drop-last-line" else value
    return json.dumps(doc)  # NaN / Infinity as Python's json writes them


def _times(factor):
    """Every entry of a matrix (a list of rows) multiplied by ``factor``."""
    return lambda rows: [[factor * v for v in row] for row in rows]


def _unstable_h_fb_without_pole_frequencies(doc):
    """Joint 1's H_fb pole at z = 1 moved to 1.5 and the pole frequencies that would tell it
    deleted."""
    doc["joints"][0]["feedback"]["A"][0][0] *= 1.5
    del doc["feedback_pole_frequencies_hz"]


def _unstable_older_h_fb(doc):
    """Joint 1's H_fb pole at z = 1 moved to 1.5, in a file made to look older than the digest and
    the pole frequencies (version 5 without them: what the loader accepts with a warning)."""
    doc["joints"][0]["feedback"]["A"][0][0] *= 1.5
    doc["version"] = 5
    del doc["feedback_pole_frequencies_hz"], doc["matrices_sha256"]


def _heavy_recorded_arm(doc):
    doc["rigid_model"]["payload"] = 1e6


NAN, BIG = float("nan"), 1e300
ENTRY = {"num": [1.0], "den": [1.0, 1.0]}  # a valid W_Delta entry
STIFF = [BIG, 645.0]  # an arm whose identification experiments diverge
H_FB_1E308 = [[1e308, 1e308], [1e308, 1e308]]
MODEL_ARM = ["model", "--out", "{d}/out", "--arm", "{d}/x.json"]
DESIGN_X = ["design", "{d}/x.json", "--out", "{d}/out.json"]  # x.json: an edited model file
SPEC_X = ["design", "{d}/model.json", "--out", "{d}/out.json", "--spec", "{d}/x.json"]
CONFIG_C = ["design", "{d}/model.json", "--out", "{d}/out.json", "--config", "{d}/c.json"]
IDENTIFY = ["identify", "{d}", "--out", "{d}/out.json"]
SIMULATE = ["simulate", "{d}/design.json", "--out", "{d}/out"]
EXPERIMENT = ["experiment", "--out", "{d}/out", *SMALL_PLAN]
REPRODUCE_X = ["reproduce", "--out", "{d}/out", "--scenario", "{d}/x.json"]
BAD, FAILED = EXIT_BAD_INPUT, EXIT_RUN_FAILED
REPLAY_L = ["replay", "{d}/design.json", "{d}/l.csv", "--out", "{d}/out", "--python"]
EXPORT_X = ["export", "{d}/x.json", "--out", "{d}/out"]
REPLAY_X = ["replay", "{d}/x.json", "{d}/log.csv", "--out", "{d}/out", "--python"]
SIMULATE_X = ["simulate", "{d}/x.json", "--out", "{d}/out", "--experiments", "3"]
C_TIMES_3 = {"x.json": ("design6.json", ["joints", 0, "feedback", "C"], _times(3))}
"""H_fb's C of joint 1 multiplied by 3 (poles unchanged): a closed loop of spectral radius 1.30
(python-control's feedback of the ZOH-sampled Drake linearization of the built-in arm at q = 0,
computed outside the code under test in tests/design/test_controller_file_proof.py); an H_fb pole
moved from 1 to 1.5 gives 1.49 (the slow unstable pole, barely moved by the loop)."""
EDITED = "{d}/x.json: its matrices were edited after design (their SHA-256 digest is"
UNSTABLE = "{d}/x.json: the nominal closed loop (H_fb on the arm recorded in {d}/x.json linearized at q0 = "
LOG_1E300 = "t,theta_ahead_1,theta_ahead_2,theta_1,theta_2\n" + "".join(
    f"{0.004 * k!r},0.0,0.0,{1e300 if k == 8 else 0.0!r},0.0\n" for k in range(50))
"""A replay log whose line 10 has theta_1 = 1e300 (it gave a u.csv with |u| up to 1.2e305)."""

BAD_VALUES = [  # id, command line, files {name: (original, key path, value) or (text,)}, status, message
    # the arm: physics the tables cannot show, and coercions
    ("model: inertia 1e300 (was numpy 'inhomogeneous shape')", MODEL_ARM,
     {"x.json": ("arm.json", ["inertias"], [BIG, 0.03])}, BAD,
     "x.json: G_11 has 0 lightly damped antiresonances"),
    ("model: link friction 1e9 (was 'inhomogeneous shape')", MODEL_ARM,
     {"x.json": ("arm.json", ["link_friction"], [1e9, 0.42])}, BAD, "an elastic mode is lost"),
    ("model: masses 1e300 name the arm file", MODEL_ARM,
     {"x.json": ("arm.json", ["masses"], [BIG, 1.4])}, BAD,
     "--arm {d}/x.json: cannot linearize the compensated arm"),
    ("arm: version true", MODEL_ARM, {"x.json": ("arm.json", ["version"], True)}, BAD,
     "unknown format/version"),
    ("model: stiffness 1e-9 (was numpy 'inhomogeneous shape')", MODEL_ARM,
     {"x.json": ("arm.json", ["stiffness"], [1e-9, 645.0])}, BAD,
     "--arm {d}/x.json: the arm has 1 resonances at q0 = [0.0, 0.0] rad but 2 at"),
    ("arm: true as a mass (was 1 kg)", MODEL_ARM, {"x.json": ("arm.json", ["masses"], [True, 1.4])}, BAD,
     "x.json: ArmParameters.masses[0] must be a number, got True"),
    ("arm: '1' as a payload (was 1 kg)", MODEL_ARM, {"x.json": ("arm.json", ["payload"], "1")}, BAD,
     "x.json: ArmParameters.payload must be a number, got '1'"),
    ("arm: a centre of mass outside its link", MODEL_ARM,
     {"x.json": ("arm.json", ["centers_of_mass"], [5.0, 0.14])}, BAD,
     "x.json: ArmParameters.centers_of_mass[0] = 5.0 m lies outside its link"),
    # options
    ("identify --start-scale inf", [*IDENTIFY, "--start-scale", "inf"], {}, BAD,
     "--start-scale must lie in [0.001, 1000], got inf"),
    ("identify --start-scale 1e300 (was scipy 'Residuals are not finite')",
     [*IDENTIFY, "--start-scale", "1e300"], {}, BAD, "--start-scale must lie in"),
    ("identify --start-scale 1e-300", [*IDENTIFY, "--start-scale", "1e-300"], {}, BAD,
     "--start-scale must lie in"),
    ("experiment --workers 0 (was taken as 'all cores')", [*EXPERIMENT, "--workers", "0"], {}, BAD,
     "--workers must be >= 1, got 0"),
    ("excite --period-samples 1e12 (was MemoryError 1.44 TiB)",
     ["excite", "--out", "{d}/out", "--period-samples", "1000000000000", "--configurations", "nominal"], {},
     BAD,
     "samples per experiment, more than the 4194304 accepted"),
    ("excite --realizations 1e9 (ran without end)",
     ["excite", "--out", "{d}/out", "--realizations", "1000000000"], {}, BAD,
     "--realizations 1000000000 is more than the 100 a run accepts"),
    ("excite --input-rms 1e300 (was an internal error, OverflowError)",
     ["excite", "--out", "{d}/out", "--input-rms", "1e300", "--configurations", "nominal"], {}, BAD,
     "input_rms 1e+300 rad/s^2 is out of range: its spectrum level input_rms^2 x period_samples 4096"),
    ("experiment --input-rms 1e300", [*EXPERIMENT, "--input-rms", "1e300"], {}, BAD,
     "input_rms 1e+300 rad/s^2 is out of range"),
    ("experiment --realizations 1e9", [*EXPERIMENT, "--realizations", "1000000000"], {}, BAD,
     "--realizations 1000000000 is more than the 100 a run accepts"),
    ("design --anticipation 100000 (tried to allocate 74.5 GiB)",
     ["design", "{d}/model.json", "--out", "{d}/out.json", "--anticipation", "100000"], {}, BAD,
     "anticipation 100000 samples exceeds the largest accepted, 64"),
    ("design --config sample_time 0.02 for a model of 4 ms", CONFIG_C, {"c.json": ('{"sample_time": 0.02}',)},
     BAD, "sample_time 0.02 s differs from the model's sample time 0.004 s"),
    ("excite --seed 1.9: one line, not the usage block", ["excite", "--out", "{d}/out", "--seed", "1.9"],
     {}, BAD, "argument --seed: invalid int value: '1.9'"),
    # the identified model file
    ("model file: sample_time true", DESIGN_X, {"x.json": ("model.json", ["sample_time"], True)}, BAD,
     "x.json: IdentifiedModel.sample_time must be a finite number > 0 s, got True"),
    ("model file: sample_time 1e-300 (ran without end)", DESIGN_X,
     {"x.json": ("model.json", ["sample_time"], 1e-300)}, BAD,
     "x.json: sample_time 1e-300 s is below the shortest the design accepts"),
    ("model file: stiffness '1' (was taken as 1.0)", DESIGN_X,
     {"x.json": ("model.json", ["stiffness"], ["1", 645.0])}, BAD,
     "IdentifiedModel.stiffness must hold numbers only, got '1'"),
    ("model file: stiffness -1 (a design was written)", DESIGN_X,
     {"x.json": ("model.json", ["stiffness"], [-1.0, 645.0])}, BAD, "IdentifiedModel.stiffness must be > 0"),
    ("model file: a configuration's K < 0 (named no file)", DESIGN_X,
     {"x.json": ("model.json", ["configuration_parameters", 1, 0], [-699.7, 645.0])}, BAD,
     "x.json: IdentifiedModel.configuration_parameters[1]"),
    ("model file: unstable W_Delta (failed after 12 s)", DESIGN_X,
     {"x.json": ("model.json", ["w_delta"], [[{"num": [1.0], "den": [1.0, -1.0]}, ENTRY], [ENTRY, ENTRY]])},
     BAD, "IdentifiedModel.w_delta must be stable"),
    ("model file: W_Delta entries numbers ('int' object is not subscriptable)", DESIGN_X,
     {"x.json": ("model.json", ["w_delta"], [[1, 2], [3, 4]])}, BAD,
     "w_delta[0][0] must be an object with the keys num and den"),
    ("model file: W_Delta num ['a'] (python-control's message over 2 lines)", DESIGN_X,
     {"x.json": ("model.json", ["w_delta"], [[{"num": ["a"], "den": [1.0]}, ENTRY], [ENTRY, ENTRY]])}, BAD,
     "w_delta[0][0].num must be a non-empty list of finite numbers"),
    ("model file: G0.A 1 x 1", DESIGN_X, {"x.json": ("model.json", ["G0", "A"], [[1.0]])}, BAD,
     "x.json: G0: Incompatible dimensions"),
    ("model file: version true", DESIGN_X, {"x.json": ("model.json", ["version"], True)}, BAD,
     "unknown format/version"),
    ("model file: a bad metadata.rigid_model names the file", DESIGN_X,
     {"x.json": ("model.json", ["metadata"], {"rigid_model": 3})}, BAD,
     "x.json: metadata.rigid_model: expected a JSON object"),
    # misleading messages: each blamed another field, or named no file or field (issue 34)
    ("model file: configurations cut to 3 of 7 (blamed the FRF)", DESIGN_X,
     {"x.json": ("model.json", ["configurations"], [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])}, BAD,
     "x.json: IdentifiedModel.configurations has 3 rows (configurations), but frf, sigma, "
     "configuration_parameters, configuration_standard_errors hold 7: configurations was edited"),
    ("model file: one FRF frequency dropped from frf_real (numpy's broadcast error)", DESIGN_X,
     {"x.json": ("model.json", ["frf_real"], "@drop-last-line")}, BAD,
     "x.json: IdentifiedModel.frf_real has shape (7, 413, 2, 2), frf_imag (7, 414, 2, 2) (configurations x "
     "frequencies_hz x n x n = 7 x 414 x n x n): frf_real was edited"),
    ("arm: gravity 1e300 (blamed the inertias)", MODEL_ARM, {"x.json": ("arm.json", ["gravity"], BIG)}, BAD,
     "x.json: ArmParameters.gravity 1e+300 m/s^2 is outside the physical range [0, 100] m/s^2 (9.81 on "
     "Earth)"),
    ("spec: tracking_payload_kg 1e6 (named neither the file nor the field)", SPEC_X,
     {"x.json": ("spec.json", ["tracking_payload_kg"], 1e6)}, BAD,
     "--spec {d}/x.json: the cross payload goal's model (tracking_payload_kg 1e+06 kg more at the tip): "
     "cannot linearize the compensated arm"),
    ("scenario: a 3-angle experiments configuration (blamed the amplitudes)",
     [*SIMULATE, "--experiments", "1", "--scenario", "{d}/x.json"],
     {"x.json": ("scenario.json", ["experiments", "configuration"], [0.0, 0.0, 0.0])}, BAD,
     "x.json: experiments.configuration has 3 angles, but every experiments.tracking.segments[k].amplitudes "
     "has 2 (one per joint): the configuration must have one angle per joint"),
    ("export --name of 300 letters (was 'must be a C identifier': it is one)",
     ["export", "{d}/design.json", "--out", "{d}/out", "--name", "a" * 300], {}, BAD,
     "--name: 300 characters, more than the 63 significant initial characters of an identifier C99 "
     "guarantees (5.2.4.1)"),
    ("export --name math (wrote a math.h shadowing the system header under -I.)",
     ["export", "{d}/design.json", "--out", "{d}/out", "--name", "math"], {}, BAD,
     "--name math: the export would write math.h, which shadows the C standard header <math.h>"),
    ("export --name stdio", ["export", "{d}/design.json", "--out", "{d}/out", "--name", "stdio"], {}, BAD,
     "shadows the C standard header <stdio.h>"),
    # the design spec against the model (0 and 1e300 reached the search's own messages)
    ("spec: crossover_hz 0", SPEC_X, {"x.json": ("spec.json", ["crossover_hz"], 0)}, BAD,
     "--spec {d}/x.json: crossover_hz 0 Hz must lie in (0, 125) Hz"),
    ("spec: crossover_hz 1e300 (was 'Array must not contain infs or NaNs')", SPEC_X,
     {"x.json": ("spec.json", ["crossover_hz"], BIG)}, BAD, "must lie in (0, 125) Hz"),
    ("spec: settling_time_s 1e300 (was 'Maximum allowed dimension exceeded' after 19 s)", SPEC_X,
     {"x.json": ("spec.json", ["settling_time_s"], BIG)}, BAD,
     "the step-rejection test of settling_time_s 1e+300 s"),
    ("tradeoff: spec settling_time_s 1e300",
     ["tradeoff", "{d}/model.json", "--out", "{d}/out", "--spec", "{d}/x.json"],
     {"x.json": ("spec.json", ["settling_time_s"], BIG)}, BAD, "the step-rejection test"),
    ("spec: delay_margin_samples 20, above the 10.2 a 20 Hz crossing with 65 deg can have (ran 116 s)",
     SPEC_X, {"x.json": ("spec.json", ["delay_margin_samples"], 20.0)}, BAD,
     "--spec {d}/x.json: delay_margin_samples 20 exceeds 10.24, the most a loop crossing 0 dB at "
     "crossover_hz 20 Hz or above with phase_margin_deg 65 can have at the sample time 0.004 s"),
    ("tradeoff: spec delay_margin_samples 20",
     ["tradeoff", "{d}/model.json", "--out", "{d}/out", "--spec", "{d}/x.json"],
     {"x.json": ("spec.json", ["delay_margin_samples"], 20.0)}, BAD, "delay_margin_samples 20 exceeds"),
    ("spec: settling_time_s 1 ms, below two samples (missed after 38 s of design)", SPEC_X,
     {"x.json": ("spec.json", ["settling_time_s"], 0.001)}, BAD,
     "--spec {d}/x.json: settling_time_s 0.001 s is below 0.008 s, two samples of 0.004 s"),
    ("spec: spread item payload_kg 1e6 (a corner Drake cannot linearize; the message named no field)",
     SPEC_X, {"x.json": ('{"payload_kg": 1e6, "parameter_spread": 0.3}',)}, BAD,
     "--spec {d}/x.json: the spread item's corner models (payload_kg 1e+06 kg, parameter_spread 0.3): "
     "cannot linearize the compensated arm"),
    ("spec: max_sensitivity_db -1 (Bode's integral: max|S| > 0 dB)", SPEC_X,
     {"x.json": ("spec.json", ["max_sensitivity_db"], -1.0)}, BAD,
     "--spec {d}/x.json: max_sensitivity_db -1 dB is infeasible: it must be > 0 dB (Bode's"),
    ("spec: max_sensitivity_db 0 (|S| = 1 everywhere: no crossover)", SPEC_X,
     {"x.json": ("spec.json", ["max_sensitivity_db"], 0.0)}, BAD,
     "max_sensitivity_db 0 dB is infeasible: it must be > 0 dB"),
    ("spec: max_complementary_db -0.5 (the integrator makes T(1) = 1)", SPEC_X,
     {"x.json": ("spec.json", ["max_complementary_db"], -0.5)}, BAD,
     "--spec {d}/x.json: max_complementary_db -0.5 dB is infeasible: it must be >= 0 dB (the integrator"),
    ("spec: \"version\": true (was accepted as version 1)", SPEC_X,
     {"x.json": ("spec.json", ["version"], True)}, BAD,
     "expected format 'elastic-hinf/design-spec' version 1"),
    ("spec: NaN names the file", SPEC_X, {"x.json": ("spec.json", ["phase_margin_deg"], NAN)}, BAD,
     "--spec {d}/x.json: design spec: phase_margin_deg must be finite"),
    # --config (its messages named no file; "x" reached float())
    ("config: sample_time 'x'", CONFIG_C, {"c.json": ('{"sample_time": "x"}',)}, BAD,
     "--config {d}/c.json: DesignConfig.sample_time must be a finite number > 0 s, got 'x'"),
    ("config: sample_time true (was read as 1 s)", CONFIG_C, {"c.json": ('{"sample_time": true}',)}, BAD,
     "--config {d}/c.json: DesignConfig.sample_time must be a finite number > 0 s, got True"),
    ("config: empty file", CONFIG_C, {"c.json": ("",)}, BAD, "--config {d}/c.json: not valid JSON"),
    ("config: joints 3", CONFIG_C, {"c.json": ('{"joints": 3}',)}, BAD,
     "--config {d}/c.json: design config: 'joints'"),
    # scenario and controller files on the nonlinear arm
    ("scenario: tracking duration 1e300 s (would run without end)",
     [*SIMULATE, "--experiments", "1", "--scenario", "{d}/x.json"],
     {"x.json": ("scenario.json", ["experiments", "tracking", "duration"], BIG)}, BAD,
     "experiments.tracking.duration 1e+300 s is 2.5e+302 samples"),
    ("scenario: output step of 1e300 rad diverges (message over 2 lines)",
     [*SIMULATE, "--experiments", "3", "--scenario", "{d}/x.json"],
     {"x.json": ("scenario.json", ["experiments", "output_step", "amplitude"], BIG)}, FAILED,
     "SimulationDivergedError: simulation diverged at t ="),
    ("controller: H_fb of 1e308 (diverged at run time after RuntimeWarnings; refused before the run)",
     ["simulate", "{d}/x.json", "--out", "{d}/out", "--experiments", "3"],
     {"x.json": ("design.json", ["joints", 0, "feedback", "A"], H_FB_1E308)}, BAD,
     "{d}/x.json: joint 1's H_fb: the impulse response at sample 2 (C A^1 B)[0][0] = nan is not a finite "
     "number (its matrices overflow a double)"),
    # controller files that cannot be right were exported and replayed (issue 34)
    ("export: C of H_fb joint 1 x 3, digest left (exit 0; simulate diverged at 0.3 s)", EXPORT_X, C_TIMES_3,
     BAD, EDITED),
    ("replay: C of H_fb joint 1 x 3, digest left", REPLAY_X, C_TIMES_3, BAD, EDITED),
    ("simulate: C of H_fb joint 1 x 3, digest left", SIMULATE_X, C_TIMES_3, BAD, EDITED),
    ("export --allow-edited: C of H_fb joint 1 x 3 (an unstable closed loop)", [*EXPORT_X, "--allow-edited"],
     C_TIMES_3, BAD, UNSTABLE + "[0.0, 0.0] rad, sampled at 0.004 s) is unstable: spectral radius 1.30"),
    ("replay --allow-edited: C of H_fb joint 1 x 3", [*REPLAY_X, "--allow-edited"], C_TIMES_3, BAD,
     UNSTABLE),
    ("export: feedback_pole_frequencies_hz deleted (an unstable H_fb was exported with a warning)", EXPORT_X,
     {"x.json": ("design6.json", [], _unstable_h_fb_without_pole_frequencies)}, BAD,
     "{d}/x.json: missing keys ['feedback_pole_frequencies_hz']"),
    ("replay: an unstable H_fb in a file made to look older (no digest, no pole frequencies)", REPLAY_X,
     {"x.json": ("design6.json", [], _unstable_older_h_fb)}, BAD,
     UNSTABLE + "[0.0, 0.0] rad, sampled at 0.004 s) is unstable: spectral radius 1.49"),
    ("export: an unstable H_fb in a file made to look older", EXPORT_X,
     {"x.json": ("design6.json", [], _unstable_older_h_fb)}, BAD, UNSTABLE),
    ("export --allow-edited: H_ff D = 1e308 (exported)", [*EXPORT_X, "--allow-edited"],
     {"x.json": ("design6.json", ["joints", 0, "feedforward", "D"], [[1e308]])}, BAD,
     "{d}/x.json: joint 1's H_ff: D[0][0] = 1e+308 (rad/s^2)/rad is outside the physical range of a gain, "
     "|gain| <= 2.67e+10 (rad/s^2)/rad (u of 10000 rad/s^2 for one count of a 24-bit encoder)"),
    ("export: H_ff D = 1e308, digest left", EXPORT_X,
     {"x.json": ("design6.json", ["joints", 0, "feedforward", "D"], [[1e308]])}, BAD, EDITED),
    ("export: a 1e6 kg payload in the recorded arm (exported)", EXPORT_X,
     {"x.json": ("design6.json", [], _heavy_recorded_arm)}, BAD,
     "{d}/x.json: the nominal closed loop cannot be recomputed with the arm recorded in {d}/x.json: cannot "
     "linearize the compensated arm at q0 = [0.0, 0.0] rad"),
    ("replay: a 1e6 kg payload in the recorded arm", REPLAY_X,
     {"x.json": ("design6.json", [], _heavy_recorded_arm)}, BAD,
     "{d}/x.json: the nominal closed loop cannot be recomputed with the arm recorded in {d}/x.json"),
    ("controller: sample_time edited to 2 ms (was simulated at 2 ms)",
     ["simulate", "{d}/x.json", "--out", "{d}/out", "--experiments", "3"],
     {"x.json": ("design4.json", ["sample_time"], 0.002)}, BAD,
     "x.json: sample_time 0.002 s disagrees with the matrices: joint 0's H_fb pole recorded at"),
    ("controller: structure edited to coupled (was \"missing keys ['feedforward']\")",
     ["simulate", "{d}/x.json", "--out", "{d}/out", "--experiments", "3"],
     {"x.json": ("design4.json", ["structure"], "coupled")}, BAD,
     "x.json: structure 'coupled' needs the n x n 'feedforward' of a coupled design, and the file has none"),
    ("controller: anticipation_samples 100000 (the reference never reached the loop)",
     ["simulate", "{d}/x.json", "--out", "{d}/out", "--experiments", "3"],
     {"x.json": ("design.json", ["anticipation_samples"], 100000)}, BAD,
     "x.json: anticipation_samples 100000 samples exceeds the largest accepted, 64"),
    ("controller: anticipation_samples 2.7 (refused, not truncated)",
     ["simulate", "{d}/x.json", "--out", "{d}/out", "--experiments", "3"],
     {"x.json": ("design.json", ["anticipation_samples"], 2.7)}, BAD,
     "x.json: anticipation_samples must be an integer >= 0 samples, got 2.7"),
    ("simulate --arm with 3 joints for a 2-joint controller file", [*SIMULATE, "--arm", "{d}/arm3.json"], {},
     BAD, "arm3.json has 3 joints, the controller file"),
    ("replay: H_fb of 1e308 (wrote a u.csv of inf; then ReplayDivergedError; refused before the run)",
     ["replay", "{d}/x.json", "{d}/log.csv", "--out", "{d}/out", "--python"],
     {"x.json": ("design.json", ["joints", 0, "feedback", "A"], H_FB_1E308)}, BAD,
     "{d}/x.json: joint 1's H_fb: the impulse response at sample 2 (C A^1 B)[0][0] = nan is not a finite"),
    ("replay: theta_1 = 1e300 on one line (wrote |u| up to 1.2e305)", REPLAY_L, {"l.csv": (LOG_1E300,)}, BAD,
     "{d}/l.csv: line 10, column 'theta_1': angle 1e+300 rad is outside the physical range of a motor "
     "angle, |angle| <= 25.13 rad (four turns)"),
    ("replay --u0 1e300,1e300 (was accepted)",
     ["replay", "{d}/design.json", "{d}/log.csv", "--out", "{d}/out", "--python", "--u0", "1e300,1e300"], {},
     BAD, "--u0: value 1 (u_1) 1e+300 rad/s^2 is outside the physical range |u| <= 10000 rad/s^2"),
    ("experiment: a diverging arm, one process (6 lines of RuntimeWarning before)",
     [*EXPERIMENT, "--arm", "{d}/x.json", "--workers", "1"], {"x.json": ("arm.json", ["stiffness"], STIFF)},
     FAILED, "CampaignError: identification experiment configuration 0 (q0 = [0.0, 0.0] rad), joint 1, "
     "realization 0: RuntimeError: identification experiment diverged at t = 0.004 s (its first logged "
     "sample of u or theta that is not finite); state at the end, t = 2.048 s: [nan"),
    ("experiment: a diverging arm, two worker processes (their warnings too)",
     [*EXPERIMENT, "--arm", "{d}/x.json", "--workers", "2"], {"x.json": ("arm.json", ["stiffness"], STIFF)},
     FAILED, "identification experiment diverged"),
    ("--arm /dev/zero (was read until memory ran out)", ["model", "--out", "{d}/out", "--arm", "/dev/zero"],
     {}, BAD, "--arm /dev/zero: is not a regular file"),
    # joint counts and run sizes
    ("design --arm with 3 joints (was 'p_flex must be 3n = 9 finite values')",
     ["design", "{d}/model.json", "--out", "{d}/out.json", "--arm", "{d}/arm3.json"], {}, BAD,
     "--arm {d}/arm3.json has 3 joints, the model {d}/model.json 2"),
    ("tradeoff --arm with 3 joints",
     ["tradeoff", "{d}/model.json", "--out", "{d}/out", "--arm", "{d}/arm3.json"], {}, BAD,
     "has 3 joints, the model"),
    ("reproduce: scenario realizations 1e9 (ran without end)", REPRODUCE_X,
     {"x.json": ("scenario.json", ["sizes", "realizations"], 10**9)}, BAD,
     "x.json: sizes.realizations 1000000000 is more than the 100 a run accepts"),
    ("reproduce: scenario periods 1e9 (was MemoryError 59.6 TiB)", REPRODUCE_X,
     {"x.json": ("scenario.json", ["periods"], 10**9)}, BAD, "samples an identification experiment accepts"),
    ("reproduce: scenario sample_time 1 s (named no file)", REPRODUCE_X,
     {"x.json": ("scenario.json", ["sample_time"], 1.0)}, BAD,
     "x.json: sample_time 1 s: the identification multisine: need 0 < f_min < f_max < Nyquist"),
    ("reproduce --sets 1e9 (ran without end)", ["reproduce", "--out", "{d}/out", "--sets", "1000000000"], {},
     BAD, "--sets 1000000000 is more than the 10000 a run accepts"),
    # outputs
    ("--out under a file ('[Errno 17] File exists')", ["arm", "--out", "{d}/arm.json/x.json"], {}, BAD,
     "--out {d}/arm.json/x.json: {d}/arm.json is a file, not a folder"),
    ("--out under a file, a folder output", ["excite", "--out", "{d}/arm.json/x", *SMALL_PLAN], {}, BAD,
     "{d}/arm.json is a file, not a folder"),
]


@pytest.mark.parametrize("argv, files, status, message", [c[1:] for c in BAD_VALUES],
                         ids=[c[0] for c in BAD_VALUES])
def test_a_bad_value_gets_one_line_and_its_exit_status(work, capfd, argv, files, status, message):
    for name, edit in files.items():
        (work / name).write_text(edit[0] if len(edit) == 1 else _edited(work, *edit))
    got, err = _run(argv, work, capfd)
    assert got == status and len(err) == 1, err
    assert message.format(d=work) in err[0], err
    assert not (work / "out").exists() and not (work / "out.json").exists()
    assert not list(work.glob(".out*"))  # no staging file or folder left


# ----- runs that finish (exit 0) with one warning: an input that cannot be checked, a failed picture -----

def _renderer(monkeypatch, exe) -> None:
    import diagrams.graphviz

    monkeypatch.setattr(diagrams.graphviz, "graphviz_executable", lambda: str(exe))


def _missing_renderer(monkeypatch, work) -> None:
    _renderer(monkeypatch, work / "no-dot")


def _failing_renderer(monkeypatch, work) -> None:
    exe = work / "bad-dot"
    exe.write_text("#!/bin/sh\necho 'Warning: starting' >&2\n"
                   "echo 'dot: cannot load the png plugin' >&2\nexit 3\n")
    exe.chmod(0o755)
    _renderer(monkeypatch, exe)


SIMULATE_6 = ["simulate", "{d}/design6.json", "--out", "{d}/out", "--experiments", "3"]

WARNED = [  # id, command line, set-up (monkeypatch, work) or None, the one warning
    ("export: a version-1 controller file (its sample time was taken on trust)",
     ["export", "{d}/design.json", "--out", "{d}/out"], None,
     "{d}/design.json: controller file version 1 records no feedback_pole_frequencies_hz, so its "
     "sample_time 0.004 s cannot be checked against its matrices, and no matrices_sha256, so an edit of its "
     "matrices after design cannot be detected (re-running `elastic-hinf design`"),
    ("replay: a version-3 controller file without feedback_pole_frequencies_hz",
     ["replay", "{d}/design3.json", "{d}/log.csv", "--out", "{d}/out", "--python"], None,
     "{d}/design3.json: controller file version 3 records no feedback_pole_frequencies_hz"),
    ("export: a version-5 controller file (an edit of its matrices cannot be detected)",
     ["export", "{d}/design5.json", "--out", "{d}/out"], None,
     "{d}/design5.json: controller file version 5 records no matrices_sha256, so an edit of its matrices "
     "after design cannot be detected"),
    ("export --allow-edited: C of H_fb joint 1 x 1.02 (a stable closed loop: one warning)",
     ["export", "{d}/x.json", "--out", "{d}/out", "--allow-edited"], "c_times_1.02",
     "--allow-edited: {d}/x.json: its matrices were edited after design"),
    ("simulate: the Graphviz renderer missing (was exit 2, as a bad input)", SIMULATE_6, _missing_renderer,
     "the Graphviz renderer {d}/no-dot failed (No such file or directory): no PNG picture of the "
     "diagrams, their .dot sources are written"),
    ("simulate: the Graphviz renderer fails (was exit 1, an internal error)", SIMULATE_6, _failing_renderer,
     "the Graphviz renderer {d}/bad-dot failed (exit status 3: dot: cannot load the png plugin)"),
]


@pytest.mark.parametrize("argv, setup, message", [c[1:] for c in WARNED], ids=[c[0] for c in WARNED])
def test_a_run_that_finishes_with_one_warning(work, capfd, monkeypatch, argv, setup, message):
    if setup == "c_times_1.02":  # an edited file (a table row's x.json)
        edit = _edited(work, "design6.json", ["joints", 0, "feedback", "C"], _times(1.02))
        (work / "x.json").write_text(edit)
        setup = None
    if setup is not None:
        setup(monkeypatch, work)
    with warnings.catch_warnings(record=True) as shown:
        status, err = _run(argv, work, capfd)
    assert status == 0 and not err, err
    # a file older than version 5 records no arm: that warning is tests/diagrams/test_recorded_arm.py's
    design = next(a for a in argv if a.endswith(".json")).format(d=work)
    no_arm = [w for w in shown if str(w.message).startswith(f"{design} records no arm")]
    assert len(no_arm) == (0 if design.endswith(("design5.json", "design6.json", "x.json")) else 1), \
        [str(w.message) for w in shown]
    shown = [w for w in shown if w not in no_arm]
    texts = [str(w.message) for w in shown]
    assert len(shown) == 1 and message.format(d=work) in texts[0], texts
    w = shown[0]  # shown on one line
    assert warnings.formatwarning(w.message, w.category, w.filename, w.lineno, w.line).count("\n") == 1
    assert (work / "out").is_dir() and not list(work.glob(".out*"))
    if setup is not None:  # the sources are kept, no picture
        assert len(list((work / "out" / "diagrams").glob("*.dot"))) == 2
        assert not list((work / "out" / "diagrams").glob("*.png"))


# ----- a data folder whose files are not what the manifest says ------------------------------------

@pytest.fixture(scope="module")
def data_files(tmp_path_factory):
    """A small simulated data folder (one configuration, two realizations), made once."""
    d = tmp_path_factory.mktemp("data")
    assert main(["experiment", "--out", str(d / "data"), *SMALL_PLAN, "--workers", "1"]) == 0
    return {p.name: p.read_bytes() for p in (d / "data").iterdir() if p.is_file()}


def _csv_a_folder(data):
    (data / "c0_j0_r1.csv").unlink()
    (data / "c0_j0_r1.csv").mkdir()


def _set_column(path, name, line, value):
    """Column ``name`` of the CSV ``path`` set to ``value`` at ``line`` (1-based, the header is 1;
    None: every line)."""
    lines = path.read_text().splitlines()
    c = lines[0].split(",").index(name)
    for i in range(1, len(lines)) if line is None else [line - 1]:
        cells = lines[i].split(",")
        cells[c] = value
        lines[i] = ",".join(cells)
    path.write_text("\n".join(lines) + "\n")


def _manifest_edit(**changes):
    def edit(data):
        m = json.loads((data / "manifest.json").read_text())
        for key, value in changes.items():
            if key == "file_3":
                m["experiments"][3]["file"] = value
            else:
                m[key] = value
        if m["period_samples"] > 256:  # one period of 512 in the 512-sample files: nothing to discard
            for e in m["experiments"]:
                e["discard_periods"] = 0
        (data / "manifest.json").write_text(json.dumps(m))
    return edit


def _corruption(name):
    """The data corruption ``name`` of tests/design/test_identification_checks.py."""
    def change(data):
        import tests.design.test_identification_checks as corruptions

        getattr(corruptions, name)(data)
    return change


def _secret(data):
    secret = data.parent / "secret.csv"
    secret.write_text("root:x:0:0:TOP-SECRET\n")
    return secret


def _csv_linked_out(data):
    (data / "c0_j1_r1.csv").unlink()
    (data / "c0_j1_r1.csv").symlink_to(_secret(data))


DATA_CASES = [  # id, change to the folder, message
    # each gave a plausible identification before its check (period_samples 256 for 512: K1 = 3351
    # against 699.7 with fit_success true; one u of 1e12 or theta all zero in one file: F_vm1 = 2.1
    # and 4.4 against ~41, no warning); the module cases: tests/design/test_identification_data.py
    ("period_samples half the reference's (K1 = 3351, fit_success true)", _manifest_edit(period_samples=128),
     "c0_j0_r0.csv: line 195, column 'r_1': the reference is not periodic with the manifest's "
     "period_samples 128"),
    ("period_samples twice the reference's", _manifest_edit(period_samples=512),
     "c0_j0_r0.csv: column 'r_1': 0.0 % of the reference's energy is at odd lines of period_samples 512"),
    ("one u sample of 1e12", lambda data: _set_column(data / "c0_j1_r1.csv", "u_2", 9, "1e12"),
     "c0_j1_r1.csv: line 9, column 'u_2': value 1000000000000.0 is an outlier"),
    ("theta all zero in one file (a dead channel)",
     lambda data: _set_column(data / "c0_j0_r1.csv", "theta_2", None, "0"),
     "c0_j0_r1.csv: column 'theta_2': constant value 0.0 on every line (a dead channel)"),
    ("the excited reference all zero (was 'the reference carries no energy', no file)",
     lambda data: _set_column(data / "c0_j0_r0.csv", "r_1", None, "0"),
     "c0_j0_r0.csv: column 'r_1': the excited joint's reference is zero everywhere"),
    ("a data CSV linked to a file outside the folder", _csv_linked_out,
     "c0_j1_r1.csv: points outside the data folder"),
    ("a manifest entry naming a file outside the folder",
     lambda data: (_secret(data), _manifest_edit(file_3="../secret.csv")(data)),
     "experiments[3]: 'file' must be a plain file name inside the folder, got '../secret.csv'"),
    ("a listed CSV is a folder (was 'file not found')", _csv_a_folder,
     "c0_j0_r1.csv: is a folder, expected a CSV file"),
    ("manifest.json not UTF-8 (was 'utf-8' codec can't decode)",
     lambda data: (data / "manifest.json").write_bytes(b'{"format": "\xe9"}'),
     "manifest.json: not a text/JSON file"),
    ("manifest.json binary", lambda data: (data / "manifest.json").write_bytes(b"\x89PNG\x00\xff"),
     "manifest.json: not a text/JSON file"),
    # data that cannot be right gave a confident model (exit 0): K1 = 186.6 against 699.7 with u_1 and
    # u_2 swapped in one file, K1 = 44921 with realization 1 a copy of realization 0, K unchanged and
    # W_Delta grown 100x with theta_1 negated (the same on sampled arms:
    # tests/design/test_identification_checks.py)
    ("u_1 and u_2 swapped under a correct header in one file (K1 = 186.6, exit 0)", _corruption("swap_u"),
     "c0_j0_r0.csv: joint 1: u_1 is not the manifest's PD of r_1 - theta_1 (K_p 40 1/s^2, K_d 9 1/s): "
     "relative residual 9.06 (at most 0.05; joints failing: 1, 2); swapped or sign-flipped u/theta columns? "
     "(a robot whose PD is not u = K_p e + K_d (e_k - e_(k-1)) / Ts with these gains: leave pd_gains out of "
     "the manifest)"),
    ("realization 1 a byte copy of realization 0 (K1 = 44921, exit 0)", _corruption("copy_realization"),
     "c0_j0_r1.csv: u and theta identical to those of c0_j0_r0.csv (realization 0, same configuration and "
     "joint): a copy is no new realization"),
    ("realization 1 a copy of realization 0 but for one u sample per file in its 16th digit",
     _corruption("near_copy_realization"),
     "manifest.json: configuration [0.0, 0.0]: zero noise estimate (sigma of eq (14)"),
    ("theta_1 negated in every file (exit 0, W_Delta grown to cover it)", _corruption("negate_theta_1"),
     "c0_j0_r0.csv: joint 1: theta_1 / r_1 of the excited joint is not the manifest's PD loop (K_p 40 1/s^2, "
     "K_d 9 1/s) at 0.977 Hz: phase 179 deg off (at most 90)"),
    ("manifest pd_gains of one joint for two", _manifest_edit(pd_gains={"kp": [40.0], "kd": [9.0, 9.0]}),
     "manifest.json: 'pd_gains.kp' must be 2 finite gains > 0 1/s^2, got [40.0]"),
]


@pytest.mark.parametrize("change, message", [c[1:] for c in DATA_CASES], ids=[c[0] for c in DATA_CASES])
def test_a_bad_data_folder_is_refused_naming_the_file(work, capfd, data_files, change, message):
    data = work / "data"
    data.mkdir()
    for name, content in data_files.items():
        (data / name).write_bytes(content)
    change(data)
    status, err = _run(["identify", data, "--out", "{d}/out.json"], work, capfd)
    assert status == EXIT_BAD_INPUT and len(err) == 1 and message in err[0], err
    assert "TOP-SECRET" not in err[0]  # a file outside the folder is never echoed
    assert not (work / "out.json").exists()


def test_a_fit_that_misses_the_frf_exits_4_naming_the_residual_and_the_worst_file(work, capfd, data_files):
    # a declared arm with 3 x the link masses: K, F_v, F_vm cannot make up for them, and the model
    # was written with fit_success true
    from systems.arm_parameters import assist_arm

    data = work / "data"
    data.mkdir()
    for name, content in data_files.items():
        (data / name).write_bytes(content)
    arm = assist_arm()
    arm.replace(masses=tuple(3 * m for m in arm.masses)).save(work / "heavy.json")
    status, err = _run(["identify", data, "--out", "{d}/out.json", "--arm", "{d}/heavy.json"], work, capfd)
    assert status == EXIT_RUN_FAILED and len(err) == 1, err
    # the residual's last digit follows the fit's path (measured 6.44 and 6.45 on one machine): the
    # message is checked for its words and the residual for being far above the limit of 2
    m = re.search(re.escape(f"failed: FitResidualError: {data}: the fitted K, F_v, F_vm do not reproduce the "
                            "measured FRF within its variance: weighted residual ")
                  + r"(\d+\.\d+) at configuration \[0\.0, 0\.0\] \(at most 2; (\d+\.\d+) for a model within "
                  + re.escape(f"the noise); worst fitted file {data}/c0_j0_r0.csv"), err[0])
    assert m, err
    assert float(m.group(1)) > 5.0 and float(m.group(2)) < 1.0, err
    assert not (work / "out.json").exists()


def test_identify_warns_about_a_standard_error_above_its_fraction_of_the_estimate(work, capfd, data_files):
    # two periods of 256 samples at one configuration hardly determine F_vm: the standard errors
    # of both joints exceed SE_WARNING_FRACTION (0.5) of their estimates, and identify says so
    from design.identification.model import SE_WARNING_FRACTION, IdentifiedModel

    data = work / "data"
    data.mkdir()
    for name, content in data_files.items():
        (data / name).write_bytes(content)
    assert main(["identify", str(data), "--out", str(work / "m.json")]) == 0
    out = capfd.readouterr().out
    warned = [line for line in out.splitlines() if line.startswith("warning: ")]
    model = IdentifiedModel.load(work / "m.json")
    expected = [f"warning: {name} of joint {i + 1}: standard error {ratio:.2f} x its estimate (more than "
                f"{SE_WARNING_FRACTION:g}): the data hardly determine it"
                for name, i, ratio in model.poorly_determined()]
    assert expected and [w[:len(e)] for w, e in zip(warned, expected, strict=True)] == expected, out


# ----- cases a table row cannot set up ----------------------------------------------------------------

@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs named pipes")
def test_a_device_or_pipe_is_never_replaced_even_with_force(work, capfd):
    # `arm --out /dev/null --force` replaced /dev/null with a regular file (os.replace, as root)
    fifo = work / "pipe"
    os.mkfifo(fifo)
    status, err = _run(["arm", "--out", fifo, "--force"], work, capfd)
    assert status == EXIT_BAD_INPUT and len(err) == 1 and "is not a regular file" in err[0], err
    assert fifo.is_fifo()


LINKED_OUTPUTS = [  # id, command line whose --out is {d}/link, what the link names
    ("arm --out /dev/stdout-like: a link to a pipe, with --force (replaced /dev/stdout by a file)",
     ["arm", "--out", "{d}/link", "--force"], "pipe"),
    ("spec --out a link to a file, with --force (the link was replaced, not the file)",
     ["spec", "--out", "{d}/link", "--force"], "file"),
    ("design --out a dangling link", ["design", "{d}/model.json", "--out", "{d}/link"], "missing"),
    ("model --out a link to a file", ["model", "--out", "{d}/link"], "file"),
    ("simulate --out a dangling link (mkdir failed after the simulation)",
     ["simulate", "{d}/design.json", "--out", "{d}/link", "--force"], "missing"),
]


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs named pipes")
@pytest.mark.parametrize("argv, names", [c[1:] for c in LINKED_OUTPUTS], ids=[c[0] for c in LINKED_OUTPUTS])
def test_an_output_that_is_a_symbolic_link_is_refused_and_kept(work, capfd, argv, names):
    # `arm --out /dev/stdout --force` (a link to /proc/self/fd/1, a pipe) renamed its file over the
    # link: /dev/stdout became a regular file
    target = work / f"target-{names}"
    if names == "pipe":
        os.mkfifo(target)
    elif names == "file":
        target.write_text("mine")
    (work / "link").symlink_to(target)
    status, err = _run(argv, work, capfd)
    assert status == EXIT_BAD_INPUT and len(err) == 1, err
    assert f"--out {work / 'link'} is a symbolic link" in err[0], err
    assert (work / "link").is_symlink() and os.readlink(work / "link") == str(target)
    assert names != "file" or target.read_text() == "mine"
    assert names != "missing" or not target.exists()
    assert not list(work.glob(".link*")) and not list(work.glob(".elastic-hinf*"))


def test_an_unwritable_output_folder_is_refused_before_any_work(work, capfd, monkeypatch):
    # `design --out /proc/x.json` failed after the whole design (19 s), naming a temporary file
    ro = work / "ro"
    ro.mkdir()
    if os.geteuid() == 0:  # root writes anywhere: make the folder refuse files the way a read-only mount does
        import tempfile

        real = tempfile.mkstemp

        def mkstemp(*a, dir=None, **k):
            if dir is not None and Path(dir) == ro:
                raise OSError(30, "Read-only file system")
            return real(*a, dir=dir, **k)

        monkeypatch.setattr(tempfile, "mkstemp", mkstemp)
    else:
        ro.chmod(0o555)
    try:
        for argv in (["design", "{d}/model.json", "--out", "{d}/ro/d.json"], ["model", "--out", "{d}/ro/m"],
                     ["arm", "--out", "{d}/ro/new/arm.json"]):
            status, err = _run(argv, work, capfd)
            assert status == EXIT_BAD_INPUT and len(err) == 1, err
            assert f"cannot write in {ro}" in err[0], err
    finally:
        ro.chmod(0o755)
    assert not any(ro.iterdir())


def test_written_files_get_the_usual_permissions(work, capfd):
    # files went through mkstemp, which makes them 0o600: a model file others could not read
    umask = os.umask(0o022)
    try:
        assert main(["arm", "--out", str(work / "new.json")]) == 0
    finally:
        os.umask(umask)
    assert (work / "new.json").stat().st_mode & 0o777 == 0o644
    (work / "new.json").chmod(0o640)
    assert main(["spec", "--out", str(work / "new.json"), "--force"]) == 0
    assert (work / "new.json").stat().st_mode & 0o777 == 0o640  # a replaced file keeps its mode
    capfd.readouterr()


def test_a_manifest_linked_out_of_the_data_folder_is_never_read(work, capfd):
    secret = work / "secret.json"
    secret.write_text(json.dumps({"format": "TOP-SECRET-CONTENT"}))
    data = work / "data"
    data.mkdir()
    (data / "manifest.json").symlink_to(secret)
    status, err = _run(["identify", data, "--out", "{d}/out.json"], work, capfd)
    assert status == EXIT_BAD_INPUT and len(err) == 1 and "points outside the data folder" in err[0], err
    assert "TOP-SECRET" not in err[0]


def _disk_full(*args, **kwargs):
    import errno

    raise OSError(errno.ENOSPC, "No space left on device")  # as write() raises it: no file name


FULL_DISK = [  # id, command line, what writes (module, attribute), the path named
    ("arm --out", ["arm", "--out", "{d}/a.json"], ("systems.arm_parameters", "ArmParameters.save"),
     "{d}/a.json"),
    ("spec --out", ["spec", "--out", "{d}/s.json"], ("design.analysis.spec", "DesignSpec.save"),
     "{d}/s.json"),
    ("excite --out (a folder)", ["excite", "--out", "{d}/out", *SMALL_PLAN],
     ("diagrams.commands.excite", "write_csv"), "{d}/out"),
]


@pytest.mark.parametrize("argv, writer, named", [c[1:] for c in FULL_DISK], ids=[c[0] for c in FULL_DISK])
def test_a_full_disk_names_the_output(work, capfd, monkeypatch, argv, writer, named):
    # `[Errno 28] No space left on device` named no path (issue 34: three commands)
    import importlib

    module, attribute = writer
    owner = importlib.import_module(module)
    *path, last = attribute.split(".")
    for part in path:
        owner = getattr(owner, part)
    monkeypatch.setattr(owner, last, _disk_full)
    status, err = _run(argv, work, capfd)
    assert status == EXIT_BAD_INPUT and len(err) == 1, err
    assert err[0].endswith(f"error: {named.format(d=work)}: No space left on device (while writing; nothing "
                           "was written or replaced)"), err
    assert not list(work.glob(".*partial")) and not (work / "out").exists()


def test_a_replay_that_diverges_behind_the_checks_exits_4_naming_the_line(work, capfd, monkeypatch):
    # issue 34: the H_fb of 1e308 that wrote a u.csv of inf is refused before the run now
    # (BAD_VALUES); the divergence check behind it still names the line when a file gets past
    import diagrams.commands.replay as replay_command

    monkeypatch.setattr(replay_command, "check_controller_file", lambda *a: None)
    (work / "x.json").write_text(_edited(work, "design.json", ["joints", 0, "feedback", "A"], H_FB_1E308))
    argv = ["replay", "{d}/x.json", "{d}/log.csv", "--out", "{d}/out", "--python"]
    status, err = _run(argv, work, capfd)
    assert status == EXIT_RUN_FAILED and len(err) == 1, err
    diverged = f"ReplayDivergedError: {work}/x.json on {work}/log.csv: u is not finite from line 13"
    assert diverged in err[0], err
    assert not (work / "out").exists()


def test_an_error_nobody_foresaw_is_one_line_too(work, capfd, monkeypatch):
    import diagrams.commands.arm as arm_command

    def broken(args):
        raise KeyError("some internal key")

    monkeypatch.setattr(arm_command, "run", broken)
    monkeypatch.delenv("ELASTIC_HINF_TRACEBACK", raising=False)
    status, err = _run(["arm", "--out", "{d}/a.json"], work, capfd)
    assert status == EXIT_INTERNAL_ERROR and len(err) == 1, err
    assert "internal error" in err[0] and "KeyError: 'some internal key'" in err[0], err
    monkeypatch.setenv("ELASTIC_HINF_TRACEBACK", "1")
    with pytest.raises(KeyError):
        main(["arm", "--out", str(work / "a.json")])


def _diverged():
    from diagrams.loops.closed_loop import SimulationDivergedError

    return SimulationDivergedError(1.25, np.arange(8) * 1e10, "non-finite state")


RAISED = [  # id, what the command raises, exit status, the one line (after "elastic-hinf arm: ")
    ("a read-only output folder", lambda: OSError(30, "Read-only file system", "/ro/x.json"), EXIT_BAD_INPUT,
     "error: /ro/x.json: Read-only file system"),
    ("a folder given as an input file", lambda: IsADirectoryError(21, "Is a directory", "in.json"),
     EXIT_BAD_INPUT, "error: in.json: Is a directory"),
    ("a missing output folder", lambda: FileNotFoundError(2, "No such file or directory", "/gone/x"),
     EXIT_BAD_INPUT, "error: /gone/x: No such file or directory"),
    ("memory ran out (numpy's message)",
     lambda: MemoryError("Unable to allocate 74.5 GiB for an array with shape (100000, 100000)"),
     EXIT_RUN_FAILED, "failed: MemoryError: Unable to allocate 74.5 GiB for an array"),
    ("memory ran out (no message)", MemoryError, EXIT_RUN_FAILED, "failed: MemoryError"),
    ("a diverged simulation keeps its time and state", _diverged, EXIT_RUN_FAILED,
     "failed: SimulationDivergedError: simulation diverged at t = 1.25 s (non-finite state); plant state "
     "[q, theta, dq, dtheta] = [0.e+00 1.e+10 2.e+10"),
    ("a project error over several lines", lambda: ValueError("FILE: field\n  value 3"), EXIT_BAD_INPUT,
     "error: FILE: field value 3"),
    ("Ctrl-C", KeyboardInterrupt, 130, "interrupted (no output was written or replaced)"),
]


@pytest.mark.parametrize("make, status, message", [c[1:] for c in RAISED], ids=[c[0] for c in RAISED])
def test_main_maps_every_error_to_one_line_and_its_exit_status(work, capfd, monkeypatch, make, status,
                                                               message):
    import diagrams.commands.arm as arm_command

    def raising(args):
        raise make()

    monkeypatch.setattr(arm_command, "run", raising)
    got, err = _run(["arm", "--out", "{d}/a.json"], work, capfd)
    assert got == status and len(err) == 1 and err[0].startswith(f"elastic-hinf arm: {message}"), err


def test_warnings_show_after_success_and_are_dropped_on_failure(work, capfd, monkeypatch):
    import warnings

    import diagrams.commands.arm as arm_command

    def warns(fail):
        def run(args):
            warnings.warn("a note for the user", UserWarning, stacklevel=1)
            if fail:
                raise ValueError("the one line")
            return 0
        return run

    before = os.environ.get("PYTHONWARNINGS")
    monkeypatch.setattr(arm_command, "run", warns(False))
    with pytest.warns(UserWarning, match="a note for the user"):  # shown again after the command
        assert main(["arm", "--out", str(work / "a.json")]) == 0
    monkeypatch.setattr(arm_command, "run", warns(True))
    with warnings.catch_warnings(record=True) as shown:
        warnings.simplefilter("always")
        status, err = _run(["arm", "--out", "{d}/a.json"], work, capfd)
    assert status == EXIT_BAD_INPUT and err == ["elastic-hinf arm: error: the one line"], err
    assert not shown  # dropped: the one line says what failed
    assert os.environ.get("PYTHONWARNINGS") == before  # the workers' filter is not left behind


# ----- the count docs/bad_inputs.md states --------------------------------------------------------

SET_UP_BY_HAND = (
    "a named pipe as --out, with --force",
    "a read-only output folder: design --out, model --out, arm --out in a folder to make",
    "a manifest.json linked to a file outside the data folder",
    "identify with a declared arm its data cannot fit (exit 4, the weighted residual and the worst file)",
)
"""The bad inputs of the tests above that a table row cannot set up (one per argv)."""


def bad_input_count() -> int:
    """Bad inputs the table-driven tests cover: this file's cases and the refused outputs of
    tests/diagrams/test_safe_outputs.py (``REFUSED``)."""
    from tests.diagrams.test_safe_outputs import REFUSED

    return (len(FILE_CASES) + len(DEEP_OPTIONS) + 1 + len(FULL_DISK) + len(BAD_VALUES) + len(DATA_CASES)
            + len(WARNED) + len(REFUSED) + len(LINKED_OUTPUTS) + 1 + 3 + 1 + 1)  # SET_UP_BY_HAND: 6 lines


def test_docs_state_the_number_of_bad_inputs():
    text = (Path(__file__).resolve().parents[2] / "docs" / "bad_inputs.md").read_text()
    stated = re.search(r"\*\*(\d+) bad inputs\*\*", text)
    assert stated and int(stated.group(1)) == bad_input_count(), (stated, bad_input_count())


def _stub_design(monkeypatch):
    """``design`` with its synthesis, tables and verification stubbed (they are not the point)."""
    from types import SimpleNamespace

    import diagrams.commands.design as design_command

    stub = SimpleNamespace(joints=[], sample_time=0.004, anticipation_samples=7, coupled=None,
                           law=SimpleNamespace(cross_feedback=None))
    monkeypatch.setattr(design_command, "_design", lambda *a: (stub, None))
    for name in ("print_coupled_tracking", "print_verification"):
        monkeypatch.setattr(design_command, name, lambda *a: None)
    monkeypatch.setattr(design_command, "_write_table_one", lambda d, e, path: Path(path).write_text("t"))
    monkeypatch.setattr(design_command, "_write_tracking", lambda d, path: Path(path).write_text("t"))
    monkeypatch.setattr(design_command, "from_design", lambda *a, **k: None)
    monkeypatch.setattr(design_command, "save_controllers", lambda path, cf: Path(path).write_text("{}"))
    monkeypatch.setattr(design_command, "verify_feedback", lambda *a, **k: SimpleNamespace(met=True))
    monkeypatch.setattr(design_command, "verified", lambda *a: {})
    return design_command


@pytest.mark.parametrize("failing", ["verify_feedback", "from_design"])
def test_design_that_fails_after_its_search_writes_no_file(work, capfd, monkeypatch, failing):
    # the verification ran after the controller file was written: a crash there (exit 1) left a
    # complete-looking design.json and its side files
    design_command = _stub_design(monkeypatch)

    def crash(*a, **k):
        raise KeyError("a bug")

    monkeypatch.setattr(design_command, failing, crash)
    monkeypatch.delenv("ELASTIC_HINF_TRACEBACK", raising=False)
    status, err = _run(["design", "{d}/model.json", "--out", "{d}/new.json"], work, capfd)
    assert status == EXIT_INTERNAL_ERROR and len(err) == 1 and "KeyError: 'a bug'" in err[0], err
    assert not list(work.glob("new*")) and not list(work.glob(".new*"))


def test_design_force_removes_its_stale_tuning_file(work, capfd, monkeypatch):
    # a four-block design over a structured one left the old <out>_tuning.json next to the new file
    _stub_design(monkeypatch)
    for name in ("d.json", "d_tuning.json", "d_margins.csv", "d_tracking.csv"):
        (work / name).write_text("old")
    argv = ["design", "{d}/model.json", "--out", "{d}/d.json", "--feedback", "four-block"]
    assert _run(argv, work, capfd)[0] == EXIT_BAD_INPUT  # without --force: refused, all kept
    assert (work / "d_tuning.json").read_text() == "old"
    assert _run([*argv, "--force"], work, capfd)[0] == 0
    assert (work / "d.json").read_text() == "{}" and not (work / "d_tuning.json").exists()
