# The non-hierarchical baseline of the balance experiment: inverse dynamics
# with optimal distribution of contact forces (Righetti & Schaal 2012, the
# paper's reference [8]). It is ONE quadratic program: a weighted objective
# (desired accelerations from joint-space PD on the posture, a contact-force
# regularizer) under hard physical constraints, with no momentum or CoM task.
# A QP with hard constraints is exactly a two-level cascade whose first level
# holds the constraints (when they are feasible), so it is written that way;
# all objectives share one level and are traded off by weights only.
name: baseline_righetti2012
levels:
  - name: constraints
    tasks:
      - {type: newton_euler}
      - {type: contact_constraint}
      - {type: torque_limits}
      - {type: center_of_pressure, margin: 0.005}
      - {type: friction_cone, friction_coefficient: 0.5}
  - name: weighted_objective
    tasks:
      - {type: joint_acceleration_limits, time_horizon: 0.05}
      - {type: posture, weight: 1.0, kp_joint: 20.0, kd_joint: 6.0, kp_base_rotation: 30.0,
         kd_base_rotation: 8.0, kp_base_position: 0.0, kd_base_position: 0.0}
      - {type: contact_wrench_regularizer, weight: 0.002, moment_weight: 10.0}
