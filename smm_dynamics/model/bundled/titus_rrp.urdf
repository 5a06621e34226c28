<?xml version="1.0"?>
<robot name="titus_rrp">
  <link name="base">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="100.0"/>
      <inertia ixx="8.335" ixy="0" ixz="0" iyy="8.335" iyz="0" izz="16.67"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="1.0 1.0 0.1"/></geometry>
    </visual>
  </link>
  <joint name="joint1" type="continuous">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0.5 0.0 0.0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="link1">
    <inertial>
      <origin xyz="0.33335 0 0" rpy="0 0 0"/>
      <mass value="13.33"/>
      <inertia ixx="0.005383" ixy="0" ixz="0" iyy="0.5383" iyz="0" izz="0.5383"/>
    </inertial>
    <visual>
      <origin xyz="0.33335 0 0" rpy="0 0 0"/>
      <geometry><box size="0.6667 0.05 0.05"/></geometry>
    </visual>
  </link>
  <joint name="joint2" type="continuous">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.6667 0.0 0.0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0.33335 0 0" rpy="0 0 0"/>
      <mass value="13.33"/>
      <inertia ixx="0.005383" ixy="0" ixz="0" iyy="0.5383" iyz="0" izz="0.5383"/>
    </inertial>
    <visual>
      <origin xyz="0.33335 0 0" rpy="0 0 0"/>
      <geometry><box size="0.6667 0.05 0.05"/></geometry>
    </visual>
  </link>
  <joint name="joint3" type="prismatic">
    <parent link="link2"/>
    <child link="rod"/>
    <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0.6667" upper="1.3333" effort="1000" velocity="10"/>
  </joint>
  <link name="rod">
    <inertial>
      <origin xyz="-0.3333 0 0" rpy="0 0 0"/>
      <mass value="13.33"/>
      <inertia ixx="0.005383" ixy="0" ixz="0" iyy="0.5383" iyz="0" izz="0.5383"/>
    </inertial>
    <visual>
      <origin xyz="-0.3333 0 0" rpy="0 0 0"/>
      <geometry><box size="0.6667 0.05 0.05"/></geometry>
    </visual>
  </link>
  <joint name="ee_joint" type="fixed">
    <parent link="rod"/>
    <child link="ee"/>
    <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
  </joint>
  <link name="ee">
  </link>
</robot>
