"""The ``excite`` folder documents itself: ``DIR/README.md`` says what r is, the PD it
assumes, what to log and the file names ``identify`` reads back; every number in its CSV files
is in shortest round-trip form; ``identify`` on logs with a wrong column names it.

The "robot" is ``elastic-hinf experiment`` with the same plan (the simulated arm under the
identification PD, logging ``t,r,u,theta``): its logs are what a lab following the README writes.
Reference values: the PD of the README, u[k] = u0 + Kp e[k] + Kd (e[k] - e[k-1]) / Ts with
e = theta0 + r - theta, recomputed from the logged r and theta with the README's gains and the rest
pose (theta0, u0) of :func:`diagrams.loops.compensated_arm.equilibrium`; tolerance 1e-12 of
max |u| (one rounding of a few products).
"""

import json
import re

import numpy as np
import pytest

from diagrams.cli import main
from diagrams.loops.compensated_arm import equilibrium
from diagrams.scenario import Scenario
from systems.arm_parameters import assist_arm
from systems.rigid_body import rigid_terms

PLAN = ["--period-samples", "256", "--realizations", "2", "--periods", "2"]
TS = 0.004


@pytest.fixture(scope="module")
def folders(tmp_path_factory):
    d = tmp_path_factory.mktemp("excite")
    assert main(["excite", "--out", str(d / "ref"), *PLAN]) == 0
    assert main(["experiment", "--out", str(d / "logs"), *PLAN, "--workers", "1"]) == 0
    return d / "ref", d / "logs"


def test_issue32_excite_readme_says_what_r_is_and_what_to_log(folders):
    ref, _ = folders
    text = (ref / "README.md").read_text()
    assert "e[k]   = theta0 + r[k] - theta[k]" in text
    assert "Kp = (40.0, 40.0) 1/s^2 and Kd = (9.0, 9.0) 1/s" in text
    assert "Ts = 0.004 s" in text
    assert "\nt,r_1,r_2,u_1,u_2,theta_1,theta_2\n" in text
    assert "manifest_for_logs.json" in text and "elastic-hinf identify LOGDIR --arm arm.json" in text
    # the torque-level gains of configuration 0: diag(M_L(theta0) + J) Kp, Kd of the built-in arm
    arm = assist_arm()
    eq = equilibrium(arm, np.zeros(2))
    M, _, _ = rigid_terms(arm, eq.theta0, np.zeros(2))
    diag = np.diag(M) + np.array(arm.rotor_inertias)
    row = next(line for line in text.splitlines() if line.startswith("| 0 |"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    kp_gain = [float(v) for v in cells[5].strip("()").split(",")]
    kd_gain = [float(v) for v in cells[6].strip("()").split(",")]
    np.testing.assert_allclose(kp_gain, 40.0 * diag, rtol=5e-4)
    np.testing.assert_allclose(kd_gain, 9.0 * diag, rtol=5e-4)
    assert kp_gain[0] == pytest.approx(186.0, rel=5e-4)  # (M_L11 + J1) Kp = (0.65 + 4.0) x 40


def test_issue32_logs_made_as_the_readme_says_are_what_identify_reads(folders):
    """The simulated robot's logs have the README's header and file names, its manifest is
    ``manifest_for_logs.json``, their r columns are the reference files, and their u is the PD
    of the README on their r and theta (1e-12 of max |u|)."""
    ref, logs = folders
    assert json.loads((ref / "manifest_for_logs.json").read_text()) == json.loads(
        (logs / "manifest.json").read_text())
    cfg = Scenario().configuration_array
    man = json.loads((ref / "manifest_for_logs.json").read_text())
    assert len(man["experiments"]) == 7 * 2 * 2
    for e in man["experiments"][::5]:
        log = np.loadtxt(logs / e["file"], delimiter=",", skiprows=1)
        played = np.loadtxt(ref / e["file"], delimiter=",", skiprows=1)
        assert (logs / e["file"]).read_text().splitlines()[0] == "t,r_1,r_2,u_1,u_2,theta_1,theta_2"
        np.testing.assert_array_equal(log[:, :3], played)
        r, u, theta = log[:, 1:3], log[:, 3:5], log[:, 5:7]
        eq = equilibrium(assist_arm(), cfg[int(e["file"][1])])
        err = eq.theta0 + r - theta
        prev = np.vstack([err[:1], err[:-1]])
        pd = eq.u0 + 40.0 * err + 9.0 * (err - prev) / TS
        assert np.max(np.abs(pd - u)) <= 1e-12 * np.max(np.abs(u))


def test_issue32_csv_numbers_are_in_shortest_round_trip_form(folders):
    """Every field of the reference and log CSVs is ``repr`` of its double (t = 0.004, not
    0.0040000000000000001), and t[k] is the double k Ts."""
    ref, logs = folders
    for path in (ref / "c0_j0_r0.csv", logs / "c3_j1_r1.csv"):
        lines = path.read_text().splitlines()[1:]
        tokens = [t for line in lines for t in line.split(",")]
        assert [t for t in tokens if repr(float(t)) != t] == []
        assert [line.split(",")[0] for line in lines[:4]] == ["0.0", "0.004", "0.008", "0.012"]


def test_issue32_identify_names_a_wrong_column(folders, tmp_path, capsys):
    """Logs with ``q_2`` where ``theta_2`` belongs: ``identify`` exits 2 with one line naming the
    file, line 1, the missing and the extra column."""
    _, logs = folders
    bad = tmp_path / "bad"
    bad.mkdir()
    for p in logs.iterdir():
        if p.is_file():
            (bad / p.name).write_bytes(p.read_bytes())
    f = bad / "c2_j1_r0.csv"
    f.write_text(f.read_text().replace("theta_2", "q_2", 1))
    assert main(["identify", str(bad), "--out", str(tmp_path / "model.json")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    want = r"c2_j1_r0\.csv: line 1: header .*missing columns \['theta_2'\], extra columns \['q_2'\]"
    assert re.search(want, err), err
