"""The scenario of a run (diagrams/scenario.py): defaults, file round trip, validation, CLI.

The defaults are the values the code used before the scenario held them (same seed, same numbers
in ``reproduce``):

| field (Scenario.)                     | default                         | source before (file:line)     |
|---------------------------------------|---------------------------------|-------------------------------|
| sample_time                           | 0.004 s (paper.SAMPLE_TIME)     | design/identification/        |
|                                       |                                 | excitation.py:60 (plan Ts)    |
| anticipation                          | 7 (paper.ANTICIPATION)          | diagrams/reproduce.py:88      |
| configurations                        | (0,0), (-h,0), (h,0), (0,-h),   | systems/arm_parameters.py:232 |
|                                       | (0,h), (-h,-h), (h,h); h = pi/2 | seven_configurations()        |
| quick_sizes.configurations            | rows 0, 3, 4 (sizes: all)       | diagrams/reproduce.py:96      |
| sizes/quick_sizes.realizations        | 6 / 3                           | diagrams/reproduce.py:100     |
| periods                               | 2                               | diagrams/reproduce.py:105     |
| sizes/quick_sizes.frequency_sets      | 100 / 20                        | diagrams/reproduce.py:109     |
| sizes/quick_sizes.time_sets           | 20 / 4                          | diagrams/reproduce.py:115     |
| seed, quick, structure, tradeoff      | 0, False, "coupled", False      | diagrams/reproduce.py:84-85, |
|                                       |                                 | 89-90; commands/reproduce.py:|
|                                       |                                 | 17, 22 (--seed, --structure)  |
| experiments.configuration             | (0, 0) rad                      | diagrams/experiments.py:60,   |
|                                       |                                 | 184, 229 (q0, hold((0, 0)))   |
| experiments.tracking.segments         | (1.0, 0.5) rad 0.2 Hz, 1 s +10, | diagrams/experiments.py:64-65 |
|                                       | ramp 1.5; (0.05, 0.05) rad 2 Hz,|                               |
|                                       | 11.5 s + 3, ramp 0.5            |                               |
| experiments.tracking.parts, duration  | low (1, 11), high (11.5, 14.5); | diagrams/experiments.py:47,49 |
|                                       | 15 s                            |                               |
| experiments.load_drop                 | mass 1 kg, release 1 s,         | diagrams/experiments.py:50-52,|
|                                       | duration 5 s, final window 0.2 s| 196                           |
| experiments.output_step               | 0.5 s, 0.1 rad, joint 1, 2.5 s  | diagrams/experiments.py:53-56 |
| experiments.payload                   | 1 kg                            | diagrams/reproduce.py:296,301;|
|                                       |                                 | load_drop_tradeoff.py:31;     |
|                                       |                                 | commands/simulate.py:113,136  |
| experiments.settling_band             | 0.05                            | diagrams/experiments.py:57    |

That the default scenario gives the same ``reproduce --quick`` files byte for byte (data/,
design.json, tables/) was checked once against the code before the change (the commit message);
here the file written by ``elastic-hinf scenario`` reads back as the built-in scenario, so
``reproduce --scenario`` with it runs the same scenario.
"""

import json
import math
from dataclasses import replace

import numpy as np
import pytest

from design import paper
from design.analysis.spec import DesignSpec
from design.identification.excitation import ExcitationPlan
from diagrams.cli import EXIT_BAD_INPUT, build_parser, main
from diagrams.commands.reproduce import scenario_from_args
from diagrams.experiments import output_step_experiment
from diagrams.scenario import Experiments, OutputStepExperiment, Scenario, Sizes
from systems.references import SinusoidSegment
from tests.support.fixture_design import fixture_design

H = math.pi / 2


