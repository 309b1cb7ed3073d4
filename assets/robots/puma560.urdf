<?xml version="1.0"?>
<!-- Unimation Puma 560, standard DH with the pedestal in d1, after the Robotics Toolbox for Python (models/DH/Puma560.py, v1.5.0; Corke & Armstrong-Helouvry 1994). Masses, COMs and inertias are the toolbox's; m1 = 0 as published (Izz about joint 1 = 0.35 kg m^2 is kept); armature = Jm G^2.. Written by assets/robots/write_models.py. -->
<robot name="puma560">
  <link name="base" />
  <link name="link1">
    <inertial>
      <origin xyz="0.0 0.0 0.67183" rpy="0 0 0" />
      <mass value="0.001" />
      <inertia ixx="0.17499999999999993" ixy="0.0" ixz="0.0" iyy="0.17499999999999993" iyz="0.0" izz="0.34999999999999987" />
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0" />
      <geometry>
        <cylinder radius="0.09" length="0.162" />
      </geometry>
    </visual>
    <visual>
      <origin xyz="0.0 0.0 0.335915" rpy="0.0 0.0 -1.5707963267948966" />
      <geometry>
        <capsule radius="0.072" length="0.4918300000000001" />
      </geometry>
    </visual>
    <collision>
      <origin xyz="0.0 0.0 0.335915" rpy="0.0 0.0 -1.5707963267948966" />
      <geometry>
        <capsule radius="0.072" length="0.4918300000000001" />
      </geometry>
    </collision>
  </link>
  <joint name="joint1" type="revolute">
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0" />
    <parent link="base" />
    <child link="link1" />
    <axis xyz="0 0 1" />
    <limit lower="-2.792526803190927" upper="2.792526803190927" velocity="1.5" effort="97.6" />
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0.068 0.006 0.2275" rpy="0 0 0" />
      <mass value="17.4" />
      <inertia ixx="0.13" ixy="0.0" ixz="0.0" iyy="0.524" iyz="0.0" izz="0.539" />
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0" />
      <geometry>
        <cylinder radius="0.07" length="0.12600000000000003" />
      </geometry>
    </visual>
    <visual>
      <origin xyz="0.2159 0.0 0.0" rpy="0.0 1.5707963267948966 0.0" />
      <geometry>
        <capsule radius="0.05600000000000001" length="0.2918" />
      </geometry>
    </visual>
    <collision>
      <origin xyz="0.2159 0.0 0.0" rpy="0.0 1.5707963267948966 0.0" />
      <geometry>
        <capsule radius="0.05600000000000001" length="0.2918" />
      </geometry>
    </collision>
  </link>
  <joint name="joint2" type="revolute">
    <origin xyz="0.0 0.0 0.67183" rpy="1.5707963267948966 0.0 0.0" />
    <parent link="link1" />
    <child link="link2" />
    <axis xyz="0 0 1" />
    <limit lower="-0.7853981633974483" upper="3.9269908169872414" velocity="1.5" effort="186.4" />
  </joint>
  <link name="link3">
    <inertial>
      <origin xyz="0.0 0.07 0.16415" rpy="0 0 0" />
      <mass value="4.8" />
      <inertia ixx="0.06599999999999998" ixy="0.0" ixz="0.0" iyy="0.04299999999999998" iyz="0.0" izz="0.08599999999999997" />
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0" />
      <geometry>
        <cylinder radius="0.055" length="0.099" />
      </geometry>
    </visual>
    <visual>
      <origin xyz="0.01015 0.0 0.075025" rpy="-0.1344717952821619 0.0 -1.5707963267948966" />
      <geometry>
        <capsule radius="0.044000000000000004" length="0.04141694918337246" />
      </geometry>
    </visual>
    <collision>
      <origin xyz="0.01015 0.0 0.075025" rpy="-0.1344717952821619 0.0 -1.5707963267948966" />
      <geometry>
        <capsule radius="0.044000000000000004" length="0.04141694918337246" />
      </geometry>
    </collision>
  </link>
  <joint name="joint3" type="revolute">
    <origin xyz="0.4318 0.0 0.0" rpy="0.0 0.0 0.0" />
    <parent link="link2" />
    <child link="link3" />
    <axis xyz="0 0 1" />
    <limit lower="-3.9269908169872414" upper="0.7853981633974483" velocity="1.5" effort="89.4" />
  </joint>
  <link name="link4">
    <inertial>
      <origin xyz="0.0 0.0 0.45080000000000003" rpy="0 0 0" />
      <mass value="0.82" />
      <inertia ixx="0.001799999999999999" ixy="0.0" ixz="0.0" iyy="0.001799999999999999" iyz="0.0" izz="0.0012999999999999995" />
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0" />
      <geometry>
        <cylinder radius="0.045" length="0.081" />
      </geometry>
    </visual>
    <visual>
      <origin xyz="0.0 0.0 0.1934" rpy="0.0 0.0 -1.5707963267948966" />
      <geometry>
        <capsule radius="0.036" length="0.2968" />
      </geometry>
    </visual>
    <collision>
      <origin xyz="0.0 0.0 0.1934" rpy="0.0 0.0 -1.5707963267948966" />
      <geometry>
        <capsule radius="0.036" length="0.2968" />
      </geometry>
    </collision>
  </link>
  <joint name="joint4" type="revolute">
    <origin xyz="0.0203 0.0 0.15005" rpy="-1.5707963267948966 0.0 0.0" />
    <parent link="link3" />
    <child link="link4" />
    <axis xyz="0 0 1" />
    <limit lower="-1.9198621771937625" upper="2.9670597283903604" velocity="3.0" effort="24.2" />
  </joint>
  <link name="link5">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0 0 0" />
      <mass value="0.34" />
      <inertia ixx="0.00029999999999999987" ixy="0.0" ixz="0.0" iyy="0.00029999999999999987" iyz="0.0" izz="0.0003999999999999998" />
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0" />
      <geometry>
        <cylinder radius="0.04" length="0.07200000000000001" />
      </geometry>
    </visual>
  </link>
  <joint name="joint5" type="revolute">
    <origin xyz="0.0 0.0 0.4318" rpy="1.5707963267948966 0.0 0.0" />
    <parent link="link4" />
    <child link="link5" />
    <axis xyz="0 0 1" />
    <limit lower="-1.7453292519943295" upper="1.7453292519943295" velocity="3.0" effort="20.1" />
  </joint>
  <link name="link6">
    <inertial>
      <origin xyz="0.0 0.0 0.032" rpy="0 0 0" />
      <mass value="0.09" />
      <inertia ixx="0.00015" ixy="0.0" ixz="0.0" iyy="0.00015" iyz="0.0" izz="4e-05" />
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0" />
      <geometry>
        <cylinder radius="0.03" length="0.054" />
      </geometry>
    </visual>
  </link>
  <joint name="joint6" type="revolute">
    <origin xyz="0.0 0.0 0.0" rpy="-1.5707963267948966 0.0 0.0" />
    <parent link="link5" />
    <child link="link6" />
    <axis xyz="0 0 1" />
    <limit lower="-4.642575810304916" upper="4.642575810304916" velocity="3.0" effort="21.3" />
  </joint>
  <link name="tool" />
  <joint name="tool_joint" type="fixed">
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0" />
    <parent link="link6" />
    <child link="tool" />
  </joint>
</robot>
