<?xml version="1.0"?>
<!-- A small URDF arm with the traps of real human models: a heavy root link welded to the world, a 2-DOF
     shoulder through a massless virtual link, rpy placements, an off-diagonal inertia, a fixed child link. -->
<robot name="urdf_arm">
  <link name="base">
    <inertial><origin xyz="0.01 0.02 0.1" rpy="0 0 0"/><mass value="3.5"/>
      <inertia ixx="0.05" ixy="0.001" ixz="-0.002" iyy="0.06" iyz="0.003" izz="0.04"/></inertial>
  </link>
  <joint name="shoulder_z" type="revolute">
    <origin xyz="0.0 0.1 0.3" rpy="0.2 -0.1 0.3"/><axis xyz="0 0 1"/>
    <parent link="base"/><child link="shoulder_virtual"/>
    <limit effort="50" velocity="5" lower="-2" upper="2"/>
  </joint>
  <link name="shoulder_virtual"/>
  <joint name="shoulder_x" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <parent link="shoulder_virtual"/><child link="upper"/>
    <limit effort="50" velocity="5" lower="-2" upper="2"/>
  </joint>
  <link name="upper">
    <inertial><origin xyz="0.0 0.0 -0.15" rpy="0.3 0.2 0.1"/><mass value="2.1"/>
      <inertia ixx="0.02" ixy="0.0" ixz="0.0" iyy="0.021" iyz="0.0" izz="0.004"/></inertial>
  </link>
  <joint name="elbow" type="revolute">
    <origin xyz="0.0 0.01 -0.3" rpy="0 0.4 0"/><axis xyz="0 0.6 0.8"/>
    <parent link="upper"/><child link="fore"/>
    <limit effort="50" velocity="5" lower="-2.5" upper="2.5"/>
  </joint>
  <link name="fore">
    <inertial><origin xyz="0.01 0.0 -0.12" rpy="0 0 0"/><mass value="1.2"/>
      <inertia ixx="0.01" ixy="0.0005" ixz="0.0" iyy="0.011" iyz="0.0" izz="0.002"/></inertial>
  </link>
  <joint name="grip_mount" type="fixed">
    <origin xyz="0 0 -0.28" rpy="0 0 1.0"/><parent link="fore"/><child link="hand"/>
  </joint>
  <link name="hand">
    <inertial><origin xyz="0 0 -0.04" rpy="0 0 0"/><mass value="0.45"/>
      <inertia ixx="0.0008" ixy="0" ixz="0" iyy="0.0009" iyz="0" izz="0.0003"/></inertial>
  </link>
  <joint name="slide" type="prismatic">
    <origin xyz="0.05 0 -0.05" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <parent link="hand"/><child link="tool"/>
    <limit effort="50" velocity="5" lower="-0.1" upper="0.1"/>
  </joint>
  <link name="tool">
    <inertial><origin xyz="0.02 0 0" rpy="0 0 0"/><mass value="0.3"/>
      <inertia ixx="0.0002" ixy="0" ixz="0" iyy="0.0003" iyz="0" izz="0.0003"/></inertial>
  </link>
</robot>
