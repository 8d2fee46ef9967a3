# Hydraulics of sarcos_lower_body (Herzog et al. 2014, Sect. III-A: per joint a Moog
# Series 30 flow-control servo valve and a piston with a load cell; valve currents
# sent at 1 kHz). Schema and model: hid_drake/systems/hydraulic_actuator.py
# (loaded with pydrake.common.yaml.yaml_load_typed; every key is required).
# SI units unless the key says otherwise (_ma: mA, _lpm: L/min).
#
# The real robot's cylinder sizes, lever arms and line volumes are not published;
# the numbers below are a plausible stand-in, chosen so that (checked in
# tests/test_hydraulic_actuator.py):
#   - every URDF effort limit is reachable with margin: stall torque
#     (p_s - p_t) A r >= 1.2 x effort (the margins are 1.39-1.57 x);
#   - the no-load joint speed (rated current, each metering land dropping half
#     the supply pressure) is far above the URDF's 6 rad/s (23-52 rad/s);
#   - the oil-column stiffness k = r^2 beta (A^2/V_a + A^2/V_b) against the
#     robot's lightest (free-floating, joint-space) inertias gives omega h < 1.6
#     at a 1 ms plant step (coupling note below).
#
# Derived numbers (by hid_drake.systems.hydraulic_actuator.joint_parameters):
#   K_v = 12 L/min / sqrt(35 bar) = 1.069e-7 m^3/(s sqrt(Pa)) per unit spool opening;
#   no-load flow at 21 MPa: K_v sqrt(10.5 MPa) = 20.8 L/min;
#   null-leakage conductance per land G = 0.4 L/min / 21 MPa = 3.17e-13 m^3/(s Pa).
#
# Per joint (left = right), at the standing pose; I = 1/(M^-1)_jj of the free-floating
# robot (no contact: the lightest the joint ever sees), omega h at h = 1 ms:
#   joint             A [cm^2] r [m]  stroke  stall [N m]   speed   k [N m/rad]  I [kg m^2]  omega h
#   hip_flexion        3.738   0.040  108 mm  314 (1.57x)   23 r/s    22100        0.191      0.34
#   hip_adduction      3.016   0.040   48 mm  253 (1.41x)   29 r/s    29300        0.317      0.30
#   hip_rotation       2.639   0.040   60 mm  222 (1.48x)   33 r/s    20400        0.0236     0.93
#   knee_flexion       3.738   0.040  100 mm  314 (1.57x)   23 r/s    29600        0.0823     0.60
#   ankle_rotation     2.639   0.025   29 mm  139 (1.39x)   52 r/s     5500        0.0068     0.90
#   ankle_flexion      2.639   0.030   49 mm  166 (1.39x)   44 r/s     7000        0.0126     0.75
#   ankle_adduction    2.639   0.025   24 mm  139 (1.39x)   52 r/s     5700        0.0030     1.39
#   Coupled modes (eigenvalues of M^-1 K over the joints, free-floating): max omega h =
#   1.55 at the standing pose, 1.67 with every joint at its stiffest stroke position.
#
# Coupling with the 1 ms plant: Drake's default discrete MultibodyPlant steps first
# (unrestricted update), so the actuator integrates with the velocity of the step
# the plant has just taken: symplectic Euler, stable for omega h < 2 less what the
# explicit friction takes (module docstring). Checked in simulation at 1 ms: the
# free-floating robot in zero gravity with all torque loops at zero command decays
# (no hidden oscillation), and the standing robot under the HID balance
# controller with a 100 N push balances. With the ankle dead volume of the hips
# (3 cm^3) the free-floating foot modes reach omega h ~ 1.9 and ring undamped at
# 1 ms (they decay at 0.5 ms); hence the 12 cm^3 below (valves on the shank).
robot: sarcos_lower_body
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
    # free-floating foot modes at omega h <= 1.4 at 1 ms (see the top).
    dead_volume: 1.2e-5
    end_clearance: 0.002
    viscous_friction: 500.0
    coulomb_friction: 20.0
    coulomb_velocity: 0.01
    leakage: 1.0e-14
