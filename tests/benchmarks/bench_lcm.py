"""LCM link benchmark: end-to-end latency and the hardware station's tick time.

    python tests/benchmarks/bench_lcm.py [--seconds S]

1. Tick time of the HardwareStation for the paper's robot (sarcos_lower_body: 14 joints,
   2 feet): a scripted robot publishes one (pre-encoded) status per 1 ms tick on memq://, a
   constant valve command goes in, and the Simulator advances tick by tick.  The same loop
   around a diagram with only the LcmInterfaceSystem is the baseline (publishing, pumping,
   stepping); the difference is what the station costs per tick (subscriber, decoder,
   supervisor, encoder, publisher).  Thread CPU time (time.thread_time) and wall time
   (time.perf_counter).
2. End-to-end latency: the HardwareStation and a RobotStandIn around a first-order fake
   robot (tests/lcm_fakes.py) with a PD valve controller, one memq:// bus, as fast as
   possible and at real-time rate 1: command published -> first status naming it in
   command_sequence, by the messages' clocks (simulated time) and by the wall clock, and the
   cost per tick of the whole loop.
3. The full chain (the simulated station with hydraulics and sensors, the controller
   Diagram) of the balance experiment with a 100 N push, directly wired and through LCM
   (``build_lcm_loopback_simulation``): thread CPU and wall time per tick, and the latency.

Prints figures; asserts nothing.
"""

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from pydrake.lcm import DrakeLcm
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.lcm import LcmInterfaceSystem
from pydrake.systems.primitives import ConstantVectorSource

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from lcm_fakes import IMU_AT_REST, NAMES, N, PdValveController, make_fake_station  # noqa: E402

from hid_drake.diagrams.hardware import (  # noqa: E402
    RobotInterface,
    make_hardware_station,
    robot_interface,
)
from hid_drake.diagrams.interface import connect_station_and_controller  # noqa: E402
from hid_drake.diagrams.robot_stand_in import make_lcm_loopback_station  # noqa: E402
from hid_drake.experiments.lcm_loopback import LcmTrafficMonitor, lcm_statistics  # noqa: E402
from hid_drake.lcm import DEFAULT_COMMAND_CHANNEL, DEFAULT_STATUS_CHANNEL  # noqa: E402
from hid_drake.robots import load_robot_description  # noqa: E402
from hid_drake.systems.lcm_codec import make_status_message  # noqa: E402
from hid_drake.diagrams.scenario import DisturbancesScenario, ExperimentScenario

DT = 1e-3


def _stats(values_s) -> str:
    v = np.asarray(values_s) * 1e3
    return (f"median {np.median(v):.3f} ms, p99 {np.percentile(v, 99):.3f} ms, "
            f"max {v.max():.3f} ms")


def _scripted_loop(diagram, lcm, messages, with_valve_input):
    simulator = Simulator(diagram)
    simulator.Initialize()
    wall, cpu = [], []
    for k, data in enumerate(messages):
        w0, c0 = time.perf_counter(), time.thread_time()
        lcm.Publish(DEFAULT_STATUS_CHANNEL, data)
        simulator.AdvanceTo((k + 1) * DT)
        cpu.append(time.thread_time() - c0)
        wall.append(time.perf_counter() - w0)
    return np.array(wall), np.array(cpu), simulator


