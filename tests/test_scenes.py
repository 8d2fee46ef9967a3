"""Balance scenes (Sect. IV-B, Fig. 5): one foot on a block, a rolling platform,
a balance board in the lateral and the sagittal plane.

Poses are checked with Drake's own kinematics (forward kinematics of the robot,
the scene plant's body poses against analytic rotations); closed loops against
the simulated plant's ground truth.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from pydrake.math import RotationMatrix
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant
from pydrake.systems.framework import DiagramBuilder

from hid_drake.cli import main as cli_main
from hid_drake.diagrams.scenes import (
    BLOCK_HEIGHT,
    BOARD,
    PLATFORM,
    SCENES,
    add_scene,
    motion_trajectory,
    moving_intervals,
    scene_robot_description,
    solve_standing_pose,
    support_poses,
)
from hid_drake.diagrams.interface import STATION_SENSOR_OUTPUTS
from hid_drake.diagrams.scenario import IDEAL_LOOP, EnvironmentScenario, Scenario
from hid_drake.diagrams.station import make_station
from hid_drake.experiments.scene_balance import run_scene, scene_scenario
from hid_drake.robots import load_robot_description, make_robot_plant, standing_positions
from hid_drake.experiments.outputs import latest_run_folder

ROBOT = load_robot_description("sarcos_lower_body")


def _pose_facts(description):
    """Sole positions, sole tilts [deg], base rotation and CoM of a description's
    standing pose, by Drake's forward kinematics."""
    plant, _ = make_robot_plant(description)
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, standing_positions(plant, description))
    soles, tilts = [], []
    for c in description.contacts:
        X = plant.GetFrameByName(c.frame).CalcPoseInWorld(context)
        soles.append(X.translation())
        tilts.append(np.degrees(np.arccos(np.clip(X.rotation().matrix()[2, 2], -1, 1))))
    base = plant.GetBodyByName(description.floating_base_body).EvalPoseInWorld(context)
    return (np.array(soles), np.array(tilts), base.rotation().matrix(),
            plant.CalcCenterOfMassPositionInWorld(context))


def test_every_scene_loads_and_the_block_is_as_high_as_declared():
    for name in SCENES:
        builder = DiagramBuilder()
        plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 1e-3)
        add_scene(plant, name, ROBOT)
        plant.Finalize()
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 1e-3)
    add_scene(plant, "block", ROBOT)
    plant.Finalize()
    inspector = scene_graph.model_inspector()
    (geometry,) = plant.GetCollisionGeometriesForBody(plant.GetBodyByName("block"))
    box = inspector.GetShape(geometry)
    X_WG = plant.GetBodyByName("block").EvalPoseInWorld(plant.CreateDefaultContext()) @ \
        inspector.GetPoseInFrame(geometry)
    assert X_WG.translation()[2] + box.height() / 2 == pytest.approx(BLOCK_HEIGHT)
    assert X_WG.translation()[2] - box.height() / 2 == pytest.approx(0.0)
    with pytest.raises(ValueError):
        add_scene(MultibodyPlant(0.0), "trampoline")


def test_standing_on_the_block_and_crouched():
    soles0, _, _, com0 = _pose_facts(ROBOT)
    block = scene_robot_description(ROBOT, "block")
    soles, tilts, R_base, com = _pose_facts(block)
    np.testing.assert_allclose(soles[0], soles0[0] + [0, 0, BLOCK_HEIGHT], atol=1e-9)
    np.testing.assert_allclose(soles[1], soles0[1], atol=1e-9)
    assert np.all(tilts < 1e-3)
    np.testing.assert_allclose(R_base, np.eye(3), atol=1e-9)
    np.testing.assert_allclose(com[:2], com0[:2], atol=1e-9)
    crouched = solve_standing_pose(ROBOT, crouch=0.05)
    soles, tilts, _, com = _pose_facts(crouched)
    np.testing.assert_allclose(soles, soles0, atol=1e-9)
    assert com[2] == pytest.approx(com0[2] - 0.05, abs=1e-9)
    with pytest.raises(ValueError):
        solve_standing_pose(ROBOT, crouch=0.6)   # no leg is that long the other way
    with pytest.raises(ValueError):
        solve_standing_pose(ROBOT, crouch=-0.01)


