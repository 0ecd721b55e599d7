"""The rigid model of a planar serial revolute arm from its URDF, through Drake's parser and
MultibodyPlant.

:func:`arm_from_urdf` parses the file into a MultibodyPlant and reads, at q = 0 in the world
frame: the revolute joints from the world outwards (each link is the set of bodies welded
together behind one joint, the world's welded bodies the base), their axis a (all equal: a planar
arm), the joint origins o_i and the tip (the origin of the body welded last behind the last
joint: a fixed joint to a tip link gives the last link's length). The arm's plane is normal to
a; gravity (Drake's, -9.81 m/s^2 along z unless changed) must lie in it or along a (then the arm
moves in a horizontal plane: gravity 0). In the plane, "up" is -g and x = up x a, so that a
positive joint angle turns x towards up, as the model's joint 1 measured from the horizontal.

Per link i: l_i = |o_(i+1) - o_i| projected on the plane; the composite mass m_i, its centre of
mass at c_i along the link (it must lie on the line of the joints in the plane: the model's
centres of mass do) and the inertia about that centre around a (kg m^2). Joint 1's zero must have
link 1 horizontal, joint i's zero link i along link i - 1 (the model's angles). Rotor inertias:
the reflected inertias (rotor inertia x gear ratio^2) of the joints' actuators
(``<transmission>`` with ``<drake:rotor_inertia>`` and ``<drake:gear_ratio>``), or
``rotor_inertias`` (kg m^2, through the reduction) when given. K, F_v, F_vm come from ``elastic``
(an ArmParameters: the starting values ``identify`` fits), payload 0.

The result is checked against the plant: M_L(q) + J and tau_G(q) of :mod:`systems.rigid_body` at
seeded random q against MultibodyPlant's mass matrix and gravity forces (relative 1e-10; their
agreement is rounding, ~1e-15). A URDF that is not a planar serial revolute arm is refused with a
``ValueError`` naming the joint or link.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from systems.arm_parameters import ArmParameters
from systems.rigid_body import rigid_terms

GEOMETRY_TOLERANCE = 1e-9
"""Relative tolerance (of the arm's reach, or of a unit axis) of the planarity checks, m or 1."""

CHECK_TOLERANCE = 1e-10
"""Relative agreement required between the model's M_L + J, tau_G and the plant's at random q."""


def _plant(path):
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import MultibodyPlant

    plant = MultibodyPlant(0.0)
    Parser(plant).AddModels(str(path))
    plant.Finalize()
    return plant


def _weld_groups(plant) -> dict:
    """Body index -> representative body index of its group of bodies welded together."""
    parent = {int(i): int(i) for i in range(plant.num_bodies())}

    def find(b):
        while parent[b] != b:
            b = parent[b]
        return b

    for j in range(plant.num_joints()):
        joint = plant.get_joint(_joint_index(j))
        if joint.num_velocities() == 0:
            a, b = find(int(joint.parent_body().index())), find(int(joint.child_body().index()))
            parent[b] = a
    return {b: find(b) for b in parent}


def _joint_index(j: int):
    from pydrake.multibody.tree import JointIndex

    return JointIndex(j)


def _chain(plant, source: str) -> list:
    """The moving joints from the world outwards; ``ValueError`` naming a joint that is not
    revolute, a link that floats or branches."""
    group = _weld_groups(plant)
    world = group[int(plant.world_body().index())]
    moving = [plant.get_joint(_joint_index(j)) for j in range(plant.num_joints())]
    moving = [j for j in moving if j.num_velocities() > 0]
    for j in moving:
        if "floating" in j.type_name():
            raise ValueError(f"{source}: link {j.child_body().name()!r} floats (no joint to the world): "
                             "weld the arm's base to the world link")
        if j.type_name() != "revolute":
            raise ValueError(f"{source}: joint {j.name()!r} is {j.type_name()}; a planar serial arm of "
                             "revolute joints is needed")
    chain, at = [], world
    left = list(moving)
    while left:
        nxt = [j for j in left if group[int(j.parent_body().index())] == at]
        if not nxt:
            raise ValueError(f"{source}: joint {left[0].name()!r} is not in the serial chain from the world "
                             f"(its parent link {left[0].parent_body().name()!r} is not the previous "
                             "joint's)")
        if len(nxt) > 1:
            raise ValueError(f"{source}: joints {nxt[0].name()!r} and {nxt[1].name()!r} both move link "
                             f"{nxt[0].parent_body().name()!r}'s children: not a serial arm")
        chain.append(nxt[0])
        left.remove(nxt[0])
        at = group[int(nxt[0].child_body().index())]
    if not chain:
        raise ValueError(f"{source}: no revolute joint")
    return chain


def _tip_body(plant, last, source: str):
    """The body welded (directly or through welded bodies) behind the last joint farthest from it
    along the weld chain; ``ValueError`` naming the last link when there is none."""
    child = last.child_body()
    welds = [plant.get_joint(_joint_index(j)) for j in range(plant.num_joints())]
    welds = [j for j in welds if j.num_velocities() == 0]
    body, found = child, None
    while True:
        after = [j.child_body() for j in welds if j.parent_body().index() == body.index()]
        if not after:
            break
        if len(after) > 1:
            raise ValueError(f"{source}: link {body.name()!r} has {len(after)} fixed children; the tip "
                             "must be one link welded behind the last joint")
        body = found = after[0]
    if found is None:
        raise ValueError(f"{source}: link {child.name()!r} (behind the last joint {last.name()!r}) has no "
                         "tip link: add a fixed joint to a link at the tip (it gives the last link's length)")
    return found


def _vector(text, n: int, name: str) -> tuple:
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        raise ValueError(f"{name} must be {n} comma-separated numbers, got {text!r}") from None
    if len(values) != n:
        raise ValueError(f"{name} must be {n} comma-separated numbers, got {text!r}")
    return values


def arm_from_urdf(path, elastic: ArmParameters, rotor_inertias=None, seed: int = 0) -> ArmParameters:
    """The ArmParameters of the planar serial revolute arm of the URDF ``path`` (module docstring).

    Parameters
    ----------
    path : path
        The URDF file.
    elastic : ArmParameters
        Its K, F_v, F_vm are taken (N m/rad, N m s/rad); it must have the URDF's joint count.
    rotor_inertias : sequence of float or None
        Reflected rotor inertias, kg m^2 (None: from the URDF's actuators).
    seed : int
        Seed of the random configurations of the check against MultibodyPlant.
    """
    source = str(path)
    plant = _plant(path)
    chain = _chain(plant, source)
    n = len(chain)
    if elastic.n != n:
        raise ValueError(f"{source}: {n} revolute joints, the elastic parameters' arm {elastic.n}")
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, np.zeros(plant.num_positions()))

    def pose(frame):
        return plant.CalcRelativeTransform(ctx, plant.world_frame(), frame)

    axes, origins = [], []
    for j in chain:
        X = pose(j.frame_on_child())
        axes.append(X.rotation().matrix() @ np.asarray(j.revolute_axis(), dtype=float))
        origins.append(X.translation())
    tip = _tip_body(plant, chain[-1], source)
    origins.append(pose(tip.body_frame()).translation())
    a = axes[0] / np.linalg.norm(axes[0])
    for j, ax in zip(chain[1:], axes[1:], strict=True):
        if np.linalg.norm(ax / np.linalg.norm(ax) - a) > GEOMETRY_TOLERANCE:
            raise ValueError(f"{source}: joint {j.name()!r} turns about {np.round(ax, 12).tolist()}, joint "
                             f"{chain[0].name()!r} about {np.round(a, 12).tolist()} (world, at q = 0): a "
                             "planar arm's joint axes are the same")
    g = np.asarray(plant.gravity_field().gravity_vector(), dtype=float)
    g_plane = g - a * (a @ g)
    if np.linalg.norm(g_plane) > GEOMETRY_TOLERANCE * max(np.linalg.norm(g), 1.0):
        if abs(a @ g) > GEOMETRY_TOLERANCE * np.linalg.norm(g):
            raise ValueError(f"{source}: the joint axis {np.round(a, 12).tolist()} is neither horizontal nor "
                             "vertical: gravity is not in the arm's plane")
        up = -g_plane / np.linalg.norm(g_plane)
        gravity = float(np.linalg.norm(g_plane))
    else:
        d = origins[1] - origins[0]
        d = d - a * (a @ d)
        up = np.cross(a, d / np.linalg.norm(d))
        gravity = 0.0
    x = np.cross(up, a)
    reach = sum(np.linalg.norm(origins[i + 1] - origins[i]) for i in range(n))
    tol = GEOMETRY_TOLERANCE * max(reach, 1.0)
    from pydrake.multibody.tree import BodyIndex

    lengths, masses, coms, inertias = [], [], [], []
    group = _weld_groups(plant)
    prev = None
    for i, j in enumerate(chain):
        d = origins[i + 1] - origins[i]
        d = d - a * (a @ d)
        length = float(np.linalg.norm(d))
        if length <= tol:
            raise ValueError(f"{source}: link {j.child_body().name()!r} has zero length in the arm's plane")
        e = d / length
        if i == 0 and gravity > 0 and abs(e @ up) > GEOMETRY_TOLERANCE:
            deg = np.degrees(np.arctan2(e @ up, e @ x))
            raise ValueError(f"{source}: at joint {j.name()!r}'s zero, link {j.child_body().name()!r} points "
                             f"{deg:.6g} deg from the horizontal; the model measures joint 1 from the "
                             "horizontal")
        if i == 0 and e @ x < 0:
            raise ValueError(f"{source}: at q = 0 link {j.child_body().name()!r} points against the positive "
                             f"rotation of joint {j.name()!r} (raising it lowers the tip); flip the "
                             "joint's axis")
        if i > 0 and np.linalg.norm(e - prev) > GEOMETRY_TOLERANCE:
            raise ValueError(f"{source}: at joint {j.name()!r}'s zero, link {j.child_body().name()!r} is not "
                             "along the previous link; the model measures joint i from link i - 1")
        prev = e
        rep = group[int(j.child_body().index())]
        M = plant.CalcSpatialInertia(ctx, plant.world_frame(),
                                     [BodyIndex(k) for k in range(plant.num_bodies()) if group[k] == rep])
        m = float(M.get_mass())
        com = np.asarray(M.get_com(), dtype=float)
        r = com - origins[i]
        r = r - a * (a @ r)
        if abs(r @ np.cross(a, e)) > tol:
            raise ValueError(f"{source}: link {j.child_body().name()!r}'s centre of mass is "
                             f"{r @ np.cross(a, e):.6g} m off the line of its joints; the model's lie on it")
        c = float(r @ e)
        if c < -tol or c > length + tol:
            raise ValueError(f"{source}: link {j.child_body().name()!r}'s centre of mass is at {c:.6g} m "
                             f"along a link of {length:.6g} m; the model's lie on the link")
        inertia = float(a @ M.Shift(com).CalcRotationalInertia().CopyToFullMatrix3() @ a)
        lengths.append(length)
        masses.append(m)
        coms.append(min(max(c, 0.0), length))
        inertias.append(inertia)
    drake_j = _reflected_inertias(plant, chain)
    if rotor_inertias is None:
        missing = [j.name() for j, v in zip(chain, drake_j, strict=True) if not v > 0]
        if missing:
            raise ValueError(f"{source}: joint {missing[0]!r} has no actuator with a reflected rotor inertia "
                             "(<transmission> with <drake:rotor_inertia> and <drake:gear_ratio>); give "
                             "--rotor-inertias")
        rotor = tuple(drake_j)
    else:
        rotor = tuple(float(v) for v in rotor_inertias)
    arm = ArmParameters(tuple(lengths), tuple(masses), tuple(coms), tuple(inertias), rotor, elastic.stiffness,
                        elastic.link_friction, elastic.motor_friction, payload=0.0, gravity=gravity)
    _check_against_plant(plant, chain, arm, drake_j, source, seed)
    return arm