def test_defaults_are_the_values_used_before():
    s = Scenario()
    assert s.sample_time == paper.SAMPLE_TIME == 0.004
    assert s.anticipation == paper.ANTICIPATION == 7
    np.testing.assert_array_equal(s.configuration_array,
                                  [[0, 0], [-H, 0], [H, 0], [0, -H], [0, H], [-H, -H], [H, H]])
    np.testing.assert_array_equal(s.nominal_configuration, [0.0, 0.0])
    assert s.periods == 2 and s.seed == 0 and not s.quick and s.structure == "coupled" and not s.tradeoff
    assert s.sizes == Sizes(None, 6, 100, 20)
    assert s.quick_sizes == Sizes((0, 3, 4), 3, 20, 4)
    assert (s.realizations, s.frequency_sets, s.time_sets) == (6, 100, 20)
    np.testing.assert_array_equal(s.identification_configurations, s.configuration_array)
    q = replace(s, quick=True)
    assert (q.realizations, q.frequency_sets, q.time_sets) == (3, 20, 4)
    np.testing.assert_array_equal(q.identification_configurations, s.configuration_array[[0, 3, 4]])
    assert q.with_time_sets(9).time_sets == 9 and q.with_time_sets(9).sizes.time_sets == 20
    e = s.experiments
    assert e.configuration == (0.0, 0.0)
    assert e.tracking.segments == (SinusoidSegment((1.0, 0.5), 0.2, 1.0, 10.0, 1.5),
                                   SinusoidSegment((0.05, 0.05), 2.0, 11.5, 3.0, 0.5))
    assert e.tracking.parts == {"low": (1.0, 11.0), "high": (11.5, 14.5)} and e.tracking.duration == 15.0
    assert e.tracking.windows == {"low": (1.0, 11.0), "high": (11.5, 14.5), "all": (1.0, 14.5)}
    ld = e.load_drop
    assert (ld.mass, ld.release_time, ld.duration, ld.final_window) == (1.0, 1.0, 5.0, 0.2)
    st = e.output_step
    assert (st.time, st.amplitude, st.joint, st.duration) == (0.5, 0.1, 1, 2.5)
    t, amp = st.step(2)
    assert t == 0.5 and amp.tolist() == [0.0, 0.1]
    assert e.payload == 1.0 and e.settling_band == 0.05
    assert e.tracking_motion().offset == (0.0, 0.0) and e.shortest_duration == 2.5



def test_the_identification_plan_is_the_scenarios():
    # the full study's realization count has one home, ExcitationPlan's default; the scenario's
    # plan (what reproduce runs and its report describes) takes Ts, realizations and seed from the
    # scenario, everything else from the plan's defaults
    assert Scenario().sizes.realizations == ExcitationPlan().n_realizations == 6
    assert Scenario().excitation_plan() == ExcitationPlan(n_joints=2, sample_time=0.004, n_realizations=6,
                                                          seed=0)
    s = replace(Scenario(), quick=True, seed=3, sample_time=0.002)
    assert s.excitation_plan() == ExcitationPlan(n_joints=2, sample_time=0.002, n_realizations=3, seed=3)

def test_json_round_trip(tmp_path):
    s = Scenario()
    path = tmp_path / "scenario.json"
    s.save(path)
    doc = json.loads(path.read_text())
    assert doc["format"] == "elastic-hinf/scenario" and doc["version"] == 2
    assert doc["spec"] == {k: v for k, v in DesignSpec().to_dict().items() if k not in ("format", "version")}
    assert Scenario.load(path) == s
    edited = replace(s, seed=5, quick=True, anticipation=3, quick_sizes=Sizes((0, 2), 2, 5, 2),
                     experiments=replace(s.experiments, payload=0.5,
                                         output_step=OutputStepExperiment(joint=0, amplitude=0.05)))
    edited.save(path)
    back = Scenario.load(path)
    assert back == edited and back.to_dict() == edited.to_dict()
    # a partial file keeps the other defaults, nested objects included
    assert Scenario.from_dict({"quick_sizes": {"time_sets": 7}}).quick_sizes == Sizes((0, 3, 4), 3, 20, 7)
    heavier = Scenario.from_dict({"experiments": {"load_drop": {"mass": 2.0}}})
    assert heavier.experiments.load_drop.duration == 5.0


