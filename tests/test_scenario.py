"""The typed scenario: its tagged unions in YAML, loading on top of defaults, the one
override mechanism (`set_field`, the command line's flags and ``--set``), the migration
errors of older keys, ``--robot`` on every command that builds a robot, and the scenario
each run folder's manifest records."""

import copy
import json
import pickle
import re

import pytest
from pydrake.common.yaml import yaml_dump_typed

from hid_drake import cli
from hid_drake.cli import build_parser, main
from hid_drake.cli.common import UserError
from hid_drake.cli.lcm_options import scenario_for_lcm_command
from hid_drake.diagrams.overrides import set_field
from hid_drake.diagrams.scenario import (IDEAL_LOOP, ControllerScenario, DisturbancesScenario,
                                         EnvironmentScenario, ExperimentScenario,
                                         GroundTruthEstimator, HydraulicActuation,
                                         IdealActuation, IdealSensors, LegKinematicsEstimator,
                                         PaperEstimator, PushScenario, RealisticSensors,
                                         RobotScenario, Scenario, load_scenario, scenario_file)
from hid_drake.experiments.outputs import latest_run_folder, read_manifest
from hid_drake.resources import diagrams_dir
from hid_drake.yaml_config import ConfigError


# ----------------------------------------------------------------- the YAML form


@pytest.mark.parametrize("name", sorted(p.stem for p in diagrams_dir().glob("*.yaml")))
def test_every_shipped_scenario_loads_and_reads_back_the_same(name):
    scenario = load_scenario(scenario_file(name))
    assert load_scenario(data=yaml_dump_typed(scenario)) == scenario


def test_a_tag_chooses_the_variant_and_its_parameters():
    text = ("actuation: !IdealActuation {}\n"
            "estimator: !PaperEstimator {velocity_decay_time_constant: 0.8}\n"
            "sensors: !IdealSensors {sample_period: 0.002, imu_position_in_body: [0.1, 0, 0]}\n")
    scenario = load_scenario(data=text)
    assert scenario == Scenario(actuation=IdealActuation(),
                                estimator=PaperEstimator(velocity_decay_time_constant=0.8),
                                sensors=IdealSensors(sample_period=0.002,
                                                     imu_position_in_body=[0.1, 0.0, 0.0]))
    assert scenario.effective_estimator_config().kind == "paper"
    sensors = scenario.effective_sensor_config()
    assert sensors.sample_period == 0.002 and sensors.imu.position_in_body == [0.1, 0.0, 0.0]
    assert sensors.imu.angular_velocity_noise_std == 0.0 and sensors.joint_encoders.position_noise_std == 0.0
    # the dump names every variant but the default one by its tag, and reads back the same
    dumped = yaml_dump_typed(scenario)
    assert "!IdealActuation" in dumped and "!PaperEstimator" in dumped and "!IdealSensors" in dumped
    assert load_scenario(data=dumped) == scenario


def test_an_untagged_mapping_is_the_default_variant_with_those_parameters():
    scenario = load_scenario(data="actuation: {substeps: 2}\nsensors: {seed: 5}\n"
                                  "estimator: {contact_force_on: 45.0}\n")
    assert scenario.actuation == HydraulicActuation(substeps=2)
    assert isinstance(scenario.sensors, RealisticSensors) and scenario.sensors.seed == 5
    assert scenario.estimator == LegKinematicsEstimator(contact_force_on=45.0)
    assert "!" not in yaml_dump_typed(Scenario())   # all defaults: no tag needed


def test_loading_on_top_of_defaults_keeps_what_the_yaml_leaves_out():
    defaults = Scenario(experiment=ExperimentScenario(duration=2.5),
                        environment=EnvironmentScenario(friction=0.6), actuation=IdealActuation(),
                        disturbances=DisturbancesScenario(pushes=[PushScenario(force=40.0)]))
    before = copy.deepcopy(defaults)
    scenario = load_scenario(data="environment: {friction: 0.9}\nestimator: !GroundTruthEstimator {}\n",
                             defaults=defaults)
    assert (scenario.experiment.duration, scenario.environment.friction) == (2.5, 0.9)
    assert scenario.actuation == IdealActuation() and scenario.estimator == GroundTruthEstimator()
    assert scenario.disturbances.pushes == [PushScenario(force=40.0)]
    assert defaults == before   # not changed
    # a tag of another variant starts from that variant's defaults
    hydraulic = load_scenario(data="actuation: !HydraulicActuation {}\n", defaults=defaults)
    assert hydraulic.actuation == HydraulicActuation()