def _reflected_inertias(plant, chain) -> list:
    """Reflected rotor inertia (kg m^2) of each joint's actuator, 0 without one."""
    by_joint = {}
    for k in plant.GetJointActuatorIndices():
        act = plant.get_joint_actuator(k)
        by_joint[int(act.joint().index())] = float(act.default_reflected_inertia())
    return [by_joint.get(int(j.index()), 0.0) for j in chain]


def model_and_plant_terms(plant, chain, arm: ArmParameters, drake_j, q) -> tuple:
    """((M_L(q) + J, tau_G(q)) of the model, the same from MultibodyPlant) at joint angles q
    (rad): the plant's mass matrix with its own reflected inertias ``drake_j`` swapped for the
    arm's, and minus its gravity generalized forces."""
    ctx = plant.CreateDefaultContext()
    qs = np.zeros(plant.num_positions())
    for j, v in zip(chain, q, strict=True):
        qs[j.position_start()] = v
    plant.SetPositions(ctx, qs)
    idx = [j.velocity_start() for j in chain]
    Mp = plant.CalcMassMatrix(ctx)[np.ix_(idx, idx)] - np.diag(drake_j) + np.diag(arm.rotor_inertias)
    gp = -plant.CalcGravityGeneralizedForces(ctx)[idx]
    M, _, g = rigid_terms(arm, [float(v) for v in q], [0.0] * arm.n)
    return (M + np.diag(arm.rotor_inertias), g), (Mp, gp)