def test_the_design_spec_is_part_of_the_scenario(tmp_path):
    """The spec reproduce designs to: a spec file's JSON object (partial, with or without its format
    and version), kept through save and load; a version 1 file (before the field) runs the
    default spec and may not carry one."""
    spread = DesignSpec().with_spread_item()
    assert Scenario().spec == DesignSpec()
    s = Scenario.from_dict({"spec": {"payload_kg": 3.0, "parameter_spread": 0.3}})
    assert s.spec == spread and s.spec.has_spread
    assert Scenario.from_dict({"spec": spread.to_dict()}).spec == spread
    path = tmp_path / "scenario.json"
    s.save(path)
    assert Scenario.load(path) == s
    old = {k: v for k, v in Scenario().to_dict().items() if k != "spec"}
    assert Scenario.from_dict({**old, "version": 1}) == Scenario()
    with pytest.raises(ValueError, match="a version 1 scenario has no 'spec'"):
        Scenario.from_dict({**old, "version": 1, "spec": {}})
    with pytest.raises(ValueError, match=r"spec: unknown keys \['decay'\]"):
        Scenario.from_dict({"spec": {"decay": 2.0}})
    with pytest.raises(ValueError, match="design spec: settling_band must be > 0"):
        Scenario.from_dict({"spec": {"settling_band": 0.0}})
    with pytest.raises(TypeError, match="spec must be a design spec JSON object, got list"):
        Scenario.from_dict({"spec": [1]})


@pytest.mark.parametrize("doc, key", [
    ({"sampletime": 0.004}, "'sampletime'"),
    ({"experiments": {"tracking": {"period": 1.0}}}, "experiments.tracking: unknown key 'period'"),
    ({"sizes": {"sets": 3}}, "sizes: unknown key 'sets'"),
    ({"experiments": {"tracking": {"segments": [{"amplitudes": [1, 1], "frequency_hz": 1, "start": 0,
                                                 "duration": 1, "ramp": 0.1, "phase": 0}]}}},
     "experiments.tracking.segments[0]: unknown key 'phase'"),
])
def test_unknown_keys_are_refused_by_name(doc, key):
    with pytest.raises(ValueError, match="unknown key") as err:
        Scenario.from_dict(doc)
    assert key in str(err.value)


@pytest.mark.parametrize("doc, message", [
    ({"sample_time": -0.004}, "sample_time must be a finite number > 0 s"),
    ({"sample_time": "4 ms"}, "sample_time must be a finite number"),
    ({"anticipation": -1}, "anticipation must be an integer >= 0"),
    ({"anticipation": 2.5}, "anticipation must be an integer >= 0"),
    ({"anticipation": 10**6}, "anticipation 1000000 samples exceeds the largest accepted"),
    ({"configurations": [[0.0, 0.0], [1.0]]}, r"configurations\[1\] must have 2 entries"),
    ({"configurations": []}, "configurations must be a non-empty list"),
    ({"configurations": [[0.0, 0.0, 0.0]], "quick_sizes": {"configurations": [0]}},
     "experiments.configuration has 2 joints, configurations 3"),
    ({"configurations": [[0.0, float("nan")]]}, r"configurations\[0\]\[1\] must be a finite number"),
    ({"quick_sizes": {"configurations": [0, 7]}}, "quick_sizes.configurations refers to row 7"),
    ({"quick_sizes": {"configurations": [3, 0]}}, "quick_sizes.configurations must be distinct rows"),
    ({"quick_sizes": {"realizations": 1}}, "quick_sizes.realizations must be an integer >= 2"),
    ({"sizes": {"time_sets": 0}}, "sizes.time_sets must be an integer >= 1"),
    ({"periods": 1}, "periods must be an integer >= 2"),
    ({"seed": -1}, "seed must be an integer >= 0"),
    ({"quick": "yes"}, "quick must be true or false"),
    ({"structure": "full"}, "structure must be one of"),
    ({"experiments": {"payload": -1.0}}, "experiments.payload must be >= 0"),
    ({"experiments": {"settling_band": 5}}, "experiments.settling_band must be below 1"),
    ({"experiments": {"configuration": [0.0]}},  # the two segments agree: the configuration was edited
     r"experiments.configuration has 1 angles, but every experiments.tracking.segments\[k\].amplitudes "
     "has 2"),
    ({"experiments": {"load_drop": {"mass": 0}}}, "experiments.load_drop.mass must be > 0"),
    ({"experiments": {"load_drop": {"release_time": 4.9}}},
     r"experiments.load_drop: release_time \+ final_window"),
    ({"experiments": {"output_step": {"joint": 2}}}, "experiments.output_step.joint must be below the 2"),
    ({"experiments": {"output_step": {"time": 3.0}}}, "experiments.output_step.time 3.0 s must be below"),
    ({"experiments": {"tracking": {"duration": 10.0}}}, "experiments.tracking.parts.low ends at 11.0 s"),
    ({"experiments": {"tracking": {"parts": {"low": [2.0, 1.0]}}}},
     "experiments.tracking.parts.low must be a window"),
    ({"experiments": {"tracking": {"segments": [{"amplitudes": [1.0], "frequency_hz": 1.0, "start": 0.0,
                                                 "duration": 1.0, "ramp": 0.1}]}}},
     r"experiments.tracking.segments\[0\].amplitudes must have 2 entries"),
    ({"experiments": {"tracking": {"segments": [{"amplitudes": [1.0, 1.0], "frequency_hz": 0.0, "start": 0.0,
                                                 "duration": 1.0, "ramp": 0.1}]}}},
     r"experiments.tracking.segments\[0\].frequency_hz must be > 0"),
    ({"experiments": {"tracking": {"segments": [{"amplitudes": [1.0, 1.0], "frequency_hz": 1.0, "start": 0.0,
                                                 "duration": 1.0, "ramp": 0.6}]}}},
     r"experiments.tracking.segments\[0\].ramp must be at most"),
    ({"format": "elastic-hinf/design-spec"}, "expected format 'elastic-hinf/scenario'"),
    ({"version": True}, "expected format 'elastic-hinf/scenario' version 1 or 2, got .* version True"),
])
def test_bad_values_are_refused_with_their_name(doc, message):
    with pytest.raises(ValueError, match=message):
        Scenario.from_dict(doc)


