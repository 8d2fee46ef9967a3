robot: sarcos_lower_body
supply:
  supply_pressure: 21.0e6
  tank_pressure: 0.0
  bulk_modulus: 1.0e9
valves:
  moog_series_30:
    rated_current_ma: 10.0
    rated_flow_lpm: 12.0
    rated_pressure_drop: 7.0e6
    bandwidth: 150.0
    damping_ratio: 0.7
    null_leakage_lpm: 0.4
    transition_pressure: 5.0e4
cylinders:
  hip_flexion_knee:
    bore_diameter: 0.024
    rod_diameter: 0.010
    double_rod: true
    dead_volume: 3.0e-6
    end_clearance: 0.002
    viscous_friction: 500.0
    coulomb_friction: 20.0
    coulomb_velocity: 0.01
    leakage: 1.0e-14
  hip_adduction:
    bore_diameter: 0.022
    rod_diameter: 0.010
    double_rod: true
    dead_volume: 3.0e-6
    end_clearance: 0.002
    viscous_friction: 500.0
    coulomb_friction: 20.0
    coulomb_velocity: 0.01
    leakage: 1.0e-14
  hip_rotation:
    bore_diameter: 0.020
    rod_diameter: 0.008
    double_rod: true
    dead_volume: 3.0e-6
    end_clearance: 0.002
    viscous_friction: 500.0
    coulomb_friction: 20.0
    coulomb_velocity: 0.01
    leakage: 1.0e-14
  ankle:
    bore_diameter: 0.020
    rod_diameter: 0.008
    double_rod: true
    dead_volume: 1.2e-5
    end_clearance: 0.002
    viscous_friction: 500.0
    coulomb_friction: 20.0
    coulomb_velocity: 0.01
    leakage: 1.0e-14
torque_loops:
  hip_flexion:  # K_F = 1.278e+06 N/(s mA) at the standing pose, K_nominal = 10.79 mA/(m/s)
    kp: 0.000148
    ki: 0.0118
    kd: 0.0
    derivative_cutoff: 100.0
    velocity_gain: 8.63
    bias: 0.0
  hip_adduction:  # K_F = 2.107e+06 N/(s mA) at the standing pose, K_nominal = 8.706 mA/(m/s)
    kp: 8.95e-05
    ki: 0.00716
    kd: 0.0
    derivative_cutoff: 100.0
    velocity_gain: 6.96
    bias: 0.0
  hip_rotation:  # K_F = 1.675e+06 N/(s mA) at the standing pose, K_nominal = 7.618 mA/(m/s)
    kp: 0.000113
    ki: 0.009
    kd: 0.0
    derivative_cutoff: 100.0
    velocity_gain: 6.09
    bias: 0.0
  knee_flexion:  # K_F = 1.716e+06 N/(s mA) at the standing pose, K_nominal = 10.79 mA/(m/s)
    kp: 0.00011
    ki: 0.00879
    kd: 0.0
    derivative_cutoff: 100.0
    velocity_gain: 8.63
    bias: 0.0
  ankle_rotation:  # K_F = 1.155e+06 N/(s mA) at the standing pose, K_nominal = 7.618 mA/(m/s)
    kp: 0.000163
    ki: 0.0131
    kd: 0.0
    derivative_cutoff: 100.0
    velocity_gain: 6.09
    bias: 0.0
  ankle_flexion:  # K_F = 1.02e+06 N/(s mA) at the standing pose, K_nominal = 7.618 mA/(m/s)
    kp: 0.000185
    ki: 0.0148
    kd: 0.0
    derivative_cutoff: 100.0
    velocity_gain: 6.09
    bias: 0.0
  ankle_adduction:  # K_F = 1.205e+06 N/(s mA) at the standing pose, K_nominal = 7.618 mA/(m/s)
    kp: 0.000156
    ki: 0.0125
    kd: 0.0
    derivative_cutoff: 100.0
    velocity_gain: 6.09
    bias: 0.0
joints:
  l_hip_flexion: {lever_arm: 0.04, valve: moog_series_30, cylinder: hip_flexion_knee, torque_loop: hip_flexion}
  l_hip_adduction: {lever_arm: 0.04, valve: moog_series_30, cylinder: hip_adduction, torque_loop: hip_adduction}
  l_hip_rotation: {lever_arm: 0.04, valve: moog_series_30, cylinder: hip_rotation, torque_loop: hip_rotation}
  l_knee_flexion: {lever_arm: 0.04, valve: moog_series_30, cylinder: hip_flexion_knee, torque_loop: knee_flexion}
  l_ankle_rotation: {lever_arm: 0.025, valve: moog_series_30, cylinder: ankle, torque_loop: ankle_rotation}
  l_ankle_flexion: {lever_arm: 0.03, valve: moog_series_30, cylinder: ankle, torque_loop: ankle_flexion}
  l_ankle_adduction: {lever_arm: 0.025, valve: moog_series_30, cylinder: ankle, torque_loop: ankle_adduction}
  r_hip_flexion: {lever_arm: 0.04, valve: moog_series_30, cylinder: hip_flexion_knee, torque_loop: hip_flexion}
  r_hip_adduction: {lever_arm: 0.04, valve: moog_series_30, cylinder: hip_adduction, torque_loop: hip_adduction}
  r_hip_rotation: {lever_arm: 0.04, valve: moog_series_30, cylinder: hip_rotation, torque_loop: hip_rotation}
  r_knee_flexion: {lever_arm: 0.04, valve: moog_series_30, cylinder: hip_flexion_knee, torque_loop: knee_flexion}
  r_ankle_rotation: {lever_arm: 0.025, valve: moog_series_30, cylinder: ankle, torque_loop: ankle_rotation}
  r_ankle_flexion: {lever_arm: 0.03, valve: moog_series_30, cylinder: ankle, torque_loop: ankle_flexion}
  r_ankle_adduction: {lever_arm: 0.025, valve: moog_series_30, cylinder: ankle, torque_loop: ankle_adduction}
