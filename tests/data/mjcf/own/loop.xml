<!-- Written for tests/modeling/spec/test_mjcf.py: a spatial loop closed by a connect equality
     (three joints on one side, two on the other: mobility 2), armature on a dependent joint. -->
<mujoco model="loop">
  <compiler angle="radian" autolimits="true"/>
  <worldbody>
    <body name="p1">
      <joint name="a1" axis="0 0 1" range="-3 3" armature="0.01"/>
      <inertial pos="0 0 0.1" mass="0.4" diaginertia="1e-3 1e-3 1e-4"/>
      <body name="p2" pos="0 0 0.2">
        <joint name="a2" axis="0 1 0" range="-3 3"/>
        <inertial pos="0.15 0 0" mass="0.7" diaginertia="1e-4 4e-3 4e-3"/>
        <body name="p3" pos="0.3 0 0">
          <joint name="a3" axis="0 1 0" range="-3 3" armature="0.03"/>
          <inertial pos="0.12 0 0" mass="0.5" diaginertia="1e-4 2e-3 2e-3"/>
        </body>
      </body>
    </body>
    <body name="r1" pos="0.6 0.3 0">
      <joint name="b1" axis="1 0 0" range="-3 3" armature="0.02"/>
      <inertial pos="0 0 0.12" mass="0.6" diaginertia="2e-3 2e-3 1e-4"/>
      <body name="r2" pos="0 0 0.25">
        <joint name="b2" axis="0 0 1" range="-3 3" armature="0.04"/>
        <inertial pos="-0.02 -0.15 0" mass="0.3" diaginertia="1e-3 1e-4 1e-3"/>
      </body>
    </body>
  </worldbody>
  <equality>
    <connect name="loop" body1="p3" body2="r2" anchor="0.25 0 0"/>
  </equality>
</mujoco>