def test_each_scenario_owns_its_variants():
    a, b = Scenario(**IDEAL_LOOP), Scenario(**IDEAL_LOOP)
    a.sensors.sample_period = 0.005
    assert b.sensors.sample_period == 1e-3 and IDEAL_LOOP["sensors"].sample_period == 1e-3
    assert pickle.loads(pickle.dumps(a)) == a


@pytest.mark.parametrize("text,expected", [
    ("actuation: hydraulic\n", ":1: actuation: a choice is a tagged mapping now, e.g. "
                               "'actuation: !HydraulicActuation {}'"),
    ("experiment: {duration: 1.0}\nestimator: paper\n", ":2: estimator: a choice is a tagged mapping now, e.g. "
                                          "'estimator: !PaperEstimator {}'"),
    ("sensors: !IdealSensor {}\n", ":1: sensors: unknown tag '!IdealSensor'; did you mean "
                                   "'!IdealSensors'?"),
    ("actuator_config: {hydraulics: x.yaml}\n", ":1: unknown key 'actuator_config' (the hydraulics' "
                                                "parameters are now those of actuation: "
                                                "!HydraulicActuation"),
    ("sensor_config: {seed: 3}\n", ":1: unknown key 'sensor_config' (the sensors' parameters are "
                                   "now those of sensors: !RealisticSensors"),
    ("\nestimator_config: {contact_force_on: 50}\n", ":2: unknown key 'estimator_config' (the "
                                                     "estimator's parameters are now those of "
                                                     "estimator: !LegKinematicsEstimator"),
    ("model_mass_scale: 0.9\n", ":1: unknown key 'model_mass_scale' (the controller model's mass "
                                "scale is now model_error.mass_scale)"),
    ("estimator: !PaperEstimator {kind: leg_kinematics}\n", "PaperEstimator is kind 'paper'"),
    ("sensors: !IdealSensors {imu_position_in_body: [1, 2]}\n", "imu.position_in_body must be 3"),
    ("sensors: !IdealSensors {sample_perod: 0.1}\n", ":1: unknown key 'sample_perod' in sensors; "
                                                     "did you mean 'sample_period'?"),
    ("experiment: {duration: 1}\nactuation: !HydraulicActuation {substeps: 0}\n",
     "substeps must be a positive integer"),
    ("plant: {penetration_alowance: 0.002}\n", ":1: unknown key 'penetration_alowance' in "
                                               "plant; did you mean 'penetration_allowance'?"),
    ("experiment:\n  simulator:\n    accuracy: abc\n", ":3: experiment.simulator.accuracy: expected "
                                                      "a number"),
    ("time_step: 0.001\n", ":1: unknown key 'time_step' (the plant's time step is now "
                           "plant.time_step)"),
    # the flat keys of the scenario before its sections
    ("duration: 2.0\n", ":1: unknown key 'duration' (now experiment.duration)"),
    ("actuation: !IdealActuation {}\npushes: []\n", ":2: unknown key 'pushes' (now disturbances.pushes)"),
    ("plant_config: {time_step: 0.002}\n", ":1: unknown key 'plant_config' (now plant)"),
    ("control_period: 0.002\n", ":1: unknown key 'control_period' (now controller.period)"),
    ("robot: mini_biped\n", ":1: robot: expected a mapping of keys, got 'mini_biped' (now robot.name)"),
    ("controller: baseline\n", ":1: controller: expected a mapping of keys, got 'baseline' "
                               "(now controller.name)"),
    ("hardware: true\n", ":1: hardware: expected a mapping of keys, got 'true' (now hardware.enabled)"),
    ("environment: {frition: 0.5}\n", ":1: unknown key 'frition' in environment; did you mean "
                                      "'friction'?"),
])
def test_scenario_errors_are_one_line_naming_the_file_line_and_the_new_key(tmp_path, text, expected):
    path = tmp_path / "old.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError) as error:
        load_scenario(path)
    message = str(error.value)
    assert message.startswith(str(path)) and expected in message and "\n" not in message


# ----------------------------------------------------------------- overrides


