<?xml version='1.0' encoding='utf-8'?>
<!-- The report's arm: L1 = L2 = 9 m, collision radius 0 (a line skeleton) so that clearances
     reproduce the report's exact numbers. Each link is a uniform 1 kg rod: centre of mass at its
     middle, inertia about it m L^2 / 12 = 6.75 kg m^2 across the link, 0 along it. Limits: joint1
     +-2 pi rad, joint2 +-pi rad, 10 rad/s, 100 N m.
     Loads in Pinocchio and yourdfpy. Drake's URDF parser cannot load it with a SceneGraph (the usual
     AddMultibodyPlantSceneGraph): a zero-radius collision cylinder fails Drake's check radius > 0
     (geometry/shape_specification.cc) and pydrake raises SystemExit, which ends the Python process
     unless caught (drake 1.51; a bare MultibodyPlant without a SceneGraph registers no geometry and
     loads it). Use two_link_r005.urdf (radius 0.05 m), which every tool loads. -->
<robot name="two_link">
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
        <cylinder radius="0.1" length="9.0"/>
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
        <cylinder radius="0.0" length="9.0"/>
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
        <cylinder radius="0.1" length="9.0"/>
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
        <cylinder radius="0.0" length="9.0"/>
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
