<?xml version="1.0"?>
<!-- GENERATED: dimensions, masses and inertias documented in README.md. -->
<robot name="sarcos_lower_body" xmlns:drake="http://drake.mit.edu">
  <material name="grey"><color rgba="0.6 0.6 0.65 1"/></material>
  <material name="dark"><color rgba="0.25 0.25 0.3 1"/></material>
  <material name="blue"><color rgba="0.3 0.4 0.7 1"/></material>
  <link name="pelvis">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="11"/>
      <inertia ixx="0.0924916667" ixy="0" ixz="0" iyy="0.0572916667" iyz="0" izz="0.108533333"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.2 0.28 0.15"/></geometry>
      <material name="blue"/>
    </visual>
  </link>
  <link name="torso">
    <inertial>
      <origin xyz="0 0 0.275" rpy="0 0 0"/>
      <mass value="15"/>
      <inertia ixx="0.328" ixy="0" ixz="0" iyy="0.25" iyz="0" izz="0.178"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.275" rpy="0 0 0"/>
      <geometry><box size="0.2 0.32 0.4"/></geometry>
      <material name="blue"/>
    </visual>
  </link>
  <joint name="torso_weld" type="fixed">
    <parent link="pelvis"/>
    <child link="torso"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="l_hip_flexion_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.25"/>
      <inertia ixx="0.00016" ixy="0" ixz="0" iyy="0.00016" iyz="0" izz="0.00016"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.04"/></geometry>
      <material name="dark"/>
    </visual>
  </link>
  <joint name="l_hip_flexion" type="revolute">
    <parent link="pelvis"/>
    <child link="l_hip_flexion_link"/>
    <origin xyz="0 0.09 -0.1" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.6" upper="2" effort="200" velocity="6"/>
    <dynamics damping="0.2" friction="0"/>
  </joint>
  <transmission name="l_hip_flexion_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="l_hip_flexion">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="l_hip_flexion">
      <mechanicalReduction>1</mechanicalReduction>
    </actuator>
  </transmission>
  <link name="l_hip_adduction_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.25"/>
      <inertia ixx="0.00016" ixy="0" ixz="0" iyy="0.00016" iyz="0" izz="0.00016"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.04"/></geometry>
      <material name="dark"/>
    </visual>
  </link>
  <joint name="l_hip_adduction" type="revolute">
    <parent link="l_hip_flexion_link"/>
    <child link="l_hip_adduction_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="-1 0 0"/>
    <limit lower="-0.7" upper="0.4" effort="180" velocity="6"/>
    <dynamics damping="0.2" friction="0"/>
  </joint>
  <transmission name="l_hip_adduction_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="l_hip_adduction">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="l_hip_adduction">
      <mechanicalReduction>1</mechanicalReduction>
    </actuator>
  </transmission>
  <link name="l_thigh">
    <inertial>
      <origin xyz="0 0 -0.185" rpy="0 0 0"/>
      <mass value="6"/>
      <inertia ixx="0.07385" ixy="0" ixz="0" iyy="0.07385" iyz="0" izz="0.0108"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.185" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.37"/></geometry>
      <material name="grey"/>
    </visual>
  </link>
  <joint name="l_hip_rotation" type="revolute">
    <parent link="l_hip_adduction_link"/>
    <child link="l_thigh"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-0.7" upper="0.7" effort="150" velocity="6"/>
    <dynamics damping="0.2" friction="0"/>
  </joint>
  <transmission name="l_hip_rotation_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="l_hip_rotation">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="l_hip_rotation">
      <mechanicalReduction>1</mechanicalReduction>
    </actuator>
  </transmission>
  <link name="l_shank">
    <inertial>
      <origin xyz="0 0 -0.185" rpy="0 0 0"/>
      <mass value="4"/>
      <inertia ixx="0.0481333333" ixy="0" ixz="0" iyy="0.0481333333" iyz="0" izz="0.005"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.185" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.37"/></geometry>
      <material name="grey"/>
    </visual>
  </link>
  <joint name="l_knee_flexion" type="revolute">
    <parent link="l_thigh"/>
    <child link="l_shank"/>
    <origin xyz="0 0 -0.37" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="2.4" effort="200" velocity="6"/>
    <dynamics damping="0.2" friction="0"/>
  </joint>
  <transmission name="l_knee_flexion_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="l_knee_flexion">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="l_knee_flexion">
      <mechanicalReduction>1</mechanicalReduction>
    </actuator>
  </transmission>
  <link name="l_ankle_rotation_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.25"/>
      <inertia ixx="0.00016" ixy="0" ixz="0" iyy="0.00016" iyz="0" izz="0.00016"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.04"/></geometry>
      <material name="dark"/>
    </visual>
  </link>
  <joint name="l_ankle_rotation" type="revolute">
    <parent link="l_shank"/>
    <child link="l_ankle_rotation_link"/>
    <origin xyz="0 0 -0.37" rpy="0 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-0.5" upper="0.5" effort="100" velocity="6"/>
    <dynamics damping="0.2" friction="0"/>
  </joint>
  <transmission name="l_ankle_rotation_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="l_ankle_rotation">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="l_ankle_rotation">
      <mechanicalReduction>1</mechanicalReduction>
    </actuator>
  </transmission>
  <link name="l_ankle_flexion_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.25"/>
      <inertia ixx="0.00016" ixy="0" ixz="0" iyy="0.00016" iyz="0" izz="0.00016"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.04"/></geometry>
      <material name="dark"/>
    </visual>
  </link>
  <joint name="l_ankle_flexion" type="revolute">
    <parent link="l_ankle_rotation_link"/>
    <child link="l_ankle_flexion_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.9" upper="0.6" effort="120" velocity="6"/>
    <dynamics damping="0.2" friction="0"/>
  </joint>
  <transmission name="l_ankle_flexion_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="l_ankle_flexion">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="l_ankle_flexion">
      <mechanicalReduction>1</mechanicalReduction>
    </actuator>
  </transmission>
  <link name="l_foot">
    <inertial>
      <origin xyz="0.045 0 -0.055" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.001325" ixy="0" ixz="0" iyy="0.008125" iyz="0" izz="0.008825"/>
    </inertial>
    <visual>
      <origin xyz="0.045 0 -0.055" rpy="0 0 0"/>
      <geometry><box size="0.25 0.09 0.05"/></geometry>
      <material name="grey"/>
    </visual>
    <collision name="sole_corner_0">
      <origin xyz="0.17 0.045 -0.075" rpy="0 0 0"/>
      <geometry><sphere radius="0.005"/></geometry>
      <drake:proximity_properties>
        <drake:point_contact_stiffness value="2000000"/>
        <drake:hunt_crossley_dissipation value="50"/>
        <drake:relaxation_time value="0.002"/>
        <drake:mu_dynamic value="1"/>
        <drake:mu_static value="1"/>
      </drake:proximity_properties>
    </collision>
    <collision name="sole_corner_1">
      <origin xyz="-0.08 0.045 -0.075" rpy="0 0 0"/>
      <geometry><sphere radius="0.005"/></geometry>
      <drake:proximity_properties>
        <drake:point_contact_stiffness value="2000000"/>
        <drake:hunt_crossley_dissipation value="50"/>
        <drake:relaxation_time value="0.002"/>
        <drake:mu_dynamic value="1"/>
        <drake:mu_static value="1"/>
      </drake:proximity_properties>
    </collision>
    <collision name="sole_corner_2">
      <origin xyz="-0.08 -0.045 -0.075" rpy="0 0 0"/>
      <geometry><sphere radius="0.005"/></geometry>
      <drake:proximity_properties>
        <drake:point_contact_stiffness value="2000000"/>
        <drake:hunt_crossley_dissipation value="50"/>
        <drake:relaxation_time value="0.002"/>
        <drake:mu_dynamic value="1"/>
        <drake:mu_static value="1"/>
      </drake:proximity_properties>
    </collision>
    <collision name="sole_corner_3">
      <origin xyz="0.17 -0.045 -0.075" rpy="0 0 0"/>
      <geometry><sphere radius="0.005"/></geometry>
      <drake:proximity_properties>
        <drake:point_contact_stiffness value="2000000"/>
        <drake:hunt_crossley_dissipation value="50"/>
        <drake:relaxation_time value="0.002"/>
        <drake:mu_dynamic value="1"/>
        <drake:mu_static value="1"/>
      </drake:proximity_properties>
    </collision>
  </link>
  <joint name="l_ankle_adduction" type="revolute">
    <parent link="l_ankle_flexion_link"/>
    <child link="l_foot"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="-1 0 0"/>
    <limit lower="-0.4" upper="0.4" effort="100" velocity="6"/>
    <dynamics damping="0.2" friction="0"/>
  </joint>
  <transmission name="l_ankle_adduction_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="l_ankle_adduction">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="l_ankle_adduction">
      <mechanicalReduction>1</mechanicalReduction>
    </actuator>
  </transmission>
  <link name="l_sole">
  </link>
  <joint name="l_sole_joint" type="fixed">
    <parent link="l_foot"/>
    <child link="l_sole"/>
    <origin xyz="0.045 0 -0.08" rpy="0 0 0"/>
  </joint>
  <link name="r_hip_flexion_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.25"/>
      <inertia ixx="0.00016" ixy="0" ixz="0" iyy="0.00016" iyz="0" izz="0.00016"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.04"/></geometry>
      <material name="dark"/>
    </visual>
  </link>
  <joint name="r_hip_flexion" type="revolute">
    <parent link="pelvis"/>
    <child link="r_hip_flexion_link"/>
    <origin xyz="0 -0.09 -0.1" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.6" upper="2" effort="200" velocity="6"/>
    <dynamics damping="0.2" friction="0"/>
  </joint>
  <transmission name="r_hip_flexion_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="r_hip_flexion">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="r_hip_flexion">
      <mechanicalReduction>1</mechanicalReduction>
    </actuator>
  </transmission>
  <link name="r_hip_adduction_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.25"/>
      <inertia ixx="0.00016" ixy="0" ixz="0" iyy="0.00016" iyz="0" izz="0.00016"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.04"/></geometry>
      <material name="dark"/>
    </visual>
  </link>
  <joint name="r_hip_adduction" type="revolute">
    <parent link="r_hip_flexion_link"/>
    <child link="r_hip_adduction_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.7" upper="0.4" effort="180" velocity="6"/>
    <dynamics damping="0.2" friction="0"/>
  </joint>
  <transmission name="r_hip_adduction_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="r_hip_adduction">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="r_hip_adduction">
      <mechanicalReduction>1</mechanicalReduction>
    </actuator>
  </transmission>
  <link name="r_thigh">
    <inertial>
      <origin xyz="0 0 -0.185" rpy="0 0 0"/>
      <mass value="6"/>
      <inertia ixx="0.07385" ixy="0" ixz="0" iyy="0.07385" iyz="0" izz="0.0108"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.185" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.37"/></geometry>
      <material name="grey"/>
    </visual>
  </link>
  <joint name="r_hip_rotation" type="revolute">
    <parent link="r_hip_adduction_link"/>
    <child link="r_thigh"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.7" upper="0.7" effort="150" velocity="6"/>
    <dynamics damping="0.2" friction="0"/>
  </joint>
  <transmission name="r_hip_rotation_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="r_hip_rotation">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="r_hip_rotation">
      <mechanicalReduction>1</mechanicalReduction>
    </actuator>
  </transmission>
  <link name="r_shank">
    <inertial>
      <origin xyz="0 0 -0.185" rpy="0 0 0"/>
      <mass value="4"/>
      <inertia ixx="0.0481333333" ixy="0" ixz="0" iyy="0.0481333333" iyz="0" izz="0.005"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.185" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.37"/></geometry>
      <material name="grey"/>
    </visual>
  </link>
  <joint name="r_knee_flexion" type="revolute">
    <parent link="r_thigh"/>
    <child link="r_shank"/>
    <origin xyz="0 0 -0.37" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="2.4" effort="200" velocity="6"/>
    <dynamics damping="0.2" friction="0"/>
  </joint>
  <transmission name="r_knee_flexion_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="r_knee_flexion">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="r_knee_flexion">
      <mechanicalReduction>1</mechanicalReduction>
    </actuator>
  </transmission>
  <link name="r_ankle_rotation_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.25"/>
      <inertia ixx="0.00016" ixy="0" ixz="0" iyy="0.00016" iyz="0" izz="0.00016"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.04"/></geometry>
      <material name="dark"/>
    </visual>
  </link>
  <joint name="r_ankle_rotation" type="revolute">
    <parent link="r_shank"/>
    <child link="r_ankle_rotation_link"/>
    <origin xyz="0 0 -0.37" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.5" upper="0.5" effort="100" velocity="6"/>
    <dynamics damping="0.2" friction="0"/>
  </joint>
  <transmission name="r_ankle_rotation_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="r_ankle_rotation">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="r_ankle_rotation">
      <mechanicalReduction>1</mechanicalReduction>
    </actuator>
  </transmission>
  <link name="r_ankle_flexion_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.25"/>
      <inertia ixx="0.00016" ixy="0" ixz="0" iyy="0.00016" iyz="0" izz="0.00016"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.04"/></geometry>
      <material name="dark"/>
    </visual>
  </link>
  <joint name="r_ankle_flexion" type="revolute">
    <parent link="r_ankle_rotation_link"/>
    <child link="r_ankle_flexion_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.9" upper="0.6" effort="120" velocity="6"/>
    <dynamics damping="0.2" friction="0"/>
  </joint>
  <transmission name="r_ankle_flexion_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="r_ankle_flexion">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="r_ankle_flexion">
      <mechanicalReduction>1</mechanicalReduction>
    </actuator>
  </transmission>
  <link name="r_foot">
    <inertial>
      <origin xyz="0.045 0 -0.055" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.001325" ixy="0" ixz="0" iyy="0.008125" iyz="0" izz="0.008825"/>
    </inertial>
    <visual>
      <origin xyz="0.045 0 -0.055" rpy="0 0 0"/>
      <geometry><box size="0.25 0.09 0.05"/></geometry>
      <material name="grey"/>
    </visual>
    <collision name="sole_corner_0">
      <origin xyz="0.17 0.045 -0.075" rpy="0 0 0"/>
      <geometry><sphere radius="0.005"/></geometry>
      <drake:proximity_properties>
        <drake:point_contact_stiffness value="2000000"/>
        <drake:hunt_crossley_dissipation value="50"/>
        <drake:relaxation_time value="0.002"/>
        <drake:mu_dynamic value="1"/>
        <drake:mu_static value="1"/>
      </drake:proximity_properties>
    </collision>
    <collision name="sole_corner_1">
      <origin xyz="-0.08 0.045 -0.075" rpy="0 0 0"/>
      <geometry><sphere radius="0.005"/></geometry>
      <drake:proximity_properties>
        <drake:point_contact_stiffness value="2000000"/>
        <drake:hunt_crossley_dissipation value="50"/>
        <drake:relaxation_time value="0.002"/>
        <drake:mu_dynamic value="1"/>
        <drake:mu_static value="1"/>
      </drake:proximity_properties>
    </collision>
    <collision name="sole_corner_2">
      <origin xyz="-0.08 -0.045 -0.075" rpy="0 0 0"/>
      <geometry><sphere radius="0.005"/></geometry>
      <drake:proximity_properties>
        <drake:point_contact_stiffness value="2000000"/>
        <drake:hunt_crossley_dissipation value="50"/>
        <drake:relaxation_time value="0.002"/>
        <drake:mu_dynamic value="1"/>
        <drake:mu_static value="1"/>
      </drake:proximity_properties>
    </collision>
    <collision name="sole_corner_3">
      <origin xyz="0.17 -0.045 -0.075" rpy="0 0 0"/>
      <geometry><sphere radius="0.005"/></geometry>
      <drake:proximity_properties>
        <drake:point_contact_stiffness value="2000000"/>
        <drake:hunt_crossley_dissipation value="50"/>
        <drake:relaxation_time value="0.002"/>
        <drake:mu_dynamic value="1"/>
        <drake:mu_static value="1"/>
      </drake:proximity_properties>
    </collision>
  </link>
  <joint name="r_ankle_adduction" type="revolute">
    <parent link="r_ankle_flexion_link"/>
    <child link="r_foot"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.4" upper="0.4" effort="100" velocity="6"/>
    <dynamics damping="0.2" friction="0"/>
  </joint>
  <transmission name="r_ankle_adduction_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="r_ankle_adduction">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="r_ankle_adduction">
      <mechanicalReduction>1</mechanicalReduction>
    </actuator>
  </transmission>
  <link name="r_sole">
  </link>
  <joint name="r_sole_joint" type="fixed">
    <parent link="r_foot"/>
    <child link="r_sole"/>
    <origin xyz="0.045 0 -0.08" rpy="0 0 0"/>
  </joint>
</robot>