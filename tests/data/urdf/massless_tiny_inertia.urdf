<?xml version="1.0"?>
<!-- Two links and a foot frame as example-robot-data's Bolt writes it: mass 0 with an inertia
     of 5.7e-7 kg m^2, which Pinocchio loads; read as massless, with a notice. -->
<robot name="tiny_foot">
  <link name="base"/>
  <link name="upper">
    <inertial><origin xyz="0.1 0 0"/><mass value="1.0"/><inertia ixx="0.001" iyy="0.004" izz="0.004" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="lower">
    <inertial><origin xyz="0.1 0 0"/><mass value="0.5"/><inertia ixx="0.0005" iyy="0.002" izz="0.002" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="foot">
    <inertial><mass value="0"/><inertia ixx="5.7e-7" iyy="5.7e-7" izz="5.7e-7" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="hip" type="revolute">
    <parent link="base"/><child link="upper"/><axis xyz="0 0 1"/>
    <limit lower="-2" upper="2" effort="10" velocity="3"/>
  </joint>
  <joint name="knee" type="revolute">
    <origin xyz="0.2 0 0"/><parent link="upper"/><child link="lower"/><axis xyz="0 0 1"/>
    <limit lower="-2" upper="2" effort="10" velocity="3"/>
  </joint>
  <joint name="ankle" type="fixed">
    <origin xyz="0.2 0 0"/><parent link="lower"/><child link="foot"/>
  </joint>
</robot>
