"""The low-level torque loop of every hydraulic joint: Herzog et al. 2014, Eq. (15).

    v = PID(F_des, F) + K ẋ_piston + d                                   (15)

"v is the valve command, PID is a PID control according to desired force
command and force measured from the load cells, K is a positive gain, ẋ_piston
is the piston velocity (computed from the joint velocity) and d is a constant
bias" (Sect. III-B). Here, per joint and vectorised over the joints, at the
control period T (1 kHz default):

    F_des = τ_des / r,   e = F_des − F,   ẋ_piston = r q̇_k   (r: the lever arm)
    q̇_k = β q̇_{k−1} + (1 − β)(q_k − q_{k−1}) / T,   β = exp(−T / τ_v)
          (the loop's own difference quotient of the joint encoder q, through a
          first-order low-pass of time constant τ_v, per loop; τ_v = 0: β = 0, raw)
    D_k = α D_{k−1} + (1 − α)(e_k − e_{k−1}) / T,   α = exp(−2π f_D T)
          (backward difference through a first-order low-pass at f_D)
    I_k = I_{k−1} + k_i T e_k                       (integral, kept in mA)
    v_k = sat(k_p e_k + I_k + k_d D_k + K ẋ_piston + d),   sat = clip to ± rated current.

The piston velocity comes from the joint's position sensor, differentiated here with
each loop's own filter (`TorqueLoopGains.velocity_filter_time_constant`), not taken from
the station's ``joint_velocity`` (low-passed at 4 ms for the estimator and the HID).
The hip and knee flexion loops use the raw quotient (τ_v = 0): with the 4 ms lag at
the ~150 Hz oil-column mode their loops are unstable near the ends of the stroke (the
linearised knee loop: spectral radius 1.04 at its straight-leg limit), and a 210 N
push that straightened the knees onto their limit left a 144 Hz limit cycle in both,
to the end of the run. The other loops keep 4 ms: with the raw quotient the hip
rotation loop grew through LCM (where the controller reads the robot one period
later). The raw quotient's noise is small in the command: the encoder's 16-bit
resolution is 0.1 rad/s over 1 ms, K r ≈ 0.26 mA per rad/s.

Anti-windup (``anti_windup=True``, default) by clamping: the integral moves in
the direction of the error only as far as the headroom the other terms leave
below saturation, I_k ≤ max(I_{k−1}, i_rated − u_other) (and symmetrically
below), and it is bounded to ± rated current (on its own it can never ask for
more than the valve takes). With ``anti_windup=False`` the integral always
integrates (for comparison only).
"""

import math

import numpy as np
from pydrake.systems.framework import LeafSystem

from hid_drake.systems.hydraulic_actuator import (
    HydraulicJointParameters,
    HydraulicsConfig,
    actuated_joints,
    joint_parameters,
    load_hydraulics_config,
)

__all__ = ["JointTorqueController"]


