"""The data-folder format: exact round trip and one clear error per bad-file case."""

import json

import numpy as np
import pytest

from design.identification.data import (
    ExperimentInfo,
    Manifest,
    read_data_folder,
    read_manifest,
    write_csv,
    write_manifest,
)

NP, TS = 8, 0.004


def _odd_multisine(rng, periods):
    """An odd random-phase multisine of period NP (lines 1 and 3), ``periods`` periods."""
    k = np.arange(NP)
    one = sum(np.cos(2 * np.pi * line * k / NP + rng.uniform(0, 2 * np.pi)) for line in (1, 3))
    return np.tile(one, periods)


def _write_folder(folder, n_real=2, periods=2, seed=0):
    rng = np.random.default_rng(seed)
    infos = []
    for m in range(n_real):
        for j in range(2):
            name = f"c0_j{j}_r{m}.csv"
            N = periods * NP
            t = np.arange(N) * TS
            r = np.zeros((N, 2))
            r[:, j] = _odd_multisine(rng, periods)
            write_csv(folder / name, t, r, rng.normal(size=(N, 2)) * 1e3, rng.normal(size=(N, 2)) / 7)
            infos.append(ExperimentInfo(name, (0.0, 0.5), j, m, 1))
    write_manifest(folder, Manifest(TS, NP, 2, tuple(infos)))
    return folder


def _edit_line(path, line_no, new):
    lines = path.read_text().splitlines()
    lines[line_no - 1] = new
    path.write_text("\n".join(lines) + "\n")


def test_round_trip_is_exact(tmp_path):
    _write_folder(tmp_path)
    rng = np.random.default_rng(0)
    data = read_data_folder(tmp_path)
    assert len(data.experiments) == 4
    N = 2 * NP
    e = data.experiments[0]
    np.testing.assert_array_equal(e.t, np.arange(N) * TS)
    r = np.zeros((N, 2))
    r[:, 0] = _odd_multisine(rng, 2)
    np.testing.assert_array_equal(e.r, r)
    np.testing.assert_array_equal(e.u, rng.normal(size=(N, 2)) * 1e3)
    np.testing.assert_array_equal(e.theta, rng.normal(size=(N, 2)) / 7)
    assert e.info == ExperimentInfo("c0_j0_r0.csv", (0.0, 0.5), 0, 0, 1)
    np.testing.assert_array_equal(data.configurations(), [[0.0, 0.5]])
    assert read_manifest(tmp_path).to_dict() == json.loads((tmp_path / "manifest.json").read_text())


def test_missing_column(tmp_path):
    _write_folder(tmp_path)
    _edit_line(tmp_path / "c0_j1_r0.csv", 1, "t,r_1,r_2,u_1,u_2,theta_1")
    with pytest.raises(ValueError, match=r"c0_j1_r0.csv: line 1: .*missing columns \['theta_2'\]"):
        read_data_folder(tmp_path)


def test_extra_column(tmp_path):
    _write_folder(tmp_path)
    _edit_line(tmp_path / "c0_j0_r1.csv", 1, "t,r_1,r_2,u_1,u_2,theta_1,theta_2,tau_1")
    with pytest.raises(ValueError, match=r"c0_j0_r1.csv: line 1: .*extra columns \['tau_1'\]"):
        read_data_folder(tmp_path)


def test_row_with_a_missing_value(tmp_path):
    _write_folder(tmp_path)
    _edit_line(tmp_path / "c0_j0_r0.csv", 5, "0.016,1,2,3,4,5")
    with pytest.raises(ValueError, match=r"c0_j0_r0.csv: line 5: 6 values, expected 7"):
        read_data_folder(tmp_path)


def test_non_numeric_value(tmp_path):
    _write_folder(tmp_path)
    _edit_line(tmp_path / "c0_j0_r0.csv", 7, "0.024,0,0,abc,0,0,0")
    with pytest.raises(ValueError, match=r"c0_j0_r0.csv: line 7, column 'u_1': 'abc' is not a number"):
        read_data_folder(tmp_path)


