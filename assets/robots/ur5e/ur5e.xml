<!-- Universal Robots UR5e (published DH, masses and COMs; cylinder inertias). Written by assets/robots/write_models.py. -->
<mujoco model="ur5e">
  <compiler angle="radian" autolimits="true" />
  <option integrator="implicitfast" />
  <default>
    <default class="ur5e">
      <joint axis="0 0 1" />
      <general gaintype="fixed" biastype="affine" />
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" rgba="0.85 0.85 0.87 1" />
      </default>
      <default class="collision">
        <geom group="3" />
      </default>
    </default>
  </default>
  <custom>
    <numeric name="armsim_max_velocity" data="3.141592653589793 3.141592653589793 3.141592653589793 3.141592653589793 3.141592653589793 3.141592653589793" />
    <numeric name="armsim_max_acceleration" data="5.0 5.0 5.0 10.0 10.0 10.0" />
  </custom>
  <worldbody>
    <body name="base" childclass="ur5e">
      <geom class="visual" type="cylinder" size="0.0825 0.02" pos="0.0 0.0 -0.02" />
      <body name="link1" pos="0.0 0.0 0.0" quat="1.0 0.0 0.0 0.0" gravcomp="1">
        <inertial pos="0.0 -0.0019300000000000016 0.13689" mass="3.761" fullinertia="0.010439999999999996 0.010439999999999996 0.0067699999999999965 0.0 0.0 0.0" />
        <joint name="joint1" range="-6.283185307179586 6.283185307179586" armature="0.1" />
        <geom class="visual" type="cylinder" size="0.075 0.0675" pos="0.0 0.0 0.0" quat="1.0 0.0 0.0 0.0" />
        <geom class="collision" name="link1_collision1" type="capsule" size="0.06 0.0062500000000000056" pos="0.0 0.0 0.08125" quat="0.7071067811865475 0.0 0.0 -0.7071067811865475" />
        <geom class="visual" type="capsule" size="0.06 0.0062500000000000056" pos="0.0 0.0 0.08125" quat="0.7071067811865475 0.0 0.0 -0.7071067811865475" />
        <body name="link2" pos="0.0 0.0 0.1625" quat="0.7071067811865475 0.7071067811865475 0.0 0.0" gravcomp="1">
          <inertial pos="-0.2125 0.0 0.11336" mass="8.058" fullinertia="0.01175 0.1272 0.1272 0.0 0.0 0.0" />
          <joint name="joint2" range="-6.283185307179586 6.283185307179586" armature="0.1" />
          <geom class="visual" type="cylinder" size="0.065 0.0585" pos="0.0 0.0 0.0" quat="1.0 0.0 0.0 0.0" />
          <geom class="collision" name="link2_collision1" type="capsule" size="0.052000000000000005 0.1475" pos="-0.2125 0.0 0.0" quat="0.7071067811865475 0.0 -0.7071067811865475 0.0" />
          <geom class="visual" type="capsule" size="0.052000000000000005 0.1475" pos="-0.2125 0.0 0.0" quat="0.7071067811865475 0.0 -0.7071067811865475 0.0" />
          <body name="link3" pos="-0.425 0.0 0.0" quat="1.0 0.0 0.0 0.0" gravcomp="1">
            <inertial pos="-0.2422 0.0 0.0265" mass="2.846" fullinertia="0.00228 0.03759 0.03759 0.0 0.0 0.0" />
            <joint name="joint3" range="-3.141592653589793 3.141592653589793" armature="0.1" />
            <geom class="visual" type="cylinder" size="0.055 0.0495" pos="0.0 0.0 0.0" quat="1.0 0.0 0.0 0.0" />
            <geom class="collision" name="link3_collision1" type="capsule" size="0.044000000000000004 0.1411" pos="-0.1961 0.0 0.0" quat="0.7071067811865475 0.0 -0.7071067811865475 0.0" />
            <geom class="visual" type="capsule" size="0.044000000000000004 0.1411" pos="-0.1961 0.0 0.0" quat="0.7071067811865475 0.0 -0.7071067811865475 0.0" />
            <body name="link4" pos="-0.3922 0.0 0.0" quat="1.0 0.0 0.0 0.0" gravcomp="1">
              <inertial pos="0.0 -0.01634 0.1315" mass="1.37" fullinertia="0.0026999999999999993 0.0020499999999999993 0.0026999999999999993 0.0 0.0 0.0" />
              <joint name="joint4" range="-6.283185307179586 6.283185307179586" armature="0.02" />
              <geom class="visual" type="cylinder" size="0.035 0.03150000000000001" pos="0.0 0.0 0.0" quat="1.0 0.0 0.0 0.0" />
              <geom class="collision" name="link4_collision1" type="capsule" size="0.028000000000000004 0.03165" pos="0.0 0.0 0.06665" quat="0.7071067811865475 0.0 0.0 -0.7071067811865475" />
              <geom class="visual" type="capsule" size="0.028000000000000004 0.03165" pos="0.0 0.0 0.06665" quat="0.7071067811865475 0.0 0.0 -0.7071067811865475" />
              <body name="link5" pos="0.0 0.0 0.1333" quat="0.7071067811865475 0.7071067811865475 0.0 0.0" gravcomp="1">
                <inertial pos="0.0 0.01634 0.0979" mass="1.3" fullinertia="0.0025599999999999993 0.001949999999999999 0.0025599999999999993 0.0 0.0 0.0" />
                <joint name="joint5" range="-6.283185307179586 6.283185307179586" armature="0.02" />
                <geom class="visual" type="cylinder" size="0.035 0.03150000000000001" pos="0.0 0.0 0.0" quat="1.0 0.0 0.0 0.0" />
                <geom class="collision" name="link5_collision1" type="capsule" size="0.028000000000000004 0.014849999999999995" pos="0.0 0.0 0.04985" quat="0.7071067811865475 0.0 0.0 -0.7071067811865475" />
                <geom class="visual" type="capsule" size="0.028000000000000004 0.014849999999999995" pos="0.0 0.0 0.04985" quat="0.7071067811865475 0.0 0.0 -0.7071067811865475" />
                <body name="link6" pos="0.0 0.0 0.0997" quat="0.7071067811865475 -0.7071067811865475 0.0 0.0" gravcomp="1">
                  <inertial pos="0.0 0.0 0.098441" mass="0.365" fullinertia="0.00028 0.00028 0.00037 0.0 0.0 0.0" />
                  <joint name="joint6" range="-6.283185307179586 6.283185307179586" armature="0.02" />
                  <geom class="visual" type="cylinder" size="0.035 0.03150000000000001" pos="0.0 0.0 0.0" quat="1.0 0.0 0.0 0.0" />
                  <geom class="collision" name="link6_collision1" type="capsule" size="0.028000000000000004 0.014799999999999994" pos="0.0 0.0 0.0498" quat="0.7071067811865475 0.0 0.0 -0.7071067811865475" />
                  <geom class="visual" type="capsule" size="0.028000000000000004 0.014799999999999994" pos="0.0 0.0 0.0498" quat="0.7071067811865475 0.0 0.0 -0.7071067811865475" />
                  <site name="attachment_site" pos="0.0 0.0 0.0996" quat="1.0 0.0 0.0 0.0" size="0.01" />
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <general name="actuator1" joint="joint1" class="ur5e" gainprm="4406.0" biasprm="0.0 -4406.0 -140.3" ctrlrange="-6.533185307179586 6.533185307179586" forcerange="-150.0 150.0" />
    <general name="actuator2" joint="joint2" class="ur5e" gainprm="9664.0" biasprm="0.0 -9664.0 -307.6" ctrlrange="-6.533185307179586 6.533185307179586" forcerange="-150.0 150.0" />
    <general name="actuator3" joint="joint3" class="ur5e" gainprm="3724.0" biasprm="0.0 -3724.0 -118.5" ctrlrange="-3.391592653589793 3.391592653589793" forcerange="-150.0 150.0" />
    <general name="actuator4" joint="joint4" class="ur5e" gainprm="181.1" biasprm="0.0 -181.1 -5.765" ctrlrange="-6.533185307179586 6.533185307179586" forcerange="-28.0 28.0" />
    <general name="actuator5" joint="joint5" class="ur5e" gainprm="105.5" biasprm="0.0 -105.5 -3.358" ctrlrange="-6.533185307179586 6.533185307179586" forcerange="-28.0 28.0" />
    <general name="actuator6" joint="joint6" class="ur5e" gainprm="80.42" biasprm="0.0 -80.42 -2.56" ctrlrange="-6.533185307179586 6.533185307179586" forcerange="-28.0 28.0" />
  </actuator>
  <keyframe>
    <key name="home" qpos="0.0 -1.5707963267948966 1.5707963267948966 -1.5707963267948966 -1.5707963267948966 0.0" ctrl="0.0 -1.5707963267948966 1.5707963267948966 -1.5707963267948966 -1.5707963267948966 0.0" />
  </keyframe>
</mujoco>