def test_set_field_takes_a_choice_by_its_kind_and_keeps_a_variant_already_chosen():
    scenario = Scenario(actuation=HydraulicActuation(substeps=2))
    assert set_field(scenario, "actuation", "hydraulic") == HydraulicActuation(substeps=2)
    set_field(scenario, "actuation.substeps", "3")
    assert scenario.actuation.substeps == 3
    set_field(scenario, "actuation", "ideal")
    assert scenario.actuation == IdealActuation()
    set_field(scenario, "estimator", "paper")
    set_field(scenario, "estimator.contact_force_on", "55")
    assert scenario.estimator == PaperEstimator(contact_force_on=55.0)
    set_field(scenario, "robot.packages.my_robot", "/tmp/my_robot")
    set_field(scenario, "model_error.link_mass_scales.l_thigh", "1.2")
    set_field(scenario, "plant.time_step", "0.0005")
    assert scenario.robot.packages == {"my_robot": "/tmp/my_robot"}
    assert scenario.plant.time_step == 0.0005
    assert scenario.model_error.link_mass_scales == {"l_thigh": 1.2}
    scenario.validate()


@pytest.mark.parametrize("path,text,expected", [
    ("actuation", "pneumatic", "no variant 'pneumatic'; valid: hydraulic, ideal"),
    ("estimator", "papr", "did you mean 'paper'?"),
    ("sensor_config.seed", "3", "now those of sensors: !RealisticSensors"),
    ("model_mass_scale", "0.9", "now model_error.mass_scale"),
    ("actuation.substep", "2", "did you mean 'substeps'?"),
    # the flat keys of the scenario before its sections name their new key
    ("duration", "2", "duration: scenario has no field 'duration' (now experiment.duration)"),
    ("pushes.0.force", "80", "now disturbances.pushes"),
    ("plant_config.time_step", "0.002", "now plant"),
    ("robot", "mini_biped", "robot: scenario.robot is a section (now robot.name)"),
    ("hardware", "true", "hardware: scenario.hardware is a section (now hardware.enabled)"),
    ("experiment.durration", "2", "did you mean 'duration'?"),
])
def test_set_field_errors_name_the_field(path, text, expected):
    with pytest.raises(ValueError, match=re.escape(expected)):
        set_field(Scenario(), path, text)


def test_the_flags_are_overrides_through_set_field():
    """balance's flags and --set end in the same fields as set_field on the default."""
    parser = build_parser()
    args = parser.parse_args(["balance", "--no-meshcat", "--duration", "2.5", "--push-force", "80",
                              "--actuation", "ideal", "--set", "environment.friction=0.6",
                              "--set", "sensors=ideal", "--set", "disturbances.pushes.0.direction_deg=90"])
    scenario = args.scenario_of(args)
    expected = Scenario(disturbances=DisturbancesScenario(
        pushes=[PushScenario(start_time=1.0, duration=0.1, force=100.0)]))
    for path, text in (("experiment.duration", "2.5"), ("disturbances.pushes.0.force", "80"),
                       ("actuation", "ideal"), ("environment.friction", "0.6"), ("sensors", "ideal"),
                       ("disturbances.pushes.0.direction_deg", "90"), ("experiment.meshcat", "false")):
        set_field(expected, path, text)
    assert scenario == expected
    args = parser.parse_args(["balance", "--set", "environment.frction=0.6"])
    with pytest.raises(UserError, match=r"--set environment.frction=0.6: .*did you mean 'friction'\?"):
        args.scenario_of(args)


# ----------------------------------------------------------------- --robot everywhere


ROBOT_COMMANDS = [
    ["balance", "--ideal-loop", "--no-meshcat"],
    ["balance", "--scene", "block", "--ideal-loop", "--no-meshcat"],   # the scenes
    ["track", "--ideal-loop", "--no-meshcat"],
    ["step", "--ideal-loop", "--no-meshcat"],
    ["envelope", "--ideal-loop"],
    ["compare", "--ideal-loop"],
    ["model-error", "--ideal-loop"],
    ["lcm-loopback", "--actuation", "ideal", "--no-meshcat"],
]


