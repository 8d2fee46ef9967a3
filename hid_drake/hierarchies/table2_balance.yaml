# Table II of the paper: momentum-based balance (Sect. IV-B).
# Priority 1: physical consistency. Priority 2: balance, posture, regularizer.
name: table2_balance
levels:
  - name: physical_consistency
    tasks:
      - {type: newton_euler}
      - {type: torque_limits}
      - {type: contact_constraint}
      - {type: center_of_pressure, margin: 0.005}
      - {type: friction_cone, friction_coefficient: 0.5, min_normal_force: 0.0}
  - name: balance
    tasks:
      - {type: joint_acceleration_limits, time_horizon: 0.05}
      - {type: momentum, form: kinematic, weight: 1.0,
         kp_linear: [40.0, 40.0, 60.0], kd_linear: [12.0, 12.0, 15.0], kd_angular: 4.0}
      - {type: posture, weight: 0.05, kp_joint: 20.0, kd_joint: 6.0,
         kp_base_rotation: 30.0, kd_base_rotation: 8.0, kp_base_position: 0.0, kd_base_position: 0.0}
      - {type: contact_wrench_regularizer, weight: 0.002, moment_weight: 10.0}
