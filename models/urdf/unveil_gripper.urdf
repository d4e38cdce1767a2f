<?xml version="1.0"?>
<!--
  The unveiling gripper: a palm and two rigid fingers at a fixed aperture of 50 mm (between the
  finger surfaces), for pushing leaves aside. The model's origin is the flange frame (weld `palm`
  to the arm's `tool0`). The fingers are capsules (radius 8 mm) that end 0.14 m in front of the
  flange. `tool` is at the middle of the finger tips; its z-axis is the approach axis (the flange
  normal) and the fingers lie along its y-axis.
-->
<robot name="unveil_gripper" xmlns:drake="http://drake.mit.edu">
  <material name="palm_grey"><color rgba="0.35 0.36 0.38 1"/></material>
  <material name="finger_orange"><color rgba="0.90 0.45 0.10 1"/></material>

  <link name="palm">
    <inertial>
      <origin xyz="0 0 0.025"/>
      <mass value="0.35"/>
      <inertia ixx="0.00026" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="0.0003"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.005"/>
      <geometry><cylinder radius="0.035" length="0.01"/></geometry>
      <material name="palm_grey"/>
    </visual>
    <visual>
      <origin xyz="0 0 0.025"/>
      <geometry><box size="0.04 0.09 0.03"/></geometry>
      <material name="palm_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.025"/>
      <geometry><box size="0.04 0.09 0.03"/></geometry>
    </collision>
  </link>

  <joint name="left_finger_fixed_joint" type="fixed">
    <parent link="palm"/>
    <child link="left_finger"/>
    <origin xyz="0 0.033 0.04" rpy="0 0 0"/>
  </joint>
  <link name="left_finger">
    <inertial>
      <origin xyz="0 0 0.05"/>
      <mass value="0.03"/>
      <inertia ixx="0.000026" ixy="0" ixz="0" iyy="0.000026" iyz="0" izz="0.000001"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.05"/>
      <geometry><drake:capsule radius="0.008" length="0.084"/></geometry>
      <material name="finger_orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.05"/>
      <geometry><drake:capsule radius="0.008" length="0.084"/></geometry>
    </collision>
  </link>

  <joint name="right_finger_fixed_joint" type="fixed">
    <parent link="palm"/>
    <child link="right_finger"/>
    <origin xyz="0 -0.033 0.04" rpy="0 0 0"/>
  </joint>
  <link name="right_finger">
    <inertial>
      <origin xyz="0 0 0.05"/>
      <mass value="0.03"/>
      <inertia ixx="0.000026" ixy="0" ixz="0" iyy="0.000026" iyz="0" izz="0.000001"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.05"/>
      <geometry><drake:capsule radius="0.008" length="0.084"/></geometry>
      <material name="finger_orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.05"/>
      <geometry><drake:capsule radius="0.008" length="0.084"/></geometry>
    </collision>
  </link>

  <joint name="tool_fixed_joint" type="fixed">
    <parent link="palm"/>
    <child link="tool"/>
    <origin xyz="0 0 0.14" rpy="0 0 0"/>
  </joint>
  <link name="tool"/>
</robot>
