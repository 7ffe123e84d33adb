<?xml version="1.0"?>
<!-- A two-link arm carrying what published descriptions carry beside URDF: a drake: element
     inside <limit> whose prefix is never declared (as in a UR5e description), a xacro: leftover
     and a gazebo block. Strict XML otherwise. -->
<robot name="foreign">
  <link name="base"/>
  <link name="upper">
    <inertial><origin xyz="0.15 0 0"/><mass value="1.2"/><inertia ixx="0.001" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="fore">
    <inertial><origin xyz="0.12 0 0"/><mass value="0.8"/><inertia ixx="0.001" iyy="0.006" izz="0.006" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="shoulder" type="revolute">
    <parent link="base"/><child link="upper"/><axis xyz="0 0 1"/>
    <limit lower="-2" upper="2" effort="50" velocity="3"><drake:acceleration value="10"/></limit>
  </joint>
  <xacro:property name="forearm_length" value="0.3"/>
  <joint name="elbow" type="revolute">
    <origin xyz="0.3 0 0"/>
    <parent link="upper"/><child link="fore"/><axis xyz="0 0 1"/>
    <limit lower="-2.5" upper="2.5" effort="30" velocity="3"/>
  </joint>
  <gazebo reference="fore"><material>Gazebo/Grey</material></gazebo>
</robot>
