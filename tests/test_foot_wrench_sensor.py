"""FootWrenchSensor: sole-frame ground-reaction wrenches and CoPs (Fig. 4's measured CoP)."""

from dataclasses import dataclass

import numpy as np
import pytest
from pydrake.geometry import (AddCompliantHydroelasticProperties, AddContactMaterial,
                              AddRigidHydroelasticProperties, Box, HalfSpace,
                              ProximityProperties, Sphere)
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.plant import (AddMultibodyPlantSceneGraph, ContactModel,
                                     CoulombFriction, MultibodyPlant)
from pydrake.multibody.tree import FixedOffsetFrame, SpatialInertia, UnitInertia
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from hid_drake import _core
from hid_drake.systems.foot_wrench_sensor import FootWrenchSensor, center_of_pressure

G = 9.81
L, W, H, R = 0.25, 0.09, 0.05, 0.005  # sole rectangle, box height, corner sphere radius


@dataclass(frozen=True)
class Contact:  # duck-types hid_drake.robots.ContactSpec
    name: str
    frame: str
    support_polygon: np.ndarray


POLY = np.array([[L / 2, W / 2], [-L / 2, W / 2], [-L / 2, -W / 2], [L / 2, -W / 2]])


def _add_foot(plant, name, mass, extra_mass=0.0, extra_offset=(0.0, 0.0), hydro=False):
    """A box 'foot' with 4 corner spheres; the sole frame is on a separate welded link
    (as in the URDF), origin at the sole centre on the sole plane; an optional point mass
    welded at (x, y) in the box frame shifts the CoM."""
    box = plant.AddRigidBody(f"{name}_box", SpatialInertia.SolidBoxWithMass(mass, L, W, H))
    fr = CoulombFriction(1.0, 1.0)
    if hydro:
        props = ProximityProperties()
        AddContactMaterial(dissipation=1.0, friction=fr, properties=props)
        AddCompliantHydroelasticProperties(resolution_hint=0.02, hydroelastic_modulus=1e7,
                                           properties=props)
        plant.RegisterCollisionGeometry(box, RigidTransform(), Box(L, W, H),
                                        f"{name}_hydro", props)
        sole_z = -H / 2
    else:
        for sx in (-1, 1):
            for sy in (-1, 1):
                plant.RegisterCollisionGeometry(
                    box, RigidTransform([sx * L / 2, sy * W / 2, -H / 2]), Sphere(R),
                    f"{name}_corner_{sx}_{sy}", fr)
        sole_z = -H / 2 - R
    sole = plant.AddRigidBody(f"{name}_sole_link",
                              SpatialInertia(1e-3, np.zeros(3), UnitInertia(1e-4, 1e-4, 1e-4)))
    plant.WeldFrames(box.body_frame(), sole.body_frame(), RigidTransform([0, 0, sole_z]))
    plant.AddFrame(FixedOffsetFrame(f"{name}_sole", sole.body_frame(), RigidTransform()))
    if extra_mass:
        extra = plant.AddRigidBody(
            f"{name}_extra", SpatialInertia(extra_mass, np.zeros(3),
                                            UnitInertia(1e-4, 1e-4, 1e-4)))
        plant.WeldFrames(box.body_frame(), extra.body_frame(),
                         RigidTransform([extra_offset[0], extra_offset[1], 0.0]))
    return box, sole


