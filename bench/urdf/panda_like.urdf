<?xml version="1.0"?>
<!-- PANDA-LIKE 7-DOF arm, written for the impulsekit benchmark (bench/run.py). An
     approximation, not Franka Emika's model: the joint origins, axes and limits are those of
     the standard franka_description panda_arm URDF, the link masses and centres of mass are
     close to the published identified values (Gaz et al. 2019), the inertias are
     solid-cylinder approximations about the centres of mass (with small products of inertia),
     not the published ones. No meshes, no hand; every joint revolute with limits. The flange
     (panda_link8) is panda_link7 + (0, 0, 0.107): pass it with
     the derive options contact-link panda_link7, contact-xyz 0,0,0.107. -->
<robot name="panda_like">
  <link name="panda_link0">
    <inertial>
      <origin xyz="-0.0256 0 0.0573" rpy="0 0 0"/>
      <mass value="2.81"/>
      <inertia ixx="0.0075" ixy="0" ixz="0" iyy="0.0100" iyz="0" izz="0.0090"/>
    </inertial>
  </link>

  <joint name="panda_joint1" type="revolute">
    <parent link="panda_link0"/>
    <child link="panda_link1"/>
    <origin xyz="0 0 0.333" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" effort="87" velocity="2.175"/>
  </joint>
  <link name="panda_link1">
    <inertial>
      <origin xyz="0.003875 0.002081 -0.04762" rpy="0 0 0"/>
      <mass value="4.970684"/>
      <inertia ixx="0.0434" ixy="-0.0001" ixz="0.0007" iyy="0.0432" iyz="0.0019" izz="0.0122"/>
    </inertial>
  </link>

  <joint name="panda_joint2" type="revolute">
    <parent link="panda_link1"/>
    <child link="panda_link2"/>
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.7628" upper="1.7628" effort="87" velocity="2.175"/>
  </joint>
  <link name="panda_link2">
    <inertial>
      <origin xyz="-0.003141 -0.02872 0.003495" rpy="0 0 0"/>
      <mass value="0.646926"/>
      <inertia ixx="0.00546" ixy="-0.0004" ixz="0.0002" iyy="0.00117" iyz="0.0001" izz="0.00546"/>
    </inertial>
  </link>

  <joint name="panda_joint3" type="revolute">
    <parent link="panda_link2"/>
    <child link="panda_link3"/>
    <origin xyz="0 -0.316 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" effort="87" velocity="2.175"/>
  </joint>
  <link name="panda_link3">
    <inertial>
      <origin xyz="0.027518 0.039252 -0.066502" rpy="0 0 0"/>
      <mass value="3.228604"/>
      <inertia ixx="0.02713" ixy="-0.0008" ixz="-0.0020" iyy="0.02713" iyz="-0.0022" izz="0.00581"/>
    </inertial>
  </link>

  <joint name="panda_joint4" type="revolute">
    <parent link="panda_link3"/>
    <child link="panda_link4"/>
    <origin xyz="0.0825 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0718" upper="-0.0698" effort="87" velocity="2.175"/>
  </joint>
  <link name="panda_link4">
    <inertial>
      <origin xyz="-0.05317 0.104419 0.027454" rpy="0 0 0"/>
      <mass value="3.587895"/>
      <inertia ixx="0.03016" ixy="0.0014" ixz="-0.0002" iyy="0.00646" iyz="0.0015" izz="0.03016"/>
    </inertial>
  </link>

  <joint name="panda_joint5" type="revolute">
    <parent link="panda_link4"/>
    <child link="panda_link5"/>
    <origin xyz="-0.0825 0.384 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" effort="12" velocity="2.61"/>
  </joint>
  <link name="panda_link5">
    <inertial>
      <origin xyz="-0.011953 0.041065 -0.038437" rpy="0 0 0"/>
      <mass value="1.225946"/>
      <inertia ixx="0.00718" ixy="-0.0004" ixz="-0.0007" iyy="0.00718" iyz="0.0001" izz="0.00154"/>
    </inertial>
  </link>

  <joint name="panda_joint6" type="revolute">
    <parent link="panda_link5"/>
    <child link="panda_link6"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.0175" upper="3.7525" effort="12" velocity="2.61"/>
  </joint>
  <link name="panda_link6">
    <inertial>
      <origin xyz="0.060149 -0.014117 -0.010517" rpy="0 0 0"/>
      <mass value="1.666555"/>
      <inertia ixx="0.00209" ixy="0.0001" ixz="-0.0002" iyy="0.00418" iyz="0.0001" izz="0.00418"/>
    </inertial>
  </link>

  <joint name="panda_joint7" type="revolute">
    <parent link="panda_link6"/>
    <child link="panda_link7"/>
    <origin xyz="0.088 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" effort="12" velocity="2.61"/>
  </joint>
  <link name="panda_link7">
    <inertial>
      <origin xyz="0.010517 -0.004252 0.061597" rpy="0 0 0"/>
      <mass value="0.735522"/>
      <inertia ixx="0.00108" ixy="-0.00004" ixz="-0.0001" iyy="0.00108" iyz="-0.00006" izz="0.000925"/>
    </inertial>
  </link>
</robot>