torque_loops:
  # Eq. (15), v = PID(F_des, F) + K xdot_piston + d. Blocked-piston force dynamics:
  # dF/dt = K_F i with K_F = A beta K_v sqrt(p_s/2) (1/V_a + 1/V_b) / i_rated
  # (an integrator behind the 150 Hz spool and the 1 ms command delay).
  # kp = 2 pi 30 Hz / K_F (K_F at the standing pose): a 30 Hz force loop, except
  # hip_flexion (0.8 x) and hip_rotation (0.75 x): at 30 Hz their loops are unstable
  # at the ends of the stroke, where K_F is several times larger (the largest factors
  # stable at every stroke position: 0.9 and 0.9). xdot_piston is the loop's own
  # difference quotient of the joint encoder through velocity_filter_time_constant
  # (JointTorqueController): 0 (raw) at hip and knee flexion, whose loops the 4 ms
  # lag of the station's joint_velocity destabilised at the stroke ends (the knee at
  # its straight-leg limit: a 144 Hz limit cycle after a 210 N push); 4 ms elsewhere
  # (the hip rotation loop with the raw quotient grew through LCM, which reads the
  # robot one period later). tests/test_joint_torque_controller.py checks the
  # linearised loop at the position limits.
  # ki = 80 kp [1/s] (integral zero at 13 Hz: removes the steady error the null
  # leakage causes); kd = 0 (no phase to gain through a filtered derivative
  # between the spool lag and the delay; the filter is configured anyway);
  # K = 0.6 K_nominal, K_nominal = i_rated A / (K_v sqrt(p_s/2)): the current whose
  # no-load flow matches the piston's displacement flow. Linearised stability of
  # the discrete loop (actuator + controller + the joint's inertia, 1 ms) holds for
  # 0.5 < K/K_nominal < 1.1 over every stroke position and 1-100x the free-floating
  # inertia; below, the stroke-end hip/knee loops oscillate at ~100 Hz, above, the
  # joint runs away. 0.6 rather than the window's middle: over LCM the controller reads
  # the robot one period later, and with 0.8 the loop ran away after a 100 N push
  # (tests/test_hardware_station.py); on the simulated station 0.6 and 0.8 balance
  # alike. d = 0: the modelled valve has no null bias and the cylinders
  # equal areas, so no holding current is needed.
  # Measured on a blocked joint (tests/test_joint_torque_controller.py): a 5 Hz
  # sine of half the effort limit is tracked within 4 % amplitude and 10 deg.
  hip_flexion:      # K_F = 1.278e6 N/(s mA), K_nominal = 10.79 mA/(m/s)
    kp: 0.000118
    ki: 0.00944
    kd: 0.0
    derivative_cutoff: 100.0
    velocity_gain: 6.4725
    bias: 0.0
    velocity_filter_time_constant: 0.0
  hip_adduction:    # K_F = 2.107e6 N/(s mA), K_nominal = 8.706 mA/(m/s)
    kp: 8.95e-05
    ki: 0.00716
    kd: 0.0
    derivative_cutoff: 100.0
    velocity_gain: 5.22
    bias: 0.0
    velocity_filter_time_constant: 0.004
  hip_rotation:     # K_F = 1.675e6 N/(s mA), K_nominal = 7.618 mA/(m/s)
    kp: 8.48e-05
    ki: 0.00675
    kd: 0.0
    derivative_cutoff: 100.0
    velocity_gain: 4.5675
    bias: 0.0
    velocity_filter_time_constant: 0.004
  knee_flexion:     # K_F = 1.716e6 N/(s mA), K_nominal = 10.79 mA/(m/s)
    kp: 0.00011
    ki: 0.00879
    kd: 0.0
    derivative_cutoff: 100.0
    velocity_gain: 6.4725
    bias: 0.0
    velocity_filter_time_constant: 0.0
  ankle_rotation:   # K_F = 1.155e6 N/(s mA), K_nominal = 7.618 mA/(m/s)
    kp: 0.000163
    ki: 0.0131
    kd: 0.0
    derivative_cutoff: 100.0
    velocity_gain: 4.5675
    bias: 0.0
    velocity_filter_time_constant: 0.004
  ankle_flexion:    # K_F = 1.020e6 N/(s mA), K_nominal = 7.618 mA/(m/s)
    kp: 0.000185
    ki: 0.0148
    kd: 0.0
    derivative_cutoff: 100.0
    velocity_gain: 4.5675
    bias: 0.0
    velocity_filter_time_constant: 0.004
  ankle_adduction:  # K_F = 1.205e6 N/(s mA), K_nominal = 7.618 mA/(m/s)
    kp: 0.000156
    ki: 0.0125
    kd: 0.0
    derivative_cutoff: 100.0
    velocity_gain: 4.5675
    bias: 0.0
    velocity_filter_time_constant: 0.004
joints:
  # Lever arms: 4 cm at the hips and knee (a 0.74 m leg with 5-8 cm link
  # cross-sections), 3 cm / 2.5 cm at the ankle (small foot, short links).
  # x_p = x_p0 + r q; the stroke r (q_max - q_min) + 2 x end_clearance is sized from
  # the URDF position limits (the constant lever arm is a simplification of the
  # real linkages, whose moment arm varies with the angle).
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
