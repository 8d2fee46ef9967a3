"""The station (the simulated robot behind the robot's ports), the controller Diagram and
the full chain (hid_drake.diagrams.station / controller / simulation).

Checked against independent references: port names and sizes against the plant and the
robot description; the station's readings against the plant's own kinematics; the
ideal-torque, true-state loop against the old wiring rebuilt here from its parts (plant,
push, controller; torques straight in, true state back); the estimator's logged errors
against Drake's kinematics of the logged states; the full chain (hydraulics, realistic
sensors, leg-kinematics estimator) against the balance criteria of the paper's
experiment (soles fixed, CoPs inside the soles, torques within the limits, every tick
solved). The pushes from 90, 180 and 270 deg are marked slow.
"""

import itertools

import numpy as np
import pytest
from balance_checks import check_full_chain_balances
from pydrake.geometry import Meshcat, MeshcatParams, MeshcatVisualizer
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.systems.analysis import ExtractSimulatorConfig, Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, VectorLogSink

from hid_drake.diagrams.controller import make_controller_stack, make_hid_controller
from hid_drake.diagrams.interface import STATION_INPUTS, STATION_SENSOR_OUTPUTS
from hid_drake.diagrams.scenario import (
    ACTUATIONS,
    ESTIMATORS,
    IDEAL_LOOP,
    SENSOR_KINDS,
    DisturbancesScenario,
    ExperimentScenario,
    IdealSensors,
    PushScenario,
    RobotScenario,
    Scenario,
    load_scenario,
)
from hid_drake.diagrams.simulation import build_simulation
from hid_drake.diagrams.station import make_station
from hid_drake.experiments.balance import make_simulator, run_balance, simulate, write_outputs
from hid_drake.experiments.log import BalanceLog
from hid_drake.robots import add_ground, add_robot, load_robot_description, standing_state
from hid_drake.systems.push_disturbance import PushDisturbance, push_from_direction

# Under pytest-xdist (--dist loadgroup) these tests stay on one worker: its module
# fixtures run the 100 N push once for all of them.
pytestmark = pytest.mark.xdist_group("test_station")


@pytest.fixture(scope="module")
def description():
    return load_robot_description("sarcos_lower_body")


def output_sizes(system) -> dict:
    return {system.get_output_port(i).get_name(): system.get_output_port(i).size()
            for i in range(system.num_output_ports())}


def input_sizes(system) -> dict:
    return {system.get_input_port(i).get_name(): system.get_input_port(i).size()
            for i in range(system.num_input_ports())}


# ------------------------------------------------------------------------ ports

@pytest.mark.parametrize("actuation", ["hydraulic", "ideal"])
def test_station_exports_exactly_the_robot_interface_and_true_ports(description, actuation):
    scenario = Scenario(actuation=ACTUATIONS[actuation](), experiment=ExperimentScenario(meshcat=False))
    station = make_station(scenario, description=description)
    plant = station.plant
    n = plant.num_actuators()
    c = len(description.contacts)
    assert station.get_name() == "station"
    assert n == 14 and c == 2
    assert input_sizes(station) == {STATION_INPUTS[actuation]: n}
    outputs = output_sizes(station)
    robot = {name: size for name, size in outputs.items() if not name.startswith("true_")}
    expected = {"joint_position": n, "joint_velocity": n, "imu": 10, "foot_wrenches": 6 * c}
    if actuation == "hydraulic":
        expected["load_cell_force"] = n
    assert robot == expected
    assert set(robot) <= set(STATION_SENSOR_OUTPUTS)
    nx = plant.num_positions() + plant.num_velocities()
    for name, size in {"true_state": nx, "true_foot_wrenches": 6 * c, "true_centers_of_pressure": 2 * c,
                       "true_joint_torque": n, "true_push_force": 3}.items():
        assert outputs[name] == size, name
    assert ("true_piston_force" in outputs) == (actuation == "hydraulic")


@pytest.mark.parametrize("actuation,estimator,sensors", list(itertools.product(
    ["hydraulic", "ideal"], ["leg_kinematics", "paper", "ground_truth"], ["realistic", "ideal"])))
