<?xml version="1.0"?>
<!-- Interbotix ViperX 300 5-DOF, standard DH equivalent to its URDF up to ee_gripper_link. Masses from capsule volumes at 700 kg/m^3 (a hollow aluminium and servo arm; about 2.8 kg in all); armature and torque limits after Dynamixel XM540/XM430 servos (approximate).. Written by assets/robots/write_models.py. -->
<robot name="vx300">
  <link name="base" />
  <link name="link1">
    <inertial>
      <origin xyz="0.0 0.0 0.063375" rpy="0 0 0" />
      <mass value="0.8316365167720644" />
      <inertia ixx="0.002902500525081577" ixy="0.0" ixz="0.0" iyy="0.002902500525081577" iyz="0.0" izz="0.0007879255010561833" />
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0" />
      <geometry>
        <cylinder radius="0.045" length="0.081" />
      </geometry>
    </visual>
    <visual>
      <origin xyz="0.0 0.0 0.063375" rpy="0.0 0.0 -1.5707963267948966" />
      <geometry>
        <capsule radius="0.036" length="0.036750000000000005" />
      </geometry>
    </visual>
    <collision>
      <origin xyz="0.0 0.0 0.063375" rpy="0.0 0.0 -1.5707963267948966" />
      <geometry>
        <capsule radius="0.036" length="0.036750000000000005" />
      </geometry>
    </collision>
  </link>
  <joint name="joint1" type="revolute">
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0" />
    <parent link="base" />
    <child link="link1" />
    <axis xyz="0 0 1" />
    <limit lower="-3.141592653589793" upper="3.141592653589793" velocity="2.0" effort="10.0" />
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0.02977500000000001 -0.15 0.0" rpy="0 0 0" />
      <mass value="0.9496589028427077" />
      <inertia ixx="0.009817215552030861" ixy="0.0018363135138872691" ixz="0.0" iyy="0.0009307740924101908" iyz="0.0" izz="0.010181723784537487" />
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0" />
      <geometry>
        <cylinder radius="0.035" length="0.06300000000000001" />
      </geometry>
    </visual>
    <visual>
      <origin xyz="0.02977500000000001 -0.15 0.0" rpy="1.374843489806683 1.5707963267948966 0.0" />
      <geometry>
        <capsule radius="0.028000000000000004" length="0.23585323686369575" />
      </geometry>
    </visual>
    <collision>
      <origin xyz="0.02977500000000001 -0.15 0.0" rpy="1.374843489806683 1.5707963267948966 0.0" />
      <geometry>
        <capsule radius="0.028000000000000004" length="0.23585323686369575" />
      </geometry>
    </collision>
  </link>
  <joint name="joint2" type="revolute">
    <origin xyz="0.0 0.0 0.12675" rpy="-1.5707963267948966 0.0 0.0" />
    <parent link="link1" />
    <child link="link2" />
    <axis xyz="0 0 1" />
    <limit lower="-1.85" upper="1.7628" velocity="2.0" effort="20.0" />
  </joint>
  <link name="link3">
    <inertial>
      <origin xyz="0.029205183805135905 -0.14712938944652842 0.0" rpy="0 0 0" />
      <mass value="0.6729291463989339" />
      <inertia ixx="0.006422374784403871" ixy="0.0012161463374315447" ixz="0.0" iyy="0.0005370980317213402" iyz="0.0" izz="0.006663779832384031" />
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0" />
      <geometry>
        <cylinder radius="0.03" length="0.054" />
      </geometry>
    </visual>
    <visual>
      <origin xyz="0.026284665424622315 -0.1324164505018756 0.0" rpy="1.3748434898066826 1.5707963267948966 0.0" />
      <geometry>
        <capsule radius="0.024" length="0.21000000000000005" />
      </geometry>
    </visual>
    <collision>
      <origin xyz="0.026284665424622315 -0.1324164505018756 0.0" rpy="1.3748434898066826 1.5707963267948966 0.0" />
      <geometry>
        <capsule radius="0.024" length="0.21000000000000005" />
      </geometry>
    </collision>
  </link>
  <joint name="joint3" type="revolute">
    <origin xyz="0.05955000000000002 -0.3 0.0" rpy="-3.1415926535897927 0.0 -1.374843489806683" />
    <parent link="link2" />
    <child link="link3" />
    <axis xyz="0 0 1" />
    <limit lower="-1.6057" upper="1.7628" velocity="2.0" effort="10.0" />
  </joint>
  <link name="link4">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0 0 0" />
      <mass value="0.07916813487046277" />
      <inertia ixx="2.85005285533666e-05" ixy="0.0" ixz="0.0" iyy="2.85005285533666e-05" iyz="0.0" izz="2.85005285533666e-05" />
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0" />
      <geometry>
        <cylinder radius="0.03" length="0.054" />
      </geometry>
    </visual>
  </link>
  <joint name="joint4" type="revolute">
    <origin xyz="0.05841036761027181 -0.29425877889305685 0.0" rpy="0.0 0.0 -1.3748434898066828" />
    <parent link="link3" />
    <child link="link4" />
    <axis xyz="0 0 1" />
    <limit lower="-2.2689" upper="1.8675" velocity="3.0" effort="5.0" />
  </joint>
  <link name="link5">
    <inertial>
      <origin xyz="0.0 0.0 0.08847" rpy="0 0 0" />
      <mass value="0.289009507170054" />
      <inertia ixx="0.0011185316152531708" ixy="0.0" ixz="0.0" iyy="0.0011185316152531708" iyz="0.0" izz="8.745204018658869e-05" />
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0" />
      <geometry>
        <cylinder radius="0.025" length="0.045000000000000005" />
      </geometry>
    </visual>
    <visual>
      <origin xyz="0.0 0.0 0.10097" rpy="0.0 0.0 -1.5707963267948966" />
      <geometry>
        <capsule radius="0.020000000000000004" length="0.10193999999999999" />
      </geometry>
    </visual>
    <collision>
      <origin xyz="0.0 0.0 0.10097" rpy="0.0 0.0 -1.5707963267948966" />
      <geometry>
        <capsule radius="0.020000000000000004" length="0.10193999999999999" />
      </geometry>
    </collision>
  </link>
  <joint name="joint5" type="revolute">
    <origin xyz="0.0 0.0 0.0" rpy="1.5707963267948966 0.0 1.5707963267948966" />
    <parent link="link4" />
    <child link="link5" />
    <axis xyz="0 0 1" />
    <limit lower="-3.141592653589793" upper="3.141592653589793" velocity="3.0" effort="3.0" />
  </joint>
  <link name="tool" />
  <joint name="tool_joint" type="fixed">
    <origin xyz="0.0 0.0 0.17694" rpy="0.0 0.0 0.0" />
    <parent link="link5" />
    <child link="tool" />
  </joint>
</robot>
