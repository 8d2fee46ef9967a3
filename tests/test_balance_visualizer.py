"""BalanceVisualizer: Meshcat markers for CoM, CoM reference, CoPs and support polygons."""

from dataclasses import dataclass

import numpy as np
import pytest
from pydrake.geometry import HalfSpace, Meshcat, Sphere
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, CoulombFriction
from pydrake.multibody.tree import FixedOffsetFrame, SpatialInertia
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from hid_drake.systems.balance_visualizer import BalanceVisualizer, add_balance_visualization
from hid_drake.systems.foot_wrench_sensor import FootWrenchSensor

L, W, H, R = 0.25, 0.09, 0.05, 0.005
POLY = np.array([[L / 2, W / 2], [-L / 2, W / 2], [-L / 2, -W / 2], [L / 2, -W / 2]])


@dataclass(frozen=True)
class Contact:  # duck-types hid_drake.robots.ContactSpec
    name: str
    frame: str
    support_polygon: np.ndarray


CONTACTS = [Contact("left_foot", "left_sole", POLY), Contact("right_foot", "right_sole", POLY)]


@pytest.fixture(scope="module")
def meshcat():
    return Meshcat()


def _scene(meshcat, with_sensor=False):
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=1e-3)
    plant.RegisterCollisionGeometry(plant.world_body(), RigidTransform(), HalfSpace(),
                                    "ground", CoulombFriction(1.0, 1.0))
    boxes = []
    for name in ("left", "right"):
        box = plant.AddRigidBody(name, SpatialInertia.SolidBoxWithMass(3.0, L, W, H))
        plant.RegisterVisualGeometry(box, RigidTransform(), Sphere(0.03), name, [0.5, 0.5, 0.5, 1])
        for sx in (-1, 1):
            for sy in (-1, 1):
                plant.RegisterCollisionGeometry(
                    box, RigidTransform([sx * L / 2, sy * W / 2, -H / 2]), Sphere(R),
                    f"{name}_{sx}_{sy}", CoulombFriction(1.0, 1.0))
        plant.AddFrame(FixedOffsetFrame(f"{name}_sole", box.body_frame(),
                                        RigidTransform([0, 0, -H / 2 - R])))
        boxes.append(box)
    plant.Finalize()
    vis = add_balance_visualization(builder, plant, meshcat, CONTACTS)
    if with_sensor:
        sensor = builder.AddSystem(FootWrenchSensor(plant, CONTACTS))
        builder.Connect(plant.get_contact_results_output_port(),
                        sensor.GetInputPort("contact_results"))
        builder.Connect(plant.get_state_output_port(), sensor.GetInputPort("plant_state"))
        builder.Connect(sensor.GetOutputPort("centers_of_pressure"),
                        vis.GetInputPort("centers_of_pressure"))
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    pc = plant.GetMyMutableContextFromRoot(context)
    plant.SetFreeBodyPose(pc, boxes[0], RigidTransform(RollPitchYaw(0, 0, 0.4),
                                                       [0.05, 0.12, H / 2 + R]))
    plant.SetFreeBodyPose(pc, boxes[1], RigidTransform([0.0, -0.12, H / 2 + R]))
    return diagram, context, plant, vis


def test_publish_sets_paths_and_marker_poses(meshcat):
    diagram, context, plant, vis = _scene(meshcat)
    vc = vis.GetMyMutableContextFromRoot(context)
    cops = np.array([0.03, -0.01, np.nan, np.nan])  # right foot unloaded
    vis.GetInputPort("centers_of_pressure").FixValue(vc, cops)
    vis.GetInputPort("predicted_centers_of_pressure").FixValue(vc, [0.02, 0.0, 0.01, 0.01])
    vis.GetInputPort("com_reference").FixValue(vc, [0.1, 0.0, 0.7] + [0.0] * 6)
    diagram.ForcedPublish(context)

    for path in ["/hid/com", "/hid/com_ground", "/hid/com_reference",
                 "/hid/feet/left_foot/support_polygon", "/hid/feet/left_foot/cop_measured",
                 "/hid/feet/right_foot/cop_predicted", "/drake/visualizer"]:
        assert meshcat.HasPath(path), path

    poses = vis.calc_marker_poses(vc)
    pc = plant.GetMyContextFromRoot(context)
    p_com = plant.CalcCenterOfMassPositionInWorld(pc)
    np.testing.assert_allclose(p_com, [0.025, 0.0, H / 2 + R], atol=1e-12)  # by construction
    np.testing.assert_allclose(poses["/hid/com"].translation(), p_com)
    np.testing.assert_allclose(poses["/hid/com_ground"].translation(),
                               [p_com[0], p_com[1], 0.001])
    np.testing.assert_allclose(poses["/hid/com_reference"].translation(), [0.1, 0.0, 0.7])
    X_WS = plant.GetFrameByName("left_sole").CalcPoseInWorld(pc)
    assert poses["/hid/feet/left_foot"].IsExactlyEqualTo(X_WS)
    np.testing.assert_allclose(poses["/hid/feet/left_foot/cop_measured"].translation(),
                               [0.03, -0.01, 0.002])
    # the world position of the measured CoP marker = X_WS * (x, y, 0.002)
    np.testing.assert_allclose((X_WS @ poses["/hid/feet/left_foot/cop_measured"]).translation(),
                               X_WS @ np.array([0.03, -0.01, 0.002]))
    assert poses["/hid/feet/right_foot/cop_measured"] is None  # NaN → hidden
    np.testing.assert_allclose(poses["/hid/feet/right_foot/cop_predicted"].translation(),
                               [0.01, 0.01, 0.002])


