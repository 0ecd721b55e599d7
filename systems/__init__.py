"""Drake LeafSystems and the arm model of elastic-hinf (no controller design, no simulation)."""

from systems.arm_parameters import ArmParameters, assist_arm
from systems.elastic_joint_plant import ElasticJointPlant, ElasticJointPlant_
from systems.rigid_compensator import RigidCompensator, RigidCompensator_

__all__ = [
    "ArmParameters",
    "assist_arm",
    "ElasticJointPlant",
    "ElasticJointPlant_",
    "RigidCompensator",
    "RigidCompensator_",
]
