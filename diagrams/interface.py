"""The station interface: the port names every station exports, and how a controller
Diagram is connected to a station by those names.

Both stations (`hid_drake.diagrams.station.make_station`: the simulated robot, or the
robot over LCM of `hid_drake.diagrams.hardware`) have these ports, in actuator order
(n joints) and contact order (c contacts):

    input   valve_command (n) [mA]          servo-valve currents
            (simulated with actuation ideal: joint_torque_command (n) [N m] instead)
    outputs joint_position (n) [rad]        joint encoders
            joint_velocity (n) [rad/s]
            load_cell_force (n) [N]         piston load cells
            imu (10)                        [quaternion wxyz (4); angular velocity (3) rad/s;
                                             specific force (3) m/s^2], IMU frame
            foot_wrenches (6 c)             foot F/T [f; m] per contact, sole frame

Each station adds its own ports beside these (the simulated one its ground truth
``true_*``, the hardware one ``status_info``, ``reset``, ...): see their docstrings.
"""

from hid_drake.systems.lcm_codec import IMU_SIZE

__all__ = ["STATION_SENSOR_OUTPUTS", "STATION_INPUTS", "StationPorts",
           "station_interface_sizes", "connect_station_and_controller"]

#: The station's sensor outputs (the robot's readings), in the order of the status message.
STATION_SENSOR_OUTPUTS = ("joint_position", "joint_velocity", "load_cell_force", "imu",
                          "foot_wrenches")
#: The station's command input per actuation.
STATION_INPUTS = {"hydraulic": "valve_command", "ideal": "joint_torque_command"}


class StationPorts:
    """Typed accessors of the station interface, for a Diagram subclass that exports it."""

    def command_input_port(self):
        """``valve_command``, or ``joint_torque_command`` (simulated, ideal actuation)."""
        name = "valve_command" if self.HasInputPort("valve_command") else "joint_torque_command"
        return self.GetInputPort(name)

    def joint_position_output_port(self):
        return self.GetOutputPort("joint_position")

    def joint_velocity_output_port(self):
        return self.GetOutputPort("joint_velocity")

    def load_cell_force_output_port(self):
        return self.GetOutputPort("load_cell_force")

    def imu_output_port(self):
        return self.GetOutputPort("imu")

    def foot_wrenches_output_port(self):
        return self.GetOutputPort("foot_wrenches")


def station_interface_sizes(station) -> tuple[int, int]:
    """(n, c) of a station Diagram: input valve_command (n), outputs joint_position,
    joint_velocity, load_cell_force (n), imu (10), foot_wrenches (6 c).  ValueError naming
    every missing or mis-sized port."""
    problems = []
    if not station.HasInputPort("valve_command"):
        problems.append("no input 'valve_command'")
        n = None
    else:
        n = station.GetInputPort("valve_command").size()
    expected = {"joint_position": n, "joint_velocity": n, "load_cell_force": n, "imu": IMU_SIZE}
    for name, size in expected.items():
        if not station.HasOutputPort(name):
            problems.append(f"no output '{name}'")
        elif size is not None and station.GetOutputPort(name).size() != size:
            problems.append(f"output '{name}' has size {station.GetOutputPort(name).size()}, "
                            f"expected {size}")
    c = None
    if not station.HasOutputPort("foot_wrenches"):
        problems.append("no output 'foot_wrenches'")
    else:
        size = station.GetOutputPort("foot_wrenches").size()
        if size % 6:
            problems.append(f"output 'foot_wrenches' has size {size}, not a multiple of 6")
        c = size // 6
    if problems:
        raise ValueError(f"'{station.get_name()}' does not have the station interface: "
                         + "; ".join(problems))
    return n, c


def connect_station_and_controller(builder, station, controller,
                                   references: dict | None = None) -> list[str]:
    """Connect the two Diagrams by port name (never by index).

    Every controller input is fed by the output port of that name in ``references``
    (name -> OutputPort, e.g. ``com_reference``) or else by the station output of that
    name; every station input by the controller output of that name, where the controller
    has one (the hardware station's optional ``reset`` and ``initial_status`` stay free).

    Returns the controller inputs that neither side has (left unconnected).  ValueError
    when the station's command input (`STATION_INPUTS`) has no controller output.
    """
    references = references or {}
    unconnected = []
    for i in range(controller.num_input_ports()):
        port = controller.get_input_port(i)
        name = port.get_name()
        if name in references:
            builder.Connect(references[name], port)
        elif station.HasOutputPort(name):
            builder.Connect(station.GetOutputPort(name), port)
        else:
            unconnected.append(name)
    for i in range(station.num_input_ports()):
        port = station.get_input_port(i)
        name = port.get_name()
        if controller.HasOutputPort(name):
            builder.Connect(controller.GetOutputPort(name), port)
        elif name in STATION_INPUTS.values():
            raise ValueError(f"the controller diagram has no output {name!r} for the "
                             f"station's command input")
    return unconnected