def test_moving_supports_against_analytic_poses():
    """The board's top face turns about world x (lateral) or y (sagittal) through
    (0, 0, support height); the platform translates and yaws about its centre."""
    angle = np.radians(7.0)
    # (the sagittal board is the same model welded turned by 90 deg about z)
    for name, rotation in (("balance_board_lateral", RotationMatrix.MakeXRotation(angle)),
                           ("balance_board_sagittal", RotationMatrix.MakeYRotation(angle)
                            @ RotationMatrix.MakeZRotation(np.pi / 2))):
        (X,) = support_poses(name, [[angle, 0.0]])
        np.testing.assert_allclose(X.rotation().matrix(), rotation.matrix(), atol=1e-12)
        np.testing.assert_allclose(X.translation(), [0, 0, BOARD[name].support_height],
                                   atol=1e-12)
    (X,) = support_poses("rolling_platform", [[0.02, -0.01, 0.3, 0, 0, 0]])
    np.testing.assert_allclose(X.translation(), [0.02, -0.01, PLATFORM.support_height],
                               atol=1e-12)
    np.testing.assert_allclose(X.rotation().matrix(), RotationMatrix.MakeZRotation(0.3).matrix(),
                               atol=1e-12)
    # Fig. 5: the board moves up, then down (through the other side), then back to level
    assert moving_intervals("balance_board_lateral") == [(0.5, 2.0), (3.0, 5.0), (6.0, 7.5)]
    assert moving_intervals("block") == []


def test_one_foot_on_the_block_stands():
    run = run_scene("block", duration=1.0, ideal_loop=True)
    s = run.summary
    assert s["survived"] and s["controller_status_counts"]["OK"] == 1000
    assert s["min_cop_margin_m"] > 0.0 and s["feet_stationary"]
    assert s["max_sole_tilt_deg"] < 0.1 and s["max_com_deviation_m"] < 1e-3


def test_balance_board_tilts_to_9_5_deg_with_flat_feet():
    """Up to +9.5 deg in the lateral plane (the first 2 s of the Fig. 5 motion)."""
    run = run_scene("balance_board_lateral", duration=2.0, ideal_loop=True)
    s = run.summary
    assert s["survived"]
    assert s["support_motion_range"]["board_tilt"][1] == pytest.approx(9.5, abs=0.05)
    assert s["max_sole_tilt_deg"] == pytest.approx(9.5, abs=0.1)   # in the world: with the board
    assert s["max_sole_tilt_on_support_deg"] < 0.1                # on the board: flat
    assert s["feet_stationary"] and s["min_cop_margin_m"] > 0.02


def test_rolling_platform_carries_stationary_feet():
    """The forward/backward reversals (first 1.7 s): the feet move 3 cm in the world
    and stay put on the platform, CoPs inside the soles."""
    run = run_scene("rolling_platform", duration=1.7, ideal_loop=True)
    s = run.summary
    assert s["survived"]
    assert s["max_sole_slip_m"] > 0.025                     # the world sees them move
    assert s["max_sole_slip_on_support_m"] < 1e-3          # the platform does not
    assert s["min_cop_margin_m"] > 0.0


def test_cli_balance_on_a_scene(tmp_path):
    code = cli_main(["balance", "--scene", "balance_board_sagittal", "--duration", "1.0",
                     "--ideal-loop", "--no-meshcat", "--quiet", "--output-dir", str(tmp_path)])
    assert code == 0
    tmp_path = latest_run_folder(tmp_path)   # the run's own folder under --output-dir
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["scene"] == "balance_board_sagittal" and s["scenario"]["pushes"] == []
    assert (s["actuation"], s["estimator"], s["sensors"]) == ("ideal", "ground_truth", "ideal")
    assert (tmp_path / "fig5.png").stat().st_size > 1000
    with pytest.raises(ValueError):
        Scenario(environment=EnvironmentScenario(scene="trampoline")).validate()


