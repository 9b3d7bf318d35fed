<?xml version="1.0"?>
<robot name="spatial7">
  <link name="base_mount"/>
  <joint name="joint1" type="continuous">
    <origin xyz="0 0 0" rpy="0 -0 0"/>
    <parent link="base_mount"/>
    <child link="link1"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="link1">
  </link>
  <joint name="joint2" type="continuous">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="link1"/>
    <child link="link2"/>
    <axis xyz="0 1 0"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="1.04 0 0" rpy="0 0 0"/>
      <mass value="55.67"/>
      <inertia ixx="1.1134" ixy="0" ixz="0" iyy="49.52" iyz="0" izz="49.52"/>
    </inertial>
  </link>
  <joint name="joint3" type="continuous">
    <origin xyz="2.08 0 0" rpy="0 0 0"/>
    <parent link="link2"/>
    <child link="link3"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="link3">
  </link>
  <joint name="joint4" type="continuous">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="link3"/>
    <child link="link4"/>
    <axis xyz="0 1 0"/>
  </joint>
  <link name="link4">
    <inertial>
      <origin xyz="0.52 0 0" rpy="0 0 0"/>
      <mass value="68.9475"/>
      <inertia ixx="1.37895" ixy="0" ixz="0" iyy="42.199947" iyz="0" izz="42.199947"/>
    </inertial>
  </link>
  <joint name="joint5" type="continuous">
    <origin xyz="1.04 0 0" rpy="0 0 0"/>
    <parent link="link4"/>
    <child link="link5"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="link5">
    <inertial>
      <origin xyz="0.52 0 0" rpy="0 0 0"/>
      <mass value="22.9825"/>
      <inertia ixx="0.45965" ixy="0" ixz="0" iyy="14.066649" iyz="0" izz="14.066649"/>
    </inertial>
  </link>
  <joint name="joint6" type="continuous">
    <origin xyz="1.04 0 0" rpy="0 0 0"/>
    <parent link="link5"/>
    <child link="link6"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="link6">
  </link>
  <joint name="joint7" type="continuous">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="link6"/>
    <child link="link7"/>
    <axis xyz="0 1 0"/>
  </joint>
  <link name="link7">
    <inertial>
      <origin xyz="0.475 0 0" rpy="0 0 0"/>
      <mass value="456.53"/>
      <inertia ixx="36.5224" ixy="0" ixz="0" iyy="80.11" iyz="0" izz="80.11"/>
    </inertial>
  </link>
  <joint name="tip_joint" type="fixed">
    <origin xyz="0.862 0 0"/>
    <parent link="link7"/>
    <child link="tip"/>
  </joint>
  <link name="tip"/>
</robot>