@pytest.mark.parametrize("argv", ROBOT_COMMANDS, ids=lambda argv: " ".join(argv[:3]))
def test_robot_on_every_command_that_builds_a_robot(argv):
    parser = build_parser()
    args = parser.parse_args(argv + ["--robot", "mini_biped"])
    assert args.scenario_of(args).robot.name == "mini_biped"
    args = parser.parse_args(argv + ["--robot", "mini_bipd"])
    with pytest.raises(UserError, match="--robot mini_bipd: .*did you mean 'mini_biped'"):
        args.scenario_of(args)


@pytest.mark.parametrize("command", ["hardware", "robot-sim"])
def test_robot_on_the_lcm_commands(command):
    args = build_parser().parse_args([command, "--robot", "mini_biped", "--lcm-url", "memq://robot"])
    assert scenario_for_lcm_command(args).robot.name == "mini_biped"


def test_robot_on_sweep(tmp_path, monkeypatch):
    """The sweep's base scenario gets --robot (its trials are copies of it)."""
    from hid_drake.experiments import sweep

    seen = {}

    def grid_trials(base, assignments):
        seen["robot"] = base.robot.name
        raise ValueError("stop here")
    monkeypatch.setattr(sweep, "grid_trials", grid_trials)
    code = main(["sweep", "--robot", "mini_biped", "--set", "environment.friction=0.5,0.9",
                 "--output-dir", str(tmp_path)])
    assert code == 2 and seen == {"robot": "mini_biped"}


# ----------------------------------------------------------------- the manifest's scenario


def _independent_scenarios():
    """Each command's scenario, built here from the experiment functions' own keywords."""
    from hid_drake.experiments.compare import comparison_cases
    from hid_drake.experiments.envelope import EnvelopeSettings, push_scenario
    from hid_drake.experiments.model_error import model_error_scenarios
    from hid_drake.experiments.stepping import stepping_scenario
    from hid_drake.experiments.tracking import tracking_scenario
    mini = {"robot": RobotScenario(name="mini_biped"), **IDEAL_LOOP}
    return {
        "track": (["--no-meshcat", "--motion", "forward_vertical"],
                  tracking_scenario("forward_vertical", ideal_loop=True,
                                    controller=ControllerScenario(hierarchy="table3_tracking"),
                                    overrides=[("robot.name", "mini_biped")])),
        "step": (["--no-meshcat", "--steps", "2"],
                 stepping_scenario(2, robot=RobotScenario(name="mini_biped", crouch=0.0), **IDEAL_LOOP)),
        "envelope": ([], push_scenario("hid", 0.0, 400.0, EnvelopeSettings(), **mini)),
        "compare": ([], comparison_cases(False, "table3_tracking", True,
                                         [("robot.name", "mini_biped")])[0].scenario),
        "model-error": ([], model_error_scenarios(controller=ControllerScenario(name="hid"),
                                                  ideal_loop=True, **mini)["model_error"]),
    }


@pytest.mark.parametrize("command", ["track", "step", "envelope", "compare", "model-error"])
def test_the_manifest_records_the_scenario_the_command_runs(command, tmp_path, monkeypatch):
    """The run folder's manifest.json has the scenario as YAML; it reads back as the scenario
    the experiment builds (the command's run itself is replaced: no simulation here)."""
    module = {c.__name__.rsplit(".", 1)[-1]: c for c in cli.command_modules()}[command.replace("-", "_")]
    monkeypatch.setattr(module, "run", lambda args: 0)
    flags, expected = _independent_scenarios()[command]
    argv = [command, "--ideal-loop", "--robot", "mini_biped", "--output-dir", str(tmp_path), *flags]
    assert main(argv) == 0
    manifest = read_manifest(latest_run_folder(tmp_path, command))
    assert manifest["scenario_yaml"] is not None
    assert load_scenario(data=manifest["scenario_yaml"]) == expected
    assert json.loads(json.dumps(manifest["options"]))["robot"] == "mini_biped"


def test_the_readmes_scenario_and_hierarchy_examples_load():
    """The YAML examples of the README's scenario section are what the loaders read."""
    import re

    from pathlib import Path

    from hid_drake.hierarchy import Hierarchy
    readme = (Path(__file__).resolve().parent.parent / "README.md").read_text()
    blocks = re.findall(r"```yaml\n(.*?)```", readme, re.S)
    scenario = [b for b in blocks if b.startswith("actuation:")]
    hierarchy = [b for b in blocks if b.startswith("name: mine\nlevels:")]
    assert len(scenario) == 1 and len(hierarchy) == 1
    loaded = load_scenario(data=scenario[0])
    assert loaded.estimator == PaperEstimator(velocity_decay_time_constant=0.8)
    assert loaded.sensors.seed == 3 and loaded.model_error.mass_scale == 0.9
    tasks = Hierarchy.from_yaml(data=hierarchy[0]).task_names()
    assert tasks == ["newton_euler", "torque_limits", "contact_constraint", "friction_cone",
                     "momentum", "posture"]


