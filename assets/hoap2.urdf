<?xml version="1.0"?>
<!-- HOAP-2 upper body for hoapimit (crates/sim). Frames: x forward, y left, z up; metres,
     radians, kilograms. Numbers from /work/shared/DESIGN.md ("HOAP-2 kinematics"); one
     collision box per link as in the paper's Fig. 6 (the torso also carries the head).
     Inertias are those of a solid box of the link mass. The torso is the root; the legs
     hang from the pelvis on fixed joints. The simulator fixes the pelvis to the floor and
     lets the waist pitch bend the torso (see crates/sim/README.md). -->
<robot name="hoap2">
  <link name="torso">
    <inertial>
      <origin xyz="-0.03 0 0.085" rpy="0 0 0"/>
      <mass value="2.376"/>
      <inertia ixx="7.3062e-03" ixy="0" ixz="0" iyy="6.4350e-03" iyz="0" izz="4.8312e-03"/>
    </inertial>
    <collision name="torso_box0">
      <origin xyz="-0.03 0 0.085" rpy="0 0 0"/>
      <geometry><box size="0.1 0.12 0.15"/></geometry>
    </collision>
    <collision name="torso_box1">
      <origin xyz="-0.03 0 0.21" rpy="0 0 0"/>
      <geometry><box size="0.08 0.09 0.09"/></geometry>
    </collision>
  </link>
  <link name="pelvis">
    <inertial>
      <origin xyz="-0.034 0 -0.03" rpy="0 0 0"/>
      <mass value="0.498"/>
      <inertia ixx="7.0135e-04" ixy="0" ixz="0" iyy="4.3990e-04" iyz="0" izz="9.3375e-04"/>
    </inertial>
    <collision name="pelvis_box0">
      <origin xyz="-0.034 0 -0.03" rpy="0 0 0"/>
      <geometry><box size="0.09 0.12 0.05"/></geometry>
    </collision>
  </link>
  <link name="l_thigh">
    <inertial>
      <origin xyz="0 0 -0.05" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="4.2187e-04" ixy="0" ixz="0" iyy="4.4167e-04" iyz="0" izz="1.8854e-04"/>
    </inertial>
    <collision name="l_thigh_box0">
      <origin xyz="0 0 -0.05" rpy="0 0 0"/>
      <geometry><box size="0.05 0.045 0.09"/></geometry>
    </collision>
  </link>
  <link name="l_shank">
    <inertial>
      <origin xyz="0 0 -0.05" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="4.2187e-04" ixy="0" ixz="0" iyy="4.4167e-04" iyz="0" izz="1.8854e-04"/>
    </inertial>
    <collision name="l_shank_box0">
      <origin xyz="0 0 -0.05" rpy="0 0 0"/>
      <geometry><box size="0.05 0.045 0.09"/></geometry>
    </collision>
  </link>
  <link name="l_foot">
    <inertial>
      <origin xyz="0.01 0 -0.0175" rpy="0 0 0"/>
      <mass value="0.228"/>
      <inertia ixx="9.1675e-05" ixy="0" ixz="0" iyy="2.1328e-04" iyz="0" izz="2.5840e-04"/>
    </inertial>
    <collision name="l_foot_box0">
      <origin xyz="0.01 0 -0.0175" rpy="0 0 0"/>
      <geometry><box size="0.1 0.06 0.035"/></geometry>
    </collision>
  </link>
  <link name="r_thigh">
    <inertial>
      <origin xyz="0 0 -0.05" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="4.2187e-04" ixy="0" ixz="0" iyy="4.4167e-04" iyz="0" izz="1.8854e-04"/>
    </inertial>
    <collision name="r_thigh_box0">
      <origin xyz="0 0 -0.05" rpy="0 0 0"/>
      <geometry><box size="0.05 0.045 0.09"/></geometry>
    </collision>
  </link>
  <link name="r_shank">
    <inertial>
      <origin xyz="0 0 -0.05" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="4.2187e-04" ixy="0" ixz="0" iyy="4.4167e-04" iyz="0" izz="1.8854e-04"/>
    </inertial>
    <collision name="r_shank_box0">
      <origin xyz="0 0 -0.05" rpy="0 0 0"/>
      <geometry><box size="0.05 0.045 0.09"/></geometry>
    </collision>
  </link>
  <link name="r_foot">
    <inertial>
      <origin xyz="0.01 0 -0.0175" rpy="0 0 0"/>
      <mass value="0.228"/>
      <inertia ixx="9.1675e-05" ixy="0" ixz="0" iyy="2.1328e-04" iyz="0" izz="2.5840e-04"/>
    </inertial>
    <collision name="r_foot_box0">
      <origin xyz="0.01 0 -0.0175" rpy="0 0 0"/>
      <geometry><box size="0.1 0.06 0.035"/></geometry>
    </collision>
  </link>
  <link name="l_shoulder_pitch_link">
    <inertial>
      <origin xyz="0 -0.02 0" rpy="0 0 0"/>
      <mass value="0.199"/>
      <inertia ixx="3.3167e-05" ixy="0" ixz="0" iyy="5.3067e-05" iyz="0" izz="3.3167e-05"/>
    </inertial>
    <collision name="l_shoulder_pitch_link_box0">
      <origin xyz="0 -0.02 0" rpy="0 0 0"/>
      <geometry><box size="0.04 0.02 0.04"/></geometry>
    </collision>
  </link>
  <link name="l_shoulder_roll_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.201"/>
      <inertia ixx="1.3400e-05" ixy="0" ixz="0" iyy="1.3400e-05" iyz="0" izz="1.3400e-05"/>
    </inertial>
  </link>
  <link name="l_upper_arm">
    <inertial>
      <origin xyz="0.055 0 0" rpy="0 0 0"/>
      <mass value="0.22"/>
      <inertia ixx="5.8667e-05" ixy="0" ixz="0" iyy="1.1917e-04" iyz="0" izz="1.1917e-04"/>
    </inertial>
    <collision name="l_upper_arm_box0">
      <origin xyz="0.055 0 0" rpy="0 0 0"/>
      <geometry><box size="0.07 0.04 0.04"/></geometry>
    </collision>
  </link>
  <link name="l_forearm">
    <inertial>
      <origin xyz="0.055 0 0" rpy="0 0 0"/>
      <mass value="0.168"/>
      <inertia ixx="4.0432e-05" ixy="0" ixz="0" iyy="8.8816e-05" iyz="0" izz="8.8816e-05"/>
    </inertial>
    <collision name="l_forearm_box0">
      <origin xyz="0.055 0 0" rpy="0 0 0"/>
      <geometry><box size="0.07 0.038 0.038"/></geometry>
    </collision>
  </link>
  <link name="l_hand">
    <inertial>
      <origin xyz="0.025 0 0" rpy="0 0 0"/>
      <mass value="0.047"/>
      <inertia ixx="8.7146e-06" ixy="0" ixz="0" iyy="1.2240e-05" iyz="0" izz="1.6058e-05"/>
    </inertial>
    <collision name="l_hand_box0">
      <origin xyz="0.025 0 0" rpy="0 0 0"/>
      <geometry><box size="0.05 0.04 0.025"/></geometry>
    </collision>
  </link>
  <link name="r_shoulder_pitch_link">
    <inertial>
      <origin xyz="0 0.02 0" rpy="0 0 0"/>
      <mass value="0.199"/>
      <inertia ixx="3.3167e-05" ixy="0" ixz="0" iyy="5.3067e-05" iyz="0" izz="3.3167e-05"/>
    </inertial>
    <collision name="r_shoulder_pitch_link_box0">
      <origin xyz="0 0.02 0" rpy="0 0 0"/>
      <geometry><box size="0.04 0.02 0.04"/></geometry>
    </collision>
  </link>
  <link name="r_shoulder_roll_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.201"/>
      <inertia ixx="1.3400e-05" ixy="0" ixz="0" iyy="1.3400e-05" iyz="0" izz="1.3400e-05"/>
    </inertial>
  </link>
  <link name="r_upper_arm">
    <inertial>
      <origin xyz="0.055 0 0" rpy="0 0 0"/>
      <mass value="0.22"/>
      <inertia ixx="5.8667e-05" ixy="0" ixz="0" iyy="1.1917e-04" iyz="0" izz="1.1917e-04"/>
    </inertial>
    <collision name="r_upper_arm_box0">
      <origin xyz="0.055 0 0" rpy="0 0 0"/>
      <geometry><box size="0.07 0.04 0.04"/></geometry>
    </collision>
  </link>
  <link name="r_forearm">
    <inertial>
      <origin xyz="0.055 0 0" rpy="0 0 0"/>
      <mass value="0.168"/>
      <inertia ixx="4.0432e-05" ixy="0" ixz="0" iyy="8.8816e-05" iyz="0" izz="8.8816e-05"/>
    </inertial>
    <collision name="r_forearm_box0">
      <origin xyz="0.055 0 0" rpy="0 0 0"/>
      <geometry><box size="0.07 0.038 0.038"/></geometry>
    </collision>
  </link>
  <link name="r_hand">
    <inertial>
      <origin xyz="0.025 0 0" rpy="0 0 0"/>
      <mass value="0.047"/>
      <inertia ixx="8.7146e-06" ixy="0" ixz="0" iyy="1.2240e-05" iyz="0" izz="1.6058e-05"/>
    </inertial>
    <collision name="r_hand_box0">
      <origin xyz="0.025 0 0" rpy="0 0 0"/>
      <geometry><box size="0.05 0.04 0.025"/></geometry>
    </collision>
  </link>
  <joint name="waist_pitch" type="revolute">
    <parent link="torso"/>
    <child link="pelvis"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.01750" upper="1.57080" effort="9" velocity="5"/>
  </joint>
  <joint name="l_hip_fixed" type="fixed">
    <parent link="pelvis"/>
    <child link="l_thigh"/>
    <origin xyz="-0.034 0.039 -0.055" rpy="0 0 0"/>
  </joint>
  <joint name="l_knee_fixed" type="fixed">
    <parent link="l_thigh"/>
    <child link="l_shank"/>
    <origin xyz="0 0 -0.1" rpy="0 0 0"/>
  </joint>
  <joint name="l_ankle_fixed" type="fixed">
    <parent link="l_shank"/>
    <child link="l_foot"/>
    <origin xyz="0 0 -0.1" rpy="0 0 0"/>
  </joint>
  <joint name="r_hip_fixed" type="fixed">
    <parent link="pelvis"/>
    <child link="r_thigh"/>
    <origin xyz="-0.034 -0.039 -0.055" rpy="0 0 0"/>
  </joint>
  <joint name="r_knee_fixed" type="fixed">
    <parent link="r_thigh"/>
    <child link="r_shank"/>
    <origin xyz="0 0 -0.1" rpy="0 0 0"/>
  </joint>
  <joint name="r_ankle_fixed" type="fixed">
    <parent link="r_shank"/>
    <child link="r_foot"/>
    <origin xyz="0 0 -0.1" rpy="0 0 0"/>
  </joint>
  <joint name="l_shoulder_pitch" type="revolute">
    <parent link="torso"/>
    <child link="l_shoulder_pitch_link"/>
    <origin xyz="-0.034 0.0995 0.09" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.58820" upper="2.63540" effort="9" velocity="5"/>
  </joint>
  <joint name="l_shoulder_roll" type="revolute">
    <parent link="l_shoulder_pitch_link"/>
    <child link="l_shoulder_roll_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.01750" upper="1.67550" effort="9" velocity="5"/>
  </joint>
  <joint name="l_upper_arm_twist" type="revolute">
    <parent link="l_shoulder_roll_link"/>
    <child link="l_upper_arm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.58820" upper="1.58820" effort="9" velocity="5"/>
  </joint>
  <joint name="l_elbow" type="revolute">
    <parent link="l_upper_arm"/>
    <child link="l_forearm"/>
    <origin xyz="0.101 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.00710" upper="0.01745" effort="9" velocity="5"/>
  </joint>
  <joint name="l_hand_fixed" type="fixed">
    <parent link="l_forearm"/>
    <child link="l_hand"/>
    <origin xyz="0.1 0 0" rpy="0 0 0"/>
  </joint>
  <joint name="r_shoulder_pitch" type="revolute">
    <parent link="torso"/>
    <child link="r_shoulder_pitch_link"/>
    <origin xyz="-0.034 -0.0995 0.09" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.58820" upper="2.63540" effort="9" velocity="5"/>
  </joint>
  <joint name="r_shoulder_roll" type="revolute">
    <parent link="r_shoulder_pitch_link"/>
    <child link="r_shoulder_roll_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.67550" upper="0.01750" effort="9" velocity="5"/>
  </joint>
  <joint name="r_upper_arm_twist" type="revolute">
    <parent link="r_shoulder_roll_link"/>
    <child link="r_upper_arm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.58820" upper="1.58820" effort="9" velocity="5"/>
  </joint>
  <joint name="r_elbow" type="revolute">
    <parent link="r_upper_arm"/>
    <child link="r_forearm"/>
    <origin xyz="0.101 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.00710" upper="0.01745" effort="9" velocity="5"/>
  </joint>
  <joint name="r_hand_fixed" type="fixed">
    <parent link="r_forearm"/>
    <child link="r_hand"/>
    <origin xyz="0.1 0 0" rpy="0 0 0"/>
  </joint>
</robot>
