<?xml version='1.0' encoding='utf-8'?>
<!-- Four links of 5, 5, 4 and 4 m (reach 18 m, as two_link.urdf), collision capsules of radius 0.05 m;
     each link a uniform 1 kg rod (centre of mass at its middle, inertia m L^2 / 12 across it, 0
     along it). Limits: joint1 +-2 pi rad, joint2..joint4 +-pi rad, 10 rad/s, 100 N m. Loads in
     Pinocchio, yourdfpy and Drake. Written by
     arm_plan.robot.urdf_writer.serial_urdf_xml((5.0, 5.0, 4.0, 4.0), 0.05, name='four_link'). -->
<robot name="four_link">
  <link name="base_link">
    <visual name="base_visual">
      <geometry>
        <cylinder radius="0.3" length="0.2"/>
      </geometry>
      <material name="base_grey">
        <color rgba="0.3 0.3 0.3 1.0"/>
      </material>
    </visual>
  </link>
  <link name="link1">
    <inertial>
      <origin xyz="2.5 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <mass value="1.0"/>
      <inertia ixx="0.0" ixy="0.0" ixz="0.0" iyy="2.0833333333333335" iyz="0.0" izz="2.0833333333333335"/>
    </inertial>
    <visual name="link1_visual">
      <geometry>
        <cylinder radius="0.1" length="5.0"/>
      </geometry>
      <origin xyz="2.5 0.0 0.0" rpy="-0.0 1.5707963267948966 0.0"/>
      <material name="link1_colour">
        <color rgba="0.2 0.4 0.8 1.0"/>
      </material>
    </visual>
    <visual name="link1_joint_visual">
      <geometry>
        <sphere radius="0.15"/>
      </geometry>
      <material name="link1_colour">
        <color rgba="0.2 0.4 0.8 1.0"/>
      </material>
    </visual>
    <collision name="link1_capsule">
      <geometry>
        <cylinder radius="0.05" length="5.0"/>
      </geometry>
      <origin xyz="2.5 0.0 0.0" rpy="-0.0 1.5707963267948966 0.0"/>
    </collision>
    <collision_checking>
      <capsule name="link1_capsule"/>
    </collision_checking>
  </link>
  <link name="link2">
    <inertial>
      <origin xyz="2.5 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <mass value="1.0"/>
      <inertia ixx="0.0" ixy="0.0" ixz="0.0" iyy="2.0833333333333335" iyz="0.0" izz="2.0833333333333335"/>
    </inertial>
    <visual name="link2_visual">
      <geometry>
        <cylinder radius="0.1" length="5.0"/>
      </geometry>
      <origin xyz="2.5 0.0 0.0" rpy="-0.0 1.5707963267948966 0.0"/>
      <material name="link2_colour">
        <color rgba="0.95 0.55 0.1 1.0"/>
      </material>
    </visual>
    <visual name="link2_joint_visual">
      <geometry>
        <sphere radius="0.15"/>
      </geometry>
      <material name="link2_colour">
        <color rgba="0.95 0.55 0.1 1.0"/>
      </material>
    </visual>
    <collision name="link2_capsule">
      <geometry>
        <cylinder radius="0.05" length="5.0"/>
      </geometry>
      <origin xyz="2.5 0.0 0.0" rpy="-0.0 1.5707963267948966 0.0"/>
    </collision>
    <collision_checking>
      <capsule name="link2_capsule"/>
    </collision_checking>
  </link>
  <link name="link3">
    <inertial>
      <origin xyz="2.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <mass value="1.0"/>
      <inertia ixx="0.0" ixy="0.0" ixz="0.0" iyy="1.3333333333333333" iyz="0.0" izz="1.3333333333333333"/>
    </inertial>
    <visual name="link3_visual">
      <geometry>
        <cylinder radius="0.1" length="4.0"/>
      </geometry>
      <origin xyz="2.0 0.0 0.0" rpy="-0.0 1.5707963267948966 0.0"/>
      <material name="link3_colour">
        <color rgba="0.2 0.65 0.3 1.0"/>
      </material>
    </visual>
    <visual name="link3_joint_visual">
      <geometry>
        <sphere radius="0.15"/>
      </geometry>
      <material name="link3_colour">
        <color rgba="0.2 0.65 0.3 1.0"/>
      </material>
    </visual>
    <collision name="link3_capsule">
      <geometry>
        <cylinder radius="0.05" length="4.0"/>
      </geometry>
      <origin xyz="2.0 0.0 0.0" rpy="-0.0 1.5707963267948966 0.0"/>
    </collision>
    <collision_checking>
      <capsule name="link3_capsule"/>
    </collision_checking>
  </link>
  <link name="link4">
    <inertial>
      <origin xyz="2.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <mass value="1.0"/>
      <inertia ixx="0.0" ixy="0.0" ixz="0.0" iyy="1.3333333333333333" iyz="0.0" izz="1.3333333333333333"/>
    </inertial>
    <visual name="link4_visual">
      <geometry>
        <cylinder radius="0.1" length="4.0"/>
      </geometry>
      <origin xyz="2.0 0.0 0.0" rpy="-0.0 1.5707963267948966 0.0"/>
      <material name="link4_colour">
        <color rgba="0.6 0.3 0.7 1.0"/>
      </material>
    </visual>
    <visual name="link4_joint_visual">
      <geometry>
        <sphere radius="0.15"/>
      </geometry>
      <material name="link4_colour">
        <color rgba="0.6 0.3 0.7 1.0"/>
      </material>
    </visual>
    <collision name="link4_capsule">
      <geometry>
        <cylinder radius="0.05" length="4.0"/>
      </geometry>
      <origin xyz="2.0 0.0 0.0" rpy="-0.0 1.5707963267948966 0.0"/>
    </collision>
    <collision_checking>
      <capsule name="link4_capsule"/>
    </collision_checking>
  </link>
  <link name="tip"/>
  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit effort="100.0" velocity="10.0" lower="-6.283185307179586" upper="6.283185307179586"/>
  </joint>
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="5.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit effort="100.0" velocity="10.0" lower="-3.141592653589793" upper="3.141592653589793"/>
  </joint>
  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="5.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit effort="100.0" velocity="10.0" lower="-3.141592653589793" upper="3.141592653589793"/>
  </joint>
  <joint name="joint4" type="revolute">
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="4.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit effort="100.0" velocity="10.0" lower="-3.141592653589793" upper="3.141592653589793"/>
  </joint>
  <joint name="tip_joint" type="fixed">
    <parent link="link4"/>
    <child link="tip"/>
    <origin xyz="4.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
  </joint>
</robot>
