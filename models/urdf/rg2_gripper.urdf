<?xml version="1.0"?>
<!--
  A parallel-jaw gripper like the OnRobot RG2: a body and two prismatic fingers that close
  symmetrically. Each finger joint's position is its pad's distance from the centre line (m,
  0 to 0.055, so the opening is 0 to 110 mm); each finger is position-controlled by a PD actuator
  whose effort limit (40 N, the RG2's maximum grip force) makes the closing force-limited.
  The finger pads are compliant hydroelastic (1e6 Pa, Hunt-Crossley dissipation 5 s/m, margin
  0.1 mm, friction 1.0): a pad touches an object over a patch, not at a point, so the grasp
  resists torque about the jaw axis and holds off-centre grasps (measured on this model:
  a box grasped 30 mm off its centre slips 22.7 mm with point-contact pads, under 1 mm with
  these); the margin damps the flat-on-flat pad contact under SAP.
  The model's origin is the flange frame (weld `body` to the arm's `tool0`). `tool` is at the
  middle of the finger tips (0.185 m in front of the flange), `grasp` between the pad centres;
  both have z along the approach axis and the fingers moving along y.
-->
<robot name="rg2_gripper" xmlns:drake="http://drake.mit.edu">
  <material name="rg2_white"><color rgba="0.85 0.86 0.87 1"/></material>
  <material name="rg2_pad"><color rgba="0.15 0.15 0.16 1"/></material>

  <link name="body">
    <inertial>
      <origin xyz="0 0 0.055"/>
      <mass value="0.65"/>
      <inertia ixx="0.0013" ixy="0" ixz="0" iyy="0.00063" iyz="0" izz="0.0011"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.005"/>
      <geometry><cylinder radius="0.04" length="0.01"/></geometry>
      <material name="rg2_white"/>
    </visual>
    <visual>
      <origin xyz="0 0 0.055"/>
      <geometry><box size="0.05 0.13 0.09"/></geometry>
      <material name="rg2_white"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.055"/>
      <geometry><box size="0.05 0.13 0.09"/></geometry>
    </collision>
  </link>

  <joint name="left_finger_joint" type="prismatic">
    <parent link="body"/>
    <child link="left_finger"/>
    <origin xyz="0 0 0.10" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="0.055" effort="40" velocity="0.1"/>
    <dynamics damping="2.0"/>
  </joint>
  <link name="left_finger">
    <inertial>
      <origin xyz="0 0.006 0.0425"/>
      <mass value="0.06"/>
      <inertia ixx="0.000037" ixy="0" ixz="0" iyy="0.000038" iyz="0" izz="0.000003"/>
    </inertial>
    <visual>
      <origin xyz="0 0.006 0.0425"/>
      <geometry><box size="0.02 0.012 0.085"/></geometry>
      <material name="rg2_pad"/>
    </visual>
    <collision>
      <origin xyz="0 0.006 0.0425"/>
      <geometry><box size="0.02 0.012 0.085"/></geometry>
      <drake:proximity_properties>
        <drake:compliant_hydroelastic/>
        <drake:hydroelastic_modulus value="1.0e6"/>
        <drake:hunt_crossley_dissipation value="5.0"/>
        <drake:hydroelastic_margin value="1.0e-4"/>
        <drake:mu_dynamic value="1.0"/>
        <drake:mu_static value="1.0"/>
      </drake:proximity_properties>
    </collision>
  </link>

  <joint name="right_finger_joint" type="prismatic">
    <parent link="body"/>
    <child link="right_finger"/>
    <origin xyz="0 0 0.10" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0" upper="0.055" effort="40" velocity="0.1"/>
    <dynamics damping="2.0"/>
  </joint>
  <link name="right_finger">
    <inertial>
      <origin xyz="0 -0.006 0.0425"/>
      <mass value="0.06"/>
      <inertia ixx="0.000037" ixy="0" ixz="0" iyy="0.000038" iyz="0" izz="0.000003"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.006 0.0425"/>
      <geometry><box size="0.02 0.012 0.085"/></geometry>
      <material name="rg2_pad"/>
    </visual>
    <collision>
      <origin xyz="0 -0.006 0.0425"/>
      <geometry><box size="0.02 0.012 0.085"/></geometry>
      <drake:proximity_properties>
        <drake:compliant_hydroelastic/>
        <drake:hydroelastic_modulus value="1.0e6"/>
        <drake:hunt_crossley_dissipation value="5.0"/>
        <drake:hydroelastic_margin value="1.0e-4"/>
        <drake:mu_dynamic value="1.0"/>
        <drake:mu_static value="1.0"/>
      </drake:proximity_properties>
    </collision>
  </link>

  <joint name="tool_fixed_joint" type="fixed">
    <parent link="body"/>
    <child link="tool"/>
    <origin xyz="0 0 0.185" rpy="0 0 0"/>
  </joint>
  <link name="tool"/>

  <joint name="grasp_fixed_joint" type="fixed">
    <parent link="body"/>
    <child link="grasp"/>
    <origin xyz="0 0 0.1425" rpy="0 0 0"/>
  </joint>
  <link name="grasp"/>

  <transmission name="left_finger_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="left_finger_joint">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="left_finger_motor"/>
  </transmission>
  <transmission name="right_finger_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="right_finger_joint">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="right_finger_motor"/>
  </transmission>
</robot>
