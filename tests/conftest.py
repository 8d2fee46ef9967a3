"""Fixtures shared by several test modules (pytest finds them here; no test module imports
another).  Helper functions that are not fixtures live in plain modules beside the tests
(lcm_fakes.py, hqp_reference.py, task_problems.py, balance_checks.py).
"""

from typing import NamedTuple

import pytest
from pydrake.multibody.plant import MultibodyPlant

from hid_drake.model import WholeBodyModel
from hid_drake.robots import add_robot, load_robot_description, make_robot_plant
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


class WholeBodyRobot(NamedTuple):
    """A robot's description, its plant (alone, finalized) and the controller's
    `WholeBodyModel` of it (the task and row-writer tests)."""
    description: object
    plant: object
    model: WholeBodyModel


@pytest.fixture(scope="session")
def make_whole_body_robot():
    """``make_whole_body_robot(name)``: the `WholeBodyRobot` of a shipped robot."""
    def make(name: str) -> WholeBodyRobot:
        description = load_robot_description(name)
        plant, _ = make_robot_plant(description)
        return WholeBodyRobot(description, plant, WholeBodyModel(plant, description.contacts))
    return make
