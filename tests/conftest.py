"""Fixtures shared by several test modules (pytest finds them here; no test module imports
another).  Helper functions that are not fixtures live in plain modules beside the tests
(lcm_fakes.py, hqp_reference.py, task_problems.py).
"""

import pytest
from pydrake.multibody.plant import MultibodyPlant

from hid_drake.robots import add_robot, load_robot_description
from hid_drake.systems.hydraulic_actuator import (
    actuated_joints,
    joint_parameters,
    load_hydraulics_config,
)


# The Sarcos hydraulics, its plant and its joint parameters (the actuator and torque-loop
# tests).
@pytest.fixture(scope="module")
def config():
    return load_hydraulics_config("sarcos_lower_body")


@pytest.fixture(scope="module")
def robot_plant():
    plant = MultibodyPlant(1e-3)
    add_robot(plant, load_robot_description("sarcos_lower_body"))
    plant.Finalize()
    return plant


@pytest.fixture(scope="module")
def params(config, robot_plant):
    return joint_parameters(config, *actuated_joints(robot_plant))
