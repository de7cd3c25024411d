<?xml version="1.0"?>
<!-- Franka Emika Panda, written for postgrasp from Franka's published kinematics.
     Collision geometry: cylinders fitted by tools/fit_panda_collision.py to enclose the convex hull
     of each link's collision mesh. Visual meshes are referenced but not needed. -->
<robot name="panda">
  <link name="panda_link0">
    <visual><geometry><mesh filename="package://franka_description/meshes/visual/link0.dae"/></geometry></visual>
    <collision>
      <origin xyz="-0.07853 0 0.06" rpy="-0 1.5708 0"/>
      <geometry><cylinder radius="0.1037" length="0.1551"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0.06999" rpy="0 0 0"/>
      <geometry><cylinder radius="0.1033" length="0.1440"/></geometry>
    </collision>
  </link>
  <link name="panda_link1">
    <visual><geometry><mesh filename="package://franka_description/meshes/visual/link1.dae"/></geometry></visual>
    <collision>
      <origin xyz="0 0 -0.09831" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0771" length="0.1914"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 -0.05335 0" rpy="-1.5708 0 0"/>
      <geometry><cylinder radius="0.0620" length="0.1560"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 -0.04058 -0.05913" rpy="0.588003 0 0"/>
      <geometry><cylinder radius="0.0771" length="0.1449"/></geometry>
    </collision>
  </link>
  <link name="panda_link2">
    <visual><geometry><mesh filename="package://franka_description/meshes/visual/link2.dae"/></geometry></visual>
    <collision>
      <origin xyz="0 -0.10048 0" rpy="-1.5708 0 0"/>
      <geometry><cylinder radius="0.0776" length="0.1911"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0.05326" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0629" length="0.1565"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 -0.06027 0.03982" rpy="-0.982794 0 0"/>
      <geometry><cylinder radius="0.0775" length="0.1459"/></geometry>
    </collision>
  </link>
  <link name="panda_link3">
    <visual><geometry><mesh filename="package://franka_description/meshes/visual/link3.dae"/></geometry></visual>
    <collision>
      <origin xyz="0 0 -0.05422" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0706" length="0.1376"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.0825 0.03781 0" rpy="-1.5708 0 0"/>
      <geometry><cylinder radius="0.0713" length="0.1508"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.04092 0.0248 -0.04032" rpy="-0.558599 0.718546 -0.214598"/>
      <geometry><cylinder radius="0.0721" length="0.1224"/></geometry>
    </collision>
  </link>
  <link name="panda_link4">
    <visual><geometry><mesh filename="package://franka_description/meshes/visual/link4.dae"/></geometry></visual>
    <collision>
      <origin xyz="0 0 0.03788" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0750" length="0.1503"/></geometry>
    </collision>
    <collision>
      <origin xyz="-0.0825 0.03875 0" rpy="-1.5708 0 0"/>
      <geometry><cylinder radius="0.0765" length="0.1745"/></geometry>
    </collision>
    <collision>
      <origin xyz="-0.04052 0.03438 0.03053" rpy="-2.27942 -0.729956 1.38644"/>
      <geometry><cylinder radius="0.0772" length="0.1206"/></geometry>
    </collision>
  </link>
  <link name="panda_link5">
    <visual><geometry><mesh filename="package://franka_description/meshes/visual/link5.dae"/></geometry></visual>
    <collision>
      <origin xyz="0 0 -0.22365" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0866" length="0.0858"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0.03033 -0.11933" rpy="-0.463648 0 0"/>
      <geometry><cylinder radius="0.0870" length="0.2289"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0.06003 0" rpy="-1.5708 0 0"/>
      <geometry><cylinder radius="0.0718" length="0.1437"/></geometry>
    </collision>
  </link>
  <link name="panda_link6">
    <visual><geometry><mesh filename="package://franka_description/meshes/visual/link6.dae"/></geometry></visual>
    <collision>
      <origin xyz="0 0 0.01059" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0689" length="0.0954"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.088 0 0.00384" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0789" length="0.0997"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.05535 0.01887 0" rpy="-1.5708 1.24224 -1.24224"/>
      <geometry><cylinder radius="0.0687" length="0.1163"/></geometry>
    </collision>
  </link>
  <link name="panda_link7">
    <visual><geometry><mesh filename="package://franka_description/meshes/visual/link7.dae"/></geometry></visual>
    <collision>
      <origin xyz="0 0 0.07942" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0560" length="0.0588"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.035 0.035 0.07941" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0495" length="0.0588"/></geometry>
    </collision>
  </link>
  <link name="panda_link8">
  </link>
  <link name="panda_hand">
    <visual><geometry><mesh filename="package://franka_description/meshes/visual/hand.dae"/></geometry></visual>
    <collision>
      <origin xyz="0 -0.00178 0.02" rpy="-1.5708 0 0"/>
      <geometry><cylinder radius="0.0499" length="0.2084"/></geometry>
    </collision>
  </link>
  <link name="panda_hand_tcp">
  </link>
  <link name="panda_leftfinger">
    <visual><geometry><mesh filename="package://franka_description/meshes/visual/finger.dae"/></geometry></visual>
    <collision>
      <origin xyz="0 0.013 0.0274" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0190" length="0.0582"/></geometry>
    </collision>
  </link>
  <link name="panda_rightfinger">
    <visual><geometry><mesh filename="package://franka_description/meshes/visual/finger.dae"/></geometry></visual>
    <collision>
      <origin xyz="0 -0.013 0.0274" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0190" length="0.0582"/></geometry>
    </collision>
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
