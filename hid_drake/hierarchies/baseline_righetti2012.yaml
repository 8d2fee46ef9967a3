# The non-hierarchical baseline of the balance experiment: inverse dynamics
# with optimal distribution of contact forces (Righetti & Schaal 2012, the
# paper's reference [8]). ONE weighted QP (Eq. 5 without a cascade), no
# momentum task: desired accelerations come from joint-space PD on posture,
# the physical constraints are heavily weighted rows of the same QP.
name: baseline_righetti2012
levels:
  - name: single_qp
    tasks:
      - {type: newton_euler, weight: 1000.0}
      - {type: contact_constraint, weight: 1000.0}
      - {type: torque_limits, weight: 1000.0}
      - {type: center_of_pressure, weight: 1000.0, margin: 0.005}
      - {type: friction_cone, weight: 1000.0, friction_coefficient: 0.5}
      - {type: posture, weight: 1.0, kp_joint: 20.0, kd_joint: 6.0, kp_base_rotation: 30.0,
         kd_base_rotation: 8.0, kp_base_position: 0.0, kd_base_position: 0.0}
      - {type: contact_wrench_regularizer, weight: 0.002, moment_weight: 10.0}
