<?xml version="1.0"?>
<!-- Seed 003 (Antonello, Valverde, Tsiotras), Tables 1 and 3: six-DOF arm on a 120 kg satellite.
     Generated once from the tables (modified DH of Craig, link frames = DH frames {i}); see
     docs/actuators.md for the readings (mount height, theta_0 offsets, ee frame). -->
<robot name="antonello2019_smm">
  <link name="base">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="120.0"/>
      <inertia ixx="12.2" ixy="0" ixz="0" iyy="13.0" iyz="0" izz="16.3"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.8 0.8 0.8"/></geometry>
    </visual>
  </link>
  <joint name="joint1" type="continuous">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0.0 0.0 2.2" rpy="0.0 0.0 0.0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="link1">
    <inertial>
      <origin xyz="0.0 0.0 -0.9" rpy="0 0 0"/>
      <mass value="16.89"/>
      <inertia ixx="5.29" ixy="0" ixz="0" iyy="4.99" iyz="0" izz="0.32"/>
    </inertial>
  </link>
  <joint name="joint2" type="continuous">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.0 0.0 0.0" rpy="1.5707963267948963 0.0 0.0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0.394 0.0 0.0" rpy="0 0 0"/>
      <mass value="6.59"/>
      <inertia ixx="0.03" ixy="0" ixz="0" iyy="1.89" iyz="0" izz="1.87"/>
    </inertial>
  </link>
  <joint name="joint3" type="continuous">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.842 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="link3">
    <inertial>
      <origin xyz="0.413 0.0 0.0" rpy="0 0 0"/>
      <mass value="2.71"/>
      <inertia ixx="0.06" ixy="0" ixz="0" iyy="0.78" iyz="0" izz="0.78"/>
    </inertial>
  </link>
  <joint name="joint4" type="continuous">
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="0.849 -0.163 0.0" rpy="-1.5707963267948963 0.0 0.0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="link4">
    <inertial>
      <origin xyz="0.0 0.096 0.049" rpy="0 0 0"/>
      <mass value="0.59"/>
      <inertia ixx="0.0115" ixy="0" ixz="0" iyy="0.00407" iyz="0" izz="0.00754"/>
    </inertial>
  </link>
  <joint name="joint5" type="continuous">
    <parent link="link4"/>
    <child link="link5"/>
    <origin xyz="0.0 0.0 0.0" rpy="-0.7853981633974483 -1.5707963267948966 -0.7853981633974483"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="link5">
    <inertial>
      <origin xyz="0.0045 0.153 0.045" rpy="0 0 0"/>
      <mass value="0.29"/>
      <inertia ixx="0.00141" ixy="0" ixz="0" iyy="0.00131" iyz="0" izz="0.000167"/>
    </inertial>
  </link>
  <joint name="joint6" type="continuous">
    <parent link="link5"/>
    <child link="link6"/>
    <origin xyz="0.0 0.0 0.0" rpy="-1.5707963267948963 0.0 0.0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="link6">
    <inertial>
      <origin xyz="0.0 0.0 0.081" rpy="0 0 0"/>
      <mass value="0.17"/>
      <inertia ixx="0.00121" ixy="0" ixz="0" iyy="0.00118" iyz="0" izz="3.51e-05"/>
    </inertial>
  </link>
  <joint name="ee_joint" type="fixed">
    <parent link="link6"/>
    <child link="ee"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="ee"/>
</robot>
