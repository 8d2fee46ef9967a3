"""Real-time factor of the full chain and where its time goes.

    python tests/benchmarks/bench_station.py [--duration 5] [--no-ideal]

The balance run of `hid-drake balance` (sarcos_lower_body, Table II, 100 N x 0.1 s
push at t = 1 s) with the default scenario: hydraulic actuators under the Eq. 15
torque loop, realistic sensors, the leg-kinematics estimator.

1. Unprofiled: wall-clock (perf_counter) and thread CPU (time.thread_time) of
   ``AdvanceTo(duration)``; real-time factor = simulated / wall (and / CPU).
2. Profiled, the same run: every Python callback of the chain's systems is wrapped
   (before the systems are built, so the bound methods Drake holds are the wrapped
   ones) and timed exclusively (a callback's time excludes the timed callbacks it
   evaluates through its input ports). Categories:
     controller  HierarchicalInverseDynamicsController update (the QP cascade)
     torque loop JointTorqueController update
     actuator    HydraulicActuator update and output cache
     sensors     JointEncoders, ImuOrientationSensor, ImuMeasurement,
                 NoisyVectorSensor (load cells, foot F/T) readings and sample updates,
                 FootWrenchSensor (contact results -> sole wrenches); Drake's own
                 Accelerometer/Gyroscope run inside these when pulled
     estimator   StateEstimator update and its cache entries
     plant+rest  what is left: the MultibodyPlant step (SAP), Drake's event dispatch,
                 the loggers, the push source, the selector gains
   Each in wall and thread CPU seconds, per simulated second and per 1 ms tick.
3. For comparison (unless --no-ideal): the ideal-torque, true-state loop (IDEAL_LOOP).
Run it when nothing else runs on the machine; it prints figures, it asserts nothing.
"""

from __future__ import annotations

import argparse
import functools
import time
from collections import defaultdict

from hid_drake.diagrams.scenario import (
    IDEAL_LOOP,
    DisturbancesScenario,
    ExperimentScenario,
    PushScenario,
    Scenario,
)
from hid_drake.diagrams.simulation import build_simulation
from hid_drake.experiments.balance import make_simulator
from hid_drake.systems import sensors as sensors_module
from hid_drake.systems.foot_wrench_sensor import FootWrenchSensor
from hid_drake.systems.hid_controller import HierarchicalInverseDynamicsController
from hid_drake.systems.hydraulic_actuator import HydraulicActuator
from hid_drake.systems.joint_torque_controller import JointTorqueController
from hid_drake.systems.state_estimator import StateEstimator

CATEGORIES = {
    "controller": [(HierarchicalInverseDynamicsController, ("_update",))],
    "torque loop": [(JointTorqueController, ("_update", "_initialize"))],
    "actuator": [(HydraulicActuator, ("_update", "_calc_outputs"))],
    "sensors": [(sensors_module.JointEncoders, ("_calc_measurement", "_initialize")),
                (sensors_module.SampledNoiseSystem, ("_on_unrestricted_sample", "_on_discrete_sample")),
                (sensors_module.ImuOrientationSensor, ("_calc_orientation",)),
                (sensors_module.ImuMeasurement, ("_calc_imu",)),
                (sensors_module.NoisyVectorSensor, ("_calc_reading",)),
                (FootWrenchSensor, ("_calc_wrench_cache",))],
    "estimator": [(StateEstimator, ("_on_update", "_on_initialization", "_calc_readings",
                                    "_calc_scratch_context", "_calc_foot_kinematics"))],
}


