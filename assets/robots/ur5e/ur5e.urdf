<?xml version="1.0"?>
<!-- Universal Robots UR5e (published DH, masses and COMs; cylinder inertias). Written by assets/robots/write_models.py. -->
<robot name="ur5e">
  <link name="base" />
  <link name="link1">
    <inertial>
      <origin xyz="0.0 -0.0019300000000000016 0.13689" rpy="0 0 0" />
      <mass value="3.761" />
      <inertia ixx="0.010439999999999996" ixy="0.0" ixz="0.0" iyy="0.010439999999999996" iyz="0.0" izz="0.0067699999999999965" />
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0" />
      <geometry>
        <cylinder radius="0.075" length="0.135" />
      </geometry>
    </visual>
    <visual>
      <origin xyz="0.0 0.0 0.08125" rpy="0.0 0.0 -1.5707963267948966" />
      <geometry>
        <capsule radius="0.06" length="0.012500000000000011" />
      </geometry>
    </visual>
    <collision>
      <origin xyz="0.0 0.0 0.08125" rpy="0.0 0.0 -1.5707963267948966" />
      <geometry>
        <capsule radius="0.06" length="0.012500000000000011" />
      </geometry>
    </collision>
  </link>
  <joint name="joint1" type="revolute">
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0" />
    <parent link="base" />
    <child link="link1" />
    <axis xyz="0 0 1" />
    <limit lower="-6.283185307179586" upper="6.283185307179586" velocity="3.141592653589793" effort="150.0" />
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="-0.2125 0.0 0.11336" rpy="0 0 0" />
      <mass value="8.058" />
      <inertia ixx="0.01175" ixy="0.0" ixz="0.0" iyy="0.1272" iyz="0.0" izz="0.1272" />
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0" />
      <geometry>
        <cylinder radius="0.065" length="0.117" />
      </geometry>
    </visual>
    <visual>
      <origin xyz="-0.2125 0.0 0.0" rpy="0.0 -1.5707963267948966 0.0" />
      <geometry>
        <capsule radius="0.052000000000000005" length="0.295" />
      </geometry>
    </visual>
    <collision>
      <origin xyz="-0.2125 0.0 0.0" rpy="0.0 -1.5707963267948966 0.0" />
      <geometry>
        <capsule radius="0.052000000000000005" length="0.295" />
      </geometry>
    </collision>
  </link>
  <joint name="joint2" type="revolute">
    <origin xyz="0.0 0.0 0.1625" rpy="1.5707963267948966 0.0 0.0" />
    <parent link="link1" />
    <child link="link2" />
    <axis xyz="0 0 1" />
    <limit lower="-6.283185307179586" upper="6.283185307179586" velocity="3.141592653589793" effort="150.0" />
  </joint>
  <link name="link3">
    <inertial>
      <origin xyz="-0.2422 0.0 0.0265" rpy="0 0 0" />
      <mass value="2.846" />
      <inertia ixx="0.00228" ixy="0.0" ixz="0.0" iyy="0.03759" iyz="0.0" izz="0.03759" />
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0" />
      <geometry>
        <cylinder radius="0.055" length="0.099" />
      </geometry>
    </visual>
    <visual>
      <origin xyz="-0.1961 0.0 0.0" rpy="0.0 -1.5707963267948966 0.0" />
      <geometry>
        <capsule radius="0.044000000000000004" length="0.2822" />
      </geometry>
    </visual>
    <collision>
      <origin xyz="-0.1961 0.0 0.0" rpy="0.0 -1.5707963267948966 0.0" />
      <geometry>
        <capsule radius="0.044000000000000004" length="0.2822" />
      </geometry>
    </collision>
  </link>
  <joint name="joint3" type="revolute">
    <origin xyz="-0.425 0.0 0.0" rpy="0.0 0.0 0.0" />
    <parent link="link2" />
    <child link="link3" />
    <axis xyz="0 0 1" />
    <limit lower="-3.141592653589793" upper="3.141592653589793" velocity="3.141592653589793" effort="150.0" />
  </joint>
  <link name="link4">
    <inertial>
      <origin xyz="0.0 -0.01634 0.1315" rpy="0 0 0" />
      <mass value="1.37" />
      <inertia ixx="0.0026999999999999993" ixy="0.0" ixz="0.0" iyy="0.0020499999999999993" iyz="0.0" izz="0.0026999999999999993" />
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0" />
      <geometry>
        <cylinder radius="0.035" length="0.06300000000000001" />
      </geometry>
    </visual>
    <visual>
      <origin xyz="0.0 0.0 0.06665" rpy="0.0 0.0 -1.5707963267948966" />
      <geometry>
        <capsule radius="0.028000000000000004" length="0.0633" />
      </geometry>
    </visual>
    <collision>
      <origin xyz="0.0 0.0 0.06665" rpy="0.0 0.0 -1.5707963267948966" />
      <geometry>
        <capsule radius="0.028000000000000004" length="0.0633" />
      </geometry>
    </collision>
  </link>
  <joint name="joint4" type="revolute">
    <origin xyz="-0.3922 0.0 0.0" rpy="0.0 0.0 0.0" />
    <parent link="link3" />
    <child link="link4" />
    <axis xyz="0 0 1" />
    <limit lower="-6.283185307179586" upper="6.283185307179586" velocity="3.141592653589793" effort="28.0" />
  </joint>
  <link name="link5">
    <inertial>
      <origin xyz="0.0 0.01634 0.0979" rpy="0 0 0" />
      <mass value="1.3" />
      <inertia ixx="0.0025599999999999993" ixy="0.0" ixz="0.0" iyy="0.001949999999999999" iyz="0.0" izz="0.0025599999999999993" />
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0" />
      <geometry>
        <cylinder radius="0.035" length="0.06300000000000001" />
      </geometry>
    </visual>
    <visual>
      <origin xyz="0.0 0.0 0.04985" rpy="0.0 0.0 -1.5707963267948966" />
      <geometry>
        <capsule radius="0.028000000000000004" length="0.02969999999999999" />
      </geometry>
    </visual>
    <collision>
      <origin xyz="0.0 0.0 0.04985" rpy="0.0 0.0 -1.5707963267948966" />
      <geometry>
        <capsule radius="0.028000000000000004" length="0.02969999999999999" />
      </geometry>
    </collision>
  </link>
  <joint name="joint5" type="revolute">
    <origin xyz="0.0 0.0 0.1333" rpy="1.5707963267948966 0.0 0.0" />
    <parent link="link4" />
    <child link="link5" />
    <axis xyz="0 0 1" />
    <limit lower="-6.283185307179586" upper="6.283185307179586" velocity="3.141592653589793" effort="28.0" />
  </joint>
  <link name="link6">
    <inertial>
      <origin xyz="0.0 0.0 0.098441" rpy="0 0 0" />
      <mass value="0.365" />
      <inertia ixx="0.00028" ixy="0.0" ixz="0.0" iyy="0.00028" iyz="0.0" izz="0.00037" />
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0" />
      <geometry>
        <cylinder radius="0.035" length="0.06300000000000001" />
      </geometry>
    </visual>
    <visual>
      <origin xyz="0.0 0.0 0.0498" rpy="0.0 0.0 -1.5707963267948966" />
      <geometry>
        <capsule radius="0.028000000000000004" length="0.029599999999999987" />
      </geometry>
    </visual>
    <collision>
      <origin xyz="0.0 0.0 0.0498" rpy="0.0 0.0 -1.5707963267948966" />
      <geometry>
        <capsule radius="0.028000000000000004" length="0.029599999999999987" />
      </geometry>
    </collision>
  </link>
  <joint name="joint6" type="revolute">
    <origin xyz="0.0 0.0 0.0997" rpy="-1.5707963267948966 0.0 0.0" />
    <parent link="link5" />
    <child link="link6" />
    <axis xyz="0 0 1" />
    <limit lower="-6.283185307179586" upper="6.283185307179586" velocity="3.141592653589793" effort="28.0" />
  </joint>
  <link name="tool" />
  <joint name="tool_joint" type="fixed">
    <origin xyz="0.0 0.0 0.0996" rpy="0.0 0.0 0.0" />
    <parent link="link6" />
    <child link="tool" />
  </joint>
</robot>