def test_controller_inputs_are_station_outputs_of_the_same_name(description, actuation, estimator, sensors):
    scenario = Scenario(actuation=ACTUATIONS[actuation](), estimator=ESTIMATORS[estimator](),
                        sensors=SENSOR_KINDS[sensors](), experiment=ExperimentScenario(meshcat=False))
    station = make_station(scenario, description=description)
    stack = make_controller_stack(scenario, description)
    assert stack.diagram.get_name() == "controller"
    station_out = output_sizes(station)
    controller_in = input_sizes(stack.diagram)
    controller_out = output_sizes(stack.diagram)
    assert controller_in.pop("com_reference") == 9
    for name, size in controller_in.items():
        assert station_out.get(name) == size, name
    for name, size in input_sizes(station).items():
        assert controller_out.get(name) == size, name
    # ground truth reaches the controller only with the ground-truth estimator
    truth = {name for name in controller_in if name.startswith("true_")}
    assert truth == ({"true_state"} if estimator == "ground_truth" else set())
    systems = {s.get_name() for s in stack.diagram.GetSystems()}
    assert ("state_estimator" in systems) == (estimator != "ground_truth")
    assert ("joint_torque_controller" in systems) == (actuation == "hydraulic")
    assert "hid_controller" in systems
    assert stack.estimator is None or stack.estimator.config.kind == estimator


def test_station_readings_are_the_plants(description):
    """Ideal sensors, the robot standing, the chambers holding given torques: encoders,
    IMU orientation and specific force, load cells and the actuator's torque read what the
    plant's own kinematics and the set torques say."""
    scenario = Scenario(sensors=IdealSensors(), experiment=ExperimentScenario(meshcat=False))
    station = make_station(scenario, description=description)
    plant, diagram = station.plant, station
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    x = standing_state(plant, description)
    plant.SetPositionsAndVelocities(plant_context, x)
    torque = np.linspace(-20.0, 30.0, plant.num_actuators())
    station.actuator.set_joint_torque(station.actuator.GetMyMutableContextFromRoot(context), torque)
    diagram.GetInputPort("valve_command").FixValue(context, np.zeros(plant.num_actuators()))
    diagram.ExecuteInitializationEvents(context)
    joints = [plant.get_joint_actuator(i).joint() for i in plant.GetJointActuatorIndices()]
    out = {name: diagram.GetOutputPort(name).Eval(context) for name in output_sizes(diagram)}
    np.testing.assert_array_equal(out["joint_position"], [j.GetOnePosition(plant_context) for j in joints])
    np.testing.assert_array_equal(out["joint_velocity"], 0.0)
    np.testing.assert_array_equal(out["true_state"], x)
    pelvis = plant.GetBodyByName(description.floating_base_body)
    wxyz = plant.EvalBodyPoseInWorld(plant_context, pelvis).rotation().ToQuaternion().wxyz()
    np.testing.assert_allclose(np.abs(out["imu"][0:4] @ wxyz), 1.0, atol=1e-12)
    np.testing.assert_allclose(out["imu"][7:10], [0.0, 0.0, 9.81], atol=1e-12)  # at rest: +g up
    np.testing.assert_allclose(out["true_joint_torque"], torque, rtol=1e-12, atol=1e-9)  # at rest, no friction
    np.testing.assert_array_equal(out["load_cell_force"], out["true_piston_force"])
    lever_arm = station.actuator.parameters.lever_arm
    np.testing.assert_allclose(out["load_cell_force"] * lever_arm, torque, rtol=1e-12, atol=1e-9)


def test_hydraulic_actuation_needs_the_robots_hydraulics_file():
    scenario = Scenario(robot=RobotScenario(name="mini_biped"),
                        experiment=ExperimentScenario(meshcat=False))
    with pytest.raises(ValueError, match=r"mini_biped_hydraulics\.yaml does not exist.*--actuation ideal"):
        build_simulation(scenario)


# -------------------------------------------------------------------- scenario

def test_scenario_yaml_applies_drakes_configs(tmp_path, description):
    path = tmp_path / "scenario.yaml"
    path.write_text(
        "actuation: !IdealActuation {}\nestimator: !PaperEstimator {contact_force_on: 50.0}\n"
        "sensors: !IdealSensors {sample_period: 0.002}\n"
        "plant: {penetration_allowance: 0.002}\n"
        "experiment:\n"
        "  simulator: {integration_scheme: runge_kutta2, target_realtime_rate: 0.5}\n"
        "  visualization: {publish_period: 0.05}\n"
        "  duration: 0.01\n  meshcat: false\n")
    scenario = load_scenario(path)
    assert scenario.plant.penetration_allowance == 0.002
    default = MultibodyPlantConfig()
    assert scenario.plant.stiction_tolerance == default.stiction_tolerance   # left out: Drake's
    assert scenario.plant.discrete_contact_approximation == "sap"            # left out: ours
    assert scenario.experiment.visualization.publish_period == 0.05
    sensors = scenario.effective_sensor_config()
    assert sensors.sample_period == 0.002 and sensors.imu.angular_velocity_noise_std == 0.0  # ideal
    config = scenario.effective_estimator_config()
    assert config.kind == "paper" and config.contact_force_on == 50.0
    assert config.joint_velocity_filter_time_constant == 0.0   # ideal sensors: true velocities
    sim = build_simulation(scenario)
    assert sim.plant.get_discrete_contact_approximation().name == "kSap"
    applied = ExtractSimulatorConfig(make_simulator(sim))
    assert applied.integration_scheme == "runge_kutta2" and applied.target_realtime_rate == 0.5
    assert load_scenario(path) == scenario