def test_unconnected_optional_inputs_hide_markers(meshcat):
    diagram, context, plant, vis = _scene(meshcat)
    diagram.ForcedPublish(context)  # must not throw with only plant_state connected
    poses = vis.calc_marker_poses(vis.GetMyContextFromRoot(context))
    assert poses["/hid/com_reference"] is None
    assert poses["/hid/feet/left_foot/cop_measured"] is None
    assert poses["/hid/feet/left_foot/cop_predicted"] is None


def test_simulate_with_sensor_and_recording(meshcat):
    diagram, context, plant, vis = _scene(meshcat, with_sensor=True)
    assert vis.meshcat_visualizer is not None and vis.contact_visualizer is not None
    sim = Simulator(diagram, context)
    vis.start_recording()
    sim.AdvanceTo(0.2)
    vis.publish_recording()
    vc = vis.GetMyContextFromRoot(sim.get_context())
    poses = vis.calc_marker_poses(vc)
    # boxes at rest with centred CoMs: measured CoPs near the sole centres
    for foot in ("left_foot", "right_foot"):
        np.testing.assert_allclose(
            poses[f"/hid/feet/{foot}/cop_measured"].translation()[:2], 0.0, atol=1e-4)
    assert meshcat.HasPath("/drake/contact_forces")
    assert "hid" in meshcat.StaticHtml()


def test_validation(meshcat):
    diagram, context, plant, vis = _scene(meshcat)
    with pytest.raises(ValueError, match="publish_period"):
        BalanceVisualizer(meshcat, plant, CONTACTS, publish_period=0.0)
    with pytest.raises(ValueError, match="no unique frame"):
        BalanceVisualizer(meshcat, plant, [Contact("x", "nope", POLY)])
    with pytest.raises(ValueError, match="support_polygon"):
        BalanceVisualizer(meshcat, plant, [Contact("x", "left_sole", POLY[:2])])


def test_contact_force_arrows_scaled_to_the_robots_weight():
    from hid_drake.systems.balance_visualizer import (WEIGHT_ARROW_LENGTH_M,
                                                      contact_force_arrow_params)
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlantSceneGraph(builder, time_step=1e-3)
    plant.AddRigidBody("a", SpatialInertia.SolidBoxWithMass(3.0, L, W, H))
    plant.AddRigidBody("b", SpatialInertia.SolidBoxWithMass(48.0, L, W, H))
    plant.Finalize()
    params = contact_force_arrow_params(plant, 0.02)
    weight = 51.0 * 9.81
    # the robot's weight is WEIGHT_ARROW_LENGTH_M long; one foot's half of it half as long
    assert weight / params.newtons_per_meter == pytest.approx(WEIGHT_ARROW_LENGTH_M)
    assert 0.5 * weight / params.newtons_per_meter == pytest.approx(0.15)
    assert params.publish_period == 0.02
    assert params.newtons_per_meter > 100 * 10.0 / 100   # not Drake's 10 N/m (a 25 m arrow)


def test_station_visualization_without_the_half_space_warning(caplog):
    """The station's Meshcat: Drake's visualization with the scaled contact arrows, and
    no "Meshcat does not display HalfSpace geometry" warning for the ground."""
    import logging

    from pydrake.lcm import DrakeLcm
    from pydrake.multibody.meshcat import ContactVisualizer
    from pydrake.visualization import VisualizationConfig

    from hid_drake.systems.balance_visualizer import add_station_visualization
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=1e-3)
    plant.RegisterCollisionGeometry(plant.world_body(), RigidTransform(), HalfSpace(),
                                    "ground", CoulombFriction(1.0, 1.0))
    body = plant.AddRigidBody("box", SpatialInertia.SolidBoxWithMass(3.0, L, W, H))
    plant.RegisterCollisionGeometry(body, RigidTransform(), Sphere(R), "s",
                                    CoulombFriction(1.0, 1.0))
    plant.Finalize()
    meshcat = Meshcat()
    with caplog.at_level(logging.WARNING, logger="drake"):
        add_station_visualization(builder, plant, scene_graph, meshcat, VisualizationConfig(),
                                  DrakeLcm("memq://null"))
        diagram = builder.Build()
        context = diagram.CreateDefaultContext()
        diagram.ForcedPublish(context)
    assert not [r for r in caplog.records if "HalfSpace" in r.getMessage()]
    visualizers = [s for s in diagram.GetSystems() if isinstance(s, ContactVisualizer)]
    assert len(visualizers) == 1      # ours: Drake's own (publish_contacts) is replaced
