<?xml version='1.0' encoding='utf-8'?>
<!-- Companion of two_link.urdf that every tool loads (Pinocchio, yourdfpy, Drake): the same arm
     (L1 = L2 = 9 m, uniform 1 kg rods, the same limits) with collision capsules of radius 0.05 m.
     Written by arm_plan.urdf_builder.two_link_urdf_xml(9, 9, 0.05). -->
<robot name="two_link_r005">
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
      <origin xyz="4.5 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <mass value="1.0"/>
      <inertia ixx="0.0" ixy="0.0" ixz="0.0" iyy="6.75" iyz="0.0" izz="6.75"/>
    </inertial>
    <visual name="link1_visual">
      <geometry>
        <cylinder radius="0.1" length="9"/>
      </geometry>
      <origin xyz="4.5 0.0 0.0" rpy="-0.0 1.5707963267948966 0.0"/>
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
        <cylinder radius="0.05" length="9"/>
      </geometry>
      <origin xyz="4.5 0.0 0.0" rpy="-0.0 1.5707963267948966 0.0"/>
    </collision>
    <collision_checking>
      <capsule name="link1_capsule"/>
    </collision_checking>
  </link>
  <link name="link2">
    <inertial>
      <origin xyz="4.5 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <mass value="1.0"/>
      <inertia ixx="0.0" ixy="0.0" ixz="0.0" iyy="6.75" iyz="0.0" izz="6.75"/>
    </inertial>
    <visual name="link2_visual">
      <geometry>
        <cylinder radius="0.1" length="9"/>
      </geometry>
      <origin xyz="4.5 0.0 0.0" rpy="-0.0 1.5707963267948966 0.0"/>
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
        <cylinder radius="0.05" length="9"/>
      </geometry>
      <origin xyz="4.5 0.0 0.0" rpy="-0.0 1.5707963267948966 0.0"/>
    </collision>
    <collision_checking>
      <capsule name="link2_capsule"/>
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
    <origin xyz="9.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit effort="100.0" velocity="10.0" lower="-3.141592653589793" upper="3.141592653589793"/>
  </joint>
  <joint name="tip_joint" type="fixed">
    <parent link="link2"/>
    <child link="tip"/>
    <origin xyz="9.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
  </joint>
</robot>
