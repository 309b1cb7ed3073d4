<mujoco model="vx300">
  <compiler autolimits="true" angle="radian"/>
  <option timestep="0.001" integrator="implicitfast"/>
  <default>
    <default class="/">
      <default class="vx300">
        <joint type="hinge" axis="0 0 1"/>
        <default class="visual">
          <geom contype="0" conaffinity="0" group="2" mass="0"/>
        </default>
        <default class="collision">
          <geom type="capsule" contype="1" conaffinity="7" group="3" density="700" rgba="0.3 0.5 0.9 0.4"/>
        </default>
      </default>
    </default>
  </default>
  <worldbody>
    <body name="link1" childclass="vx300" pos="0 0 0" quat="1 0 0 0" gravcomp="1">
      <joint name="joint1" range="-3.141592653589793 3.141592653589793" armature="0.05"/>
      <geom name="link1_motor" class="visual" type="cylinder" size="0.05175 0.05175" rgba="0.15 0.15 0.18 1"/>
      <geom name="link1_d_collision" class="collision" conaffinity="5" size="0.045" fromto="0 0 0 0 0 0.12675"/>
      <geom name="link1_d_visual" class="visual" type="capsule" size="0.045" fromto="0 0 0 0 0 0.12675" rgba="0.8 0.8 0.82 1"/>
      <body name="link2" pos="0 0 0.12675" quat="0.7071067811865475 -0.7071067811865475 0 0" gravcomp="1">
        <joint name="joint2" range="-1.85 1.7628" armature="0.1"/>
        <geom name="link2_motor" class="visual" type="cylinder" size="0.04025 0.04025" rgba="0.15 0.15 0.18 1"/>
        <geom name="link2_a_collision" class="collision" size="0.035" fromto="0 0 0 0.05955000000000002 -0.3 0"/>
        <geom name="link2_a_visual" class="visual" type="capsule" size="0.035" fromto="0 0 0 0.05955000000000002 -0.3 0" rgba="0.95 0.55 0.15 1"/>
        <body name="link3" pos="0.05955000000000002 -0.3 0" quat="0 0.772884605024441 -0.6345465997987962 0" gravcomp="1">
          <joint name="joint3" range="-1.6057 1.7628" armature="0.05"/>
          <geom name="link3_motor" class="visual" type="cylinder" size="0.034499999999999996 0.034499999999999996" rgba="0.15 0.15 0.18 1"/>
          <geom name="link3_a_collision" class="collision" size="0.03" fromto="0 0 0 0.05841036761027181 -0.29425877889305685 0"/>
          <geom name="link3_a_visual" class="visual" type="capsule" size="0.03" fromto="0 0 0 0.05841036761027181 -0.29425877889305685 0" rgba="0.8 0.8 0.82 1"/>
          <body name="link4" pos="0.05841036761027181 -0.29425877889305685 0" quat="0.7728846050244412 0 0 -0.6345465997987962" gravcomp="1">
            <joint name="joint4" range="-2.2689 1.8675" armature="0.02"/>
            <geom name="link4_motor" class="visual" type="cylinder" size="0.034499999999999996 0.034499999999999996" rgba="0.15 0.15 0.18 1"/>
            <inertial pos="0 0 0" mass="0.07916813487046277" diaginertia="2.85005285533666e-05 2.85005285533666e-05 2.85005285533666e-05"/>
            <body name="link5" pos="0 0 0" quat="0.5000000000000001 0.5 0.5 0.5" gravcomp="1">
              <joint name="joint5" range="-3.141592653589793 3.141592653589793" armature="0.01"/>
              <geom name="link5_motor" class="visual" type="cylinder" size="0.028749999999999998 0.028749999999999998" rgba="0.15 0.15 0.18 1"/>
              <geom name="link5_d_collision" class="collision" size="0.025" fromto="0 0 0 0 0 0.17694"/>
              <geom name="link5_d_visual" class="visual" type="capsule" size="0.025" fromto="0 0 0 0 0 0.17694" rgba="0.8 0.8 0.82 1"/>
              <site name="attachment_site" group="5" pos="0 0 0.17694" quat="1 0 0 0" size="0.01"/>
              <geom name="tool_visual" class="visual" type="sphere" size="0.015" pos="0 0 0.17694" rgba="0.1 0.7 0.3 1"/>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <contact>
    <exclude name="//unnamed_contact_0" body1="link1" body2="link2"/>
    <exclude name="//unnamed_contact_1" body1="link2" body2="link3"/>
    <exclude name="//unnamed_contact_2" body1="link3" body2="link4"/>
    <exclude name="//unnamed_contact_3" body1="link4" body2="link5"/>
    <exclude name="//unnamed_contact_4" body1="link3" body2="link5"/>
  </contact>
  <actuator>
    <position name="actuator1" class="/" ctrlrange="-3.141592653589793 3.141592653589793" forcerange="-10 10" joint="joint1" kp="624.4" kv="19.88"/>
    <position name="actuator2" class="/" ctrlrange="-1.85 1.7628" forcerange="-20 20" joint="joint2" kp="1309" kv="41.68"/>
    <position name="actuator3" class="/" ctrlrange="-1.6057 1.7628" forcerange="-10 10" joint="joint3" kp="488.3" kv="15.54"/>
    <position name="actuator4" class="/" ctrlrange="-2.2689 1.8675" forcerange="-5 5" joint="joint4" kp="92.42" kv="2.942"/>
    <position name="actuator5" class="/" ctrlrange="-3.141592653589793 3.141592653589793" forcerange="-3 3" joint="joint5" kp="39.82" kv="1.268"/>
  </actuator>
  <custom>
    <numeric name="armsim_max_velocity" data="2 2 2 3 3"/>
    <numeric name="armsim_max_acceleration" data="5 5 5 8 8"/>
  </custom>
  <keyframe>
    <key name="home" qpos="0 0 0 0 0" ctrl="0 0 0 0 0"/>
  </keyframe>
</mujoco>
