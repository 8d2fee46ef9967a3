# Hydraulics of humanoid25 (the 25-DoF timing-study robot): the legs, supply and
# valves are those of sarcos_lower_body (see models/sarcos_lower_body_hydraulics.yaml
# for where every number comes from); the torso and arm joints add two small
# cylinders below. Same design rules, checked in tests/test_hydraulic_actuator.py:
# stall torque >= 1.2 x every URDF effort limit (here 1.39-1.57 x), no-load speed
# > 6 rad/s (23-80 rad/s), and at a 1 ms step the oil-column modes against the
# free-floating inertias stay at omega h <= 1.56 (1.72 with every joint at its
# stiffest stroke position); the torque-loop gains follow the same formulas
# (kp = 2 pi 30 Hz / K_F at the standing pose, ki = 80 kp, K = 0.8 K_nominal).
#   joint              A [cm^2] r [m]  stroke  stall [N m]   I [kg m^2]  omega h
#   torso_rotation      2.639   0.040   68 mm  222 (1.48x)    0.105      0.42
#   torso_flexion       3.738   0.040   60 mm  314 (1.57x)    0.122      0.54
#   torso_adduction     2.639   0.040   44 mm  222 (1.48x)    0.267      0.31
#   shoulder_flexion    2.639   0.025  104 mm  139 (1.39x)    0.075      0.28
#   shoulder_adduction  2.639   0.025   74 mm  139 (1.39x)    0.168      0.23
#   shoulder_rotation   1.728   0.025   79 mm   91 (1.51x)    0.0041     0.97
#   elbow_flexion       1.728   0.025   66 mm   91 (1.51x)    0.0121     0.66
robot: humanoid25
supply:
  # 21 MPa = 3000 psi: the supply pressure of the Moog Type 30 catalogue (rated
  # "at 3000 psi / 210 bar") and of the Sarcos hydraulic humanoids.
  supply_pressure: 21.0e6
  # Return line, gauge pressure (the model's pressures are gauge).
  tank_pressure: 0.0
  # Effective bulk modulus: mineral oil ~1.5-1.7 GPa at 200 bar, lowered by
  # entrained air and the compliance of seals, walls and lines; 1.0 GPa is the
  # low end of the usual 1-1.5 GPa design range for servo actuators.
  bulk_modulus: 1.0e9
valves:
  moog_series_30:
    # Rated current: a catalogue coil option (the Type 30 offers several); only
    # scales the command: the loop gains below are per mA.
    rated_current_ma: 10.0
    # Moog Type 30 catalogue: Series 30 maximum rated flow 3.1 gpm = 12 L/min.
    rated_flow_lpm: 12.0
    # Servovalves are rated at a 1000 psi = 70 bar *total* valve drop (35 bar per
    # metering land, no load); used here. (Reading the catalogue's "at 3000 psi" as
    # the rating drop would lower K_v by sqrt(3): no-load speeds 13-30 rad/s,
    # still above the 6 rad/s limit.)
    rated_pressure_drop: 7.0e6
    # Spool: second order; the Series 30 is a high-response valve (-90 deg phase
    # between 100 and 200 Hz for typical models): 150 Hz, damping 0.7.
    bandwidth: 150.0
    damping_ratio: 0.7
    # Internal leakage at null with blocked ports, excluding the pilot stage's flow
    # (assumed; a few tenths of a L/min is typical of small servovalves). It sets
    # the pressures at null (p_s/2 in both chambers) and a small pressure-flow
    # coefficient.
    null_leakage_lpm: 0.4
    # delta of g(dp) = dp (dp^2 + delta^2)^(-1/4): 0.5 bar, where orifice flow
    # stops being turbulent; within 0.25 % of sqrt above 5 bar.
    transition_pressure: 5.0e4
