<?xml version="1.0"?>
<!-- A small spatial arm for the cross-CPU determinism test (tests/integration/test_portability.py):
     tilted joint origins, rotated inertial frames and fixed links lumped into their parents, so
     that derive multiplies rotation matrices (the numbers OpenBLAS would round by CPU). -->
<robot name="spatial_arm">
  <link name="base"/>
  <link name="shoulder">
    <inertial>
      <origin xyz="0.01 0.02 0.07" rpy="0.3 -0.2 0.7"/>
      <mass value="2.3"/>
      <inertia ixx="0.011" ixy="0.0007" ixz="-0.0003" iyy="0.013" iyz="0.0011" izz="0.0071"/>
    </inertial>
  </link>
  <link name="upper">
    <inertial>
      <origin xyz="0.13 -0.01 0.02" rpy="-0.41 0.17 1.3"/>
      <mass value="1.7"/>
      <inertia ixx="0.0041" ixy="-0.0002" ixz="0.0004" iyy="0.023" iyz="0.0001" izz="0.0227"/>
    </inertial>
  </link>
  <link name="fore">
    <inertial>
      <origin xyz="0.11 0.003 -0.01" rpy="0.9 0.05 -0.33"/>
      <mass value="0.93"/>
      <inertia ixx="0.0017" ixy="0.0001" ixz="0.00005" iyy="0.0093" iyz="-0.0002" izz="0.0091"/>
    </inertial>
  </link>
  <link name="wrist">
    <inertial>
      <origin xyz="0.02 0.01 0.03" rpy="0.123 0.456 0.789"/>
      <mass value="0.41"/>
      <inertia ixx="0.00043" ixy="0.00001" ixz="0.00002" iyy="0.00051" iyz="0.00003" izz="0.00037"/>
    </inertial>
  </link>
  <link name="camera">
    <inertial>
      <origin xyz="0.005 -0.02 0.01" rpy="1.1 -0.7 0.2"/>
      <mass value="0.17"/>
      <inertia ixx="0.00011" ixy="0.0" ixz="0.00001" iyy="0.00007" iyz="0.0" izz="0.00013"/>
    </inertial>
  </link>
  <link name="tool">
    <inertial>
      <origin xyz="0.0 0.0 0.045" rpy="0.25 0.5 -0.75"/>
      <mass value="0.29"/>
      <inertia ixx="0.00021" ixy="0.00002" ixz="-0.00001" iyy="0.00019" iyz="0.00001" izz="0.00009"/>
    </inertial>
  </link>
  <link name="tip"/>
  <joint name="j1" type="revolute">
    <parent link="base"/><child link="shoulder"/>
    <origin xyz="0.0 0.0 0.1" rpy="0.0 0.0 0.3"/><axis xyz="0 0 1"/>
    <limit lower="-2.9" upper="2.9" effort="80" velocity="2.5"/>
  </joint>
  <joint name="j2" type="revolute">
    <parent link="shoulder"/><child link="upper"/>
    <origin xyz="0.02 0.0 0.12" rpy="1.5707963 0.1 -0.2"/><axis xyz="0 0 1"/>
    <limit lower="-2.0" upper="2.0" effort="80" velocity="2.5"/>
  </joint>
  <joint name="j3" type="revolute">
    <parent link="upper"/><child link="fore"/>
    <origin xyz="0.28 0.01 0.0" rpy="0.05 -0.12 0.4"/><axis xyz="0.1 0.2 0.97"/>
    <limit lower="-2.5" upper="2.5" effort="40" velocity="3.0"/>
  </joint>
  <joint name="wrist_mount" type="fixed">
    <parent link="fore"/><child link="wrist"/>
    <origin xyz="0.24 0.0 0.01" rpy="-1.2 0.3 0.6"/>
  </joint>
  <joint name="camera_mount" type="fixed">
    <parent link="fore"/><child link="camera"/>
    <origin xyz="0.1 0.04 0.03" rpy="0.7 0.2 -1.1"/>
  </joint>
  <joint name="tool_mount" type="fixed">
    <parent link="wrist"/><child link="tool"/>
    <origin xyz="0.03 0.0 0.06" rpy="0.35 -0.45 0.55"/>
  </joint>
  <joint name="tip_mount" type="fixed">
    <parent link="tool"/><child link="tip"/>
    <origin xyz="0.0 0.01 0.09" rpy="0 0 0"/>
  </joint>
</robot>
