<?xml version="1.0"?>
<!-- Franka Emika Panda, written for postgrasp from Franka's published kinematics.
     Collision geometry: the maker's collision hulls, meshes/collision/*.stl, written by
     tools/panda_hulls.rs from the vertices of Franka's meshes/collision/*.stl (example-robot-data
     6.0.0, Apache-2.0; ../shared/reference/panda_link_surface_points.json), and the maker's finger
     boxes. Visual meshes are referenced but not needed. -->
<robot name="panda">
  <link name="panda_link0">
    <visual><geometry><mesh filename="package://franka_description/meshes/visual/link0.dae"/></geometry></visual>
    <collision><geometry><mesh filename="meshes/collision/link0.stl"/></geometry></collision>
  </link>
  <link name="panda_link1">
    <visual><geometry><mesh filename="package://franka_description/meshes/visual/link1.dae"/></geometry></visual>
    <collision><geometry><mesh filename="meshes/collision/link1.stl"/></geometry></collision>
  </link>
  <link name="panda_link2">
    <visual><geometry><mesh filename="package://franka_description/meshes/visual/link2.dae"/></geometry></visual>
    <collision><geometry><mesh filename="meshes/collision/link2.stl"/></geometry></collision>
  </link>
  <link name="panda_link3">
    <visual><geometry><mesh filename="package://franka_description/meshes/visual/link3.dae"/></geometry></visual>
    <collision><geometry><mesh filename="meshes/collision/link3.stl"/></geometry></collision>
  </link>
  <link name="panda_link4">
    <visual><geometry><mesh filename="package://franka_description/meshes/visual/link4.dae"/></geometry></visual>
    <collision><geometry><mesh filename="meshes/collision/link4.stl"/></geometry></collision>
  </link>
  <link name="panda_link5">
    <visual><geometry><mesh filename="package://franka_description/meshes/visual/link5.dae"/></geometry></visual>
    <collision><geometry><mesh filename="meshes/collision/link5.stl"/></geometry></collision>
  </link>
  <link name="panda_link6">
    <visual><geometry><mesh filename="package://franka_description/meshes/visual/link6.dae"/></geometry></visual>
    <collision><geometry><mesh filename="meshes/collision/link6.stl"/></geometry></collision>
  </link>
  <link name="panda_link7">
    <visual><geometry><mesh filename="package://franka_description/meshes/visual/link7.dae"/></geometry></visual>
    <collision><geometry><mesh filename="meshes/collision/link7.stl"/></geometry></collision>
  </link>
  <link name="panda_link8">
  </link>
  <link name="panda_hand">
    <visual><geometry><mesh filename="package://franka_description/meshes/visual/hand.dae"/></geometry></visual>
    <collision><geometry><mesh filename="meshes/collision/hand.stl"/></geometry></collision>
  </link>
  <link name="panda_hand_tcp">
  </link>
  <link name="panda_leftfinger">
    <visual><geometry><mesh filename="package://franka_description/meshes/visual/finger.dae"/></geometry></visual>
    <collision><origin xyz="0 18.5e-3 11e-3" rpy="0 0 0"/><geometry><box size="22e-3 15e-3 20e-3"/></geometry></collision>
    <collision><origin xyz="0 6.8e-3 2.2e-3" rpy="0 0 0"/><geometry><box size="22e-3 8.8e-3 3.8e-3"/></geometry></collision>
    <collision><origin xyz="0 15.9e-3 28.35e-3" rpy="0.5235987755982988 0 0"/><geometry><box size="17.5e-3 7e-3 23.5e-3"/></geometry></collision>
    <collision><origin xyz="0 7.58e-3 45.25e-3" rpy="0 0 0"/><geometry><box size="17.5e-3 15.2e-3 18.5e-3"/></geometry></collision>
  </link>
  <link name="panda_rightfinger">
    <visual><geometry><mesh filename="package://franka_description/meshes/visual/finger.dae"/></geometry></visual>
    <collision><origin xyz="0 -18.5e-3 11e-3" rpy="0 0 0"/><geometry><box size="22e-3 15e-3 20e-3"/></geometry></collision>
    <collision><origin xyz="0 -6.8e-3 2.2e-3" rpy="0 0 0"/><geometry><box size="22e-3 8.8e-3 3.8e-3"/></geometry></collision>
    <collision><origin xyz="0 -15.9e-3 28.35e-3" rpy="-0.5235987755982988 0 0"/><geometry><box size="17.5e-3 7e-3 23.5e-3"/></geometry></collision>
    <collision><origin xyz="0 -7.58e-3 45.25e-3" rpy="0 0 0"/><geometry><box size="17.5e-3 15.2e-3 18.5e-3"/></geometry></collision>
  </link>
  <joint name="panda_joint1" type="revolute">
    <origin xyz="0 0 0.333" rpy="0.0 0.0 0.0"/>
    <parent link="panda_link0"/>
    <child link="panda_link1"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" effort="87" velocity="2.175"/>
  </joint>
  <joint name="panda_joint2" type="revolute">
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0.0 0.0"/>
    <parent link="panda_link1"/>
    <child link="panda_link2"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.7628" upper="1.7628" effort="87" velocity="2.175"/>
  </joint>
  <joint name="panda_joint3" type="revolute">
    <origin xyz="0 -0.316 0" rpy="1.5707963267948966 0.0 0.0"/>
    <parent link="panda_link2"/>
    <child link="panda_link3"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" effort="87" velocity="2.175"/>
  </joint>
  <joint name="panda_joint4" type="revolute">
    <origin xyz="0.0825 0 0" rpy="1.5707963267948966 0.0 0.0"/>
    <parent link="panda_link3"/>
    <child link="panda_link4"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0718" upper="-0.0698" effort="87" velocity="2.175"/>
  </joint>
  <joint name="panda_joint5" type="revolute">
    <origin xyz="-0.0825 0.384 0" rpy="-1.5707963267948966 0.0 0.0"/>
    <parent link="panda_link4"/>
    <child link="panda_link5"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" effort="87" velocity="2.175"/>
  </joint>
  <joint name="panda_joint6" type="revolute">
    <origin xyz="0 0 0" rpy="1.5707963267948966 0.0 0.0"/>
    <parent link="panda_link5"/>
    <child link="panda_link6"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.0175" upper="3.7525" effort="87" velocity="2.175"/>
  </joint>
  <joint name="panda_joint7" type="revolute">
    <origin xyz="0.088 0 0" rpy="1.5707963267948966 0.0 0.0"/>
    <parent link="panda_link6"/>
    <child link="panda_link7"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" effort="87" velocity="2.175"/>
  </joint>
  <joint name="panda_joint8" type="fixed">
    <origin xyz="0 0 0.107" rpy="0.0 0.0 0.0"/>
    <parent link="panda_link7"/>
    <child link="panda_link8"/>
  </joint>
  <joint name="panda_hand_joint" type="fixed">
    <origin xyz="0 0 0" rpy="0.0 0.0 -0.7853981633974483"/>
    <parent link="panda_link8"/>
    <child link="panda_hand"/>
  </joint>
  <joint name="panda_hand_tcp_joint" type="fixed">
    <origin xyz="0 0 0.1034" rpy="0.0 0.0 0.0"/>
    <parent link="panda_hand"/>
    <child link="panda_hand_tcp"/>
  </joint>
  <joint name="panda_finger_joint1" type="prismatic">
    <origin xyz="0 0 0.0584" rpy="0.0 0.0 0.0"/>
    <parent link="panda_hand"/>
    <child link="panda_leftfinger"/>
    <axis xyz="0 1 0"/>
    <limit lower="0.0" upper="0.04" effort="87" velocity="0.2"/>
  </joint>
  <joint name="panda_finger_joint2" type="prismatic">
    <origin xyz="0 0 0.0584" rpy="0.0 0.0 0.0"/>
    <parent link="panda_hand"/>
    <child link="panda_rightfinger"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0.0" upper="0.04" effort="87" velocity="0.2"/>
    <mimic joint="panda_finger_joint1"/>
  </joint>
</robot>
