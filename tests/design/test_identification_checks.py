"""The identification's checks of its own data (design/identification/checks.py) on campaigns of
arms drawn with the Section V-A sampler (seed 3434, not the acceptance arms' 2016) and of the
built-in arm.

Each arm's campaign is small (nominal configuration, 3 realizations x 2 periods x 256 samples,
default noise) so that the corrupted folders run in seconds. Measured on the three arms (the
built-in one, sampled arms 0 and 1): clean PD-law residual <= 2.2e-14, phase of theta / r <= 3 deg
off the PD loop, least realization agreement >= 0.26 and fit residual <= 0.71 against the limits
0.05, 90 deg, 0.05 and 2; corrupted: u_1 and u_2 swapped in one file 4.5-9.1, theta_1 negated
in every file 176-179 deg, realization 1 a copy of realization 0 caught byte for byte, a copy with
one sample changed in its 16th digit agreement 0.
"""

import json
import shutil

import numpy as np
import pytest

from design.identification import checks
from design.identification.data import read_data_folder
from design.identification.excitation import ExcitationPlan
from diagrams.identification.experiments import Campaign, MeasurementNoise, record_campaign
from diagrams.identification.pipeline import identify_from_folder
from systems.arm_parameters import assist_arm
from tests.support.sampled_arms import declared_arm, draw_arm

SEED = 3434
PLAN = ExcitationPlan(period_samples=256, n_realizations=3)


def _arms():
    built_in = assist_arm()
    return {"built-in": (built_in, built_in),
            **{f"sampled {k}": (draw_arm(SEED, k), declared_arm(draw_arm(SEED, k))) for k in range(2)}}


ARMS = _arms()


@pytest.fixture(scope="module")
def campaigns(tmp_path_factory):
    """A clean data folder per arm (the true arm simulated, default noise), made once."""
    out = {}
    for name, (arm, _) in ARMS.items():
        folder = tmp_path_factory.mktemp(name.replace(" ", "_"))
        record_campaign(Campaign(arm, [[0.0, 0.0]], PLAN, noise=MeasurementNoise(), seed=SEED), folder,
                        max_workers=1)
        out[name] = folder
    return out


def _copy(src, dst):
    shutil.copytree(src, dst)
    return dst


def _rows(path):
    lines = path.read_text().splitlines()
    return lines[0].split(","), [line.split(",") for line in lines[1:]]


def _write(path, head, rows):
    path.write_text(",".join(head) + "\n" + "".join(",".join(r) + "\n" for r in rows))


def swap_u(folder):
    """u_1 and u_2 swapped under a correct header in one CSV."""
    path = folder / "c0_j0_r0.csv"
    head, rows = _rows(path)
    a, b = head.index("u_1"), head.index("u_2")
    for r in rows:
        r[a], r[b] = r[b], r[a]
    _write(path, head, rows)


def negate_theta_1(folder):
    """theta_1 negated in every CSV."""
    for path in sorted(folder.glob("*.csv")):
        head, rows = _rows(path)
        c = head.index("theta_1")
        for r in rows:
            r[c] = repr(-float(r[c]))
        _write(path, head, rows)


def copy_realization(folder):
    """Realization 1 a byte copy of realization 0."""
    for path in sorted(folder.glob("*_r1.csv")):
        shutil.copyfile(folder / path.name.replace("_r1", "_r0"), path)


def near_copy_realization(folder):
    """Realization 1 a copy of realization 0 but for one u sample per file changed in its 16th digit."""
    copy_realization(folder)
    for path in sorted(folder.glob("*_r1.csv")):
        head, rows = _rows(path)
        c = head.index("u_1")
        rows[5][c] = repr(float(rows[5][c]) * (1 + 1e-15))
        _write(path, head, rows)


CORRUPTIONS = [  # id, change, message
    ("u_1 and u_2 swapped in one file", swap_u,
     "c0_j0_r0.csv: joint 1: u_1 is not the manifest's PD of r_1 - theta_1"),
    ("theta_1 negated in every file", negate_theta_1,
     "c0_j0_r0.csv: joint 1: theta_1 / r_1 of the excited joint is not the manifest's PD loop"),
    ("realization 1 a byte copy of realization 0", copy_realization,
     "c0_j0_r1.csv: u and theta identical to those of c0_j0_r0.csv (realization 0"),
    ("realization 1 a near copy of realization 0", near_copy_realization,
     "configuration [0.0, 0.0]: realizations 0 and 1 agree "),
]