@pytest.mark.parametrize("bad", ["nan", "inf", "-inf"])
def test_non_finite_value(tmp_path, bad):
    _write_folder(tmp_path)
    _edit_line(tmp_path / "c0_j1_r1.csv", 9, f"0.032,0,0,0,0,0,{bad}")
    with pytest.raises(ValueError, match=r"c0_j1_r1.csv: line 9, column 'theta_2': value .* not finite"):
        read_data_folder(tmp_path)


def test_length_not_whole_periods(tmp_path):
    _write_folder(tmp_path)
    path = tmp_path / "c0_j0_r0.csv"
    lines = path.read_text().splitlines()
    path.write_text("\n".join(lines[:-3]) + "\n")
    with pytest.raises(ValueError, match=r"c0_j0_r0.csv: line 14: 13 samples is not a whole number"):
        read_data_folder(tmp_path)


def test_sample_times_disagree_with_manifest(tmp_path):
    _write_folder(tmp_path)
    _edit_line(tmp_path / "c0_j1_r0.csv", 11, "0.0365,0,0,0,0,0,0")
    with pytest.raises(ValueError, match=r"c0_j1_r0.csv: line 11: t = 0.0365 s disagrees with the manifest"):
        read_data_folder(tmp_path)


def test_whole_file_at_another_sample_time(tmp_path):
    _write_folder(tmp_path)
    man = json.loads((tmp_path / "manifest.json").read_text())
    man["sample_time"] = 0.001
    (tmp_path / "manifest.json").write_text(json.dumps(man))
    with pytest.raises(ValueError, match=r"c0_j0_r0.csv: line 3: .*sample_time 0.001"):
        read_data_folder(tmp_path)


@pytest.mark.parametrize("key, value, match", [
    ("format", "something/else", "unknown format/version"),
    ("version", 2, "unknown format/version"),
    ("version", True, "unknown format/version"),  # JSON true equals 1 in Python: not a version
    ("period_samples", 7, "even"),
    ("n_joints", 0, "n_joints"),
    ("extra_key", 1, "unknown keys"),
])
def test_bad_manifest(tmp_path, key, value, match):
    _write_folder(tmp_path)
    man = json.loads((tmp_path / "manifest.json").read_text())
    man[key] = value
    (tmp_path / "manifest.json").write_text(json.dumps(man))
    with pytest.raises(ValueError, match=rf"manifest.json: .*{match}"):
        read_data_folder(tmp_path)


def test_bad_experiment_entries(tmp_path):
    _write_folder(tmp_path)
    path = tmp_path / "manifest.json"
    good = json.loads(path.read_text())
    for edit, match in [
        (lambda m: m["experiments"][1].update(excited_joint=2),
         r"experiments\[1\]: 'excited_joint' must be in 0..1"),
        (lambda m: m["experiments"][0].update(configuration=[0.0]), r"experiments\[0\]: 'configuration'"),
        (lambda m: m["experiments"][2].update(file="../x.csv"), r"experiments\[2\]: 'file'"),
        (lambda m: m["experiments"][3].pop("realization"), r"experiments\[3\]: keys must be"),
        (lambda m: m["experiments"][0].update(discard_periods=2),
         r"c0_j0_r0.csv: discard_periods = 2 leaves no period"),
    ]:
        m = json.loads(json.dumps(good))
        edit(m)
        path.write_text(json.dumps(m))
        with pytest.raises(ValueError, match=match):
            read_data_folder(tmp_path)


def test_fewer_realizations_than_needed(tmp_path):
    _write_folder(tmp_path, n_real=2)
    msg = r"manifest.json: configuration \[0.0, 0.5\]: 2 realization\(s\), need at least 3"
    with pytest.raises(ValueError, match=msg):
        read_data_folder(tmp_path, min_realizations=3)
    man = json.loads((tmp_path / "manifest.json").read_text())
    man["experiments"] = man["experiments"][:3]  # realization 1 lacks joint 1
    (tmp_path / "manifest.json").write_text(json.dumps(man))
    with pytest.raises(ValueError, match=r"realizations \[1\] do not excite every joint"):
        read_data_folder(tmp_path)


