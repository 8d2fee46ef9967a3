"""A TaskProblem of the Sarcos lower body at a given state, for tests/test_tasks.py and
tests/test_hierarchy.py (a helper module, not a test module)."""

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RotationMatrix

from hid_drake.formulation import DecisionLayout
from hid_drake.tasks import ControlReferences, TaskProblem

CONTACT_NAMES = ("left_foot", "right_foot")


def make_problem(model, q, v, formulation="decomposed", contacts=CONTACT_NAMES, references=None):
    qty = model.compute(q, v)
    layout = DecisionLayout(formulation, model.nv, model.num_actuators, tuple(contacts))
    if references is None:
        references = ControlReferences(
            com_position=qty.com + [0.01, -0.02, 0.005], com_velocity=np.zeros(3),
            com_acceleration=np.zeros(3), joint_positions=np.zeros(model.num_actuators),
            base_rotation=np.eye(3), base_position=np.zeros(3))
    s = model.floating_joint.position_start()
    quat = q[s:s + 4] / np.linalg.norm(q[s:s + 4])
    R = RotationMatrix(Quaternion(quat)).matrix()
    return TaskProblem(qty, model, layout, references, q[s + 4:s + 7].copy(), R)
