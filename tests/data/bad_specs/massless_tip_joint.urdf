<robot name="leg">
  <!-- the knee and the ankle move massless links only: the knee's row of the inertia matrix is zero -->
  <link name="base"/>
  <link name="thigh"><inertial><origin xyz="0.2 0 0"/><mass value="3"/><inertia ixx="0.01" iyy="0.04" izz="0.04" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="shank"/>
  <link name="foot"/>
  <joint name="hip" type="revolute"><parent link="base"/><child link="thigh"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="50" velocity="5"/></joint>
  <joint name="knee" type="revolute"><parent link="thigh"/><child link="shank"/><origin xyz="0.4 0 0"/><axis xyz="0 0 1"/><limit lower="0" upper="2" effort="50" velocity="5"/></joint>
  <joint name="ankle" type="revolute"><parent link="shank"/><child link="foot"/><origin xyz="0.4 0 0"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="20" velocity="5"/></joint>
</robot>