@pytest.mark.parametrize("name", list(ARMS))
def test_clean_campaigns_pass_every_check(campaigns, name):
    data = read_data_folder(campaigns[name])
    stats = checks.check_identification_loop(data)
    assert len(stats) == len(data.experiments) == 6
    assert max(float(s.residual.max()) for s in stats) < 1e-10
    assert max(s.phase_deg for s in stats) < 10.0
    model = identify_from_folder(campaigns[name], ARMS[name][1])
    md = model.metadata
    assert md["fit_residual_limit"] == checks.FIT_RESIDUAL_LIMIT
    assert 0.1 < md["fit_residual"][0] < 1.0, md["fit_residual"]  # about the 0.45 of a model within the noise
    assert md["realization_agreement_min"][0] > 0.2, md["realization_agreement_min"]


@pytest.mark.parametrize("name", list(ARMS))
@pytest.mark.parametrize("change, message", [c[1:] for c in CORRUPTIONS], ids=[c[0] for c in CORRUPTIONS])
def test_each_corruption_is_refused_naming_the_file(campaigns, tmp_path, name, change, message):
    folder = _copy(campaigns[name], tmp_path / "data")
    change(folder)
    with pytest.raises(ValueError, match="^" + str(folder).replace(".", r"\.")) as err:
        identify_from_folder(folder, ARMS[name][1])
    assert message in str(err.value), err.value


def test_the_statistics_separate_clean_from_corrupted(campaigns, tmp_path):
    """The refusals are not near their thresholds: the corrupted statistics are 20x (PD law) and
    1.9x (phase) beyond them, the clean ones 10^10x (PD law) within."""
    clean = read_data_folder(campaigns["sampled 0"])
    swapped = _copy(campaigns["sampled 0"], tmp_path / "swap")
    swap_u(swapped)
    negated = _copy(campaigns["sampled 0"], tmp_path / "neg")
    negate_theta_1(negated)

    def stats(folder):
        data = read_data_folder(folder) if not hasattr(folder, "manifest") else folder
        return [checks.loop_statistics(e, data.manifest) for e in data.experiments]

    assert max(float(s.residual.max()) for s in stats(clean)) < 1e-12
    assert min(stats(swapped)[0].residual) > 20 * checks.LOOP_RESIDUAL_LIMIT  # both joints of the file
    excited_1 = [s for s, e in zip(stats(negated), read_data_folder(negated).experiments, strict=True)
                 if e.info.excited_joint == 0]
    assert min(s.phase_deg for s in excited_1) > 1.9 * checks.LOOP_PHASE_DEG


def test_a_fit_on_the_wrong_rigid_model_fails_the_residual_test(campaigns):
    # link masses 3 x the true ones: K, F_v, F_vm cannot make up for them (weighted residual 6.4)
    arm = assist_arm()
    heavy = arm.replace(masses=tuple(3 * m for m in arm.masses))
    with pytest.raises(checks.FitResidualError, match=r"weighted residual (\d+\.\d+) at configuration "
                                                      r"\[0\.0, 0\.0\] \(at most 2;") as err:
        identify_from_folder(campaigns["built-in"], heavy)
    assert "worst fitted file " + str(campaigns["built-in"]) in str(err.value)
    value = float(str(err.value).split("weighted residual ")[1].split()[0])
    assert value > 2 * checks.FIT_RESIDUAL_LIMIT


def test_realization_agreement_of_independent_and_copied_blocks():
    rng = np.random.default_rng(SEED)
    blocks = rng.normal(size=(6, 200, 2, 2)) + 1j * rng.normal(size=(6, 200, 2, 2))
    mean = blocks.mean(axis=0)
    sigma = np.sqrt(np.sum(np.abs(blocks - mean) ** 2, axis=0) / (6 * 5))
    agree = checks.realization_agreement(blocks, sigma)
    off = agree[~np.eye(6, dtype=bool)]
    assert np.all((off > 0.5) & (off < 0.9)), off  # about ln 2 = 0.69 for independent realizations
    blocks[1] = blocks[0]
    mean = blocks.mean(axis=0)
    sigma = np.sqrt(np.sum(np.abs(blocks - mean) ** 2, axis=0) / (6 * 5))
    agree = checks.realization_agreement(blocks, sigma)
    assert agree[0, 1] == 0.0 and np.min(agree[~np.eye(6, dtype=bool) & (agree > 0)]) > 0.4


def test_a_manifest_without_pd_gains_skips_the_loop_check_only(campaigns, tmp_path):
    folder = _copy(campaigns["built-in"], tmp_path / "data")
    negate_theta_1(folder)
    m = json.loads((folder / "manifest.json").read_text())
    del m["pd_gains"]
    (folder / "manifest.json").write_text(json.dumps(m))
    assert checks.check_identification_loop(read_data_folder(folder)) == []
