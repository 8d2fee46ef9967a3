# 25-DoF humanoid (legs of sarcos_lower_body + 3-DoF torso + two 4-DoF arms), for timing studies.
# Robot description (schema: hid_drake/robots.py; numbers: models/README.md).
name: humanoid25
urdf: humanoid25.urdf
floating_base_body: pelvis
contacts:
  - name: left_foot
    frame: l_sole
    # the 0.25 m x 0.09 m sole rectangle, counter-clockwise, sole frame (m)
    support_polygon: [[0.125, 0.045], [-0.125, 0.045], [-0.125, -0.045], [0.125, -0.045]]
  - name: right_foot
    frame: r_sole
    # the 0.25 m x 0.09 m sole rectangle, counter-clockwise, sole frame (m)
    support_polygon: [[0.125, 0.045], [-0.125, 0.045], [-0.125, -0.045], [0.125, -0.045]]
standing_pose:
  # Pelvis origin from forward kinematics of the joint positions below, so that
  # both sole origins are at z = 0 (before contact penetration) and the midpoint
  # of the two sole centres is at the world origin; soles flat (pelvis level,
  # ankle_flexion = knee_flexion - hip_flexion).
  # CoM in this pose: 1.8 mm in front of the support-polygon centre, 0.903 m high.
  base_position: [-0.00875264409106, 0.0, 0.904342894869]
  base_rpy: [0.0, 0.0, 0.0]
  joint_positions:
    l_hip_flexion: 0.15
    l_hip_adduction: 0.0
    l_hip_rotation: 0.0
    l_knee_flexion: 0.4
    l_ankle_rotation: 0.0
    l_ankle_flexion: 0.25
    l_ankle_adduction: 0.0
    r_hip_flexion: 0.15
    r_hip_adduction: 0.0
    r_hip_rotation: 0.0
    r_knee_flexion: 0.4
    r_ankle_rotation: 0.0
    r_ankle_flexion: 0.25
    r_ankle_adduction: 0.0
    torso_rotation: 0.0
    torso_flexion: 0.0
    torso_adduction: 0.0
    l_shoulder_flexion: 0.1
    l_shoulder_adduction: -0.15
    l_shoulder_rotation: 0.0
    l_elbow_flexion: 0.35
    r_shoulder_flexion: 0.1
    r_shoulder_adduction: -0.15
    r_shoulder_rotation: 0.0
    r_elbow_flexion: 0.35
joint_groups:
  left_leg: [l_hip_flexion, l_hip_adduction, l_hip_rotation, l_knee_flexion, l_ankle_rotation, l_ankle_flexion, l_ankle_adduction]
  right_leg: [r_hip_flexion, r_hip_adduction, r_hip_rotation, r_knee_flexion, r_ankle_rotation, r_ankle_flexion, r_ankle_adduction]
  torso: [torso_rotation, torso_flexion, torso_adduction]
  left_arm: [l_shoulder_flexion, l_shoulder_adduction, l_shoulder_rotation, l_elbow_flexion]
  right_arm: [r_shoulder_flexion, r_shoulder_adduction, r_shoulder_rotation, r_elbow_flexion]
