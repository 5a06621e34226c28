<?xml version="1.0"?>
<robot name="titus_rp">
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
    <child link="collar"/>
    <origin xyz="0.5 0.0 0.0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="collar">
  </link>
  <joint name="joint2" type="prismatic">
    <parent link="collar"/>
    <child link="rod"/>
    <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0.0" upper="2.0" effort="1000" velocity="10"/>
  </joint>
  <link name="rod">
    <inertial>
      <origin xyz="-1.0 0 0" rpy="0 0 0"/>
      <mass value="40.0"/>
      <inertia ixx="0.13467" ixy="0" ixz="0" iyy="13.467" iyz="0" izz="13.467"/>
    </inertial>
    <visual>
      <origin xyz="-1.0 0 0" rpy="0 0 0"/>
      <geometry><box size="2.0 0.05 0.05"/></geometry>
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
