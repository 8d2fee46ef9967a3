"""Torque tracking of the hydraulic joints: Fig. 2 of the paper and its numbers.

Fig. 2 (Herzog et al. 2014): "Example of torque tracking performance during a
balancing experiment. The left hip flexion/extension, left knee and left ankle
flexion/extension and adduction/abduction joints are shown. Both desired (blue)
and actual (green) torques are shown."

- `plot_torque_tracking`: that figure from logged desired and actual torques.
- `torque_tracking_rmse`: per-joint RMS error and its maximum (summary.json's
  ``torque_tracking_rmse_nm``).
- `blocked_joint_frequency_response`: the Eq. (15) loop on blocked joints
  (HydraulicActuator + JointTorqueController, joint_velocity = 0) driven by a
  sine torque command; the gain and phase of the actual torque w.r.t. the
  command, fitted by least squares over whole periods.
"""

from pathlib import Path
from typing import Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

__all__ = ["FIG2_JOINTS", "torque_tracking_rmse", "plot_torque_tracking",
           "blocked_joint_frequency_response", "fit_sine"]

#: The joints of Fig. 2: left hip flexion, left knee, left ankle flexion and adduction.
FIG2_JOINTS = ("l_hip_flexion", "l_knee_flexion", "l_ankle_flexion", "l_ankle_adduction")


def torque_tracking_rmse(desired, actual) -> tuple[np.ndarray, float]:
    """(per-joint RMS of actual − desired [N m], its maximum); arrays (n, samples)."""
    desired = np.asarray(desired, dtype=float)
    actual = np.asarray(actual, dtype=float)
    if desired.shape != actual.shape or desired.ndim != 2 or desired.shape[1] == 0:
        raise ValueError(f"desired and actual must be equal (n, samples) arrays, got "
                         f"{desired.shape} and {actual.shape}")
    per_joint = np.sqrt(np.mean((actual - desired) ** 2, axis=1))
    return per_joint, float(per_joint.max())


def plot_torque_tracking(time, desired, actual, joint_names: Sequence[str],
                         joints: Sequence[str] = FIG2_JOINTS, path=None, title: str | None = None):
    """Desired (blue) and actual (green) torque of ``joints``, one panel each (Fig. 2).

    ``time`` (samples,), ``desired``/``actual`` (n, samples) in the order of
    ``joint_names``. Each panel's title gives the joint's RMS error. Returns the
    figure; saved to ``path`` when given. ValueError for an unknown joint name.
    """
    time = np.asarray(time, dtype=float)
    desired = np.asarray(desired, dtype=float)
    actual = np.asarray(actual, dtype=float)
    names = list(joint_names)
    if desired.shape != actual.shape or desired.shape != (len(names), time.size):
        raise ValueError(f"need desired/actual of shape ({len(names)}, {time.size}), got "
                         f"{desired.shape} and {actual.shape}")
    missing = [j for j in joints if j not in names]
    if missing:
        raise ValueError(f"joints {missing} are not among {names}")
    rmse, _ = torque_tracking_rmse(desired, actual)
    fig, axes = plt.subplots(len(joints), 1, figsize=(8, 2.0 * len(joints) + 0.6), sharex=True,
                             squeeze=False)
    for ax, joint in zip(axes[:, 0], joints):
        k = names.index(joint)
        ax.plot(time, desired[k], color="tab:blue", lw=1.2, label="desired")
        ax.plot(time, actual[k], color="tab:green", lw=1.0, label="actual")
        ax.set_ylabel("τ [N m]")
        ax.set_title(f"{joint}  (RMS error {rmse[k]:.2f} N m)", fontsize=9, loc="left")
        ax.grid(True, lw=0.4, alpha=0.6)
    axes[0, 0].legend(fontsize=8, loc="upper right")
    axes[-1, 0].set_xlabel("time [s]")
    axes[-1, 0].set_xlim(time[0], time[-1])
    fig.suptitle(title or "Torque tracking (cf. Fig. 2)", fontsize=10)
    fig.tight_layout()
    if path is not None:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=120)
    return fig


