<?xml version="1.0"?>
<!-- The paper's human arm (DESIGN.md section 4, modeling/specs/human_arm.toml) as a URDF, written
     for the impulsekit benchmark: the Pinocchio reference model in bench/run.py. Three revolute-z
     joints in the xy-plane, links along x of 0.33, 0.26, 0.5 m, masses 2.10, 1.274, 1.70 kg at
     mid-link, inertias (x, y, z) of Table 1; the contact point (saw) is the fixed frame
     saw_tip at the end of the hand. -->
<robot name="human_arm">
  <link name="torso"/>

  <joint name="shoulder" type="revolute">
    <parent link="torso"/>
    <child link="upper_arm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.618" upper="1.571" effort="100" velocity="10"/>
  </joint>
  <link name="upper_arm">
    <inertial>
      <origin xyz="0.165 0 0" rpy="0 0 0"/>
      <mass value="2.10"/>
      <inertia ixx="0.0035" ixy="0" ixz="0" iyy="0.0208" iyz="0" izz="0.0208"/>
    </inertial>
  </link>

  <joint name="elbow" type="revolute">
    <parent link="upper_arm"/>
    <child link="forearm"/>
    <origin xyz="0.33 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0.0" upper="2.618" effort="100" velocity="10"/>
  </joint>
  <link name="forearm">
    <inertial>
      <origin xyz="0.13 0 0" rpy="0 0 0"/>
      <mass value="1.274"/>
      <inertia ixx="0.00136" ixy="0" ixz="0" iyy="0.00786" iyz="0" izz="0.00786"/>
    </inertial>
  </link>

  <joint name="wrist" type="revolute">
    <parent link="forearm"/>
    <child link="hand"/>
    <origin xyz="0.26 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.222" upper="1.222" effort="100" velocity="10"/>
  </joint>
  <link name="hand">
    <inertial>
      <origin xyz="0.25 0 0" rpy="0 0 0"/>
      <mass value="1.70"/>
      <inertia ixx="0.00056" ixy="0" ixz="0" iyy="0.0359" iyz="0" izz="0.0355"/>
    </inertial>
  </link>

  <joint name="saw_tip_joint" type="fixed">
    <parent link="hand"/>
    <child link="saw_tip"/>
    <origin xyz="0.5 0 0" rpy="0 0 0"/>
  </joint>
  <link name="saw_tip"/>
</robot>
