# iCub (29 DoF, reduced model) from the example-robot-data wheel, its URDF unmodified:
# pip install hid-drake[published-robots]. Its root's x axis points backwards, so the
# base is turned to face world +x; its soles are the URDF's sole frames (x forward).
# Collision meshes are .dae (no point contact in Drake): contact points on the sole
# corners instead, inside the lowest face of the foot's collision mesh
# (icub_simple_collision_l_foot.dae, Y up: x -0.029..0.127, y -0.030..0.031 m).
name: icub
urdf: package://example-robot-data/robots/icub_description/robots/icub_reduced.urdf
floating_base_body: base_link
actuators: {all_joints: true}
collision: sole_points
contacts:
  - {name: left_foot, frame: l_sole, support_polygon: &sole [[-0.025, -0.028], [0.12, -0.028], [0.12, 0.028], [-0.025, 0.028]]}
  - {name: right_foot, frame: r_sole, support_polygon: *sole}
standing_pose:
  base_rpy: [0, 0, 3.141592653589793]
  joint_positions:
    l_hip_pitch: 0.3
    l_knee: -0.6
    l_ankle_pitch: -0.3
    r_hip_pitch: 0.3
    r_knee: -0.6
    r_ankle_pitch: -0.3
    l_shoulder_roll: 0.3
    r_shoulder_roll: 0.3
    l_elbow: 0.5
    r_elbow: 0.5
# Its light legs (28 kg robot) need stiffer posture gains than Table I/II's 20 / 6: with
# them a hip still moved at 1.1 rad/s a second after a 60 N backward push (not settled).
# Its feet are 0.14 m apart (legs straight down: a wider stance puts the hip roll at its
# 0.30 rad limit when the CoM moves over a foot to step); so that a sideways push does
# not unload and slide the far sole (3.9 mm), Table II keeps 30 N on each sole.
task_parameters:
  table2_balance:
    posture: {kp_joint: 40.0, kd_joint: 12.0}
    friction_cone: {min_normal_force: 30.0}
  table1_stepping:
    posture: {kp_joint: 40.0, kd_joint: 12.0}
