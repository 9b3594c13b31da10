<?xml version="1.0"?>
<!-- RACOON servicer: a 1.2 m cube bus (500 kg) carrying a 7-DOF LBR-iiwa-like arm (22 kg with its
     gripper) on its +z face. Numbers and their reasons: racoon_dynamics/README.md. Collision shapes
     are cylinders here; the simulator adds coal capsules in code (the URDF parser drops <capsule>).
     Torque limits (effort): sized so the 4-s unfolding uses 60-80 % of them at peak (test_model.py). -->
<robot name="racoon_servicer">
  <link name="base">
    <inertial><origin xyz="0 0 0"/><mass value="500.0"/>
      <inertia ixx="120.0" ixy="0" ixz="0" iyy="120.0" iyz="0" izz="120.0"/></inertial>
    <visual><geometry><box size="1.2 1.2 1.2"/></geometry></visual>
    <collision><geometry><box size="1.2 1.2 1.2"/></geometry></collision>
  </link>
  <joint name="joint_1" type="revolute">
    <parent link="base"/><child link="link_1"/>
    <origin xyz="0 0 0.6" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.967060" upper="2.967060" velocity="1.7" effort="5.0"/>
  </joint>
  <link name="link_1">
    <inertial><origin xyz="0 0 0.1800"/><mass value="5.0"/>
      <inertia ixx="0.060125" ixy="0" ixz="0" iyy="0.060125" iyz="0" izz="0.012250"/></inertial>
    <visual><origin xyz="0 0 0.1800"/><geometry><cylinder radius="0.07" length="0.36"/></geometry></visual>
    <collision><origin xyz="0 0 0.1800"/><geometry><cylinder radius="0.07" length="0.36"/></geometry></collision>
  </link>
  <joint name="joint_2" type="revolute">
    <parent link="link_1"/><child link="link_2"/>
    <origin xyz="0 0 0.36" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.094395" upper="2.094395" velocity="1.7" effort="5.0"/>
  </joint>
  <link name="link_2">
    <inertial><origin xyz="0 0 0.1050"/><mass value="3.5"/>
      <inertia ixx="0.016559" ixy="0" ixz="0" iyy="0.016559" iyz="0" izz="0.007394"/></inertial>
    <visual><origin xyz="0 0 0.1050"/><geometry><cylinder radius="0.065" length="0.21"/></geometry></visual>
    <collision><origin xyz="0 0 0.1050"/><geometry><cylinder radius="0.065" length="0.21"/></geometry></collision>
  </link>
  <joint name="joint_3" type="revolute">
    <parent link="link_2"/><child link="link_3"/>
    <origin xyz="0 0 0.21" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.967060" upper="2.967060" velocity="1.75" effort="2.2"/>
  </joint>
  <link name="link_3">
    <inertial><origin xyz="0 0 0.1050"/><mass value="3.5"/>
      <inertia ixx="0.016012" ixy="0" ixz="0" iyy="0.016012" iyz="0" izz="0.006300"/></inertial>
    <visual><origin xyz="0 0 0.1050"/><geometry><cylinder radius="0.06" length="0.21"/></geometry></visual>
    <collision><origin xyz="0 0 0.1050"/><geometry><cylinder radius="0.06" length="0.21"/></geometry></collision>
  </link>
  <joint name="joint_4" type="revolute">
    <parent link="link_3"/><child link="link_4"/>
    <origin xyz="0 0 0.21" rpy="0 0 0"/><axis xyz="0 -1 0"/>
    <limit lower="-2.094395" upper="2.094395" velocity="2.25" effort="2.2"/>
  </joint>
  <link name="link_4">
    <inertial><origin xyz="0 0 0.1000"/><mass value="3.0"/>
      <inertia ixx="0.012700" ixy="0" ixz="0" iyy="0.012700" iyz="0" izz="0.005400"/></inertial>
    <visual><origin xyz="0 0 0.1000"/><geometry><cylinder radius="0.06" length="0.2"/></geometry></visual>
    <collision><origin xyz="0 0 0.1000"/><geometry><cylinder radius="0.06" length="0.2"/></geometry></collision>
  </link>
  <joint name="joint_5" type="revolute">
    <parent link="link_4"/><child link="link_5"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.967060" upper="2.967060" velocity="2.35" effort="1.0"/>
  </joint>
  <link name="link_5">
    <inertial><origin xyz="0 0 0.1000"/><mass value="2.5"/>
      <inertia ixx="0.010224" ixy="0" ixz="0" iyy="0.010224" iyz="0" izz="0.003781"/></inertial>
    <visual><origin xyz="0 0 0.1000"/><geometry><cylinder radius="0.055" length="0.2"/></geometry></visual>
    <collision><origin xyz="0 0 0.1000"/><geometry><cylinder radius="0.055" length="0.2"/></geometry></collision>
  </link>
  <joint name="joint_6" type="revolute">
    <parent link="link_5"/><child link="link_6"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.094395" upper="2.094395" velocity="3.1" effort="1.0"/>
  </joint>
  <link name="link_6">
    <inertial><origin xyz="0 0 0.0405"/><mass value="1.5"/>
      <inertia ixx="0.001758" ixy="0" ixz="0" iyy="0.001758" iyz="0" izz="0.001875"/></inertial>
    <visual><origin xyz="0 0 0.0405"/><geometry><cylinder radius="0.05" length="0.081"/></geometry></visual>
    <collision><origin xyz="0 0 0.0405"/><geometry><cylinder radius="0.05" length="0.081"/></geometry></collision>
  </link>
  <joint name="joint_7" type="revolute">
    <parent link="link_6"/><child link="link_7"/>
    <origin xyz="0 0 0.081" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.054326" upper="3.054326" velocity="3.1" effort="0.5"/>
  </joint>
  <link name="link_7">
    <inertial><origin xyz="0 0 0.0225"/><mass value="0.5"/>
      <inertia ixx="0.000337" ixy="0" ixz="0" iyy="0.000337" iyz="0" izz="0.000506"/></inertial>
    <visual><origin xyz="0 0 0.0225"/><geometry><cylinder radius="0.045" length="0.045"/></geometry></visual>
    <collision><origin xyz="0 0 0.0225"/><geometry><cylinder radius="0.045" length="0.045"/></geometry></collision>
  </link>
  <joint name="flange_joint" type="fixed"><parent link="link_7"/><child link="gripper"/><origin xyz="0 0 0.045"/></joint>
  <link name="gripper">
    <inertial><origin xyz="0 0 0.05"/><mass value="2.5"/>
      <inertia ixx="0.004" ixy="0" ixz="0" iyy="0.004" iyz="0" izz="0.003"/></inertial>
    <visual><origin xyz="0 0 0.025"/><geometry><box size="0.12 0.06 0.05"/></geometry></visual>
    <visual><origin xyz="0 0.035 0.09"/><geometry><box size="0.02 0.015 0.08"/></geometry></visual>
    <visual><origin xyz="0 -0.035 0.09"/><geometry><box size="0.02 0.015 0.08"/></geometry></visual>
    <collision><origin xyz="0 0 0.025"/><geometry><box size="0.12 0.06 0.05"/></geometry></collision>
  </link>
  <joint name="tool_joint" type="fixed"><parent link="gripper"/><child link="tool"/><origin xyz="0 0 0.12"/></joint>
  <link name="tool"/>
</robot>
