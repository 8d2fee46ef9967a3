"""Tasks and constraints of Tables I-III, each writing rows A y + a ≤ 0 or B y + b = 0."""

from hid_drake.tasks.base import (
    EQUALITY,
    INEQUALITY,
    ControlReferences,
    SwingFootReference,
    Task,
    TaskProblem,
)
from hid_drake.tasks.motion import (
    CenterOfMass,
    ContactWrenchRegularizer,
    Momentum,
    Posture,
    SwingFoot,
    rotation_error,
)
from hid_drake.tasks.physics import (
    ActuatedDynamics,
    CenterOfPressure,
    ContactConstraint,
    FrictionCone,
    JointAccelerationLimits,
    NewtonEuler,
    NormalForceLimit,
    TorqueLimits,
    polygon_halfspaces,
)

# The names a hierarchy description uses for each task type.
TASK_TYPES = {
    "newton_euler": NewtonEuler,
    "actuated_dynamics": ActuatedDynamics,
    "torque_limits": TorqueLimits,
    "contact_constraint": ContactConstraint,
    "center_of_pressure": CenterOfPressure,
    "friction_cone": FrictionCone,
    "normal_force_limit": NormalForceLimit,
    "joint_acceleration_limits": JointAccelerationLimits,
    "momentum": Momentum,
    "center_of_mass": CenterOfMass,
    "posture": Posture,
    "swing_foot": SwingFoot,
    "contact_wrench_regularizer": ContactWrenchRegularizer,
}

__all__ = [
    "EQUALITY", "INEQUALITY", "ControlReferences", "SwingFootReference", "Task", "TaskProblem",
    "CenterOfMass", "ContactWrenchRegularizer", "Momentum", "Posture", "SwingFoot",
    "ActuatedDynamics", "CenterOfPressure", "ContactConstraint", "FrictionCone",
    "JointAccelerationLimits", "NewtonEuler", "NormalForceLimit", "TorqueLimits", "TASK_TYPES",
    "polygon_halfspaces", "rotation_error",
]