class JointTorqueController(LeafSystem):
    """Eq. (15) for every hydraulic joint (the module docstring has the law).

    Input ports (actuator order, n joints):
      joint_torque_command (n) [N m]: τ_des, e.g. the HID controller's output.
      load_cell_force (n) [N]: F, the measured piston force.
      joint_position (n) [rad]: q, the encoder reading (ẋ_piston = r Δq / T).

    Output port (sample and hold of discrete state):
      valve_command (n) [mA]: servo-valve currents, within ± rated current.

    State (discrete, updated every ``period``): the integral I [mA], the
    filtered error derivative D [N/s], the previous error [N], the valve
    command [mA], the previous joint position [rad] and the loop's joint velocity
    q̇ [rad/s], each (n). An
    initialization event computes the first command from the inputs,
    v_0 = sat(k_p e_0 + d) (at rest: ẋ_piston = 0), with I = D = 0.

    Run-time input errors: a joint with a non-finite entry in any input gets
    0 mA (valve centred: the joint locks hydraulically) and keeps its
    integral and filter state until its inputs are finite again.

    Args:
        parameters: `HydraulicJointParameters` (lever arms, rated currents and
            the `TorqueLoopGains` of every joint), see `for_plant`.
        period: control period [s] (1 ms: the robot's 1 kHz valve commands).
        anti_windup: integral clamping to the saturation headroom (default True).
    """

    def __init__(self, parameters: HydraulicJointParameters, period: float = 1e-3,
                 anti_windup: bool = True):
        super().__init__()
        if not isinstance(parameters, HydraulicJointParameters):
            raise ValueError("parameters must be a HydraulicJointParameters "
                             "(see joint_parameters or JointTorqueController.for_plant)")
        if not (isinstance(period, (int, float)) and math.isfinite(period) and period > 0):
            raise ValueError(f"period must be a positive number of seconds, got {period!r}")
        self._params = p = parameters
        self._period = T = float(period)
        self._anti_windup = bool(anti_windup)
        n = self._n = p.num_joints
        gains = p.gains

        def arr(name):
            a = np.array([getattr(g, name) for g in gains], dtype=float)
            a.setflags(write=False)
            return a

        self._kp, self._ki, self._kd = arr("kp"), arr("ki"), arr("kd")
        self._velocity_gain, self._bias = arr("velocity_gain"), arr("bias")
        self._alpha = np.exp(-2.0 * math.pi * arr("derivative_cutoff") * T)
        tau_v = arr("velocity_filter_time_constant")
        self._velocity_beta = np.where(tau_v > 0, np.exp(-T / np.where(tau_v > 0, tau_v, 1.0)), 0.0)
        self._derivative_gain = (1.0 - self._alpha) / T          # D filter's input weight
        self._ki_period = self._ki * T
        self._piston_velocity_gain = self._velocity_gain * p.lever_arm   # K r [mA/(rad/s)]
        self._inverse_lever_arm = 1.0 / p.lever_arm
        self._limit = p.rated_current

        self._integral_index = self.DeclareDiscreteState(n)
        self._derivative_index = self.DeclareDiscreteState(n)
        self._error_index = self.DeclareDiscreteState(n)
        self._command_index = self.DeclareDiscreteState(n)
        self._position_index = self.DeclareDiscreteState(n)
        self._velocity_index = self.DeclareDiscreteState(n)
        self._torque_port = self.DeclareVectorInputPort("joint_torque_command", n)
        self._force_port = self.DeclareVectorInputPort("load_cell_force", n)
        self._position_port = self.DeclareVectorInputPort("joint_position", n)
        self.DeclareInitializationDiscreteUpdateEvent(self._initialize)
        self.DeclarePeriodicDiscreteUpdateEvent(T, 0.0, self._update)
        self.DeclareStateOutputPort("valve_command", self._command_index)

    @classmethod
    def for_plant(cls, plant, config: HydraulicsConfig | str, model_instance=None, **kwargs):
        """The loop of every actuated joint of ``plant`` (actuator order); ``config``
        a `HydraulicsConfig` or a robot name / YAML path (same file as the actuator's)."""
        if not isinstance(config, HydraulicsConfig):
            config = load_hydraulics_config(config)
        names, lower, upper = actuated_joints(plant, model_instance)
        return cls(joint_parameters(config, names, lower, upper), **kwargs)

    # ----------------------------------------------------------------- public
    @property
    def parameters(self) -> HydraulicJointParameters:
        return self._params

    @property
    def period(self) -> float:
        return self._period

    @property
    def anti_windup(self) -> bool:
        return self._anti_windup

    def desired_force(self, joint_torque_command) -> np.ndarray:
        """F_des = τ_des / r [N]."""
        return np.asarray(joint_torque_command, dtype=float) * self._inverse_lever_arm

    def integral(self, context) -> np.ndarray:
        """The integral term I [mA] (n) from the state."""
        return context.get_discrete_state(self._integral_index).get_value().copy()

    def set_state(self, context, integral=None, derivative=None, previous_error=None,
                  command=None) -> None:
        """Overwrite parts of the state (tests, warm starts); each (n,) finite."""
        for value, index, name in ((integral, self._integral_index, "integral"),
                                   (derivative, self._derivative_index, "derivative"),
                                   (previous_error, self._error_index, "previous_error"),
                                   (command, self._command_index, "command")):
            if value is None:
                continue
            arr = np.asarray(value, dtype=float).reshape(-1)
            if arr.shape != (self._n,) or not np.all(np.isfinite(arr)):
                raise ValueError(f"{name} must be {self._n} finite values, got shape {arr.shape}")
            context.SetDiscreteState(index, arr)

    def step(self, integral, derivative, previous_error, torque_command, load_cell_force,
             joint_velocity):
        """One control tick on explicit state arrays; returns (integral, derivative,
        error, command). The function the periodic update applies (public for tests)."""
        n = self._n
        tau = np.asarray(torque_command, dtype=float)
        force = np.asarray(load_cell_force, dtype=float)
        qdot = np.asarray(joint_velocity, dtype=float)
        if tau.shape != (n,) or force.shape != (n,) or qdot.shape != (n,):
            raise ValueError(f"JointTorqueController: inputs must have {n} entries, got "
                             f"{tau.shape}, {force.shape}, {qdot.shape}")
        finite = math.isfinite(tau.sum() + force.sum() + qdot.sum())
        if not finite:
            ok = np.isfinite(tau) & np.isfinite(force) & np.isfinite(qdot)
            tau, force, qdot = (np.where(ok, x, 0.0) for x in (tau, force, qdot))
        limit = self._limit
        error = tau * self._inverse_lever_arm - force
        derivative_new = self._alpha * derivative + self._derivative_gain * (error - previous_error)
        # k_p e + k_d D + K ẋ_piston + d, with ẋ_piston = r q̇
        proportional = (self._kp * error + self._kd * derivative_new + self._piston_velocity_gain * qdot
                        + self._bias)
        integral_new = integral + self._ki_period * error
        if self._anti_windup:
            # grow only into the headroom the other terms leave below saturation
            upper = np.maximum(integral, limit - proportional)
            lower = np.minimum(integral, -limit - proportional)
            integral_new = np.minimum(np.maximum(np.minimum(np.maximum(integral_new, lower), upper),
                                                 -limit), limit)
        command = np.minimum(np.maximum(proportional + integral_new, -limit), limit)
        if not finite:
            integral_new = np.where(ok, integral_new, integral)
            derivative_new = np.where(ok, derivative_new, derivative)
            error = np.where(ok, error, previous_error)
            command = np.where(ok, command, 0.0)
        return integral_new, derivative_new, error, command

    def initial_command(self, torque_command, load_cell_force) -> np.ndarray:
        """v_0 = sat(k_p e_0 + d) [mA] (no position difference yet: ẋ_piston = 0; 0 mA for
        joints with non-finite inputs)."""
        tau = np.asarray(torque_command, dtype=float)
        force = np.asarray(load_cell_force, dtype=float)
        error = tau * self._inverse_lever_arm - force
        command = np.clip(self._kp * error + self._bias, -self._limit, self._limit)
        return np.where(np.isfinite(command), command, 0.0)

    def piston_joint_velocity(self, previous_velocity, previous_position, joint_position) -> np.ndarray:
        """The loop's q̇_k = β q̇_{k−1} + (1 − β)(q_k − q_{k−1}) / T [rad/s] (ẋ_piston = r q̇)."""
        quotient = (np.asarray(joint_position, dtype=float)
                    - np.asarray(previous_position, dtype=float)) / self._period
        return self._velocity_beta * np.asarray(previous_velocity, dtype=float) + (1.0 - self._velocity_beta) * quotient

    # --------------------------------------------------------------- internal
    def _inputs(self, context):
        return (self._torque_port.Eval(context), self._force_port.Eval(context),
                self._position_port.Eval(context))

    def _initialize(self, context, discrete_state):
        tau, force, position = self._inputs(context)
        error = np.asarray(tau) * self._inverse_lever_arm - np.asarray(force)
        zeros = np.zeros(self._n)
        discrete_state.get_mutable_vector(self._integral_index).SetFromVector(zeros)
        discrete_state.get_mutable_vector(self._derivative_index).SetFromVector(zeros)
        discrete_state.get_mutable_vector(self._error_index).SetFromVector(
            np.where(np.isfinite(error), error, 0.0))
        discrete_state.get_mutable_vector(self._command_index).SetFromVector(
            self.initial_command(tau, force))
        position = np.asarray(position, dtype=float)
        discrete_state.get_mutable_vector(self._position_index).SetFromVector(
            np.where(np.isfinite(position), position, 0.0))

    def _update(self, context, discrete_state):
        state = context.get_discrete_state()
        tau, force, position = self._inputs(context)
        position = np.asarray(position, dtype=float)
        previous = state.get_value(self._position_index)
        previous_velocity = state.get_value(self._velocity_index)
        velocity = self.piston_joint_velocity(previous_velocity, previous, position)
        integral, derivative, error, command = self.step(
            state.get_value(self._integral_index), state.get_value(self._derivative_index),
            state.get_value(self._error_index), tau, force, velocity)
        finite = np.isfinite(position)
        discrete_state.get_mutable_vector(self._position_index).SetFromVector(
            np.where(finite, position, previous))
        discrete_state.get_mutable_vector(self._velocity_index).SetFromVector(
            np.where(finite, velocity, previous_velocity))
        discrete_state.get_mutable_vector(self._integral_index).SetFromVector(integral)
        discrete_state.get_mutable_vector(self._derivative_index).SetFromVector(derivative)
        discrete_state.get_mutable_vector(self._error_index).SetFromVector(error)
        discrete_state.get_mutable_vector(self._command_index).SetFromVector(command)
