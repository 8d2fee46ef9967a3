"""Small stand-ins for the simulated station and the controller diagram, for the LCM tests.

FirstOrderRobot has exactly the station interface (input valve_command; outputs
joint_position, joint_velocity, load_cell_force, imu, foot_wrenches, true_state) with a
closed-form response, so the tests can predict every reading:

    v[k+1] = speed_per_ma * i[k]          (a flow-control valve: current -> piston speed)
    q[k+1] = q[k] + h v[k+1]
    load_cell_force = force_per_ma * i[k]  (the current that produced the held state)

PdValveController has the controller diagram's interface (the station outputs in,
valve_command out) and computes i = kp (q_target - q) - kd v at 1 kHz (an initialization
event sets the first command); from ``runaway_time`` on it commands +runaway_current on
every joint (a controller gone wrong).
"""

import math

import numpy as np
from pydrake.systems.framework import DiagramBuilder, EventStatus, LeafSystem

NAMES = ("l_hip", "l_knee", "r_hip", "r_knee")
N = len(NAMES)
C = 2
DT = 1e-3
IMU_AT_REST = np.array([1.0, 0, 0, 0, 0, 0, 0, 0, 0, 9.81])
STANDING_WRENCHES = np.tile([0.0, 0.0, 500.0 / C, 0.0, 0.0, 0.0], C)


class FirstOrderRobot(LeafSystem):
    def __init__(self, q0=None, speed_per_ma=0.2, force_per_ma=30.0, period=DT, n=N, c=C):
        super().__init__()
        self.n = n
        self.speed_per_ma = float(speed_per_ma)
        self.force_per_ma = float(force_per_ma)
        self.period = float(period)
        q0 = np.zeros(n) if q0 is None else np.asarray(q0, dtype=float)
        # [q; v; i (the current that produced v)]
        self._state = self.DeclareDiscreteState(np.concatenate([q0, np.zeros(2 * n)]))
        self.DeclareVectorInputPort("valve_command", n)
        held = {self.xd_ticket()}

        def out(sl, scale=1.0):
            return lambda context, output: output.SetFromVector(
                scale * context.get_discrete_state(self._state).value()[sl])

        self.DeclareVectorOutputPort("joint_position", n, out(slice(0, n)),
                                     prerequisites_of_calc=held)
        self.DeclareVectorOutputPort("joint_velocity", n, out(slice(n, 2 * n)),
                                     prerequisites_of_calc=held)
        self.DeclareVectorOutputPort("load_cell_force", n,
                                     out(slice(2 * n, 3 * n), self.force_per_ma),
                                     prerequisites_of_calc=held)
        self.DeclareVectorOutputPort("imu", 10, lambda _, o: o.SetFromVector(IMU_AT_REST),
                                     prerequisites_of_calc={self.nothing_ticket()})
        wrenches = np.tile([0.0, 0.0, 500.0 / c, 0.0, 0.0, 0.0], c)
        self.DeclareVectorOutputPort("foot_wrenches", 6 * c,
                                     lambda _, o: o.SetFromVector(wrenches),
                                     prerequisites_of_calc={self.nothing_ticket()})
        self.DeclareVectorOutputPort("true_state", 2 * n, out(slice(0, 2 * n)),
                                     prerequisites_of_calc=held)
        self.DeclarePeriodicDiscreteUpdateEvent(self.period, 0.0, self._update)

    def _update(self, context, discrete_state):
        x = context.get_discrete_state(self._state).value()
        i = self.get_input_port().Eval(context)
        v = self.speed_per_ma * i
        discrete_state.set_value(self._state, np.concatenate([x[:self.n] + self.period * v, v, i]))
        return EventStatus.Succeeded()


def make_fake_station(**kwargs):
    """FirstOrderRobot inside a Diagram named "station" (as the simulated station is)."""
    builder = DiagramBuilder()
    robot = builder.AddNamedSystem("first_order_robot", FirstOrderRobot(**kwargs))
    for i in range(robot.num_input_ports()):
        builder.ExportInput(robot.get_input_port(i), robot.get_input_port(i).get_name())
    for i in range(robot.num_output_ports()):
        builder.ExportOutput(robot.get_output_port(i), robot.get_output_port(i).get_name())
    diagram = builder.Build()
    diagram.set_name("station")
    return diagram


class PdValveController(LeafSystem):
    def __init__(self, q_target, kp=20.0, kd=0.0, runaway_time=math.inf, runaway_current=10.0,
                 period=DT, c=C):
        super().__init__()
        self.q_target = np.asarray(q_target, dtype=float)
        n = self.q_target.size
        self.kp, self.kd = float(kp), float(kd)
        self.runaway_time = float(runaway_time)
        self.runaway_current = float(runaway_current)
        self._q = self.DeclareVectorInputPort("joint_position", n)
        self._v = self.DeclareVectorInputPort("joint_velocity", n)
        for name, size in (("load_cell_force", n), ("imu", 10), ("foot_wrenches", 6 * c)):
            self.DeclareVectorInputPort(name, size)
        self._command = self.DeclareDiscreteState(n)
        self.DeclareVectorOutputPort(
            "valve_command", n,
            lambda c, o: o.SetFromVector(c.get_discrete_state(self._command).value()),
            prerequisites_of_calc={self.xd_ticket()})
        self.DeclareInitializationDiscreteUpdateEvent(self._update)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)

    def command(self, time, q, v):
        if time >= self.runaway_time:
            return np.full(self.q_target.size, self.runaway_current)
        return self.kp * (self.q_target - q) - self.kd * v

    def _update(self, context, discrete_state):
        discrete_state.set_value(self._command, self.command(
            context.get_time(), self._q.Eval(context), self._v.Eval(context)))
        return EventStatus.Succeeded()
