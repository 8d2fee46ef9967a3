# Table I of the paper: the stepping task of the 25-DoF humanoid used for the
# timing study (Sect. III, Fig. 3; `hid-drake step`). Eq. (12) is priority 1 in
# the full layout and disappears in the decomposed one.
#
# Table I prints the priorities 1, 2, 3, 4, 5, 4, 5: CoM and posture sharing
# priority 4, the swing foot and the wrench regularizer sharing priority 5. Read
# literally, priority 4 (3 CoM rows + 25 posture and 6 base rows, all equalities)
# uses the whole nullspace left by the physics, and in single support the swing
# foot at priority 5 has nothing left to act on: the foot would not swing. The
# reading used here keeps the table's order of the tasks and gives each of them
# its own priority: CoM 4, swing foot 5, posture 6, regularizer 7.
#
# Added to the table: normal_force_limit at priority 3 (the contact-switching ramps
# of `StepSequencer`: a foot is unloaded before lift-off and loaded after touchdown,
# so that the torques do not jump at the switch; without a limit input it is the
# harmless f_z <= 3 m g).
name: table1_stepping
levels:
  - name: actuated_dynamics
    tasks:
      - !actuated_dynamics {}
  - name: physical_consistency
    tasks:
      - !newton_euler {}
      - !torque_limits {}
      # velocity_gain: a foot that has just landed (or lifted a little under no load)
      # is brought to rest instead of drifting at its touchdown velocity
      - !contact_constraint {velocity_gain: 20.0}
      - !center_of_pressure {margin: 0.005}
  - name: contact_forces_and_joint_limits
    tasks:
      # yaw rows of the sole's contact wrench cone (as in table2_balance):
      # without them the unloading foot turns about its loaded corner
      # min_normal_force: a foot in contact is pressed onto the ground with at least 30 N
      # (the unloaded landing foot otherwise hovers on the full chain, the hydraulic
      # joints' torque errors moving it: 4-5 mm slip after a touchdown)
      - !friction_cone {friction_coefficient: 0.5, yaw_moment_bounds: true, min_normal_force: 30.0}
      - !normal_force_limit {}
      - !joint_acceleration_limits {time_horizon: 0.05}
  - name: center_of_mass
    tasks:
      - !center_of_mass {form: kinematic, kp: 40.0, kd: 12.0}
  - name: swing_foot
    tasks:
      # [linear (3); angular (3)]: the foot's small inertia makes its attitude loop soft
      # (stiffness kp x its inertia), and on the full chain the swing ankle's hydraulic
      # torque error (~3 N m) tilted the foot 9 deg with kp 400 (2-3 deg now); the
      # linear gains halve the swing-tracking error (10 -> 4-7 mm) against the joints' lag
      - !swing_foot {kp: [900.0, 900.0, 900.0, 4900.0, 4900.0, 4900.0],
         kd: [60.0, 60.0, 60.0, 140.0, 140.0, 140.0]}
  - name: posture
    tasks:
      - !posture {kp_joint: 20.0, kd_joint: 6.0, kp_base_rotation: 30.0,
         kd_base_rotation: 8.0, kp_base_position: 0.0, kd_base_position: 0.0}
  - name: regularizer
    tasks:
      # no even share of the weight (normal_weight 0): the load follows the CoM
      - !contact_wrench_regularizer {moment_weight: 10.0, normal_weight: 0.0}