@pytest.mark.parametrize("value", [True, 0, -1, math.nan, math.inf, "0.004"], ids=repr)
def test_the_sample_time_goes_through_designs_one_validator(value):
    """Scenario's sample_time is checked by design.sample_time.check_period, in code and from a file."""
    message = f"sample_time must be a finite number > 0 s, got {value!r}"
    for make in (lambda: Scenario(sample_time=value), lambda: Scenario.from_dict({"sample_time": value})):
        with pytest.raises(ValueError) as err:
            make()
        assert str(err.value).endswith(message)


def test_a_scenario_built_in_code_is_checked_too():
    with pytest.raises(ValueError, match="sample_time must be a finite number > 0 s"):
        Scenario(sample_time=-1.0)
    with pytest.raises(ValueError, match="anticipation must be an integer >= 0"):
        replace(Scenario(), anticipation=-1)
    with pytest.raises(ValueError, match="experiments.output_step.amplitude must be > 0"):
        OutputStepExperiment(amplitude=0.0)
    with pytest.raises(TypeError, match="must be a JSON object"):
        Scenario.from_dict([1, 2])


def test_load_names_the_file(tmp_path):
    path = tmp_path / "s.json"
    path.write_text("{not json")
    with pytest.raises(ValueError, match="not valid JSON"):
        Scenario.load(path)
    path.write_text(json.dumps({"seed": -2}))
    with pytest.raises(ValueError, match=f"{path}: seed must be an integer >= 0"):
        Scenario.load(path)


def test_the_experiments_read_their_scenario():
    """A shorter output step than the default's runs for its own duration and step time."""
    ex = Experiments(output_step=OutputStepExperiment(time=0.2, amplitude=0.05, duration=0.6))
    r = output_step_experiment(fixture_design(), experiments=ex)
    assert r.times[0] == pytest.approx(0.0, abs=1e-9) and r.times[-1] == pytest.approx(0.4, abs=1e-9)
    assert r.deviation[0, 1] == pytest.approx(0.05, abs=1e-3)