def _scene(extra_mass=0.0, extra_offset=(0.0, 0.0), yaw=0.0, hydro=False):
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlantSceneGraph(builder, time_step=1e-3)
    plant.set_contact_model(ContactModel.kHydroelasticWithFallback)
    ground = ProximityProperties()
    AddContactMaterial(friction=CoulombFriction(1.0, 1.0), properties=ground)
    if hydro:
        AddRigidHydroelasticProperties(properties=ground)
    plant.RegisterCollisionGeometry(plant.world_body(), RigidTransform(), HalfSpace(),
                                    "ground", ground)
    left, _ = _add_foot(plant, "left", 4.0, extra_mass, extra_offset, hydro)
    right, _ = _add_foot(plant, "right", 2.0, hydro=hydro)
    plant.Finalize()
    contacts = [Contact("left_foot", "left_sole", POLY), Contact("right_foot", "right_sole", POLY)]
    sensor = builder.AddSystem(FootWrenchSensor(plant, contacts))
    builder.Connect(plant.get_contact_results_output_port(),
                    sensor.GetInputPort("contact_results"))
    builder.Connect(plant.get_state_output_port(), sensor.GetInputPort("plant_state"))
    diagram = builder.Build()
    sim = Simulator(diagram)
    pc = plant.GetMyMutableContextFromRoot(sim.get_mutable_context())
    z0 = H / 2 + (0.0 if hydro else R)
    plant.SetFreeBodyPose(pc, left, RigidTransform(RollPitchYaw(0, 0, yaw), [0.3, 0.2, z0]))
    plant.SetFreeBodyPose(pc, right, RigidTransform([0.0, -0.5, 1.0]))  # in the air
    return sim, plant, sensor, left


def _read(sim, sensor):
    ctx = sensor.GetMyContextFromRoot(sim.get_context())
    return (sensor.GetOutputPort("foot_wrenches").Eval(ctx),
            sensor.GetOutputPort("centers_of_pressure").Eval(ctx),
            sensor.GetOutputPort("foot_normal_forces").Eval(ctx))


def test_point_contact_box_weight_and_centered_cop():
    sim, plant, sensor, _ = _scene(yaw=0.5)
    sim.AdvanceTo(0.3)
    # Drake 1.51 discrete SAP + point contact reports point pairs, not hydroelastic.
    results = plant.get_contact_results_output_port().Eval(
        plant.GetMyContextFromRoot(sim.get_context()))
    assert results.num_point_pair_contacts() == 4
    assert results.num_hydroelastic_contacts() == 0
    wrenches, cops, fz = _read(sim, sensor)
    m_left = 4.0 + 1e-3  # box + sole link
    np.testing.assert_allclose(fz[0], m_left * G, rtol=1e-4)
    np.testing.assert_allclose(wrenches[2], m_left * G, rtol=1e-4)
    np.testing.assert_allclose(wrenches[0:2], 0.0, atol=1e-6)  # no friction at rest
    np.testing.assert_allclose(wrenches[5], 0.0, atol=1e-6)
    np.testing.assert_allclose(cops[0:2], [0.0, 0.0], atol=1e-5)
    # the right foot is in the air: zero wrench, NaN CoP
    np.testing.assert_array_equal(wrenches[6:], np.zeros(6))
    assert fz[1] == 0.0
    assert np.all(np.isnan(cops[2:]))


def test_offset_mass_moves_cop_to_predicted_point():
    m_box, m_extra, offset = 4.0, 2.0, (0.09, 0.03)
    sim, plant, sensor, _ = _scene(m_extra, offset, yaw=-0.7)
    sim.AdvanceTo(0.3)
    wrenches, cops, fz = _read(sim, sensor)
    m_total = m_box + m_extra + 1e-3
    predicted = np.array(offset) * m_extra / m_total  # CoM projection, sole frame
    np.testing.assert_allclose(fz[0], m_total * G, rtol=1e-4)
    np.testing.assert_allclose(cops[0:2], predicted, atol=1e-5)
    # moments about the sole origin: m_x = y f_z, m_y = -x f_z
    np.testing.assert_allclose(wrenches[3:5], [predicted[1] * fz[0], -predicted[0] * fz[0]],
                               rtol=1e-3)


def test_hydroelastic_contact_also_supported():
    m_box, m_extra, offset = 4.0, 2.0, (-0.06, 0.02)
    sim, plant, sensor, _ = _scene(m_extra, offset, yaw=0.3, hydro=True)
    sim.AdvanceTo(0.3)
    results = plant.get_contact_results_output_port().Eval(
        plant.GetMyContextFromRoot(sim.get_context()))
    assert results.num_hydroelastic_contacts() == 1
    _, cops, fz = _read(sim, sensor)
    m_total = m_box + m_extra + 1e-3
    np.testing.assert_allclose(fz[0], m_total * G, rtol=1e-3)
    np.testing.assert_allclose(cops[0:2], np.array(offset) * m_extra / m_total, atol=1e-4)