def test_missing_file_and_invalid_json(tmp_path):
    _write_folder(tmp_path)
    (tmp_path / "c0_j1_r1.csv").unlink()
    with pytest.raises(ValueError, match=r"c0_j1_r1.csv: file not found"):
        read_data_folder(tmp_path)
    (tmp_path / "manifest.json").write_text("{\n  \"format\": oops\n}")
    with pytest.raises(ValueError, match=r"manifest.json: line 2: not valid JSON"):
        read_data_folder(tmp_path)
    with pytest.raises(ValueError, match="manifest.json: file not found"):
        read_data_folder(tmp_path / "nowhere")


def _column(path, name):
    head = path.read_text().splitlines()[0].split(",")
    return head.index(name)


def _set(path, name, line, value):
    """Replace column ``name`` at ``line`` (1-based, header = 1); ``line`` None: every line."""
    lines = path.read_text().splitlines()
    c = _column(path, name)
    for i in range(1, len(lines)) if line is None else [line - 1]:
        cells = lines[i].split(",")
        cells[c] = value
        lines[i] = ",".join(cells)
    path.write_text("\n".join(lines) + "\n")


def _manifest_period(folder, n_p):
    m = json.loads((folder / "manifest.json").read_text())
    m["period_samples"] = n_p
    (folder / "manifest.json").write_text(json.dumps(m))


# each input gave a plausible identification before the cross-checks (as reported when they were
# asked for, on the default campaign: period_samples 256 for 512 gave K1 = 3351 against 699.7,
# fit_success true; one u of 1e12 or theta all zero in one file gave F_vm1 = 2.1 and 4.4 against
# ~41, no warning)
CROSS_CHECKS = [
    ("period half the reference's", lambda d: _manifest_period(d, NP // 2),
     "not periodic with the manifest's period_samples 4"),
    ("period twice the reference's", lambda d: _manifest_period(d, 2 * NP),
     "0.0 % of the reference's energy is at odd lines of period_samples 16"),
    ("an outlier in u", lambda d: _set(d / "c0_j1_r1.csv", "u_2", 9, "1e12"), "c0_j1_r1.csv: line 9, column "
     "'u_2': value 1000000000000.0 is an outlier"),
    ("a dead theta channel", lambda d: _set(d / "c0_j0_r1.csv", "theta_2", None, "0"), "c0_j0_r1.csv: column "
     "'theta_2': constant value 0.0 on every line (a dead channel)"),
    ("a zero reference", lambda d: _set(d / "c0_j0_r0.csv", "r_1", None, "0"), "column 'r_1': the excited "
     "joint's reference is zero everywhere"),
]


@pytest.mark.parametrize("edit, match", [c[1:] for c in CROSS_CHECKS], ids=[c[0] for c in CROSS_CHECKS])
def test_samples_are_cross_checked_against_the_manifest(tmp_path, edit, match):
    _write_folder(tmp_path, periods=4)
    read_data_folder(tmp_path)  # valid before the edit
    edit(tmp_path)
    with pytest.raises(ValueError) as err:
        read_data_folder(tmp_path)
    assert match in str(err.value)


def test_a_symlink_out_of_the_folder_is_not_followed(tmp_path):
    # a data file linked to a file outside the folder: refused by name, its content never echoed
    folder = tmp_path / "data"
    folder.mkdir()
    _write_folder(folder)
    secret = tmp_path / "secret.csv"
    secret.write_text("root:x:0:0:secret\n")
    (folder / "c0_j1_r1.csv").unlink()
    (folder / "c0_j1_r1.csv").symlink_to(secret)
    with pytest.raises(ValueError, match="c0_j1_r1.csv: points outside the data folder") as err:
        read_data_folder(folder)
    assert "root:x" not in str(err.value)