cylinders:
  # Double-rod (equal-area) cylinders: equal stall torque both ways and zero force
  # at p_a = p_b = p_s/2 with the spool centred. Bores/rods are the smallest
  # round sizes (mm) meeting the 1.2 x effort margin with the lever arms of `joints`.
  hip_flexion_knee:          # 200 N m joints
    bore_diameter: 0.024
    rod_diameter: 0.010
    double_rod: true
    # Valve manifold-mounted on the cylinder: ports and passages, per chamber.
    dead_volume: 3.0e-6
    # Piston travel left at each end at the joint's position limits.
    end_clearance: 0.002
    # Seal friction of a small low-friction servo cylinder: viscous 500 N s/m,
    # Coulomb 20 N smoothed over 1 cm/s (the smoothing slope 2000 N s/m acts as
    # explicit damping at 1 ms: it must stay well below 2 I / (r^2 h) of the
    # lightest joints, ~ 9600 N s/m for ankle adduction).
    viscous_friction: 500.0
    coulomb_friction: 20.0
    coulomb_velocity: 0.01
    # Cross-piston leakage (laminar): 0.013 L/min at 21 MPa across the piston.
    leakage: 1.0e-14
  hip_adduction:             # 180 N m
    bore_diameter: 0.022
    rod_diameter: 0.010
    double_rod: true
    dead_volume: 3.0e-6
    end_clearance: 0.002
    viscous_friction: 500.0
    coulomb_friction: 20.0
    coulomb_velocity: 0.01
    leakage: 1.0e-14
  hip_rotation:              # 150 N m
    bore_diameter: 0.020
    rod_diameter: 0.008
    double_rod: true
    dead_volume: 3.0e-6
    end_clearance: 0.002
    viscous_friction: 500.0
    coulomb_friction: 20.0
    coulomb_velocity: 0.01
    leakage: 1.0e-14
  ankle:                     # 100-120 N m
    bore_diameter: 0.020
    rod_diameter: 0.008
    double_rod: true
    # Valves on the shank (keeps the foot light), connected by ~0.4 m of 6 mm
    # bore line (11 cm^3) + manifold: 12 cm^3 per chamber. This also keeps the
    # free-floating foot modes at omega h <= 1.4 at 1 ms (see sarcos_lower_body_hydraulics.yaml).
    dead_volume: 1.2e-5
    end_clearance: 0.002
    viscous_friction: 500.0
    coulomb_friction: 20.0
    coulomb_velocity: 0.01
    leakage: 1.0e-14
  # Arm cylinders: valves on the cylinders (3 cm^3 dead volume), friction as the legs'.
  arm:                       # shoulder flexion/adduction, 100 N m
    bore_diameter: 0.020
    rod_diameter: 0.008
    double_rod: true
    dead_volume: 3.0e-6
    end_clearance: 0.002
    viscous_friction: 500.0
    coulomb_friction: 20.0
    coulomb_velocity: 0.01
    leakage: 1.0e-14
  forearm:                   # shoulder rotation, elbow, 60 N m
    bore_diameter: 0.016
    rod_diameter: 0.006
    double_rod: true
    dead_volume: 3.0e-6
    end_clearance: 0.002
    viscous_friction: 500.0
    coulomb_friction: 20.0
    coulomb_velocity: 0.01
    leakage: 1.0e-14
