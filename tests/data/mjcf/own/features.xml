<!-- Written for tests/modeling/spec/test_mjcf.py: the MJCF features the five Menagerie arms do not use
     (angle="degree", euler / axisangle / xyaxes / quat orientations, inertia from geoms, childclass
     overriding a default, a slide joint, a motor's ctrlrange x gear and actuatorfrcrange as effort). -->
<mujoco model="features">
  <compiler angle="degree" autolimits="true"/>
  <default>
    <joint axis="0 0 1" armature="0.02" damping="0.5"/>
    <geom density="800"/>
    <default class="wrist">
      <joint axis="1 0 0" armature="0.005" frictionloss="0.1"/>
    </default>
  </default>
  <worldbody>
    <body name="base" pos="0 0 0.1" euler="0 0 30">
      <geom type="cylinder" size="0.05 0.02"/>
      <body name="upper" pos="0 0 0.05" axisangle="0 1 0 20">
        <joint name="shoulder" range="-90 90" actuatorfrcrange="-40 40"/>
        <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.03"/>
        <body name="fore" pos="0.3 0 0" xyaxes="0 1 0 -1 0 0" childclass="wrist">
          <joint name="elbow" range="-120 120"/>
          <inertial pos="0.1 0 0" mass="0.8" diaginertia="0.001 0.004 0.004"/>
          <body name="hand" pos="0.25 0 0" quat="0.9 0.1 0.2 0.3">
            <joint name="wrist" type="slide" axis="0 1 0" range="-0.05 0.05"/>
            <geom type="box" size="0.04 0.03 0.02" pos="0.02 0 0"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="elbow_motor" joint="elbow" gear="50" ctrlrange="-1 1"/>
    <position name="wrist_servo" joint="wrist" kp="100" ctrlrange="-0.05 0.05"/>
  </actuator>
</mujoco>
