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
  # The pelvis position is computed by forward kinematics (hid_drake/robots.py):
  # sole origins on z = 0, their midpoint at the world origin; the soles are
  # flat with a level pelvis because ankle_flexion = knee_flexion - hip_flexion.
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