torque_loops:
  # Eq. (15) gains, computed as for sarcos_lower_body (see that file; hip_flexion
  # 0.8 x and hip_rotation 0.75 x the 30 Hz value, as there), and lowered likewise
  # where the loop is not stable at the ends of the stroke with this robot's
  # inertias: torso_rotation 0.7 x, torso_flexion 0.5 x, shoulder_flexion 0.8 x (about
  # 0.9 x the largest factor stable at every stroke position).
  hip_flexion:       # K_F = 1.278e6 N/(s mA), K_nominal = 10.79 mA/(m/s)
    kp: 0.000118
    ki: 0.00944
    kd: 0.0
    derivative_cutoff: 100.0
    velocity_gain: 8.63
    bias: 0.0
    velocity_filter_time_constant: 0.0
  hip_adduction:     # K_F = 2.107e6 N/(s mA), K_nominal = 8.706 mA/(m/s)
    kp: 8.95e-05
    ki: 0.00716
    kd: 0.0
    derivative_cutoff: 100.0
    velocity_gain: 6.96
    bias: 0.0
    velocity_filter_time_constant: 0.004
  hip_rotation:      # K_F = 1.675e6 N/(s mA), K_nominal = 7.618 mA/(m/s)
    kp: 8.48e-05
    ki: 0.00675
    kd: 0.0
    derivative_cutoff: 100.0
    velocity_gain: 6.09
    bias: 0.0
    velocity_filter_time_constant: 0.004
  knee_flexion:      # K_F = 1.716e6 N/(s mA), K_nominal = 10.79 mA/(m/s)
    kp: 0.00011
    ki: 0.00879
    kd: 0.0
    derivative_cutoff: 100.0
    velocity_gain: 8.63
    bias: 0.0
    velocity_filter_time_constant: 0.0
  ankle_rotation:    # K_F = 1.155e6 N/(s mA), K_nominal = 7.618 mA/(m/s)
    kp: 0.000163
    ki: 0.0131
    kd: 0.0
    derivative_cutoff: 100.0
    velocity_gain: 6.09
    bias: 0.0
    velocity_filter_time_constant: 0.004
  ankle_flexion:     # K_F = 1.020e6 N/(s mA), K_nominal = 7.618 mA/(m/s)
    kp: 0.000185
    ki: 0.0148
    kd: 0.0
    derivative_cutoff: 100.0
    velocity_gain: 6.09
    bias: 0.0
    velocity_filter_time_constant: 0.004
  ankle_adduction:   # K_F = 1.205e6 N/(s mA), K_nominal = 7.618 mA/(m/s)
    kp: 0.000156
    ki: 0.0125
    kd: 0.0
    derivative_cutoff: 100.0
    velocity_gain: 6.09
    bias: 0.0
    velocity_filter_time_constant: 0.004
  torso_rotation:    # K_F = 1.527e6 N/(s mA), K_nominal = 7.618 mA/(m/s)
    kp: 8.61e-05
    ki: 0.00691
    kd: 0.0
    derivative_cutoff: 100.0
    velocity_gain: 6.09
    bias: 0.0
    velocity_filter_time_constant: 0.004
  torso_flexion:     # K_F = 2.024e6 N/(s mA), K_nominal = 10.79 mA/(m/s)
    kp: 4.66e-05
    ki: 0.00373
    kd: 0.0
    derivative_cutoff: 100.0
    velocity_gain: 8.63
    bias: 0.0
    velocity_filter_time_constant: 0.004
  torso_adduction:   # K_F = 2.076e6 N/(s mA), K_nominal = 7.618 mA/(m/s)
    kp: 9.08e-05
    ki: 0.00726
    kd: 0.0
    derivative_cutoff: 100.0
    velocity_gain: 6.09
    bias: 0.0
    velocity_filter_time_constant: 0.004
  shoulder_flexion:  # K_F = 1.251e6 N/(s mA), K_nominal = 7.618 mA/(m/s)
    kp: 0.000121
    ki: 0.00968
    kd: 0.0
    derivative_cutoff: 100.0
    velocity_gain: 6.09
    bias: 0.0
    velocity_filter_time_constant: 0.004
  shoulder_adduction: # K_F = 1.887e6 N/(s mA), K_nominal = 7.618 mA/(m/s)
    kp: 9.99e-05
    ki: 0.00799
    kd: 0.0
    derivative_cutoff: 100.0
    velocity_gain: 6.09
    bias: 0.0
    velocity_filter_time_constant: 0.004
  shoulder_rotation: # K_F = 1.218e6 N/(s mA), K_nominal = 4.988 mA/(m/s)
    kp: 0.000155
    ki: 0.0124
    kd: 0.0
    derivative_cutoff: 100.0
    velocity_gain: 3.99
    bias: 0.0
    velocity_filter_time_constant: 0.004
  elbow_flexion:     # K_F = 1.706e6 N/(s mA), K_nominal = 4.988 mA/(m/s)
    kp: 0.00011
    ki: 0.00884
    kd: 0.0
    derivative_cutoff: 100.0
    velocity_gain: 3.99
    bias: 0.0
    velocity_filter_time_constant: 0.004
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
  torso_rotation: {lever_arm: 0.04, valve: moog_series_30, cylinder: hip_rotation, torque_loop: torso_rotation}
  torso_flexion: {lever_arm: 0.04, valve: moog_series_30, cylinder: hip_flexion_knee, torque_loop: torso_flexion}
  torso_adduction: {lever_arm: 0.04, valve: moog_series_30, cylinder: hip_rotation, torque_loop: torso_adduction}
  l_shoulder_flexion: {lever_arm: 0.025, valve: moog_series_30, cylinder: arm, torque_loop: shoulder_flexion}
  l_shoulder_adduction: {lever_arm: 0.025, valve: moog_series_30, cylinder: arm, torque_loop: shoulder_adduction}
  l_shoulder_rotation: {lever_arm: 0.025, valve: moog_series_30, cylinder: forearm, torque_loop: shoulder_rotation}
  l_elbow_flexion: {lever_arm: 0.025, valve: moog_series_30, cylinder: forearm, torque_loop: elbow_flexion}
  r_shoulder_flexion: {lever_arm: 0.025, valve: moog_series_30, cylinder: arm, torque_loop: shoulder_flexion}
  r_shoulder_adduction: {lever_arm: 0.025, valve: moog_series_30, cylinder: arm, torque_loop: shoulder_adduction}
  r_shoulder_rotation: {lever_arm: 0.025, valve: moog_series_30, cylinder: forearm, torque_loop: shoulder_rotation}
  r_elbow_flexion: {lever_arm: 0.025, valve: moog_series_30, cylinder: forearm, torque_loop: elbow_flexion}
