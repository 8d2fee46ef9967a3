# Table I of the paper: the stepping task of the 25-DoF humanoid used for the
# timing study. The table prints priorities 1, 2, 3, 4, 5, 4, 5; read
# literally, CoM and posture share priority 4 and the swing foot and the
# wrench regularizer share priority 5. Eq. (12) is priority 1 in the full
# layout and disappears in the decomposed one.
name: table1_stepping
levels:
  - name: actuated_dynamics
    tasks:
      - {type: actuated_dynamics}
  - name: physical_consistency
    tasks:
      - {type: newton_euler}
      - {type: torque_limits}
      - {type: contact_constraint}
      - {type: center_of_pressure, margin: 0.005}
  - name: contact_forces_and_joint_limits
    tasks:
      - {type: friction_cone, friction_coefficient: 0.5}
      - {type: joint_acceleration_limits, time_horizon: 0.05}
  - name: com_and_posture
    tasks:
      - {type: center_of_mass, form: kinematic, kp: 40.0, kd: 12.0}
      - {type: posture, weight: 0.05, kp_joint: 20.0, kd_joint: 6.0, kp_base_rotation: 30.0,
         kd_base_rotation: 8.0, kp_base_position: 0.0, kd_base_position: 0.0}
  - name: swing_foot_and_regularizer
    tasks:
      - {type: swing_foot, kp: 100.0, kd: 20.0}
      - {type: contact_wrench_regularizer, weight: 0.01, moment_weight: 10.0}