def test_meshcat_visualization_is_applied_inside_the_station(description):
    params = MeshcatParams()
    params.host = "localhost"
    meshcat = Meshcat(params)
    scenario = Scenario(**IDEAL_LOOP, experiment=ExperimentScenario(duration=0.01))
    sim = build_simulation(scenario, meshcat=meshcat)
    inside = [s for s in sim.station.GetSystems() if isinstance(s, MeshcatVisualizer)]
    assert inside, "ApplyVisualizationConfig added no MeshcatVisualizer"
    headless = build_simulation(scenario)
    assert not [s for s in headless.station.GetSystems() if isinstance(s, MeshcatVisualizer)]
    simulate(sim)


# ------------------------------------------------------------ the ideal loop

def old_wiring_states(scenario: Scenario, description) -> tuple[np.ndarray, np.ndarray]:
    """The loop as build_simulation wired it before the station: the plant, the push, the
    controller fed with the true state, its torques straight into the plant; the logged
    true state (times, (T, nx))."""
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(MultibodyPlantConfig(time_step=1e-3, discrete_contact_approximation="sap"),
                                 builder)
    instance = add_robot(plant, description)
    friction = scenario.environment.friction
    add_ground(plant, static_friction=friction, dynamic_friction=friction)
    plant.Finalize()
    pushes = [push_from_direction(p.start_time, p.duration, p.force, p.direction_deg, p.height)
              for p in scenario.disturbances.pushes]
    push = builder.AddSystem(PushDisturbance(plant, "pelvis", pushes))
    builder.Connect(push.GetOutputPort("applied_spatial_force"), plant.get_applied_spatial_force_input_port())
    controller = builder.AddSystem(make_hid_controller(scenario, description))
    builder.Connect(plant.get_state_output_port(instance), controller.GetInputPort("estimated_state"))
    builder.Connect(controller.GetOutputPort("joint_torque_command"), plant.get_actuation_input_port(instance))
    x0 = standing_state(plant, description)
    scratch = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(scratch, x0)
    com = np.concatenate([plant.CalcCenterOfMassPositionInWorld(scratch, [instance]), np.zeros(6)])
    source = builder.AddSystem(ConstantVectorSource(com))
    builder.Connect(source.get_output_port(), controller.GetInputPort("com_reference"))
    log = builder.AddSystem(VectorLogSink(plant.num_multibody_states(), scenario.experiment.log_period))
    builder.Connect(plant.get_state_output_port(instance), log.get_input_port())
    simulator = Simulator(builder.Build())
    plant.SetPositionsAndVelocities(plant.GetMyMutableContextFromRoot(simulator.get_mutable_context()), x0)
    simulator.AdvanceTo(scenario.experiment.duration)
    data = log.FindLog(simulator.get_context())
    return data.sample_times(), data.data().T


def test_ideal_loop_equals_the_old_wiring(description):
    """actuation ideal, estimator ground_truth: the station and controller Diagrams give the
    trajectory of the old direct wiring (the sensors, the pass-through and the loggers beside
    it change nothing)."""
    scenario = Scenario(
        **IDEAL_LOOP, experiment=ExperimentScenario(duration=0.3, meshcat=False),
        disturbances=DisturbancesScenario(pushes=[PushScenario(start_time=0.1, duration=0.1,
                                                               force=100.0, direction_deg=30.0)]))
    t_old, x_old = old_wiring_states(scenario, description)
    sim = build_simulation(scenario)
    context = simulate(sim)
    log = sim.loggers["robot_state"].FindLog(context)
    np.testing.assert_array_equal(log.sample_times(), t_old)
    assert np.max(np.abs(x_old[-1] - x_old[0])) > 1e-3          # the push moved it
    np.testing.assert_allclose(log.data().T, x_old, rtol=0.0, atol=1e-12)


# ------------------------------------------------------------------ full chain

def full_chain_push(direction_deg: float):
    """The default scenario (hydraulics, realistic sensors, leg-kinematics estimator):
    100 N for 0.1 s at 0.3 s, judged 1.6 s after the push."""
    scenario = Scenario(
        experiment=ExperimentScenario(duration=2.0, meshcat=False),
        disturbances=DisturbancesScenario(pushes=[PushScenario(start_time=0.3, duration=0.1,
                                                               force=100.0, direction_deg=direction_deg)]))
    assert (scenario.actuation.kind, scenario.estimator.kind, scenario.sensors.kind) == ("hydraulic", "leg_kinematics", "realistic")
    return run_balance(scenario)


@pytest.fixture(scope="module")
def forward_push():
    return full_chain_push(0.0)