def test_scenario_command_writes_the_default_and_reproduce_reads_it(tmp_path, capsys):
    path = tmp_path / "scenario.json"
    assert main(["scenario", "--out", str(path)]) == 0
    assert "wrote the default scenario" in capsys.readouterr().out
    assert Scenario.load(path) == Scenario()
    assert main(["scenario", "--out", str(path)]) == EXIT_BAD_INPUT  # exists: --force replaces it
    assert "--force" in capsys.readouterr().err
    assert main(["scenario", "--out", str(path), "--force"]) == 0
    out = str(tmp_path / "run")
    args = build_parser().parse_args(["reproduce", "--out", out, "--scenario", str(path)])
    assert scenario_from_args(args) == Scenario()
    args = build_parser().parse_args(["reproduce", "--out", out, "--scenario", str(path), "--quick",
                                      "--seed", "3", "--sets", "2", "--structure", "decentralized"])
    assert scenario_from_args(args) == replace(Scenario(), quick=True, seed=3, structure="decentralized",
                                               quick_sizes=Sizes((0, 3, 4), 3, 20, 2))
    # options not given keep the file's values
    replace(Scenario(), seed=4, quick=True).save(path)
    args = build_parser().parse_args(["reproduce", "--out", out, "--scenario", str(path)])
    assert scenario_from_args(args) == replace(Scenario(), seed=4, quick=True)


def test_reproduce_spec_option_replaces_the_scenarios_spec(tmp_path, capsys):
    spec = tmp_path / "spec.json"
    assert main(["spec", "--spread", "--out", str(spec)]) == 0
    out = str(tmp_path / "run")
    args = build_parser().parse_args(["reproduce", "--out", out, "--spec", str(spec)])
    assert scenario_from_args(args) == replace(Scenario(), spec=DesignSpec().with_spread_item())
    scenario = tmp_path / "scenario.json"
    replace(Scenario(), seed=4).save(scenario)
    args = build_parser().parse_args(["reproduce", "--out", out, "--scenario", str(scenario),
                                      "--spec", str(spec)])
    assert scenario_from_args(args) == replace(Scenario(), seed=4, spec=DesignSpec().with_spread_item())
    capsys.readouterr()
    spec.write_text(json.dumps({"settling_band": 2.0}))
    assert main(["reproduce", "--out", out, "--spec", str(spec)]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert "settling_band must be < 1" in err and str(spec) in err
    assert not (tmp_path / "run").exists()
    # the spec file is an input: the output folder may not hold it
    assert main(["reproduce", "--out", str(tmp_path), "--spec", str(spec), "--force"]) == EXIT_BAD_INPUT


def test_reproduce_refuses_a_bad_scenario_before_any_work(tmp_path, capsys):
    path = tmp_path / "scenario.json"
    path.write_text(json.dumps({"experiments": {"load_drop": {"mas": 1.0}}}))
    out = tmp_path / "run"
    assert main(["reproduce", "--out", str(out), "--scenario", str(path)]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert "experiments.load_drop: unknown key 'mas'" in err and str(path) in err
    assert not out.exists()
    path.write_text(json.dumps({"sample_time": 0}))
    assert main(["reproduce", "--out", str(out), "--scenario", str(path)]) == EXIT_BAD_INPUT
    assert "sample_time must be a finite number > 0 s" in capsys.readouterr().err
    # the scenario file is an input: the output folder may not hold it
    assert main(["reproduce", "--out", str(tmp_path), "--scenario", str(path), "--force"]) == EXIT_BAD_INPUT


def test_reproduce_refuses_a_scenario_for_another_joint_count(tmp_path, capsys):
    # the built-in arm has 2 joints: a valid 3-joint scenario is refused before any work, in one
    # line naming both joint counts (exit 2, no traceback, no output folder)
    d = Scenario().to_dict()
    d["configurations"] = [[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.0, 0.1, 0.0], [0.0, 0.0, 0.1],
                           [0.2, 0.0, 0.0]]
    d["experiments"]["configuration"] = [0.0, 0.0, 0.0]
    for seg in d["experiments"]["tracking"]["segments"]:
        seg["amplitudes"] = seg["amplitudes"] + [0.1]
    path = tmp_path / "three_joints.json"
    path.write_text(json.dumps(d))
    assert Scenario.load(path).n == 3
    out = tmp_path / "run"
    assert main(["reproduce", "--out", str(out), "--scenario", str(path), "--quick"]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert "3-joint configurations" in err and "2 joints" in err and str(path) in err
    assert not out.exists()
