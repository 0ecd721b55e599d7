"""TEST-ONLY URDF files of planar 2-link arms, written from ArmParameters.

The arm moves in the world's x-z plane (Drake's gravity along -z), its joints turn about -y (so
a positive angle lifts a link pointing along +x), link 1 is horizontal at q = 0 and link 2 along
link 1; each link's centre of mass is on the link at c_i, its inertia I_i about the y axis; a
fixed joint to a massless ``tip`` link marks the end of link 2. Each joint has a transmission
whose ``drake:rotor_inertia`` x ``drake:gear_ratio``^2 is the arm's rotor inertia.
"""

from __future__ import annotations


def planar_arm_urdf(arm, gear: float = 100.0, joint2: str = "revolute", axis2: str = "0 -1 0",
                    world: bool = True, tip: bool = True, transmissions: bool = True) -> str:
    """URDF text of the 2-link ``arm`` (module docstring); the keyword arguments break it in the
    ways the refusal tests need (another joint type or axis for joint 2, no weld to the world,
    no tip link, no transmissions)."""
    length, m, c, inertia, rotor = (arm.link_lengths, arm.masses, arm.centers_of_mass, arm.inertias,
                                    arm.rotor_inertias)
    links = "".join(f"""
  <link name="link{i + 1}">
    <inertial><origin xyz="{c[i]!r} 0 0"/><mass value="{m[i]!r}"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="{inertia[i]!r}" iyz="0" izz="{inertia[i]!r}"/></inertial>
  </link>""" for i in range(2))
    mount = ('<link name="world"/>\n  <joint name="mount" type="fixed"><parent link="world"/>'
             '<child link="base"/></joint>') if world else ""
    end = (f'<link name="tip"/>\n  <joint name="tip_joint" type="fixed"><parent link="link2"/>'
           f'<child link="tip"/><origin xyz="{length[1]!r} 0 0"/></joint>') if tip else ""
    limit = '<limit effort="100" velocity="10" lower="-3" upper="3"/>'
    trans = "".join(f"""
  <transmission name="t{i + 1}"><type>transmission_interface/SimpleTransmission</type>
    <joint name="j{i + 1}"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="a{i + 1}"><mechanicalReduction>1</mechanicalReduction>
      <drake:rotor_inertia value="{rotor[i] / gear**2!r}"/><drake:gear_ratio value="{gear!r}"/></actuator>
  </transmission>""" for i in range(2)) if transmissions else ""
    return f"""<?xml version="1.0"?>
<robot name="arm" xmlns:drake="http://drake.mit.edu">
  {mount}
  <link name="base"/>{links}
  <joint name="j1" type="revolute"><parent link="base"/><child link="link1"/><origin xyz="0 0 0"/>
    <axis xyz="0 -1 0"/>{limit}</joint>
  <joint name="j2" type="{joint2}"><parent link="link1"/><child link="link2"/>
    <origin xyz="{length[0]!r} 0 0"/><axis xyz="{axis2}"/>{limit}</joint>
  {end}{trans}
</robot>
"""