def fit_sine(time, signal, frequency: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Least-squares fit signal ≈ a sin(2π f t) + b cos(2π f t) + c per row;
    returns (amplitude, phase [rad] of a sine, offset), each (rows,)."""
    t = np.asarray(time, dtype=float)
    y = np.atleast_2d(np.asarray(signal, dtype=float))
    w = 2.0 * np.pi * frequency
    basis = np.stack([np.sin(w * t), np.cos(w * t), np.ones_like(t)], axis=1)
    (a, b, c), *_ = np.linalg.lstsq(basis, y.T, rcond=None)
    return np.hypot(a, b), np.arctan2(b, a), c


def blocked_joint_frequency_response(parameters, frequencies=(1.0, 5.0, 10.0),
                                     amplitude=None, joint_positions=None, periods: int = 2,
                                     settle: float = 0.4, anti_windup: bool = True) -> dict:
    """Gain and phase of the Eq. (15) loop on blocked joints.

    ``parameters``: `HydraulicJointParameters` (n joints); ``amplitude`` (n,)
    [N m] of the sine command (default half of each joint's stall torque, a large
    signal); ``joint_positions`` (n,) [rad] where the pistons are blocked (default
    mid-stroke). Each frequency is simulated for
    ``settle`` seconds plus ``periods`` periods, fitted over the last ``periods``.

    Returns {"frequencies": (k,), "gain": (k, n), "phase_deg": (k, n),
    "time": list of arrays, "desired": list of (n, samples), "actual": list ...}.
    """
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import ConstantVectorSource, Sine, VectorLogSink

    from hid_drake.systems.hydraulic_actuator import HydraulicActuator
    from hid_drake.systems.joint_torque_controller import JointTorqueController

    p = parameters
    n = p.num_joints
    if amplitude is None:
        amplitude = 0.5 * np.minimum(*p.stall_torque())
    amplitude = np.broadcast_to(np.asarray(amplitude, dtype=float), (n,)).copy()
    if joint_positions is None:
        joint_positions = (0.5 * p.stroke - p.piston_offset) / p.lever_arm
    joint_positions = np.asarray(joint_positions, dtype=float)
    result = {"frequencies": np.asarray(frequencies, dtype=float), "gain": [], "phase_deg": [],
              "time": [], "desired": [], "actual": []}
    for f in result["frequencies"]:
        builder = DiagramBuilder()
        actuator = builder.AddSystem(HydraulicActuator(p))
        controller = builder.AddSystem(JointTorqueController(p, anti_windup=anti_windup))
        command = builder.AddSystem(Sine(amplitude, np.full(n, 2 * np.pi * f), np.zeros(n)))
        position = builder.AddSystem(ConstantVectorSource(joint_positions))
        velocity = builder.AddSystem(ConstantVectorSource(np.zeros(n)))
        builder.Connect(command.get_output_port(0), controller.GetInputPort("joint_torque_command"))
        builder.Connect(actuator.GetOutputPort("piston_force"), controller.GetInputPort("load_cell_force"))
        builder.Connect(position.get_output_port(), controller.GetInputPort("joint_position"))
        builder.Connect(controller.GetOutputPort("valve_command"), actuator.GetInputPort("valve_command"))
        builder.Connect(position.get_output_port(), actuator.GetInputPort("joint_position"))
        builder.Connect(velocity.get_output_port(), actuator.GetInputPort("joint_velocity"))
        desired_log = builder.AddSystem(VectorLogSink(n, actuator.period))
        actual_log = builder.AddSystem(VectorLogSink(n, actuator.period))
        builder.Connect(command.get_output_port(0), desired_log.get_input_port())
        builder.Connect(actuator.GetOutputPort("joint_torque"), actual_log.get_input_port())
        simulator = Simulator(builder.Build())
        duration = settle + periods / f
        simulator.AdvanceTo(duration)
        context = simulator.get_context()
        t = actual_log.FindLog(context).sample_times()
        actual = actual_log.FindLog(context).data()
        desired = desired_log.FindLog(context).data()
        window = t >= duration - periods / f - 1e-9
        amp_a, ph_a, _ = fit_sine(t[window], actual[:, window], f)
        amp_d, ph_d, _ = fit_sine(t[window], desired[:, window], f)
        result["gain"].append(amp_a / amp_d)
        result["phase_deg"].append(np.degrees(np.angle(np.exp(1j * (ph_a - ph_d)))))
        result["time"].append(t)
        result["desired"].append(desired)
        result["actual"].append(actual)
    result["gain"] = np.array(result["gain"])
    result["phase_deg"] = np.array(result["phase_deg"])
    return result
