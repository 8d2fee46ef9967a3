# A small 12-DoF biped (34.2 kg) configured from its URDF alone: the URDF
# (mini_biped/mini_biped.urdf) has no <transmission>s and no sole frames, and
# its meshes are package://mini_biped/ URIs. This YAML adds everything else.
# Schema: hid_drake/robots.py; the model: models/README.md.
name: mini_biped
urdf: mini_biped/mini_biped.urdf
packages:
  mini_biped: mini_biped            # package://mini_biped/... -> models/mini_biped/
floating_base_body: pelvis
actuators:
  all_joints: true                  # one actuator per revolute joint, effort from <limit>
collision: urdf                     # the URDF's four sole spheres per foot are usable
contacts:
  # Sole frames added on the feet: no pose given, so each is put at the centre
  # of the foot's lowest collision points (the four sphere bottoms), axes of the
  # foot frame; the support polygon is their convex hull.
  - name: left_foot
    body: l_foot
  - name: right_foot
    body: r_foot
standing_pose:
  # Soles flat with a level pelvis: hip_pitch + knee + ankle_pitch = 0. The
  # pelvis position comes from forward kinematics.
  joint_positions:
    l_hip_pitch: -0.25
    l_knee: 0.5
    l_ankle_pitch: -0.25
    r_hip_pitch: -0.25
    r_knee: 0.5
    r_ankle_pitch: -0.25
