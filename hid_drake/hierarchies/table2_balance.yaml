# Table II of the paper: momentum-based balance (Sect. IV-B).
# Priority 1: physical consistency. Priority 2: balance, posture, regularizer.
# Weights (the diagonals of W, Eq. 7) of the priority-2 tasks: momentum rows are in
# N and N m, posture rows in rad/s^2; momentum 0.3 against posture 1.0 keeps the
# upper body upright under pushes at the torso (with the momentum task dominating,
# the least-squares trade-off pitched the torso until the joints hit their limits)
# while the momentum feedback still stops the CoM (see the closing notes of the
# balance issue for the sweep that chose them).
name: table2_balance
levels:
  - name: physical_consistency
    tasks:
      - {type: newton_euler}
      - {type: torque_limits}
      - {type: contact_constraint}
      # 5 mm from the sole edges. A larger margin keeps the unloaded foot's CoP off
      # its edge under diagonal pushes (with 5 mm a 100 N push at 135 deg rolls it onto
      # two corners and it pivots 3 deg: 7.5 mm at the sole origin; 15 mm: 0.5 mm) but
      # costs lateral capacity: with 10 mm or more the 150 N lateral push falls.
      - {type: center_of_pressure, margin: 0.005}
      - {type: friction_cone, friction_coefficient: 0.5, min_normal_force: 0.0}
  - name: balance
    tasks:
      - {type: joint_acceleration_limits, time_horizon: 0.05}
      - {type: momentum, form: kinematic, weight: 0.3,
         kp_linear: [40.0, 40.0, 60.0], kd_linear: [12.0, 12.0, 15.0], kd_angular: 4.0}
      - {type: posture, weight: 1.0, kp_joint: 20.0, kd_joint: 6.0,
         kp_base_rotation: 30.0, kd_base_rotation: 8.0, kp_base_position: 0.0, kd_base_position: 0.0}
      - {type: contact_wrench_regularizer, weight: 0.002, moment_weight: 10.0}