def bench_station_tick(ticks: int):
    description = load_robot_description("sarcos_lower_body")
    robot = robot_interface(description)
    n, c = robot.num_joints, robot.num_contacts
    rng = np.random.default_rng(0)
    # joint positions inside every joint's limits (the decoder rejects a status out of range)
    messages = [make_status_message(robot.joint_names, rng.uniform(0.0, 0.1, size=n),
                                    rng.normal(size=n),
                                    rng.normal(size=n) * 100, IMU_AT_REST,
                                    rng.normal(size=6 * c), utime=1000 * k, sequence=k + 1
                                    ).encode() for k in range(ticks)]
    results = {}
    for label in ("baseline", "station"):
        lcm = DrakeLcm(f"memq://bench_tick_{label}")
        builder = DiagramBuilder()
        if label == "station":
            station = builder.AddSystem(make_hardware_station(robot, lcm=lcm))
            valves = builder.AddSystem(ConstantVectorSource(np.full(n, 1.0)))
            builder.Connect(valves.get_output_port(), station.GetInputPort("valve_command"))
        else:
            builder.AddSystem(LcmInterfaceSystem(lcm))
        lcm.Subscribe(DEFAULT_COMMAND_CHANNEL, lambda data: None)
        wall, cpu, simulator = _scripted_loop(builder.Build(), lcm, messages, label == "station")
        results[label] = (wall[ticks // 10:], cpu[ticks // 10:])  # skip the warm-up
        if label == "station":
            context = station.GetMyContextFromRoot(simulator.get_context())
            accepted = station.GetOutputPort("status_info").Eval(context)[5]
    print(f"HardwareStation tick, sarcos_lower_body ({n} joints, {c} feet), {ticks} ticks "
          f"(accepted {accepted:.0f} statuses):")
    for label, (wall, cpu) in results.items():
        print(f"  {label:9s} wall {_stats(wall)}; CPU {_stats(cpu)}")
    wall_extra = np.median(results["station"][0]) - np.median(results["baseline"][0])
    cpu_extra = np.median(results["station"][1]) - np.median(results["baseline"][1])
    print(f"  station cost per tick (median difference): wall {wall_extra * 1e3:.3f} ms, "
          f"CPU {cpu_extra * 1e3:.3f} ms")


def bench_loop_latency(seconds: float, realtime_rate: float):
    robot = RobotInterface("fake", NAMES, ("left", "right"), np.full(N, 10.0), np.full(N, 10.0))
    builder = DiagramBuilder()
    station = builder.AddSystem(make_lcm_loopback_station(
        make_fake_station(), robot, lcm_url=f"memq://bench_loop_{realtime_rate}"))
    controller = builder.AddSystem(PdValveController(np.full(N, 0.3), kp=5.0))
    connect_station_and_controller(builder, station, controller)
    monitor = LcmTrafficMonitor(station.lcm, DEFAULT_STATUS_CHANNEL, DEFAULT_COMMAND_CHANNEL)
    simulator = Simulator(builder.Build())
    simulator.set_target_realtime_rate(realtime_rate)
    simulator.Initialize()
    w0, c0 = time.perf_counter(), time.thread_time()
    simulator.AdvanceTo(seconds)
    wall, cpu = time.perf_counter() - w0, time.thread_time() - c0
    stats = lcm_statistics(station, simulator.get_context(), monitor)
    ticks = seconds / DT
    rate = "as fast as possible" if realtime_rate == 0 else f"real-time rate {realtime_rate:g}"
    print(f"Loopback (stand-in + fake robot + hardware station + PD controller), {seconds:g} s, "
          f"{rate}:")
    print(f"  per tick: wall {wall / ticks * 1e3:.3f} ms, CPU {cpu / ticks * 1e3:.3f} ms "
          f"(real-time factor {seconds / wall:.2f}x)")
    lat, lat_wall = monitor.latencies, monitor.wall_latencies
    print(f"  end-to-end latency, messages' clocks: {_stats(lat)} ({lat.size} commands)")
    print(f"  end-to-end latency, wall clock:       {_stats(lat_wall)}")
    print(f"  statuses {stats['status_messages']}, commands {stats['command_messages']}, "
          f"dropped {stats['statuses']['dropped']}, rejected {stats['statuses']['rejected']}, "
          f"safe-mode entries {stats['safe_mode_entries']}")


def bench_full_chain(seconds: float):
    from hid_drake.diagrams.scenario import Scenario, PushScenario
    from hid_drake.diagrams.simulation import build_simulation
    from hid_drake.experiments.balance import run_balance
    from hid_drake.experiments.lcm_loopback import build_lcm_loopback_simulation
    scenario = Scenario(
        experiment=ExperimentScenario(duration=seconds, meshcat=False),
        disturbances=DisturbancesScenario(pushes=[PushScenario(start_time=0.3, duration=0.1,
                                                               force=100.0)]))
    print(f"Full chain (hydraulics, realistic sensors, leg-kinematics estimator, HID), "
          f"{seconds:g} s with a 100 N push:")
    for label in ("direct", "through LCM"):
        if label == "direct":
            sim, monitor = build_simulation(scenario), None
        else:
            sim, _, monitor = build_lcm_loopback_simulation(scenario, lcm_url="memq://bench_full")
        w0, c0 = time.perf_counter(), time.thread_time()
        run = run_balance(scenario, sim=sim)   # simulation + log extraction and metrics
        cpu, wall = time.thread_time() - c0, time.perf_counter() - w0
        ticks = seconds / DT
        text = (f"  {label:12s} per tick (incl. evaluation): wall {wall / ticks * 1e3:.3f} ms, "
                f"CPU {cpu / ticks * 1e3:.3f} ms (simulation alone: wall "
                f"{run.wall_time_s / ticks * 1e3:.3f} ms); survived {run.summary['survived']}, max CoM "
                f"deviation {run.summary['max_com_deviation_m'] * 1e3:.1f} mm")
        if monitor is not None:
            text += f"; latency {_stats(monitor.latencies)}"
        print(text)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=2.0)
    parser.add_argument("--full-chain-seconds", type=float, default=1.0,
                        help="simulated time of part 3 (0: skip it)")
    args = parser.parse_args()
    bench_station_tick(int(args.seconds / DT))
    bench_loop_latency(args.seconds, 0.0)
    bench_loop_latency(min(args.seconds, 1.0), 1.0)
    if args.full_chain_seconds > 0:
        bench_full_chain(args.full_chain_seconds)


if __name__ == "__main__":
    main()
