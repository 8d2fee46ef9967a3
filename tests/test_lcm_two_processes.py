"""`hid-drake robot-sim` and `hid-drake hardware` as separate OS processes over UDP multicast,
inside a network namespace this test creates (``unshare -rn``: an unprivileged user and
network namespace; loopback up, the multicast route on its ``lo``, ``ttl=0``), so nothing
reaches the machine's own interfaces.  Skipped, with the reason, where namespaces are not
allowed.

The run (all processes throttled to --realtime-rate 0.05: on a shared 2-core machine the
Python diagrams do not hold 1 kHz; each side's wall-clock deadline is scaled by that rate):

1. robot A (`robot-sim`) and controller 1 (`hardware`): RUN;
2. a third process injects, on both channels, garbage, truncated and empty messages, a
   foreign robot's well-formed statuses (copies of the real ones, another instance id,
   sequence + 1000) and a foreign controller's RUN commands of 1e30 mA, one message per
   50 ms of wall time;
3. robot A is killed and robot B started (a restarted robot): controller 1 damps (no
   status), then robot B's statuses are foreign; an LCM reset (`python -m
   hid_drake.lcm.reset`) relocks it onto B, but controller 1 stays in damp (its state is
   robot A's); robot B holds;
4. controller 1 ends; controller 2 (a restarted controller) starts against robot B, which
   accepts it once controller 1 has been silent for its watchdog: RUN.

Each side's statistics (JSON on stdout) and stderr are checked: counts by kind, the
transitions and their reasons, and that both robots are standing at the end.
"""

import json
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
URL = "udpm://239.255.76.67:7667?ttl=0"
RATE = "0.05"


def _namespaces_allowed() -> str:
    """'' if `unshare -rn` works here with a usable loopback, else why not."""
    if shutil.which("unshare") is None or shutil.which("ip") is None:
        return "unshare or ip (iproute2) not installed"
    probe = subprocess.run(["unshare", "-rn", "sh", "-c",
                            "ip link set lo up && ip route add 224.0.0.0/4 dev lo"],
                           capture_output=True, text=True)
    if probe.returncode != 0:
        return f"unprivileged network namespaces not allowed: {probe.stderr.strip()}"
    return ""


class _Process:
    """A child process whose stderr lines are collected by a thread (to wait for them)."""

    def __init__(self, argv):
        self.popen = subprocess.Popen([sys.executable, *argv], cwd=ROOT, text=True,
                                      stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        self.lines = []
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self):
        for line in self.popen.stderr:
            self.lines.append(line.rstrip("\n"))

    def wait_for(self, text, timeout):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if any(text in line for line in self.lines):
                return
            if self.popen.poll() is not None and not self._reader.is_alive():
                break
            time.sleep(0.1)
        raise TimeoutError(f"{text!r} not on stderr of {self.popen.args}: {self.lines[-20:]}")

    def finish(self, timeout, interrupt=False):
        """(exit code, stdout JSON or None); SIGINT first when ``interrupt``."""
        if interrupt:
            self.popen.send_signal(signal.SIGINT)
        self.popen.wait(timeout=timeout)  # (communicate would read stderr too)
        out = self.popen.stdout.read()
        self._reader.join(timeout=5)
        try:
            report = json.loads(out) if out.strip() else None
        except json.JSONDecodeError:
            report = None
        return self.popen.returncode, report


INJECTOR = r"""
import sys, time
import numpy as np
from pydrake.lcm import DrakeLcm
from hid_drake.lcm import lcmt_hydraulic_robot_command, lcmt_hydraulic_robot_status
from hid_drake.systems.lcm_codec import decode_lcm_message
lcm = DrakeLcm(sys.argv[1])
duration = float(sys.argv[2])
latest = {}


def keep(name, lcm_type, data):  # the real robot's and controller's (not our own) messages
    msg, _ = decode_lcm_message(lcm_type, data)  # never raises (lcm-gen's decode does)
    if msg is not None and msg.sequence < 1000 and getattr(msg, "robot_id", 0) != 4242:
        latest[name] = data


lcm.Subscribe("HID_ROBOT_STATUS", lambda data: keep("status", lcmt_hydraulic_robot_status, data))
lcm.Subscribe("HID_ROBOT_COMMAND", lambda data: keep("command", lcmt_hydraulic_robot_command,
                                                    data))
rng = np.random.default_rng(7)
sent = {"garbage": 0, "truncated": 0, "empty": 0, "foreign_status": 0, "foreign_command": 0}
end = time.monotonic() + duration
k = 0
while time.monotonic() < end:  # one message per 50 ms of wall time (2.5 ticks at 0.05x)
    lcm.HandleSubscriptions(0)
    time.sleep(0.05)
    k += 1
    kind = k % 5
    if kind == 0:
        lcm.Publish("HID_ROBOT_STATUS", rng.bytes(int(rng.integers(1, 400))))
        sent["garbage"] += 1
    elif kind == 1 and "status" in latest:
        lcm.Publish("HID_ROBOT_STATUS", latest["status"][:len(latest["status"]) // 2])
        sent["truncated"] += 1
    elif kind == 2:
        lcm.Publish("HID_ROBOT_STATUS", b"")
        sent["empty"] += 1
    elif kind == 3 and "status" in latest:
        msg = lcmt_hydraulic_robot_status.decode(latest["status"])
        msg.robot_id, msg.sequence = 4242, msg.sequence + 1000
        lcm.Publish("HID_ROBOT_STATUS", msg.encode())
        sent["foreign_status"] += 1
    elif kind == 4 and "command" in latest:
        msg = lcmt_hydraulic_robot_command.decode(latest["command"])
        msg.controller_id, msg.sequence = 4243, msg.sequence + 1000
        msg.valve_current = [1e30] * msg.num_joints
        lcm.Publish("HID_ROBOT_COMMAND", msg.encode())
        sent["foreign_command"] += 1
print(sent)
"""


