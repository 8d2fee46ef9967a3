"""The balance experiment of Sect. IV-B: stand, get pushed, recover.

`run_balance` builds the scenario's diagram (``hid_drake.diagrams.simulation``),
simulates it, and turns the loggers into a `BalanceLog` (ground-truth CoM,
centroidal momentum and sole poses are recomputed from the logged robot
state with the simulated plant's `WholeBodyModel`; the commanded and applied
torques and, with an estimator, its floating-base errors come along).
`write_outputs` writes the Fig. 4-style plots, the torque tracking (Fig. 2)
and estimator error plots, ``summary.json`` and the raw ``log.npz``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import EventStatus

from hid_drake.diagrams.scenario import Scenario
from hid_drake.diagrams.simulation import Simulation, build_simulation
from hid_drake.experiments.log import BalanceLog
from hid_drake.experiments.metrics import compute_balance_metrics, update_survival
from hid_drake.model import WholeBodyModel
from hid_drake.systems.push_disturbance import push_from_direction
from hid_drake.experiments.outputs import output_folder, write_summary


@dataclass
class BalanceRun:
    """The outcome of one run."""
    scenario: Scenario
    log: BalanceLog
    summary: dict
    wall_time_s: float
    simulation: Simulation
    context: object = None     # the root context at the end (the loggers' data live in it)


#: Seconds of wall-clock time between two calls of a `simulate` progress callback.
PROGRESS_PERIOD_S = 0.5


def fall_detector(sim: Simulation):
    """A `simulate` stop condition: returns "fallen" once a survival criterion of
    `compute_balance_metrics` has failed for good (the pelvis below
    ``min_pelvis_height_fraction`` of its initial height, or the CoM more than
    ``max_com_horizontal_deviation_m`` from the scenario's initial CoM reference,
    horizontally), else None. For constant CoM references (pushes); the ground
    truth is read from the simulated plant."""
    from hid_drake.experiments.metrics import SURVIVAL_CRITERIA
    plant = sim.plant
    base = plant.GetBodyByName(sim.description.floating_base_body)
    instance = base.model_instance()
    scratch = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(scratch, sim.initial_state)
    min_height = SURVIVAL_CRITERIA["min_pelvis_height_fraction"] * \
        base.EvalPoseInWorld(scratch).translation()[2]
    max_xy = SURVIVAL_CRITERIA["max_com_horizontal_deviation_m"]
    reference_xy = np.asarray(sim.com_reference[:2])

    def fallen(root_context) -> str | None:
        plant_context = plant.GetMyContextFromRoot(root_context)
        if base.EvalPoseInWorld(plant_context).translation()[2] < min_height:
            return "fallen"
        com = plant.CalcCenterOfMassPositionInWorld(plant_context, [instance])
        if np.linalg.norm(com[:2] - reference_xy) >= max_xy:
            return "fallen"
        return None

    return fallen


def make_simulator(sim: Simulation) -> Simulator:
    """A Simulator of ``sim.diagram`` with the scenario's ``experiment.simulator``
    (``ApplySimulatorConfig``) and `Simulation.set_initial_conditions` in its context
    (not yet initialized)."""
    simulator = Simulator(sim.diagram)
    ApplySimulatorConfig(sim.scenario.experiment.simulator, simulator)
    sim.set_initial_conditions(simulator.get_mutable_context())
    return simulator


def simulate(sim: Simulation, realtime_rate: float | None = None, record: bool = False,
             progress=None, stop: dict | None = None, stop_condition=None):
    """Run the diagram from the robot's standing state; returns the root context.

    The Simulator is `make_simulator`'s (the scenario's ``experiment.simulator``, the initial
    conditions of `Simulation.set_initial_conditions`); ``realtime_rate``, if given,
    overrides its target real-time rate.

    ``progress(simulated_time, duration, wall_time)`` is called from a
    Simulator monitor at most every `PROGRESS_PERIOD_S` of wall-clock time. The
    run ends early, keeping what was logged, on Ctrl-C (``KeyboardInterrupt``)
    or when the simulation itself fails (e.g. a push so large that the state or
    the QP data overflow): then ``stop`` (if given) receives ``reason``
    ("interrupted" or "simulation_failed"), ``time_s`` and ``message``.
    ``stop_condition(root_context)`` (e.g. `fall_detector`), checked every step,
    ends the run when it returns a reason (a string), which goes to ``stop``.
    """
    simulator = make_simulator(sim)
    context = simulator.get_mutable_context()
    sim.controller.profiler.clear()
    if realtime_rate is not None:
        simulator.set_target_realtime_rate(realtime_rate)
    if progress is not None or stop_condition is not None:
        start, last = time.perf_counter(), [time.perf_counter()]

        def monitor(root_context):
            now = time.perf_counter()
            if progress is not None and now - last[0] >= PROGRESS_PERIOD_S:
                last[0] = now
                progress(root_context.get_time(), sim.scenario.experiment.duration, now - start)
            if stop_condition is not None:
                reason = stop_condition(root_context)
                if reason:
                    if stop is not None:
                        stop.update(reason=reason, time_s=root_context.get_time(),
                                    message=f"stopped: {reason}")
                    return EventStatus.ReachedTermination(sim.diagram, reason)
            return EventStatus.Succeeded()

        simulator.set_monitor(monitor)
    if record and sim.visualizer is not None:
        sim.visualizer.start_recording()
    try:
        simulator.Initialize()
        simulator.AdvanceTo(sim.scenario.experiment.duration)
    except KeyboardInterrupt:
        if stop is not None:
            stop.update(reason="interrupted", time_s=context.get_time(), message="Ctrl-C")
    except (RuntimeError, ValueError) as e:
        if stop is None:
            raise
        first_sentence = str(e).strip().splitlines()[0].split(". ")[0].rstrip(".")
        stop.update(reason="simulation_failed", time_s=context.get_time(),
                    message=f"{type(e).__name__}: {first_sentence}")
    if record and sim.visualizer is not None:
        sim.visualizer.publish_recording()
    return context


def extract_log(sim: Simulation, context) -> BalanceLog:
    """Ground-truth time series of a finished simulation."""
    state_log = sim.loggers["robot_state"].FindLog(context)
    t = state_log.sample_times()
    X = state_log.data().T
    plant = robot_state_plant(sim)
    nq = plant.num_positions()
    model = WholeBodyModel(plant, sim.description.contacts)
    names = model.contact_names
    com = np.zeros((len(t), 3))
    momentum = np.zeros((len(t), 6))
    sole_p = {n: np.zeros((len(t), 3)) for n in names}
    sole_R = {n: np.zeros((len(t), 3, 3)) for n in names}
    base_z = np.zeros(len(t))
    z_index = model.floating_joint.position_start() + 6
    valid = len(t)
    for k, x in enumerate(X):
        try:
            with np.errstate(over="ignore", invalid="ignore"):
                qty = model.compute(x[:nq], x[nq:])
        except ValueError:  # a state that blew up (NaN, non-unit quaternion): keep what came before
            valid = k
            break
        com[k], momentum[k] = qty.com, qty.h
        base_z[k] = x[z_index]
        for n in names:
            sole_p[n][k] = qty.contacts[n].position
            sole_R[n][k] = qty.contacts[n].rotation
    if valid < len(t):
        t, com, momentum, base_z = t[:valid], com[:valid], momentum[:valid], base_z[:valid]
        sole_p = {n: v[:valid] for n, v in sole_p.items()}
        sole_R = {n: v[:valid] for n, v in sole_R.items()}

    def resample(logger_name):
        log = sim.loggers[logger_name].FindLog(context)
        idx = np.clip(np.searchsorted(log.sample_times(), t - 1e-9), 0, log.num_samples() - 1)
        return log.data().T[idx]

    cops = resample("centers_of_pressure")
    layout = sim.controller.diagnostics_layout
    diag = resample("diagnostics")
    cop_pred = diag[:, layout["centers_of_pressure"]]
    tau_command = resample("joint_torque_command")
    tau = resample("true_joint_torque") if "true_joint_torque" in sim.loggers else tau_command
    robot = plant.GetBodyByName(sim.description.floating_base_body).model_instance()
    joint_names = tuple(plant.get_joint_actuator(i).joint().name() for i in plant.GetJointActuatorIndices(robot))
    estimate = {}
    if "estimated_state" in sim.loggers:
        estimate = base_estimate_errors(sim, X[:len(t)], resample("estimated_state"), plant)
    ticks = sim.controller.profiler.wall_times()
    pushes = []
    for p in sim.scenario.disturbances.pushes:
        push = push_from_direction(p.start_time, p.duration, p.force, p.direction_deg, p.height,
                                   heading_deg=sim.description.standing_heading_deg)
        pushes.append((push.start_time, push.duration, push.force_world))
    return BalanceLog(
        time=t, com=com, com_reference=(resample("com_reference")[:, 0:3]
                                        if "com_reference" in sim.loggers
                                        else np.tile(sim.com_reference[:3], (len(t), 1))),
        momentum=momentum,
        cop_measured={n: cops[:, 2 * i:2 * i + 2] for i, n in enumerate(names)},
        cop_predicted={n: cop_pred[:, 2 * i:2 * i + 2] for i, n in enumerate(names)},
        sole_position=sole_p, sole_rotation=sole_R,
        support_polygon={c.name: np.asarray(c.support_polygon) for c in sim.description.contacts},
        pelvis_height=base_z, joint_torque=tau,
        torque_limit=sim.controller.whole_body_model.torque_limit.copy(),
        controller_tick_s=ticks, pushes=pushes, contact_names=names,
        joint_torque_command=tau_command, joint_names=joint_names, **estimate)


def true_joint_velocity(sim: Simulation, context, samples: int) -> np.ndarray:
    """The true joint velocities (actuator order) of the first ``samples`` samples of the
    ``robot_state`` log (the `BalanceLog`'s time base): (samples, n) [rad/s]."""
    plant = robot_state_plant(sim)
    robot = plant.GetBodyByName(sim.description.floating_base_body).model_instance()
    rows = plant.num_positions() + np.array(
        [plant.get_joint_actuator(i).joint().velocity_start() for i in plant.GetJointActuatorIndices(robot)],
        dtype=int)
    return sim.loggers["robot_state"].FindLog(context).data().T[:samples, rows]


def robot_state_plant(sim: Simulation):
    """A plant in the layout of the ``robot_state`` log (the station's ``true_state``, the
    robot's model instance): the simulated plant when nothing else in it has states (flat
    ground, the welded block), else (a moving scene) a plant of the robot alone."""
    plant = sim.plant
    instance = plant.GetBodyByName(sim.description.floating_base_body).model_instance()
    if plant.num_multibody_states() == plant.num_multibody_states(instance):
        return plant
    from hid_drake.robots import make_robot_plant
    return make_robot_plant(sim.description)[0]


def _floating_base_rows(plant, body_name: str):
    """Rows of the floating base's quaternion (wxyz) and of its translational velocity
    v_WBo (world frame) in x = [q; v] (Drake's quaternion floating joint: q = [qw qx qy qz
    p], v = [ω; v], at the body's own position/velocity starts)."""
    body = plant.GetBodyByName(body_name)
    q0 = body.floating_positions_start()
    v0 = plant.num_positions() + body.floating_velocities_start_in_v()
    return np.arange(q0, q0 + 4), np.arange(v0 + 3, v0 + 6)


def base_estimate_errors(sim: Simulation, true_states: np.ndarray, estimated_states: np.ndarray,
                         true_plant=None) -> dict:
    """The estimator's floating-base errors, sample by sample (both (T, nx), each in its
    own plant's layout: ``true_plant``'s, default `robot_state_plant`, and the controller
    model's): ``base_velocity_true``, ``base_velocity_estimated`` (T, 3) [m/s]
    and ``base_orientation_error`` (T,) [rad] = the angle of R_est R_trueᵀ,
    2 acos |<q_est, q_true>|."""
    body = sim.description.floating_base_body
    if true_plant is None:
        true_plant = robot_state_plant(sim)
    q_true, v_true = _floating_base_rows(true_plant, body)
    q_est, v_est = _floating_base_rows(sim.controller.whole_body_model.plant, body)
    quaternion_true = true_states[:, q_true]
    quaternion_est = estimated_states[:, q_est]
    dot = np.abs(np.sum(quaternion_true * quaternion_est, axis=1)) / (
        np.linalg.norm(quaternion_true, axis=1) * np.linalg.norm(quaternion_est, axis=1))
    return {"base_velocity_true": true_states[:, v_true], "base_velocity_estimated": estimated_states[:, v_est],
            "base_orientation_error": 2.0 * np.arccos(np.clip(dot, 0.0, 1.0))}


def controller_status_counts(sim: Simulation, context) -> dict:
    """How many controller ticks ended in each `ControllerStatus` (t = 0 holds no tick)."""
    from hid_drake.systems.hid_controller import ControllerStatus
    log = sim.loggers["diagnostics"].FindLog(context)
    status = log.data()[sim.controller.diagnostics_layout["status"]].ravel()[log.sample_times() > 0]
    return {s.name: int(np.sum(status == s.value)) for s in ControllerStatus}


def run_balance(scenario: Scenario, meshcat=None, realtime_rate: float | None = None,
                progress=None, sim: Simulation | None = None,
                stop_when_fallen: bool = False) -> BalanceRun:
    """Build (unless ``sim`` is given), simulate and evaluate one balance scenario.

    A run stopped early (Ctrl-C, or a simulation failure such as an
    overflowing push) still returns its log and summary: ``summary["stopped"]``
    says why and when, and a failed simulation counts as a fall. With
    ``stop_when_fallen`` the run also ends as soon as it has fallen for good
    (`fall_detector`; reason "fallen", survived false): sweeps save the time.
    """
    if sim is None:
        sim = build_simulation(scenario, meshcat=meshcat)
    stop = {}
    start = time.perf_counter()
    context = simulate(sim, realtime_rate=realtime_rate, record=meshcat is not None,
                       progress=progress, stop=stop,
                       stop_condition=fall_detector(sim) if stop_when_fallen else None)
    wall = time.perf_counter() - start
    log = extract_log(sim, context)
    summary = compute_balance_metrics(log, joint_velocity=true_joint_velocity(sim, context, log.time.size))
    summary["stopped"] = stop or None
    if stop.get("reason") in ("simulation_failed", "fallen"):
        summary["failure_details"]["run_completed"] = f"stopped at {stop['time_s']:.2f} s: {stop['message']}"
        update_survival(summary, run_completed=False)
        summary["upright"] = False
    summary["controller_status_counts"] = controller_status_counts(sim, context)
    cpu_ms = sim.controller.profiler.cpu_times() * 1e3
    if cpu_ms.size:  # thread CPU time: what the code controls on a shared machine
        summary["controller_tick_cpu_ms"] = {"median": float(np.median(cpu_ms)),
                                             "p99": float(np.percentile(cpu_ms, 99)),
                                             "max": float(cpu_ms.max())}
    summary["experiment"] = "balance"
    summary["actuation"] = scenario.actuation.kind
    summary["estimator"] = scenario.estimator.kind
    summary["sensors"] = scenario.sensors.kind
    summary["torque_tracking_rmse_nm"] = torque_tracking_summary(log) if scenario.actuation.kind == "hydraulic" else None
    summary["estimator_velocity_rmse_mps"] = estimator_velocity_rmse(log)
    summary["estimator_orientation_max_deg"] = (None if log.base_orientation_error is None else
                                                float(np.degrees(np.max(log.base_orientation_error))))
    summary["scenario"] = {
        "controller": scenario.controller.name, "hierarchy": scenario.controller.hierarchy_name,
        "robot": scenario.robot.name, "formulation": scenario.controller.formulation,
        "actuation": scenario.actuation.kind, "estimator": scenario.estimator.kind, "sensors": scenario.sensors.kind,
        "duration_s": scenario.experiment.duration,
        "pushes": [vars(p) for p in scenario.disturbances.pushes],
        "scene": scenario.environment.scene or "flat",
    }
    summary["wall_time_s"] = wall
    simulated = float(context.get_time())
    summary["simulated_time_s"] = simulated
    summary["realtime_factor"] = simulated / wall if wall > 0 else None
    return BalanceRun(scenario, log, summary, wall, sim, context)


def torque_tracking_summary(log: BalanceLog) -> dict:
    """``{"per_joint": {joint: RMS of actual − commanded torque [N m]}, "max": ...}`` over the
    whole run (summary.json ``torque_tracking_rmse_nm``)."""
    from hid_drake.experiments.torque_tracking import torque_tracking_rmse
    per_joint, worst = torque_tracking_rmse(log.joint_torque_command.T, log.joint_torque.T)
    return {"per_joint": {name: float(e) for name, e in zip(log.joint_names, per_joint)}, "max": worst}


def estimator_velocity_rmse(log: BalanceLog) -> float | None:
    """RMS over the run of ‖v_est − v_true‖ of the floating-base origin [m/s] (None
    without an estimator)."""
    if log.base_velocity_true is None:
        return None
    error = np.linalg.norm(log.base_velocity_estimated - log.base_velocity_true, axis=1)
    return float(np.sqrt(np.mean(error ** 2)))


def write_outputs(run: BalanceRun, output_dir) -> list[Path]:
    """Fig. 4-style plots, summary.json and log.npz into ``output_dir``."""
    from hid_drake.experiments.plots import plot_balance, plot_station
    output_dir = output_folder(output_dir)
    paths = list(plot_balance(run.log, output_dir))
    paths.extend(plot_station(run.log, output_dir, torque_tracking=run.scenario.actuation.kind == "hydraulic"))
    paths.append(write_summary(run.summary, output_dir))
    paths.append(run.log.save_npz(output_dir / "log.npz"))
    return paths