@pytest.mark.slow
@pytest.mark.parametrize("name", ["rolling_platform", "balance_board_lateral",
                                  "balance_board_sagittal"])
def test_whole_scene_motion(name):
    """The whole Fig. 5 motion on the full chain (the default). On the boards the soles
    stay put (< 1 mm on the board, CoPs inside). On the rolling platform they slide
    3.9 mm on it (2.5 mm with the IMU's orientation passed through, before the attitude
    filter) and a CoP touches its edge (0.3 mm outside; the ideal loop: 0.06 mm, inside):
    the leg-kinematics estimator takes the stance feet as fixed in the world while the
    platform accelerates them."""
    run = run_scene(name)
    s = run.summary
    assert s["actuation"] == "hydraulic" and s["estimator"] == "leg_kinematics"
    assert s["survived"] and s["settled"], s["failures"]
    rolling = name == "rolling_platform"
    assert s["max_sole_slip_on_support_m"] < (5e-3 if rolling else 1e-3)
    assert s["min_cop_margin_m"] > (-1e-3 if rolling else 0.0)
    assert s["max_sole_tilt_on_support_deg"] < 0.5
    assert s["final_com_error_m"] < 0.005


def test_the_station_exports_a_moving_scenes_state_on_true_scene_state():
    """Only a moving scene adds an output (its model instance's [q; v]); the robot's
    interface is the same on every scene."""
    for name, size in (("", None), ("block", None), ("rolling_platform", 6),
                       ("balance_board_sagittal", 2)):
        station = make_station(Scenario(**IDEAL_LOOP, environment=EnvironmentScenario(scene=name)), description=ROBOT)
        diagram = station
        for port in STATION_SENSOR_OUTPUTS[:2] + ("imu", "foot_wrenches", "true_state"):
            assert diagram.HasOutputPort(port)
        assert diagram.HasInputPort("joint_torque_command")
        if size is None:
            assert not diagram.HasOutputPort("true_scene_state")
        else:
            assert diagram.GetOutputPort("true_scene_state").size() == size
            plant = station.plant
            scene = plant.GetModelInstanceByName(
                {"rolling_platform": "rolling_platform"}.get(name, "balance_board"))
            assert plant.num_multibody_states(scene) == size
    block = scene_scenario("block", ideal_loop=True)
    assert {k: getattr(block, k) for k in IDEAL_LOOP} == IDEAL_LOOP
    full = scene_scenario("block")
    assert (full.actuation.kind, full.estimator.kind, full.sensors.kind) == ("hydraulic", "leg_kinematics", "realistic")


@pytest.mark.slow
def test_the_full_chain_balances_on_the_tilting_board():
    """The full chain (the default: hydraulics behind the Eq. 15 loop, realistic sensors
    and the leg-kinematics estimator), on the board tilting all the way up to 9.5 deg
    (0.5-2.0 s) and held there for 1 s; the board follows its set-point spline (the
    TrajectorySource's, evaluated here by Drake)."""
    run = run_scene("balance_board_lateral", duration=3.0)
    s = run.summary
    assert (s["actuation"], s["estimator"], s["sensors"]) == ("hydraulic", "leg_kinematics",
                                                             "realistic")
    assert s["survived"] and s["controller_status_counts"]["OK"] == 3000, s["failures"]
    assert s["support_motion_range"]["board_tilt"][1] == pytest.approx(9.5, abs=0.05)
    assert s["max_sole_tilt_on_support_deg"] < 0.1 and s["feet_stationary"]
    assert s["estimator_velocity_rmse_mps"] < 0.01
    log = run.simulation.loggers["scene_state"].FindLog(run.context)
    spline = motion_trajectory(BOARD["balance_board_lateral"])
    expected = np.array([spline.value(t)[0, 0] for t in log.sample_times()])
    assert np.max(expected) > np.radians(9.4)                  # it did tilt, all the way
    np.testing.assert_allclose(log.data()[0], expected, atol=np.radians(0.05))
