<?xml version="1.0"?>
<!--
  Universal Robots UR5, written from the published kinematics and masses (no meshes).

  Kinematics (standard DH of the UR5, metres): d1 = 0.089159, a2 = 0.425, a3 = 0.39225,
  d4 = 0.10915, d5 = 0.09465, d6 = 0.0823. The joint frames follow the usual URDF layout of the
  UR family: the shoulder offset 0.13585 m, the elbow offset -0.1197 m and the wrist-1 offset
  0.093 m add up to d4. base_link is rotated by pi about z with respect to the DH base frame.
  `tool0` is the flange frame: its z-axis is the flange normal.

  Masses (kg): shoulder 3.7, upper arm 8.393, forearm 2.275, wrist 1 1.219, wrist 2 1.219,
  wrist 3 0.1879; inertias are those of solid cylinders of the link's size.
  Limits: position +-2 pi rad, velocity pi rad/s, effort 150 N m (joints 1-3) and 28 N m (wrist).
  Geometry: cylinders only, same for visual and collision.
-->
<robot name="ur5" xmlns:drake="http://drake.mit.edu">
  <material name="ur_grey"><color rgba="0.62 0.64 0.66 1"/></material>
  <material name="ur_blue"><color rgba="0.25 0.45 0.70 1"/></material>
  <material name="ur_dark"><color rgba="0.20 0.20 0.22 1"/></material>

  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.043"/>
      <mass value="4.0"/>
      <inertia ixx="0.00809" ixy="0" ixz="0" iyy="0.00809" iyz="0" izz="0.01125"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.043"/>
      <geometry><cylinder radius="0.075" length="0.086"/></geometry>
      <material name="ur_dark"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.043"/>
      <geometry><cylinder radius="0.075" length="0.086"/></geometry>
    </collision>
  </link>

  <joint name="shoulder_pan_joint" type="revolute">
    <parent link="base_link"/>
    <child link="shoulder_link"/>
    <origin xyz="0 0 0.089159" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="150" velocity="3.141592653589793"/>
  </joint>

  <link name="shoulder_link">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="3.7"/>
      <inertia ixx="0.010267" ixy="0" ixz="0" iyy="0.010267" iyz="0" izz="0.00666"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.14"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <visual>
      <origin xyz="0 0.07 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.055" length="0.08"/></geometry>
      <material name="ur_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.14"/></geometry>
    </collision>
  </link>

  <joint name="shoulder_lift_joint" type="revolute">
    <parent link="shoulder_link"/>
    <child link="upper_arm_link"/>
    <origin xyz="0 0.13585 0" rpy="0 1.5707963267948966 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="150" velocity="3.141592653589793"/>
  </joint>

  <link name="upper_arm_link">
    <inertial>
      <origin xyz="0 0 0.2125"/>
      <mass value="8.393"/>
      <inertia ixx="0.13245" ixy="0" ixz="0" iyy="0.13245" iyz="0" izz="0.012237"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.06" length="0.13"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <visual>
      <origin xyz="0 0 0.2125"/>
      <geometry><cylinder radius="0.045" length="0.33"/></geometry>
      <material name="ur_grey"/>
    </visual>
    <visual>
      <origin xyz="0 -0.04 0.425" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.05" length="0.12"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.06" length="0.13"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0.2125"/>
      <geometry><cylinder radius="0.045" length="0.33"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 -0.04 0.425" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.05" length="0.12"/></geometry>
    </collision>
  </link>

  <joint name="elbow_joint" type="revolute">
    <parent link="upper_arm_link"/>
    <child link="forearm_link"/>
    <origin xyz="0 -0.1197 0.425" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="150" velocity="3.141592653589793"/>
  </joint>

  <link name="forearm_link">
    <inertial>
      <origin xyz="0 0 0.196"/>
      <mass value="2.275"/>
      <inertia ixx="0.030079" ixy="0" ixz="0" iyy="0.030079" iyz="0" izz="0.00182"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.196"/>
      <geometry><cylinder radius="0.035" length="0.31"/></geometry>
      <material name="ur_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.196"/>
      <geometry><cylinder radius="0.035" length="0.31"/></geometry>
    </collision>
  </link>

  <joint name="wrist_1_joint" type="revolute">
    <parent link="forearm_link"/>
    <child link="wrist_1_link"/>
    <origin xyz="0 0 0.39225" rpy="0 1.5707963267948966 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="28" velocity="3.141592653589793"/>
  </joint>

  <link name="wrist_1_link">
    <inertial>
      <origin xyz="0 0.045 0"/>
      <mass value="1.219"/>
      <inertia ixx="0.00195" ixy="0" ixz="0" iyy="0.000975" iyz="0" izz="0.00195"/>
    </inertial>
    <visual>
      <origin xyz="0 0.035 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.04" length="0.13"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <collision>
      <origin xyz="0 0.035 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.04" length="0.13"/></geometry>
    </collision>
  </link>

  <joint name="wrist_2_joint" type="revolute">
    <parent link="wrist_1_link"/>
    <child link="wrist_2_link"/>
    <origin xyz="0 0.093 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="28" velocity="3.141592653589793"/>
  </joint>

  <link name="wrist_2_link">
    <inertial>
      <origin xyz="0 0 0.045"/>
      <mass value="1.219"/>
      <inertia ixx="0.00195" ixy="0" ixz="0" iyy="0.00195" iyz="0" izz="0.000975"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.035"/>
      <geometry><cylinder radius="0.04" length="0.11"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.035"/>
      <geometry><cylinder radius="0.04" length="0.11"/></geometry>
    </collision>
  </link>

  <joint name="wrist_3_joint" type="revolute">
    <parent link="wrist_2_link"/>
    <child link="wrist_3_link"/>
    <origin xyz="0 0 0.09465" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="28" velocity="3.141592653589793"/>
  </joint>

  <link name="wrist_3_link">
    <inertial>
      <origin xyz="0 0.0513 0"/>
      <mass value="0.1879"/>
      <inertia ixx="0.000126" ixy="0" ixz="0" iyy="0.000132" iyz="0" izz="0.000126"/>
    </inertial>
    <visual>
      <origin xyz="0 0.0513 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.0375" length="0.062"/></geometry>
      <material name="ur_dark"/>
    </visual>
    <collision>
      <origin xyz="0 0.0513 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.0375" length="0.062"/></geometry>
    </collision>
  </link>

  <!-- The flange frame: z along the flange normal, x as in the UR convention. -->
  <joint name="tool0_fixed_joint" type="fixed">
    <parent link="wrist_3_link"/>
    <child link="tool0"/>
    <origin xyz="0 0.0823 0" rpy="-1.5707963267948966 0 0"/>
  </joint>
  <link name="tool0"/>

  <!-- Actuators: one per joint, geared; PD gains are set by the station from the scenario. -->
  <transmission name="shoulder_pan_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="shoulder_pan_joint">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="shoulder_pan_motor">
      <drake:rotor_inertia value="1.0e-5"/>
      <drake:gear_ratio value="100"/>
    </actuator>
  </transmission>
  <transmission name="shoulder_lift_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="shoulder_lift_joint">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="shoulder_lift_motor">
      <drake:rotor_inertia value="1.0e-5"/>
      <drake:gear_ratio value="100"/>
    </actuator>
  </transmission>
  <transmission name="elbow_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="elbow_joint">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="elbow_motor">
      <drake:rotor_inertia value="1.0e-5"/>
      <drake:gear_ratio value="100"/>
    </actuator>
  </transmission>
  <transmission name="wrist_1_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="wrist_1_joint">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="wrist_1_motor">
      <drake:rotor_inertia value="2.0e-6"/>
      <drake:gear_ratio value="100"/>
    </actuator>
  </transmission>
  <transmission name="wrist_2_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="wrist_2_joint">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="wrist_2_motor">
      <drake:rotor_inertia value="2.0e-6"/>
      <drake:gear_ratio value="100"/>
    </actuator>
  </transmission>
  <transmission name="wrist_3_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="wrist_3_joint">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="wrist_3_motor">
      <drake:rotor_inertia value="2.0e-6"/>
      <drake:gear_ratio value="100"/>
    </actuator>
  </transmission>
</robot>
