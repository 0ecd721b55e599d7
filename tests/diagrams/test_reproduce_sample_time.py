"""``reproduce`` honours the scenario's sample time and preview horizon in every stage:
a scenario with Ts = 2 ms and Na = 5 identifies, designs (the structured, four-block and PID
routes) and reports at 2 ms.

The run is ``reproduce --quick`` on a scenario whose quick sizes are cut to 2 realizations and
2 + 2 Monte Carlo sets (~60-100 s on the shared 2-core machine): the stages are the same, fewer
of their items.
"""

import json

import numpy as np
import pytest

from design.control.controller_file import load_controllers
from diagrams.cli import main
from diagrams.scenario import Scenario, Sizes

TS = 0.002
NA = 5


@pytest.fixture(scope="module")
def run_2ms(tmp_path_factory):
    d = tmp_path_factory.mktemp("reproduce_2ms")
    sc = Scenario(sample_time=TS, anticipation=NA, quick_sizes=Sizes((0, 3, 4), 2, 2, 2))
    sc.save(d / "scenario.json")
    out = d / "run"
    assert main(["reproduce", "--out", str(out), "--scenario", str(d / "scenario.json"), "--quick",
                 "--seed", "3", "--quiet"]) == 0
    return out


@pytest.mark.slow
def test_issue32_reproduce_designs_at_the_scenario_sample_time(run_2ms):
    """Regression: the design stage took the default config's 4 ms whatever the scenario said.
    design.json and model.json are at 0.002 s with Na = 5; the controller file loads (its H_fb
    pole frequencies, recomputed at 0.002 s, agree with the recorded ones to 1e-6: the matrices
    were designed at 2 ms) and every discrete system in it has dt = 0.002 s."""
    doc = json.loads((run_2ms / "design.json").read_text())
    assert doc["sample_time"] == TS and doc["anticipation_samples"] == NA
    assert json.loads((run_2ms / "model.json").read_text())["sample_time"] == TS
    cf = load_controllers(run_2ms / "design.json")
    law = cf.law
    assert law.sample_time == TS
    assert all(s.dt == TS for s in (*law.feedback, *np.atleast_1d(law.feedforward)))
    # the recorded rigid model is the arm the run identified with (the built-in arm), the estimate
    # that arm with the K, F_v, F_vm identified at 2 ms
    from design.identification.model import IdentifiedModel
    from diagrams.identification.model import with_flexible
    from systems.arm_parameters import assist_arm

    assert cf.rigid_model == assist_arm().to_dict()
    model = IdentifiedModel.load(run_2ms / "model.json")
    assert cf.estimated_arm == with_flexible(assist_arm(), model.nominal_parameters).to_dict()


@pytest.mark.slow
def test_issue32_reproduce_report_states_the_scenario_sample_time(run_2ms):
    report = (run_2ms / "report.md").read_text()
    assert "discrete at Ts = 0.002 s" in report and f"Na = {NA} samples (0.01 s)" in report
    assert "Ts = 2 ms" in report  # the identification section's
    assert "Ts = 0.004" not in report
