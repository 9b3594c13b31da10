<?xml version="1.0"?>
<!-- RACOON target: a 1 m cube bus with two 2 x 0.8 x 0.02 m solar panels on its +-y faces and a grapple
     fixture on its -x face. 200 kg in all (bus 180 kg, panels 10 kg each). The simulator treats it as
     one torque-free rigid body (inertia below, about the centre of mass at the bus centre); the panels
     and the bus are collision obstacles. The capture point frame sits on the fixture with its z axis
     pointing into the bus: at capture the servicer's tool frame coincides with it (thesis Fig. 5.13). -->
<robot name="racoon_target">
  <link name="target">
    <!-- bus 180*(1+1)/12 = 30 on each axis; each panel 10 kg at y = +-1.5 m:
         Ixx = 30 + 2*(10*(2^2+0.02^2)/12 + 10*1.5^2) = 81.667, Iyy = 30 + 2*10*(0.8^2+0.02^2)/12 = 31.067,
         Izz = 30 + 2*(10*(0.8^2+2^2)/12 + 10*1.5^2) = 82.733 -->
    <inertial><origin xyz="0 0 0"/><mass value="200.0"/>
      <inertia ixx="81.667" ixy="0" ixz="0" iyy="31.067" iyz="0" izz="82.733"/></inertial>
    <visual><geometry><box size="1.0 1.0 1.0"/></geometry></visual>
    <collision><geometry><box size="1.0 1.0 1.0"/></geometry></collision>
  </link>
  <joint name="panel_left_joint" type="fixed"><parent link="target"/><child link="panel_left"/><origin xyz="0 1.5 0"/></joint>
  <link name="panel_left">
    <visual><geometry><box size="0.8 2.0 0.02"/></geometry></visual>
    <collision><geometry><box size="0.8 2.0 0.02"/></geometry></collision>
  </link>
  <joint name="panel_right_joint" type="fixed"><parent link="target"/><child link="panel_right"/><origin xyz="0 -1.5 0"/></joint>
  <link name="panel_right">
    <visual><geometry><box size="0.8 2.0 0.02"/></geometry></visual>
    <collision><geometry><box size="0.8 2.0 0.02"/></geometry></collision>
  </link>
  <!-- grapple fixture: a 0.1 m post on the -x face; the capture point is at its tip -->
  <joint name="fixture_joint" type="fixed"><parent link="target"/><child link="fixture"/><origin xyz="-0.55 0 0" rpy="0 1.5707963267948966 0"/></joint>
  <link name="fixture">
    <visual><geometry><cylinder radius="0.02" length="0.1"/></geometry></visual>
  </link>
  <joint name="capture_point_joint" type="fixed"><parent link="target"/><child link="capture_point"/><origin xyz="-0.6 0 0" rpy="0 1.5707963267948966 0"/></joint>
  <link name="capture_point"/>
</robot>
