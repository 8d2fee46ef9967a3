# Table III of the paper: CoM tracking with five priorities (Sect. IV-C).
# The CoM task is the force form, Eq. (19), with a PD reference.
name: table3_tracking
levels:
  - name: newton_euler
    tasks:
      - {type: newton_euler}
  - name: torque_limits_and_contacts
    tasks:
      - {type: torque_limits}
      - {type: contact_constraint}
  - name: contact_forces_and_com
    tasks:
      - {type: center_of_pressure, margin: 0.005}
      - {type: friction_cone, friction_coefficient: 0.5}
      - {type: joint_acceleration_limits, time_horizon: 0.05}
      - {type: center_of_mass, form: force, kp: [40.0, 40.0, 60.0], kd: [12.0, 12.0, 15.0]}
  - name: posture
    tasks:
      - {type: posture, kp_joint: 20.0, kd_joint: 6.0, kp_base_rotation: 30.0, kd_base_rotation: 8.0,
         kp_base_position: 0.0, kd_base_position: 0.0}
  - name: wrench_regularizer
    tasks:
      - {type: contact_wrench_regularizer, moment_weight: 10.0}