def test_center_of_pressure_function():
    # two vertical forces on the sole plane: 30 N at (0.1, 0.02), 10 N at (-0.1, -0.02)
    pts = np.array([[0.1, 0.02, 0.0], [-0.1, -0.02, 0.0]])
    fs = np.array([[0.0, 0.0, 30.0], [0.0, 0.0, 10.0]])
    m = sum(np.cross(p, f) for p, f in zip(pts, fs))
    cop = center_of_pressure(np.concatenate([fs.sum(axis=0), m]))
    np.testing.assert_allclose(cop, [0.05, 0.01])
    assert np.all(np.isnan(center_of_pressure(np.array([0, 0, 0.5, 0.1, 0, 0]))))
    assert np.all(np.isnan(center_of_pressure(np.array([0, 0, -20.0, 0, 0, 0]))))


def test_validation():
    plant = MultibodyPlant(1e-3)
    plant.AddRigidBody("b", SpatialInertia.SolidBoxWithMass(1.0, 0.1, 0.1, 0.1))
    plant.Finalize()
    with pytest.raises(ValueError, match="no unique frame"):
        FootWrenchSensor(plant, [Contact("f", "nope", POLY)])
    with pytest.raises(ValueError, match="at least one"):
        FootWrenchSensor(plant, [])
    with pytest.raises(ValueError, match="duplicate"):
        FootWrenchSensor(plant, [Contact("f", "b", POLY), Contact("f", "b", POLY)])
    with pytest.raises(ValueError, match="share body"):
        FootWrenchSensor(plant, [Contact("f", "b", POLY), Contact("g", "b", POLY)])
    with pytest.raises(ValueError, match="min_normal_force"):
        FootWrenchSensor(plant, [Contact("f", "b", POLY)], min_normal_force=0.0)
    s = FootWrenchSensor(plant, [Contact("f", "b", POLY)])
    for name in ("foot_wrenches", "centers_of_pressure", "foot_normal_forces"):
        assert s.HasOutputPort(name)
    for name in ("contact_results", "plant_state"):
        assert s.HasInputPort(name)


def test_sole_wrench_sums_against_numpy_on_rotated_soles():
    """The core's sums and change of frame against numpy: random forces, points, moments,
    three soles with random rotations; the wrench is about each sole origin, in its frame."""
    rng = np.random.default_rng(4)
    k, c = 9, 3
    owner = rng.integers(0, c, k).astype(np.int32)
    forces, points, moments = rng.normal(size=(k, 3)), rng.normal(size=(k, 3)), rng.normal(size=(k, 3))
    rotations = np.array([RotationMatrix(RollPitchYaw(rng.uniform(-3, 3, 3))).matrix() for _ in range(c)])
    origins = rng.normal(size=(c, 3))
    out = np.empty(6 * c)
    _core.sole_wrenches(owner, forces, points, moments, rotations, origins, out)
    for s in range(c):
        mine = owner == s
        f = forces[mine].sum(axis=0)
        m = (np.cross(points[mine] - origins[s], forces[mine]) + moments[mine]).sum(axis=0)
        np.testing.assert_allclose(out[6 * s:6 * s + 6], np.r_[rotations[s].T @ f, rotations[s].T @ m],
                                   rtol=1e-13, atol=1e-13)
    owner[0] = c
    with pytest.raises(ValueError, match="owner"):
        _core.sole_wrenches(owner, forces, points, moments, rotations, origins, out)
    with pytest.raises(ValueError, match="out"):
        _core.sole_wrenches(owner[:0], forces[:0], points[:0], moments[:0], rotations, origins, np.empty(5))
