<?xml version="1.0"?>
<!--
  Wrist camera mount for the UR5 flange: an adapter plate and a RealSense-sized camera body
  (90 x 25 x 25 mm, about 72 g). The model's origin is the flange frame (weld `mount_base` to the
  arm's `tool0`). `camera_optical` sits on the camera's front face, on the flange axis; its axes
  are those of a Drake camera frame C: +z forward (the flange normal), +x right, +y down.
-->
<robot name="camera_mount" xmlns:drake="http://drake.mit.edu">
  <material name="mount_black"><color rgba="0.12 0.12 0.13 1"/></material>
  <material name="camera_grey"><color rgba="0.55 0.56 0.58 1"/></material>

  <link name="mount_base">
    <inertial>
      <origin xyz="0 0 0.015"/>
      <mass value="0.17"/>
      <inertia ixx="0.00012" ixy="0" ixz="0" iyy="0.00005" iyz="0" izz="0.00012"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.005"/>
      <geometry><cylinder radius="0.035" length="0.01"/></geometry>
      <material name="mount_black"/>
    </visual>
    <visual>
      <origin xyz="0 0 0.0225"/>
      <geometry><box size="0.09 0.025 0.025"/></geometry>
      <material name="camera_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.005"/>
      <geometry><cylinder radius="0.035" length="0.01"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0.0225"/>
      <geometry><box size="0.09 0.025 0.025"/></geometry>
    </collision>
  </link>

  <joint name="camera_optical_fixed_joint" type="fixed">
    <parent link="mount_base"/>
    <child link="camera_optical"/>
    <origin xyz="0 0 0.035" rpy="0 0 0"/>
  </joint>
  <link name="camera_optical"/>
</robot>
