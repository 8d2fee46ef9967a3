"""The balance experiment through LCM, and statistics of an LCM link.

`build_lcm_loopback_simulation` builds the simulated balance experiment with its station
replaced by an LcmLoopbackStation (the simulated station behind a robot stand-in, a memq://
bus and the HardwareStation with its SafetySupervisor), so the same controller diagram runs
through the messages and the supervisor a real robot would see; `lcm_statistics` reads the
counters of both sides and an `LcmTrafficMonitor`'s latencies for summary.json.

End-to-end latency: for each command the robot applied, the time from its publication to
the first status that names it in ``command_sequence`` (the first one whose readings it could
affect, see RobotStatusEncoder), both as the messages' clocks say (the status's ``utime``
minus the command's; in one process both are the one simulated clock, and a status is
decoded at the simulated time it is published) and in wall-clock time between the monitor's
receipt of the two messages (the monitor's one clock).  Between two processes the messages'
clocks are two clocks (each process's simulator time): that latency is reported as
unavailable rather than as a difference of unrelated clocks.
"""

from __future__ import annotations

import struct
import time
from array import array

import numpy as np

from hid_drake.diagrams import simulation
from hid_drake.diagrams.hardware import HardwareStationConfig, robot_interface
from hid_drake.diagrams.robot_stand_in import DEFAULT_LOOPBACK_URL, make_lcm_loopback_station
from hid_drake.lcm import CommandMode, join_instance_id
from hid_drake.robots import load_robot_description
from hid_drake.systems.lcm_codec import CommandInfo, StatusInfo
from hid_drake.systems.fault_detector import FaultInfo
from hid_drake.systems.safety_supervisor import SupervisorReason, SupervisorStatus
from hid_drake.systems.wall_clock_deadline import deadline_statistics

__all__ = ["LcmTrafficMonitor", "lcm_statistics", "build_lcm_loopback_simulation"]

# The messages start with an 8-byte fingerprint, then (big-endian int64) utime, sequence and,
# in the status, command_sequence (hid_drake/lcm/*.lcm); reading them costs ~1 us where a
# full decode of a 14-joint status costs ~40 us.
_STATUS_HEADER = struct.Struct(">qqq")
_COMMAND_HEADER = struct.Struct(">qq")
_FINGERPRINT_BYTES = 8


def _percentiles(values) -> dict:
    values = np.asarray(values, dtype=float)
    if values.size == 0:
        return {"median": None, "p99": None, "max": None, "samples": 0}
    return {"median": float(np.median(values)), "p99": float(np.percentile(values, 99)),
            "max": float(values.max()), "samples": int(values.size)}


class LcmTrafficMonitor:
    """Counts the statuses and commands on a bus and measures the end-to-end latency.

    A measurement tool outside the diagram (Python subscriptions on the DrakeLcm, handled when
    the bus is pumped); it changes nothing in the diagram.  Memory: the latencies (8 bytes
    each per command) and the commands not yet named by a status.
    """

    def __init__(self, lcm, status_channel: str, command_channel: str, clock=time.perf_counter,
                 same_clock: bool = True):
        self._clock = clock
        self._same_clock = bool(same_clock)
        self.status_messages = 0
        self.command_messages = 0
        self._pending = {}  # command sequence -> (utime [us], wall [s]) of its publication
        self._latest_named = 0
        self._latency_utime = array("d")
        self._latency_wall = array("d")
        lcm.Subscribe(command_channel, self._on_command)
        lcm.Subscribe(status_channel, self._on_status)

    def _on_command(self, data: bytes):
        self.command_messages += 1
        try:
            utime, sequence = _COMMAND_HEADER.unpack_from(data, _FINGERPRINT_BYTES)
        except struct.error:
            return
        self._pending.setdefault(sequence, (utime, self._clock()))

    def _on_status(self, data: bytes):
        self.status_messages += 1
        try:
            utime, _, command_sequence = _STATUS_HEADER.unpack_from(data, _FINGERPRINT_BYTES)
        except struct.error:
            return
        if command_sequence <= self._latest_named:
            return
        self._latest_named = command_sequence
        published = self._pending.get(command_sequence)
        if published is not None:
            self._latency_utime.append((utime - published[0]) * 1e-6)
            self._latency_wall.append(self._clock() - published[1])
        for sequence in [s for s in self._pending if s <= command_sequence]:
            del self._pending[sequence]

    @property
    def latencies(self) -> np.ndarray:
        """[s] by the messages' clocks, one per command named by a status."""
        return np.frombuffer(self._latency_utime, dtype=float).copy()

    @property
    def wall_latencies(self) -> np.ndarray:
        """[s] wall-clock time between the monitor's receipt of command and status."""
        return np.frombuffer(self._latency_wall, dtype=float).copy()

    def summary(self) -> dict:
        """Counts and latencies; ``end_to_end_latency_ms`` is ``{"unavailable": why}`` when
        the monitor was told that robot and controller run on two clocks (same_clock
        False)."""
        to_ms = 1e3
        latency = (_percentiles(self.latencies * to_ms) if self._same_clock else
                   {"unavailable": "robot and controller in two processes: their message "
                                   "clocks differ; see end_to_end_latency_wall_ms"})
        return {"status_messages": self.status_messages,
                "command_messages": self.command_messages,
                "end_to_end_latency_ms": latency,
                "end_to_end_latency_wall_ms": _percentiles(self.wall_latencies * to_ms)}


