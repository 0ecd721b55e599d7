"""``elastic-hinf arm --urdf``: the rigid model from a URDF through Drake's parser and
MultibodyPlant gives back the arm it was written from, and its eq (4) is MultibodyPlant's.

The URDFs are written here (:func:`tests.support.urdf_arms.planar_arm_urdf`) from the built-in
arm and from an arm of the Section V-A sampler (seed 3232, arm 1, its payload dropped: a URDF
has no payload field). Reference values: the arms' own fields (relative 1e-12: the lengths and
centres of mass come back through world-frame sums, ~1e-16) and eq (4), tau = (M_L + J) u +
C(theta, dtheta) dtheta + tau_G, of :func:`systems.rigid_body.rigid_terms` against
MultibodyPlant's inverse dynamics (gravity applied, the actuators' reflected inertias) at 50 seeded random
states (theta +/-pi, dtheta +/-5 rad/s, u +/-50 rad/s^2), relative 1e-10 of the term sums.
"""

import dataclasses
import json

import numpy as np
import pytest

from diagrams.cli import main
from diagrams.urdf_arm import arm_from_urdf
from systems.arm_parameters import ArmParameters, assist_arm
from systems.rigid_body import rigid_terms
from tests.support.sampled_arms import draw_arm
from tests.support.urdf_arms import planar_arm_urdf

RIGID = ("link_lengths", "masses", "centers_of_mass", "inertias", "rotor_inertias", "gravity")
ARMS = {"built-in": assist_arm, "sampled 3232/1": lambda: draw_arm(3232, 1).with_payload(0.0)}


@pytest.mark.parametrize("which", list(ARMS))
def test_issue32_urdf_gives_back_the_arm_it_was_written_from(tmp_path, capsys, which):
    arm = ARMS[which]()
    (tmp_path / "arm.urdf").write_text(planar_arm_urdf(arm))
    assert main(["arm", "--urdf", str(tmp_path / "arm.urdf"), "--out", str(tmp_path / "arm.json")]) == 0
    assert "checked against MultibodyPlant" in capsys.readouterr().out
    got = ArmParameters.load(tmp_path / "arm.json")
    for name in RIGID:
        np.testing.assert_allclose(getattr(got, name), getattr(arm, name), rtol=1e-12, err_msg=name)
    # K, F_v, F_vm: the built-in arm's (the starting values identify fits), payload 0
    built_in = assist_arm()
    assert (got.stiffness, got.link_friction, got.motor_friction) == (
        built_in.stiffness, built_in.link_friction, built_in.motor_friction)
    assert got.payload == 0.0


@pytest.mark.parametrize("which", list(ARMS))
def test_issue32_eq_4_of_the_urdf_model_is_multibody_plants(tmp_path, which):
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import MultibodyPlant
    from pydrake.multibody.tree import MultibodyForces

    arm = ARMS[which]()
    path = tmp_path / "arm.urdf"
    path.write_text(planar_arm_urdf(arm))
    model = arm_from_urdf(path, assist_arm())
    plant = MultibodyPlant(0.0)
    Parser(plant).AddModels(str(path))
    plant.Finalize()
    ctx = plant.CreateDefaultContext()
    rng = np.random.default_rng(3232)
    worst = 0.0
    for _ in range(50):
        theta, dtheta, u = rng.uniform(-np.pi, np.pi, 2), rng.uniform(-5, 5, 2), rng.uniform(-50, 50, 2)
        plant.SetPositions(ctx, theta)
        plant.SetVelocities(ctx, dtheta)
        forces = MultibodyForces(plant)
        plant.CalcForceElementsContribution(ctx, forces)  # gravity
        tau_plant = plant.CalcInverseDynamics(ctx, u, forces)
        M, h, g = rigid_terms(model, list(theta), list(dtheta))
        A = M + np.diag(model.rotor_inertias)
        tau = A @ u + h + g
        terms = np.abs(A) @ np.abs(u) + np.abs(h) + np.abs(g)
        worst = max(worst, float(np.max(np.abs(tau - tau_plant) / terms)))
    assert worst <= 1e-10


BROKEN = [
    ("joint 2 prismatic", {"joint2": "prismatic"}, "joint 'j2' is prismatic"),
    ("joint 2 about another axis", {"axis2": "0 0 1"}, "joint 'j2' turns about [0.0, 0.0, 1.0]"),
    ("joint 2 about the opposite axis", {"axis2": "0 1 0"}, "joint 'j2' turns about [0.0, 1.0, 0.0]"),
    ("base not welded to the world", {"world": False}, "link 'base' floats"),
    ("no tip link", {"tip": False}, "link 'link2' (behind the last joint 'j2') has no tip link"),
    ("no transmissions", {"transmissions": False}, "joint 'j1' has no actuator with a reflected rotor"),
]


@pytest.mark.parametrize("kw, message", [b[1:] for b in BROKEN], ids=[b[0] for b in BROKEN])
def test_issue32_a_urdf_that_is_not_a_planar_serial_arm_is_refused_naming_it(tmp_path, capsys, kw, message):
    (tmp_path / "x.urdf").write_text(planar_arm_urdf(assist_arm(), **kw))
    assert main(["arm", "--urdf", str(tmp_path / "x.urdf"), "--out", str(tmp_path / "arm.json")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and message in err, err
    assert not (tmp_path / "arm.json").exists()


def test_issue32_rotor_inertias_and_elastic_options(tmp_path):
    """Without transmissions, ``--rotor-inertias`` gives J; ``--elastic`` gives K, F_v, F_vm."""
    (tmp_path / "x.urdf").write_text(planar_arm_urdf(assist_arm(), transmissions=False))
    elastic = dataclasses.replace(assist_arm(), stiffness=(500.0, 400.0))
    elastic.save(tmp_path / "elastic.json")
    assert main(["arm", "--urdf", str(tmp_path / "x.urdf"), "--out", str(tmp_path / "arm.json"),
                 "--rotor-inertias", "4.0,0.2", "--elastic", str(tmp_path / "elastic.json")]) == 0
    got = json.loads((tmp_path / "arm.json").read_text())
    assert got["rotor_inertias"] == [4.0, 0.2] and got["stiffness"] == [500.0, 400.0]
    assert main(["arm", "--out", str(tmp_path / "b.json"), "--rotor-inertias", "1,2"]) == 2
