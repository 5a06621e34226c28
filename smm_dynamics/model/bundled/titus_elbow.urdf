<?xml version="1.0"?>
<robot name="titus_elbow">
  <link name="base">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1000.0"/>
      <inertia ixx="166.67" ixy="0" ixz="0" iyy="166.67" iyz="0" izz="166.67"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="1.0 1.0 1.0"/></geometry>
    </visual>
  </link>
  <joint name="joint1" type="continuous">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0.0 0.0 0.5" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="link1">
    <inertial>
      <origin xyz="0 0 0.25" rpy="0 0 0"/>
      <mass value="15.71"/>
      <inertia ixx="0.3665" ixy="0" ixz="0" iyy="0.3665" iyz="0" izz="0.0785"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.25" rpy="0 0 0"/>
      <geometry><cylinder length="0.5" radius="0.1"/></geometry>
    </visual>
  </link>
  <joint name="joint2" type="continuous">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.0 0.0 0.5" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <mass value="31.42"/>
      <inertia ixx="0.1571" ixy="0" ixz="0" iyy="2.6965" iyz="0" izz="2.6965"/>
    </inertial>
    <visual>
      <origin xyz="0.5 0 0" rpy="0.0 1.5707963267948966 0.0"/>
      <geometry><cylinder length="1.0" radius="0.1"/></geometry>
    </visual>
  </link>
  <joint name="joint3" type="continuous">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="1.0 0.0 0.0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
  </joint>
  <link name="link3">
    <inertial>
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <mass value="31.42"/>
      <inertia ixx="0.1571" ixy="0" ixz="0" iyy="2.6965" iyz="0" izz="2.6965"/>
    </inertial>
    <visual>
      <origin xyz="0.5 0 0" rpy="0.0 1.5707963267948966 0.0"/>
      <geometry><cylinder length="1.0" radius="0.1"/></geometry>
    </visual>
  </link>
  <joint name="ee_joint" type="fixed">
    <parent link="link3"/>
    <child link="ee"/>
    <origin xyz="1.0 0.0 0.0" rpy="0 0 0"/>
  </joint>
  <link name="ee">
  </link>
</robot>
