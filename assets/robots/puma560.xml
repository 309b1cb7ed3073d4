<mujoco model="puma560">
  <compiler autolimits="true" angle="radian"/>
  <option timestep="0.001" integrator="implicitfast"/>
  <default>
    <default class="/">
      <default class="puma560">
        <joint type="hinge" axis="0 0 1"/>
        <default class="visual">
          <geom contype="0" conaffinity="0" group="2" mass="0"/>
        </default>
        <default class="collision">
          <geom type="capsule" contype="1" conaffinity="7" group="3" density="1000" rgba="0.3 0.5 0.9 0.4"/>
        </default>
      </default>
    </default>
  </default>
  <worldbody>
    <body name="link1" childclass="puma560" pos="0 0 0" quat="1 0 0 0" gravcomp="1">
      <joint name="joint1" range="-2.792526803190927 2.792526803190927" armature="0.784029968642"/>
      <geom name="link1_motor" class="visual" type="cylinder" size="0.1035 0.1035" rgba="0.15 0.15 0.18 1"/>
      <geom name="link1_d_collision" class="collision" conaffinity="5" size="0.09" fromto="0 0 0 0 0 0.67183"/>
      <geom name="link1_d_visual" class="visual" type="capsule" size="0.09" fromto="0 0 0 0 0 0.67183" rgba="0.8 0.8 0.82 1"/>
      <inertial pos="0 0 0.67183" quat="0.7071067811865475 0.7071067811865475 0 0" mass="0.001" diaginertia="0.175 0.35 0.175"/>
      <body name="link2" pos="0 0 0.67183" quat="0.7071067811865475 0.7071067811865475 0 0" gravcomp="1">
        <joint name="joint2" range="-0.7853981633974483 3.9269908169872414" armature="2.324814845"/>
        <geom name="link2_motor" class="visual" type="cylinder" size="0.0805 0.0805" rgba="0.15 0.15 0.18 1"/>
        <geom name="link2_a_collision" class="collision" size="0.07" fromto="0 0 0 0.4318 0 0"/>
        <geom name="link2_a_visual" class="visual" type="capsule" size="0.07" fromto="0 0 0 0.4318 0 0" rgba="0.95 0.55 0.15 1"/>
        <inertial pos="0.068 0.006 0.2275" quat="1 0 0 0" mass="17.4" diaginertia="0.13 0.524 0.539"/>
        <body name="link3" pos="0.4318 0 0" quat="1 0 0 0" gravcomp="1">
          <joint name="joint3" range="-3.9269908169872414 0.7853981633974483" armature="0.576873331938"/>
          <geom name="link3_motor" class="visual" type="cylinder" size="0.06325 0.06325" rgba="0.15 0.15 0.18 1"/>
          <geom name="link3_d_collision" class="collision" size="0.055" fromto="0 0 0 0 0 0.15005"/>
          <geom name="link3_d_visual" class="visual" type="capsule" size="0.055" fromto="0 0 0 0 0 0.15005" rgba="0.8 0.8 0.82 1"/>
          <geom name="link3_a_collision" class="collision" size="0.055" fromto="0 0 0.15005 0.0203 0 0.15005"/>
          <geom name="link3_a_visual" class="visual" type="capsule" size="0.055" fromto="0 0 0.15005 0.0203 0 0.15005" rgba="0.8 0.8 0.82 1"/>
          <inertial pos="0 0.07 0.16415" quat="0.7071067811865475 -0.7071067811865475 0 0" mass="4.8" diaginertia="0.066 0.086 0.043"/>
          <body name="link4" pos="0.0203 0 0.15005" quat="0.7071067811865475 -0.7071067811865475 0 0" gravcomp="1">
            <joint name="joint4" range="-1.9198621771937625 2.9670597283903604" armature="0.19079062612368"/>
            <geom name="link4_motor" class="visual" type="cylinder" size="0.05175 0.05175" rgba="0.15 0.15 0.18 1"/>
            <geom name="link4_d_collision" class="collision" size="0.045" fromto="0 0 0 0 0 0.4318"/>
            <geom name="link4_d_visual" class="visual" type="capsule" size="0.045" fromto="0 0 0 0 0 0.4318" rgba="0.95 0.55 0.15 1"/>
            <inertial pos="0 0 0.45080000000000003" quat="0.7071067811865475 0.7071067811865475 0 0" mass="0.82" diaginertia="0.0018 0.0013 0.0018"/>
            <body name="link5" pos="0 0 0.4318" quat="0.7071067811865475 0.7071067811865475 0 0" gravcomp="1">
              <joint name="joint5" range="-1.7453292519943295 1.7453292519943295" armature="0.17070629165700002"/>
              <geom name="link5_motor" class="visual" type="cylinder" size="0.046 0.046" rgba="0.15 0.15 0.18 1"/>
              <inertial pos="0 0 0" quat="0.7071067811865475 -0.7071067811865475 0 0" mass="0.34" diaginertia="0.0003 0.0004 0.0003"/>
              <body name="link6" pos="0 0 0" quat="0.7071067811865475 -0.7071067811865475 0 0" gravcomp="1">
                <joint name="joint6" range="-4.642575810304916 4.642575810304916" armature="0.19406450566800004"/>
                <geom name="link6_motor" class="visual" type="cylinder" size="0.034499999999999996 0.034499999999999996" rgba="0.15 0.15 0.18 1"/>
                <inertial pos="0 0 0.032" quat="1 0 0 0" mass="0.09" diaginertia="0.00015 0.00015 4e-05"/>
                <site name="attachment_site" group="5" pos="0 0 0" quat="1 0 0 0" size="0.01"/>
                <geom name="tool_visual" class="visual" type="sphere" size="0.018" pos="0 0 0" rgba="0.1 0.7 0.3 1"/>
              </body>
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
    <exclude name="//unnamed_contact_4" body1="link5" body2="link6"/>
  </contact>
  <actuator>
    <position name="actuator1" class="/" ctrlrange="-2.792526803190927 2.792526803190927" forcerange="-97.6 97.6" joint="joint1" kp="14510" kv="461.8"/>
    <position name="actuator2" class="/" ctrlrange="-0.7853981633974483 3.9269908169872414" forcerange="-186.4 186.4" joint="joint2" kp="17420" kv="554.6"/>
    <position name="actuator3" class="/" ctrlrange="-3.9269908169872414 0.7853981633974483" forcerange="-89.4 89.4" joint="joint3" kp="3702" kv="117.9"/>
    <position name="actuator4" class="/" ctrlrange="-1.9198621771937625 2.9670597283903604" forcerange="-24.2 24.2" joint="joint4" kp="760.1" kv="24.19"/>
    <position name="actuator5" class="/" ctrlrange="-1.7453292519943295 1.7453292519943295" forcerange="-20.1 20.1" joint="joint5" kp="676.5" kv="21.53"/>
    <position name="actuator6" class="/" ctrlrange="-4.642575810304916 4.642575810304916" forcerange="-21.3 21.3" joint="joint6" kp="766.3" kv="24.39"/>
  </actuator>
  <custom>
    <numeric name="armsim_max_velocity" data="1.5 1.5 1.5 3 3 3"/>
    <numeric name="armsim_max_acceleration" data="3 3 3 6 6 6"/>
  </custom>
  <keyframe>
    <key name="home" qpos="0 0.7853981633974483 -3.141592653589793 0 0.7853981633974483 0" ctrl="0 0.7853981633974483 -3.141592653589793 0 0.7853981633974483 0"/>
  </keyframe>
</mujoco>