class _Reached(Exception):
    """Raised where a command would start simulating (the test has what it needs)."""


@pytest.fixture
def capture_at(monkeypatch):
    """``capture_at("module.function")``: that function (where a command starts
    simulating) replaced by one that records the scenario it is given and raises
    `_Reached`; returns the list of the scenarios recorded."""
    import importlib

    def capture_at(target: str) -> list:
        module, name = target.rsplit(".", 1)
        simulated = []

        def capture(scenario, *args, **kwargs):
            simulated.append(scenario)
            raise _Reached
        monkeypatch.setattr(importlib.import_module(module), name, capture)
        return simulated
    return capture_at


@pytest.mark.parametrize("command,target,flags", [
    ("track", "hid_drake.experiments.tracking.run_balance", ["--no-meshcat"]),
    ("step", "hid_drake.experiments.stepping.build_simulation", ["--no-meshcat", "--steps", "2"]),
    ("envelope", "hid_drake.experiments.balance.run_balance", ["--engine", "process-pool",
                                                               "--workers", "1", "--quiet"]),
    ("compare", "hid_drake.experiments.balance.run_balance", ["--quiet"]),
    ("model-error", "hid_drake.experiments.model_error.run_balance", []),
])
def test_the_overrides_reach_the_scenario_that_is_simulated(command, target, flags, tmp_path,
                                                            capture_at):
    """--robot and --set on an experiment command: the scenario its experiment hands to the
    simulation has them, and it is the one the manifest recorded."""
    simulated = capture_at(target)
    argv = [command, "--ideal-loop", "--robot", "mini_biped", "--set", "environment.friction=0.55",
            "--set", "sensors.sample_period=0.002", "--output-dir", str(tmp_path), *flags]
    with pytest.raises(_Reached):
        main(argv)
    scenario, = simulated
    assert scenario.robot.name == "mini_biped" and scenario.environment.friction == 0.55
    assert scenario.sensors == IdealSensors(sample_period=0.002)
    manifest = read_manifest(latest_run_folder(tmp_path, command))
    recorded = load_scenario(data=manifest["scenario_yaml"])
    if command == "model-error":   # (the manifest's is the run with the error; the first has none)
        recorded.model_error = scenario.model_error
    assert recorded == scenario
    assert manifest["exit_meaning"].startswith("crashed: _Reached")


# ----------------------------------------------------------------- --push-body


@pytest.mark.parametrize("command,target,flags", [
    ("balance", "hid_drake.diagrams.simulation.build_simulation", ["--no-meshcat", "--quiet"]),
    ("model-error", "hid_drake.experiments.model_error.run_balance", ["--short"]),
    ("envelope", "hid_drake.experiments.balance.run_balance", ["--engine", "process-pool",
                                                               "--workers", "1", "--quiet"]),
])
def test_push_body_on_every_command_with_a_push(command, target, flags, tmp_path, capture_at,
                                                capsys):
    """--push-body is the override disturbances.pushes.0.body (set_field) on every command
    with a push: the scenario handed to the simulation pushes that link, as the manifest
    records; a link the robot does not have is one line naming the closest, before
    anything is built."""
    simulated = capture_at(target)
    argv = [command, "--ideal-loop", "--output-dir", str(tmp_path), *flags]
    with pytest.raises(_Reached):
        main(argv + ["--push-body", "l_thigh"])
    scenario, = simulated
    assert [p.body for p in scenario.disturbances.pushes] == ["l_thigh"]
    manifest = read_manifest(latest_run_folder(tmp_path, command))
    assert load_scenario(data=manifest["scenario_yaml"]).disturbances.pushes[0].body == "l_thigh"
    assert main(argv + ["--push-body", "l_thihg"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--push-body l_thihg: not a body of sarcos_lower_body; " \
                                    "did you mean 'l_thigh'?" in err
    assert len(simulated) == 1   # (nothing built for the bad link)
