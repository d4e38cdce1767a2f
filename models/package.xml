<?xml version="1.0"?>
<package format="2">
  <name>rgb2dmp</name>
  <version>0.1.0</version>
  <description>
    Robot and scene models of rgb2dmp (two UR5 arms, a wrist camera mount, an unveiling gripper
    and an RG2-like parallel-jaw gripper), written with primitive geometry only.
  </description>
  <maintainer email="rgb2dmp@example.com">rgb2dmp developers</maintainer>
  <license>BSD-3-Clause</license>
</package>