def lcm_statistics(station, root_context, monitor: LcmTrafficMonitor | None = None) -> dict:
    """The LCM link's counters at ``root_context`` (JSON-ready).

    ``station``: a HardwareStation, or an LcmLoopbackStation (then the robot side's command
    counters too).  Keys: ``status_messages`` / ``command_messages`` (published, seen by the
    monitor), ``statuses`` (accepted, rejected, malformed, out_of_order, foreign, dropped =
    sequence gaps, relocks), ``controller_id``, ``robot_id`` (locked onto; None), ``command_lag``
    (commands sent minus acknowledged), ``wall_clock`` (deadline statistics, when enabled),
    ``commands`` (the robot's view: accepted, rejected, foreign, dropped, watchdog_trips),
    ``safe_mode_entries`` (entries into DAMP), ``mode``, ``transitions``, ``faults`` (the
    fault detector's: fault, stuck joint, detection time, each residual's peak), and the monitor's
    ``end_to_end_latency_ms`` / ``end_to_end_latency_wall_ms`` (median, p99, max, samples).
    """
    hardware = getattr(station, "hardware", station)
    context = hardware.GetMyContextFromRoot(root_context)
    info = hardware.GetOutputPort("status_info").Eval(context)
    supervisor = hardware.GetOutputPort("supervisor_status").Eval(context)
    transitions = hardware.GetOutputPort("transitions").Eval(context)
    stats = {
        "statuses": {"accepted": int(info[StatusInfo.ACCEPTED]),
                     "rejected": int(info[StatusInfo.REJECTED]),
                     "malformed": int(info[StatusInfo.MALFORMED]),
                     "out_of_order": int(info[StatusInfo.OUT_OF_ORDER]),
                     "foreign": int(info[StatusInfo.FOREIGN]),
                     "dropped": int(info[StatusInfo.SEQUENCE_GAPS]),
                     "relocks": int(info[StatusInfo.RELOCKS])},
        "controller_id": hardware.controller_id,
        "robot_id": (join_instance_id(info[StatusInfo.ROBOT_ID_HIGH],
                                      info[StatusInfo.ROBOT_ID_LOW])
                     if info[StatusInfo.LOCKED] else None),
        "command_lag": int(supervisor[SupervisorStatus.COMMAND_LAG]),
        "safe_mode_entries": int(supervisor[SupervisorStatus.DAMP_ENTRIES]),
        "mode": CommandMode(int(supervisor[SupervisorStatus.MODE])).name.lower(),
        "transitions": [{"time_s": t.time, "from": t.from_mode.name.lower(),
                         "to": t.to_mode.name.lower(), "reason": t.reason.name.lower()}
                        for t in transitions],
    }
    faults = hardware.GetOutputPort("fault_info").Eval(context)
    stats["faults"] = {
        "fault": SupervisorReason(int(faults[FaultInfo.FAULT])).name.lower(),
        "joint": (None if faults[FaultInfo.JOINT] < 0
                  else hardware.robot.joint_names[int(faults[FaultInfo.JOINT])]),
        "detection_time_s": (None if np.isnan(faults[FaultInfo.DETECTION_TIME])
                             else float(faults[FaultInfo.DETECTION_TIME])),
        "peak_valve_residual": float(faults[FaultInfo.PEAK_VALVE_RESIDUAL]),
        "peak_orientation_residual_rad": float(faults[FaultInfo.PEAK_ORIENTATION_RESIDUAL]),
        "peak_angular_velocity_residual_rad_s": float(
            faults[FaultInfo.PEAK_ANGULAR_VELOCITY_RESIDUAL])}
    if hardware.HasOutputPort("deadline_info"):
        stats["wall_clock"] = deadline_statistics(
            hardware.GetOutputPort("deadline_info").Eval(context))
    stand_in = getattr(station, "stand_in", None)
    if stand_in is not None:
        commands = stand_in.GetOutputPort("command_info").Eval(
            stand_in.GetMyContextFromRoot(root_context))
        stats["commands"] = {"accepted": int(commands[CommandInfo.ACCEPTED]),
                             "rejected": int(commands[CommandInfo.REJECTED]),
                             "foreign": int(commands[CommandInfo.FOREIGN]),
                             "dropped": int(commands[CommandInfo.SEQUENCE_GAPS]),
                             "watchdog_trips": int(commands[CommandInfo.WATCHDOG_TRIPS])}
    if monitor is not None:
        stats.update(monitor.summary())
    return stats


def build_lcm_loopback_simulation(scenario, meshcat=None, lcm_url: str | None = None):
    """(Simulation, LcmLoopbackStation, LcmTrafficMonitor) of ``scenario`` through LCM.

    ``build_simulation(scenario, meshcat, wrap_station=...)`` builds the experiment with the
    simulated station Diagram replaced by the loopback station around it (same ports; no
    ``reset`` input: DAMP stays latched for the run).
    """
    description = load_robot_description(scenario.robot.name, packages=scenario.robot.packages)
    robot = robot_interface(description)
    config = scenario.hardware.station or HardwareStationConfig()
    made = {}

    def wrap_station(station):
        loopback = make_lcm_loopback_station(
            station, robot, config, lcm_url=lcm_url or DEFAULT_LOOPBACK_URL,
            control_period=scenario.controller.period, expose_reset=False)
        made["station"] = loopback
        made["monitor"] = LcmTrafficMonitor(loopback.lcm, config.status_channel,
                                            config.command_channel)
        return loopback

    sim = simulation.build_simulation(scenario, meshcat=meshcat, wrap_station=wrap_station)
    return sim, made["station"], made["monitor"]
