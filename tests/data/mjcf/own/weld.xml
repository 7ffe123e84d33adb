<!-- Written for tests/modeling/spec/test_mjcf.py: a weld equality between bodies of two chains (its relpose computed by the compiler at qpos0). -->
<mujoco model="weld">
  <compiler angle="radian" autolimits="true"/>
  <worldbody>
    <body name="w1">
      <joint name="j1" axis="0 0 1" range="-3 3"/>
      <inertial pos="0 0 0.1" mass="0.4" diaginertia="1e-3 1e-3 1e-4"/>
      <body name="w2" pos="0 0 0.2" euler="0.3 0.2 0.1">
        <joint name="j2" axis="0 1 0" range="-3 3"/>
        <inertial pos="0.15 0 0" mass="0.7" diaginertia="1e-4 4e-3 4e-3"/>
      </body>
    </body>
    <body name="v1" pos="0.4 0.3 0.1" quat="0.9 0.1 0.3 0.2">
      <joint name="k1" axis="1 0 0" range="-3 3"/>
      <inertial pos="0 0 0.12" mass="0.6" diaginertia="2e-3 2e-3 1e-4"/>
    </body>
  </worldbody>
  <equality>
    <weld name="hold" body1="w2" body2="v1" anchor="0.05 0.02 0.1"/>
  </equality>
</mujoco>
