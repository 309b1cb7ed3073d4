<!-- Franka Emika Panda (published modified DH and limits; Gaz et al. 2019 inertias). Written by assets/robots/write_models.py. -->
<mujoco model="panda">
  <compiler angle="radian" autolimits="true" />
  <option integrator="implicitfast" />
  <default>
    <default class="panda">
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
    <numeric name="armsim_max_velocity" data="2.175 2.175 2.175 2.175 2.61 2.61 2.61" />
    <numeric name="armsim_max_acceleration" data="15.0 7.5 10.0 12.5 15.0 20.0 20.0" />
  </custom>
  <worldbody>
    <body name="base" childclass="panda">
      <geom class="visual" type="cylinder" size="0.07700000000000001 0.02" pos="0.0 0.0 -0.02" />
      <body name="link1" pos="0.0 0.0 0.0" quat="1.0 0.0 0.0 0.0" gravcomp="1">
        <inertial pos="0.003875 0.002081000000000003 0.28538" mass="4.970684" fullinertia="0.7033699999999998 0.7066099999999997 0.009116999999999997 0.0 0.0 0.0" />
        <joint name="joint1" range="-2.8973 2.8973" armature="0.1" />
        <geom class="visual" type="cylinder" size="0.07 0.06300000000000001" pos="0.0 0.0 0.0" quat="1.0 0.0 0.0 0.0" />
        <geom class="collision" name="link1_collision1" type="capsule" size="0.05600000000000001 0.0615" pos="0.0 0.0 0.1315" quat="0.7071067811865475 0.0 0.0 -0.7071067811865475" />
        <geom class="visual" type="capsule" size="0.05600000000000001 0.0615" pos="0.0 0.0 0.1315" quat="0.7071067811865475 0.0 0.0 -0.7071067811865475" />
        <body name="link2" pos="0.0 0.0 0.333" quat="0.7071067811865475 -0.7071067811865475 0.0 0.0" gravcomp="1">
          <inertial pos="-0.003141 -0.02872 0.0034950000000000016" mass="0.646926" fullinertia="0.007961999999999997 0.028109999999999986 0.025994999999999987 0.0 0.0 0.0" />
          <joint name="joint2" range="-1.7628 1.7628" armature="0.1" />
          <geom class="visual" type="cylinder" size="0.07 0.06300000000000001" pos="0.0 0.0 0.0" quat="1.0 0.0 0.0 0.0" />
          <body name="link3" pos="0.0 0.0 0.0" quat="0.7071067811865475 0.7071067811865475 0.0 0.0" gravcomp="1">
            <inertial pos="0.027518 0.039251999999999995 0.249498" mass="3.228604" fullinertia="0.03724199999999998 0.036154999999999986 0.010829999999999996 0.0 0.0 0.0" />
            <joint name="joint3" range="-2.8973 2.8973" armature="0.1" />
            <geom class="visual" type="cylinder" size="0.065 0.0585" pos="0.0 0.0 0.0" quat="1.0 0.0 0.0 0.0" />
            <geom class="collision" name="link3_collision1" type="capsule" size="0.052000000000000005 0.03329593534439245" pos="0.04125 0.0 0.158" quat="0.7013502121440316 -0.0900437667221993 0.0900437667221993 -0.7013502121440316" />
            <geom class="visual" type="capsule" size="0.052000000000000005 0.03329593534439245" pos="0.04125 0.0 0.158" quat="0.7013502121440316 -0.0900437667221993 0.0900437667221993 -0.7013502121440316" />
            <body name="link4" pos="0.0825 0.0 0.316" quat="0.7071067811865475 0.7071067811865475 0.0 0.0" gravcomp="1">
              <inertial pos="-0.05317000000000001 0.104419 0.027454000000000006" mass="3.587895" fullinertia="0.025852999999999987 0.019551999999999993 0.028322999999999987 0.0 0.0 0.0" />
              <joint name="joint4" range="-3.0718 -0.0698" armature="0.1" />
              <geom class="visual" type="cylinder" size="0.065 0.0585" pos="0.0 0.0 0.0" quat="1.0 0.0 0.0 0.0" />
              <body name="link5" pos="-0.0825 0.0 0.0" quat="0.7071067811865475 -0.7071067811865475 0.0 0.0" gravcomp="1">
                <inertial pos="-0.011953 0.041065 0.345563" mass="1.225946" fullinertia="0.03554899999999998 0.029473999999999986 0.008626999999999996 0.0 0.0 0.0" />
                <joint name="joint5" range="-2.8973 2.8973" armature="0.1" />
                <geom class="visual" type="cylinder" size="0.06 0.054" pos="0.0 0.0 0.0" quat="1.0 0.0 0.0 0.0" />
                <geom class="collision" name="link5_collision1" type="capsule" size="0.048 0.07200000000000001" pos="0.0 0.0 0.192" quat="0.7071067811865475 0.0 0.0 -0.7071067811865475" />
                <geom class="visual" type="capsule" size="0.048 0.07200000000000001" pos="0.0 0.0 0.192" quat="0.7071067811865475 0.0 0.0 -0.7071067811865475" />
                <body name="link6" pos="0.0 0.0 0.384" quat="0.7071067811865475 0.7071067811865475 0.0 0.0" gravcomp="1">
                  <inertial pos="0.060148999999999994 -0.014117 -0.010517" mass="1.666555" fullinertia="0.001963999999999999 0.0043539999999999985 0.005432999999999999 0.0 0.0 0.0" />
                  <joint name="joint6" range="-0.0175 3.7525" armature="0.1" />
                  <geom class="visual" type="cylinder" size="0.055 0.0495" pos="0.0 0.0 0.0" quat="1.0 0.0 0.0 0.0" />
                  <body name="link7" pos="0.088 0.0 0.0" quat="0.7071067811865475 0.7071067811865475 0.0 0.0" gravcomp="1">
                    <inertial pos="0.010517 -0.004252 0.061597" mass="0.735522" fullinertia="0.012516 0.010027 0.004815 0.0 0.0 0.0" />
                    <joint name="joint7" range="-2.8973 2.8973" armature="0.1" />
                    <geom class="visual" type="cylinder" size="0.05 0.045000000000000005" pos="0.0 0.0 0.0" quat="1.0 0.0 0.0 0.0" />
                    <geom class="collision" name="link7_collision1" type="capsule" size="0.04000000000000001 0.0852" pos="0.0 0.0 0.0852" quat="0.7071067811865475 0.0 0.0 -0.7071067811865475" />
                    <geom class="visual" type="capsule" size="0.04000000000000001 0.0852" pos="0.0 0.0 0.0852" quat="0.7071067811865475 0.0 0.0 -0.7071067811865475" />
                    <site name="attachment_site" pos="0.0 0.0 0.2104" quat="0.9238795325112867 0.0 0.0 -0.3826834323650898" size="0.01" />
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <general name="actuator1" joint="joint1" class="panda" gainprm="2245.0" biasprm="0.0 -2245.0 -71.46" ctrlrange="-3.1473 3.1473" forcerange="-87.0 87.0" />
    <general name="actuator2" joint="joint2" class="panda" gainprm="6101.0" biasprm="0.0 -6101.0 -194.2" ctrlrange="-2.0128 2.0128" forcerange="-87.0 87.0" />
    <general name="actuator3" joint="joint3" class="panda" gainprm="3851.0" biasprm="0.0 -3851.0 -122.6" ctrlrange="-3.1473 3.1473" forcerange="-87.0 87.0" />
    <general name="actuator4" joint="joint4" class="panda" gainprm="3510.0" biasprm="0.0 -3510.0 -111.7" ctrlrange="-3.3218 0.1802" forcerange="-87.0 87.0" />
    <general name="actuator5" joint="joint5" class="panda" gainprm="503.1" biasprm="0.0 -503.1 -16.01" ctrlrange="-3.1473 3.1473" forcerange="-12.0 12.0" />
    <general name="actuator6" joint="joint6" class="panda" gainprm="525.0" biasprm="0.0 -525.0 -16.71" ctrlrange="-0.2675 4.0024999999999995" forcerange="-12.0 12.0" />
    <general name="actuator7" joint="joint7" class="panda" gainprm="414.2" biasprm="0.0 -414.2 -13.18" ctrlrange="-3.1473 3.1473" forcerange="-12.0 12.0" />
  </actuator>
  <keyframe>
    <key name="home" qpos="0.0 -0.7853981633974483 0.0 -2.356194490192345 0.0 1.5707963267948966 0.7853981633974483" ctrl="0.0 -0.7853981633974483 0.0 -2.356194490192345 0.0 1.5707963267948966 0.7853981633974483" />
  </keyframe>
</mujoco>