class ExclusiveProfiler:
    """Exclusive wall and thread-CPU time per category of wrapped callables."""

    def __init__(self):
        self.wall = defaultdict(float)
        self.cpu = defaultdict(float)
        self.calls = defaultdict(int)
        self._stack = []        # [child wall, child cpu] of each open call
        self._originals = []

    def wrap(self, category, owner, name):
        original = owner.__dict__[name]
        profiler = self

        @functools.wraps(original)
        def timed(*args, **kwargs):
            wall0, cpu0 = time.perf_counter(), time.thread_time()
            profiler._stack.append([0.0, 0.0])
            try:
                return original(*args, **kwargs)
            finally:
                wall, cpu = time.perf_counter() - wall0, time.thread_time() - cpu0
                child_wall, child_cpu = profiler._stack.pop()
                profiler.wall[category] += wall - child_wall
                profiler.cpu[category] += cpu - child_cpu
                profiler.calls[category] += 1
                if profiler._stack:
                    profiler._stack[-1][0] += wall
                    profiler._stack[-1][1] += cpu

        setattr(owner, name, timed)
        self._originals.append((owner, name, original))

    def install(self):
        for category, entries in CATEGORIES.items():
            for owner, names in entries:
                for name in names:
                    self.wrap(category, owner, name)

    def uninstall(self):
        for owner, name, original in reversed(self._originals):
            setattr(owner, name, original)
        self._originals.clear()


def scenario(duration, **choices):
    return Scenario(
        experiment=ExperimentScenario(duration=duration, meshcat=False),
        disturbances=DisturbancesScenario(pushes=[PushScenario(start_time=1.0, duration=0.1,
                                                               force=100.0)]),
        **choices)


def timed_run(sc):
    """(wall s, thread CPU s, simulation) of AdvanceTo(duration) after Initialize."""
    sim = build_simulation(sc)
    simulator = make_simulator(sim)
    simulator.Initialize()
    wall0, cpu0 = time.perf_counter(), time.thread_time()
    simulator.AdvanceTo(sc.experiment.duration)
    return time.perf_counter() - wall0, time.thread_time() - cpu0, sim


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--duration", type=float, default=5.0)
    parser.add_argument("--no-ideal", action="store_true", help="skip the ideal-loop comparison")
    args = parser.parse_args()
    T = args.duration
    ticks = round(T / 1e-3)
    print(f"full chain (hydraulic, realistic sensors, leg_kinematics), {T} s simulated, push 100 N at 1 s\n")

    wall, cpu, sim = timed_run(scenario(T))
    hid_cpu = sim.controller.profiler.cpu_times()
    print(f"unprofiled: wall {wall:.2f} s, thread CPU {cpu:.2f} s -> real-time factor {T / wall:.2f}x "
          f"(wall), {T / cpu:.2f}x (CPU)")
    print(f"  controller ticks (its TickProfiler, CPU): median {1e3 * sorted(hid_cpu)[len(hid_cpu) // 2]:.3f} ms")

    profiler = ExclusiveProfiler()
    profiler.install()
    try:
        wall_p, cpu_p, _ = timed_run(scenario(T))
    finally:
        profiler.uninstall()
    print(f"\nprofiled: wall {wall_p:.2f} s, thread CPU {cpu_p:.2f} s (real-time factor {T / wall_p:.2f}x)")
    print(f"  {'part':12s} {'wall s':>8s} {'CPU s':>8s} {'wall/tick':>10s} {'CPU/tick':>10s} {'CPU share':>9s}")
    rows = [(c, profiler.wall[c], profiler.cpu[c]) for c in CATEGORIES]
    rows.append(("plant+rest", wall_p - sum(profiler.wall.values()), cpu_p - sum(profiler.cpu.values())))
    for name, w, c in rows:
        print(f"  {name:12s} {w:8.3f} {c:8.3f} {1e6 * w / ticks:8.0f}us {1e6 * c / ticks:8.0f}us "
              f"{100 * c / cpu_p:8.1f}%")

    if not args.no_ideal:
        wall_i, cpu_i, _ = timed_run(scenario(T, **IDEAL_LOOP))
        print(f"\nideal loop (ideal torques, true state): wall {wall_i:.2f} s, thread CPU {cpu_i:.2f} s -> "
              f"real-time factor {T / wall_i:.2f}x (wall), {T / cpu_i:.2f}x (CPU)")


if __name__ == "__main__":
    main()
