"""The Drake LeafSystems of hid_drake."""

from hid_drake.systems.balance_visualizer import BalanceVisualizer, add_balance_visualization
from hid_drake.systems.com_trajectory import SinusoidalComTrajectory
from hid_drake.systems.foot_wrench_sensor import FootWrenchSensor
from hid_drake.systems.hid_controller import (
    ControllerStatus,
    DiagnosticsLayout,
    HierarchicalInverseDynamicsController,
)
from hid_drake.systems.push_disturbance import Push, PushDisturbance, push_from_direction

__all__ = [
    "BalanceVisualizer", "add_balance_visualization", "FootWrenchSensor", "ControllerStatus",
    "DiagnosticsLayout", "HierarchicalInverseDynamicsController", "Push", "PushDisturbance",
    "push_from_direction", "SinusoidalComTrajectory",
]