def _check_against_plant(plant, chain, arm, drake_j, source: str, seed: int) -> None:
    rng = np.random.default_rng(seed)
    for _ in range(20):
        q = rng.uniform(-np.pi, np.pi, arm.n)
        (M, g), (Mp, gp) = model_and_plant_terms(plant, chain, arm, drake_j, q)
        scale_m = np.max(np.abs(Mp))
        scale_g = max(np.max(np.abs(gp)), arm.gravity * sum(arm.masses) * sum(arm.link_lengths) * 1e-3)
        dm, dg = np.max(np.abs(M - Mp)), np.max(np.abs(g - gp))
        if dm > CHECK_TOLERANCE * scale_m or dg > CHECK_TOLERANCE * scale_g:
            raise ValueError(f"{source}: the planar model read from the URDF disagrees with MultibodyPlant "
                             f"at q = {np.round(q, 6).tolist()} rad (M by {dm:.3g} kg m^2, gravity by "
                             f"{dg:.3g} N m): joint conventions other than the model's")


def load_urdf_arm(path, elastic: ArmParameters, rotor_inertias_text: str | None = None) -> ArmParameters:
    """:func:`arm_from_urdf` with ``--rotor-inertias`` as text (comma-separated kg m^2)."""
    rotor = None
    if rotor_inertias_text is not None:
        rotor = _vector(rotor_inertias_text, elastic.n, "--rotor-inertias")
    if not Path(path).is_file():
        raise ValueError(f"--urdf {path}: file not found")
    if Path(path).suffix.lower() != ".urdf":  # Drake's parser picks the format by the suffix
        raise ValueError(f"--urdf {path}: expected a URDF file (name ending in .urdf)")
    return arm_from_urdf(path, elastic, rotor)
