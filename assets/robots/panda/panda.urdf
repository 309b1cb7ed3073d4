<?xml version="1.0"?>
<!-- Franka Emika Panda (published modified DH and limits; Gaz et al. 2019 inertias). Written by assets/robots/write_models.py. -->
<robot name="panda">
  <link name="base" />
  <link name="link1">
    <inertial>
      <origin xyz="0.003875 0.002081000000000003 0.28538" rpy="0 0 0" />
      <mass value="4.970684" />
      <inertia ixx="0.7033699999999998" ixy="0.0" ixz="0.0" iyy="0.7066099999999997" iyz="0.0" izz="0.009116999999999997" />
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0" />
      <geometry>
        <cylinder radius="0.07" length="0.12600000000000003" />
      </geometry>
    </visual>
    <visual>
      <origin xyz="0.0 0.0 0.1315" rpy="0.0 0.0 -1.5707963267948966" />
      <geometry>
        <capsule radius="0.05600000000000001" length="0.123" />
      </geometry>
    </visual>
    <collision>
      <origin xyz="0.0 0.0 0.1315" rpy="0.0 0.0 -1.5707963267948966" />
      <geometry>
        <capsule radius="0.05600000000000001" length="0.123" />
      </geometry>
    </collision>
  </link>
  <joint name="joint1" type="revolute">
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0" />
    <parent link="base" />
    <child link="link1" />
    <axis xyz="0 0 1" />
    <limit lower="-2.8973" upper="2.8973" velocity="2.175" effort="87.0" />
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="-0.003141 -0.02872 0.0034950000000000016" rpy="0 0 0" />
      <mass value="0.646926" />
      <inertia ixx="0.007961999999999997" ixy="0.0" ixz="0.0" iyy="0.028109999999999986" iyz="0.0" izz="0.025994999999999987" />
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0" />
      <geometry>
        <cylinder radius="0.07" length="0.12600000000000003" />
      </geometry>
    </visual>
  </link>
  <joint name="joint2" type="revolute">
    <origin xyz="0.0 0.0 0.333" rpy="-1.5707963267948966 0.0 0.0" />
    <parent link="link1" />
    <child link="link2" />
    <axis xyz="0 0 1" />
    <limit lower="-1.7628" upper="1.7628" velocity="2.175" effort="87.0" />
  </joint>
  <link name="link3">
    <inertial>
      <origin xyz="0.027518 0.039251999999999995 0.249498" rpy="0 0 0" />
      <mass value="3.228604" />
      <inertia ixx="0.03724199999999998" ixy="0.0" ixz="0.0" iyy="0.036154999999999986" iyz="0.0" izz="0.010829999999999996" />
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0" />
      <geometry>
        <cylinder radius="0.065" length="0.117" />
      </geometry>
    </visual>
    <visual>
      <origin xyz="0.04125 0.0 0.158" rpy="-0.2553756148873818 0.0 -1.5707963267948966" />
      <geometry>
        <capsule radius="0.052000000000000005" length="0.0665918706887849" />
      </geometry>
    </visual>
    <collision>
      <origin xyz="0.04125 0.0 0.158" rpy="-0.2553756148873818 0.0 -1.5707963267948966" />
      <geometry>
        <capsule radius="0.052000000000000005" length="0.0665918706887849" />
      </geometry>
    </collision>
  </link>
  <joint name="joint3" type="revolute">
    <origin xyz="0.0 0.0 0.0" rpy="1.5707963267948966 0.0 0.0" />
    <parent link="link2" />
    <child link="link3" />
    <axis xyz="0 0 1" />
    <limit lower="-2.8973" upper="2.8973" velocity="2.175" effort="87.0" />
  </joint>
  <link name="link4">
    <inertial>
      <origin xyz="-0.05317000000000001 0.104419 0.027454000000000006" rpy="0 0 0" />
      <mass value="3.587895" />
      <inertia ixx="0.025852999999999987" ixy="0.0" ixz="0.0" iyy="0.019551999999999993" iyz="0.0" izz="0.028322999999999987" />
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0" />
      <geometry>
        <cylinder radius="0.065" length="0.117" />
      </geometry>
    </visual>
  </link>
  <joint name="joint4" type="revolute">
    <origin xyz="0.0825 0.0 0.316" rpy="1.5707963267948966 0.0 0.0" />
    <parent link="link3" />
    <child link="link4" />
    <axis xyz="0 0 1" />
    <limit lower="-3.0718" upper="-0.0698" velocity="2.175" effort="87.0" />
  </joint>
  <link name="link5">
    <inertial>
      <origin xyz="-0.011953 0.041065 0.345563" rpy="0 0 0" />
      <mass value="1.225946" />
      <inertia ixx="0.03554899999999998" ixy="0.0" ixz="0.0" iyy="0.029473999999999986" iyz="0.0" izz="0.008626999999999996" />
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0" />
      <geometry>
        <cylinder radius="0.06" length="0.108" />
      </geometry>
    </visual>
    <visual>
      <origin xyz="0.0 0.0 0.192" rpy="0.0 0.0 -1.5707963267948966" />
      <geometry>
        <capsule radius="0.048" length="0.14400000000000002" />
      </geometry>
    </visual>
    <collision>
      <origin xyz="0.0 0.0 0.192" rpy="0.0 0.0 -1.5707963267948966" />
      <geometry>
        <capsule radius="0.048" length="0.14400000000000002" />
      </geometry>
    </collision>
  </link>
  <joint name="joint5" type="revolute">
    <origin xyz="-0.0825 0.0 0.0" rpy="-1.5707963267948966 0.0 0.0" />
    <parent link="link4" />
    <child link="link5" />
    <axis xyz="0 0 1" />
    <limit lower="-2.8973" upper="2.8973" velocity="2.61" effort="12.0" />
  </joint>
  <link name="link6">
    <inertial>
      <origin xyz="0.060148999999999994 -0.014117 -0.010517" rpy="0 0 0" />
      <mass value="1.666555" />
      <inertia ixx="0.001963999999999999" ixy="0.0" ixz="0.0" iyy="0.0043539999999999985" iyz="0.0" izz="0.005432999999999999" />
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0" />
      <geometry>
        <cylinder radius="0.055" length="0.099" />
      </geometry>
    </visual>
  </link>
  <joint name="joint6" type="revolute">
    <origin xyz="0.0 0.0 0.384" rpy="1.5707963267948966 0.0 0.0" />
    <parent link="link5" />
    <child link="link6" />
    <axis xyz="0 0 1" />
    <limit lower="-0.0175" upper="3.7525" velocity="2.61" effort="12.0" />
  </joint>
  <link name="link7">
    <inertial>
      <origin xyz="0.010517 -0.004252 0.061597" rpy="0 0 0" />
      <mass value="0.735522" />
      <inertia ixx="0.012516" ixy="0.0" ixz="0.0" iyy="0.010027" iyz="0.0" izz="0.004815" />
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0" />
      <geometry>
        <cylinder radius="0.05" length="0.09000000000000001" />
      </geometry>
    </visual>
    <visual>
      <origin xyz="0.0 0.0 0.0852" rpy="0.0 0.0 -1.5707963267948966" />
      <geometry>
        <capsule radius="0.04000000000000001" length="0.1704" />
      </geometry>
    </visual>
    <collision>
      <origin xyz="0.0 0.0 0.0852" rpy="0.0 0.0 -1.5707963267948966" />
      <geometry>
        <capsule radius="0.04000000000000001" length="0.1704" />
      </geometry>
    </collision>
  </link>
  <joint name="joint7" type="revolute">
    <origin xyz="0.088 0.0 0.0" rpy="1.5707963267948966 0.0 0.0" />
    <parent link="link6" />
    <child link="link7" />
    <axis xyz="0 0 1" />
    <limit lower="-2.8973" upper="2.8973" velocity="2.61" effort="12.0" />
  </joint>
  <link name="tool" />
  <joint name="tool_joint" type="fixed">
    <origin xyz="0.0 0.0 0.2104" rpy="0.0 0.0 -0.7853981633974484" />
    <parent link="link7" />
    <child link="tool" />
  </joint>
</robot>