def test_full_chain_balances_a_forward_push(forward_push):
    check_full_chain_balances(forward_push)


@pytest.mark.slow
@pytest.mark.parametrize("direction_deg", [90.0, 180.0, 270.0])
def test_full_chain_balances_pushes_from_the_other_sides(direction_deg):
    check_full_chain_balances(full_chain_push(direction_deg))


def test_full_chain_summary_and_figures(forward_push, tmp_path):
    s, log = forward_push.summary, forward_push.log
    assert (s["actuation"], s["estimator"], s["sensors"]) == ("hydraulic", "leg_kinematics", "realistic")
    tracking = s["torque_tracking_rmse_nm"]
    assert list(tracking["per_joint"]) == list(log.joint_names) and len(log.joint_names) == 14
    error = log.joint_torque - log.joint_torque_command
    np.testing.assert_allclose(list(tracking["per_joint"].values()), np.sqrt(np.mean(error ** 2, axis=0)))
    assert tracking["max"] == max(tracking["per_joint"].values())
    # the torque loop tracks: for every joint the push loads (its command spans > 10 N m)
    # the RMS error is under 10 % of that span (cf. the 10 % amplitude criterion)
    span = np.ptp(log.joint_torque_command, axis=0)
    loaded = span > 10.0
    assert loaded.sum() >= 4
    assert np.all(np.sqrt(np.mean(error[:, loaded] ** 2, axis=0)) < 0.1 * span[loaded])
    assert 0.0 < s["estimator_velocity_rmse_mps"] < 5e-3   # the bound of the estimator's own noisy test
    paths = write_outputs(forward_push, tmp_path)
    names = {p.name for p in paths}
    assert {"fig2_torque_tracking.png", "estimator_error.png", "fig4.png", "summary.json", "log.npz"} <= names
    assert all(p.stat().st_size > 10_000 for p in paths if p.suffix == ".png")
    loaded = BalanceLog.load_npz(tmp_path / "log.npz")
    assert loaded.joint_names == log.joint_names
    for name in ("joint_torque", "joint_torque_command", "base_velocity_true", "base_velocity_estimated",
                 "base_orientation_error"):
        np.testing.assert_array_equal(getattr(loaded, name), getattr(log, name))


def test_estimator_errors_match_drakes_kinematics(forward_push, description):
    """The logged base velocities and orientation errors against Drake's own kinematics of
    the logged true and estimated states (each in its own plant: the simulated robot's and
    the controller's model), every 25th sample."""
    sim, log, context = forward_push.simulation, forward_push.log, forward_push.context
    states = {"true": sim.loggers["robot_state"].FindLog(context),
              "estimated": sim.loggers["estimated_state"].FindLog(context)}
    np.testing.assert_array_equal(states["true"].sample_times(), states["estimated"].sample_times())
    plants = {"true": sim.plant, "estimated": sim.controller.whole_body_model.plant}
    expected = {"true": log.base_velocity_true, "estimated": log.base_velocity_estimated}
    rotations = {}
    for key, plant in plants.items():
        plant_context = plant.CreateDefaultContext()
        pelvis = plant.GetBodyByName(description.floating_base_body)
        data = states[key].data().T
        rotations[key] = []
        for k in range(0, log.num_samples, 25):
            plant.SetPositionsAndVelocities(plant_context, data[k])
            v = plant.EvalBodySpatialVelocityInWorld(plant_context, pelvis).translational()
            np.testing.assert_allclose(expected[key][k], v, rtol=0.0, atol=1e-12)
            rotations[key].append(plant.EvalBodyPoseInWorld(plant_context, pelvis).rotation())
    angles = [R_est.multiply(R_true.inverse()).ToAngleAxis().angle()
              for R_est, R_true in zip(rotations["estimated"], rotations["true"])]
    np.testing.assert_allclose(log.base_orientation_error[::25], angles, rtol=0.0, atol=1e-7)
    assert 0.0 < max(angles) < np.radians(1.0)   # the AHRS-class IMU's noise and bias


def test_cli_runs_the_full_chain_by_default_and_flags_choose_the_loop():
    from hid_drake import cli
    from hid_drake.cli.scenario_options import scenario_from_args
    parser = cli.build_parser()
    default = scenario_from_args(parser.parse_args(["balance", "--no-meshcat"]))
    assert (default.actuation.kind, default.estimator.kind, default.sensors.kind) == ("hydraulic", "leg_kinematics", "realistic")
    chosen = scenario_from_args(parser.parse_args(
        ["balance", "--no-meshcat", "--actuation", "ideal", "--estimator", "ground_truth", "--sensors", "ideal"]))
    assert {k: getattr(chosen, k) for k in IDEAL_LOOP} == IDEAL_LOOP
