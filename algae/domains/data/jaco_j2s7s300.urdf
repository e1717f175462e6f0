<?xml version="1.0"?>
<!-- Kinova JACO2 j2s7s300 (7 DoF, spherical wrist), written for algae from the published
     kinematic table (shared/notes/domains.md); primitive shapes only, no meshes. Joint frames
     are exact; shapes and inertias are rough stand-ins (link_7 and hand masses assumed). -->
<robot name="j2s7s300">
  <link name="base">
    <inertial><origin xyz="0 0 0"/><mass value="0.468"/>
      <inertia ixx="0.0010647" ixy="0" ixz="0" iyy="0.0010647" iyz="0" izz="0.0003744"/></inertial>
    <visual><origin xyz="0 0 0"/><geometry><cylinder radius="0.04" length="0.15"/></geometry>
      <material name="gray"><color rgba="0.3 0.3 0.35 1"/></material></visual>
    <collision><origin xyz="0 0 0"/><geometry><cylinder radius="0.04" length="0.15"/></geometry></collision>
  </link>
  <link name="link_1">
    <inertial><origin xyz="0 0 0"/><mass value="0.748"/>
      <inertia ixx="0.0011968" ixy="0" ixz="0" iyy="0.0011968" iyz="0" izz="0.0005984"/></inertial>
    <visual><origin xyz="0 0 0"/><geometry><cylinder radius="0.04" length="0.12"/></geometry>
      <material name="gray"><color rgba="0.3 0.3 0.35 1"/></material></visual>
    <collision><origin xyz="0 0 0"/><geometry><cylinder radius="0.04" length="0.12"/></geometry></collision>
  </link>
  <link name="link_2">
    <inertial><origin xyz="0 0 0"/><mass value="0.845"/>
      <inertia ixx="0.00329726" ixy="0" ixz="0" iyy="0.00329726" iyz="0" izz="0.000676"/></inertial>
    <visual><origin xyz="0 0 0"/><geometry><cylinder radius="0.04" length="0.205"/></geometry>
      <material name="gray"><color rgba="0.3 0.3 0.35 1"/></material></visual>
    <collision><origin xyz="0 0 0"/><geometry><cylinder radius="0.04" length="0.205"/></geometry></collision>
  </link>
  <link name="link_3">
    <inertial><origin xyz="0 0 0"/><mass value="0.845"/>
      <inertia ixx="0.00329726" ixy="0" ixz="0" iyy="0.00329726" iyz="0" izz="0.000676"/></inertial>
    <visual><origin xyz="0 0 0"/><geometry><cylinder radius="0.04" length="0.205"/></geometry>
      <material name="gray"><color rgba="0.3 0.3 0.35 1"/></material></visual>
    <collision><origin xyz="0 0 0"/><geometry><cylinder radius="0.04" length="0.205"/></geometry></collision>
  </link>
  <link name="link_4">
    <inertial><origin xyz="0 0 0"/><mass value="0.676"/>
      <inertia ixx="0.0026364" ixy="0" ixz="0" iyy="0.0026364" iyz="0" izz="0.0003042"/></inertial>
    <visual><origin xyz="0 0 0"/><geometry><cylinder radius="0.03" length="0.21"/></geometry>
      <material name="gray"><color rgba="0.3 0.3 0.35 1"/></material></visual>
    <collision><origin xyz="0 0 0"/><geometry><cylinder radius="0.03" length="0.21"/></geometry></collision>
  </link>
  <link name="link_5">
    <inertial><origin xyz="0 0 0"/><mass value="0.463"/>
      <inertia ixx="0.000521492" ixy="0" ixz="0" iyy="0.000521492" iyz="0" izz="0.00020835"/></inertial>
    <visual><origin xyz="0 0 0"/><geometry><cylinder radius="0.03" length="0.104"/></geometry>
      <material name="gray"><color rgba="0.3 0.3 0.35 1"/></material></visual>
    <collision><origin xyz="0 0 0"/><geometry><cylinder radius="0.03" length="0.104"/></geometry></collision>
  </link>
  <link name="link_6">
    <inertial><origin xyz="0 0 0"/><mass value="0.463"/>
      <inertia ixx="0.000521492" ixy="0" ixz="0" iyy="0.000521492" iyz="0" izz="0.00020835"/></inertial>
    <visual><origin xyz="0 0 0"/><geometry><cylinder radius="0.03" length="0.104"/></geometry>
      <material name="gray"><color rgba="0.3 0.3 0.35 1"/></material></visual>
    <collision><origin xyz="0 0 0"/><geometry><cylinder radius="0.03" length="0.104"/></geometry></collision>
  </link>
  <link name="link_7">
    <inertial><origin xyz="0 0 0"/><mass value="0.3"/>
      <inertia ixx="0.0007075" ixy="0" ixz="0" iyy="0.0007075" iyz="0" izz="0.000135"/></inertial>
    <visual><origin xyz="0 0 0"/><geometry><cylinder radius="0.03" length="0.16"/></geometry>
      <material name="gray"><color rgba="0.3 0.3 0.35 1"/></material></visual>
    <collision><origin xyz="0 0 0"/><geometry><cylinder radius="0.03" length="0.16"/></geometry></collision>
  </link>
  <link name="end_effector">
    <inertial><origin xyz="0 0 0"/><mass value="0.05"/>
      <inertia ixx="1.29167e-05" ixy="0" ixz="0" iyy="1.29167e-05" iyz="0" izz="2.25e-05"/></inertial>
    <visual><origin xyz="0 0 0"/><geometry><cylinder radius="0.03" length="0.02"/></geometry>
      <material name="gray"><color rgba="0.3 0.3 0.35 1"/></material></visual>
    <collision><origin xyz="0 0 0"/><geometry><cylinder radius="0.03" length="0.02"/></geometry></collision>
  </link>
  <joint name="joint_1" type="continuous">
    <parent link="base"/><child link="link_1"/>
    <origin xyz="0 0 0.15675" rpy="0 3.1415926535897931 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="40" velocity="1"/>
  </joint>
  <joint name="joint_2" type="revolute">
    <parent link="link_1"/><child link="link_2"/>
    <origin xyz="0 0.0016 -0.11875" rpy="-1.5707963267948966 0 3.1415926535897931"/>
    <axis xyz="0 0 1"/>
    <limit lower="0.5236" upper="5.7596" effort="40" velocity="1"/>
  </joint>
  <joint name="joint_3" type="continuous">
    <parent link="link_2"/><child link="link_3"/>
    <origin xyz="0 -0.205 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="40" velocity="1"/>
  </joint>
  <joint name="joint_4" type="revolute">
    <parent link="link_3"/><child link="link_4"/>
    <origin xyz="0 0 -0.205" rpy="1.5707963267948966 0 3.1415926535897931"/>
    <axis xyz="0 0 1"/>
    <limit lower="0.5236" upper="5.7596" effort="40" velocity="1"/>
  </joint>
  <joint name="joint_5" type="continuous">
    <parent link="link_4"/><child link="link_5"/>
    <origin xyz="0 0.2073 -0.0114" rpy="-1.5707963267948966 0 3.1415926535897931"/>
    <axis xyz="0 0 1"/>
    <limit effort="40" velocity="1"/>
  </joint>
  <joint name="joint_6" type="revolute">
    <parent link="link_5"/><child link="link_6"/>
    <origin xyz="0 0 -0.10375" rpy="1.5707963267948966 0 3.1415926535897931"/>
    <axis xyz="0 0 1"/>
    <limit lower="0.5236" upper="5.7596" effort="40" velocity="1"/>
  </joint>
  <joint name="joint_7" type="continuous">
    <parent link="link_6"/><child link="link_7"/>
    <origin xyz="0 0.10375 0" rpy="-1.5707963267948966 0 3.1415926535897931"/>
    <axis xyz="0 0 1"/>
    <limit effort="40" velocity="1"/>
  </joint>
  <joint name="end_effector_joint" type="fixed">
    <parent link="link_7"/><child link="end_effector"/>
    <origin xyz="0 0 -0.16" rpy="0 0 0"/>
  </joint>
</robot>