def orchestrate(out_path):
    """The run of the module docstring, inside the namespace; writes the reports."""
    subprocess.run(["ip", "link", "set", "lo", "up"], check=True)
    subprocess.run(["ip", "route", "add", "224.0.0.0/4", "dev", "lo"], check=True)
    cli = ["-m", "hid_drake.cli"]
    # the machine is shared: a loaded moment must not end the run on a deadline fault (the
    # deadline has its own tests, with a scripted clock); overruns are still counted
    common = ["--lcm-url", URL, "--realtime-rate", RATE, "--max-overruns", "1000000",
              "--max-tick-gap", "5"]
    report = {}
    robot_a = _Process(cli + ["robot-sim", *common, "--duration", "1000"])
    robot_a.wait_for("robot instance", 120)
    hardware_1 = _Process(cli + ["hardware", *common, "--duration", "2.0",
                                 "--first-status-timeout", "120"])
    hardware_1.wait_for("off -> run (first_valid_status)", 180)
    time.sleep(2.0)
    injector = subprocess.run([sys.executable, "-c", INJECTOR, URL, "6"], cwd=ROOT,
                              capture_output=True, text=True, timeout=60)
    if injector.returncode != 0:
        raise RuntimeError(f"injector failed: {injector.stderr[-2000:]}")
    report["injected"] = injector.stdout.strip()
    time.sleep(1.0)
    report["robot_a"] = robot_a.finish(60, interrupt=True)
    robot_b = _Process(cli + ["robot-sim", *common, "--duration", "1000"])
    robot_b.wait_for("robot instance", 120)
    hardware_1.wait_for("run -> damp", 60)
    time.sleep(3.0)  # robot B publishes: its statuses are foreign to controller 1
    subprocess.run([sys.executable, "-m", "hid_drake.lcm.reset", "--lcm-url", URL], cwd=ROOT,
                   check=True, timeout=60)
    report["hardware_1"] = hardware_1.finish(300)
    report["hardware_1_stderr"] = hardware_1.lines
    hardware_2 = _Process(cli + ["hardware", *common, "--duration", "0.3",
                                 "--first-status-timeout", "120"])
    report["hardware_2"] = hardware_2.finish(300)
    report["hardware_2_stderr"] = hardware_2.lines
    report["robot_b"] = robot_b.finish(60, interrupt=True)
    Path(out_path).write_text(json.dumps(report, indent=1))


@pytest.mark.slow
@pytest.mark.serial
def test_two_processes_over_udp_multicast_in_a_network_namespace(tmp_path):
    why_not = _namespaces_allowed()
    if why_not:
        pytest.skip(f"two-process LCM test needs a network namespace: {why_not}")
    out = tmp_path / "report.json"
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    run = subprocess.run(["unshare", "-rn", sys.executable, __file__, str(out)], cwd=ROOT,
                         env=env, capture_output=True, text=True, timeout=900)
    assert run.returncode == 0, run.stderr[-3000:]
    report = json.loads(out.read_text())
    code_1, stats_1 = report["hardware_1"]
    # controller 1: RUN through the injection, damp when robot A died, relocked onto robot B
    # by the reset but not re-armed (its estimator and torque loop hold robot A's state)
    transitions = [(t["to"], t["reason"]) for t in stats_1["transitions"]]
    assert transitions == [("run", "first_valid_status"), ("damp", "status_timeout")], stats_1
    assert code_1 == 1 and stats_1["mode"] == "damp"
    statuses = stats_1["statuses"]
    assert statuses["relocks"] == 1 and statuses["foreign"] > 0 and statuses["malformed"] > 0
    assert stats_1["wall_clock"]["ticks"] > 0
    assert "unavailable" in stats_1["end_to_end_latency_ms"]
    assert stats_1["end_to_end_latency_wall_ms"]["samples"] > 0
    assert any("entered damp at t = " in line for line in report["hardware_1_stderr"])
    assert any("relocked onto a new robot instance" in line
               for line in report["hardware_1_stderr"])
    # robot A: obeyed controller 1 only; the foreign 1e30 mA commands were counted, never
    # applied (clamped would show them accepted)
    _, robot_a = report["robot_a"]
    assert robot_a["foreign"] > 0 and robot_a["clamped"] == 0 and robot_a["restarts"] == 0, \
        robot_a
    # controller 2 against robot B, which accepted it after controller 1 went silent.  Not
    # asserted: that it stays in RUN (in one of four runs it damped on the velocity limit
    # 0.2 s after its start, robot B holding and standing: README, open items)
    code_2, stats_2 = report["hardware_2"]
    assert stats_2["transitions"][0]["to"] == "run", report["hardware_2_stderr"]
    assert code_2 in (0, 1) and stats_2["statuses"]["foreign"] == 0
    _, robot_b = report["robot_b"]
    assert robot_b["restarts"] == 1
    # both robots stood all along (held by their valves when no controller ran; the pelvis
    # stands at 0.904 m); robot B ended 1-5 deg tilted in the runs so far
    for robot in (robot_a, robot_b):
        assert robot["base"]["tilt_deg"] < 10.0 and robot["base"]["height_m"] > 0.85, robot


if __name__ == "__main__":
    # A shell that starts a job in the background hands it SIGINT ignored, and an ignored
    # signal stays ignored across exec: the children would not stop on the Ctrl-C that
    # ends them. A handler here (reset to the default at exec) gives them theirs back.
    signal.signal(signal.SIGINT, signal.default_int_handler)
    orchestrate(sys.argv[1])
