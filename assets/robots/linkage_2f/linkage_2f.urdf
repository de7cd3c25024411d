<?xml version="1.0"?>
<!-- A 2F-85-like parallel-linkage gripper, written for postgrasp by tools/make_linkage_gripper.py (CC0-1.0). -->
<robot name="linkage_2f">
  <link name="gripper_base">
    <inertial><mass value="0.05"/><inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial>
    <collision><origin xyz="0.000000 0.000000 0.027500"/><geometry><box size="0.085000 0.075000 0.055000"/></geometry></collision>
  </link>
  <link name="gripper_tcp">
    <inertial><mass value="0.05"/><inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial>
  </link>
  <joint name="gripper_tcp_joint" type="fixed">
    <parent link="gripper_base"/><child link="gripper_tcp"/>
    <origin xyz="0 0 0.13" rpy="0 0 0"/>
  </joint>
  <link name="left_outer_knuckle">
    <inertial><mass value="0.05"/><inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial>
    <collision><origin xyz="0.000000 0.000000 0.028575"/><geometry><box size="0.010000 0.022000 0.057150"/></geometry></collision>
  </link>
  <link name="left_inner_knuckle">
    <inertial><mass value="0.05"/><inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial>
    <collision><origin xyz="0.000000 0.000000 0.028575"/><geometry><box size="0.010000 0.022000 0.057150"/></geometry></collision>
  </link>
  <link name="left_inner_finger">
    <inertial><mass value="0.05"/><inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial>
    <collision><origin xyz="-0.021492 0.000000 0.023000"/><geometry><box size="0.007000 0.022000 0.038000"/></geometry></collision>
    <collision><origin xyz="-0.008996 0.000000 0.000000"/><geometry><box size="0.017992 0.022000 0.012000"/></geometry></collision>
  </link>
  <joint name="finger_joint" type="revolute">
    <parent link="gripper_base"/><child link="left_outer_knuckle"/>
    <origin xyz="0.030600 0.000000 0.061000" rpy="0 0.701707392 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0" upper="0.8" effort="60" velocity="2"/>
  </joint>
  <joint name="left_inner_knuckle_joint" type="revolute">
    <parent link="gripper_base"/><child link="left_inner_knuckle"/>
    <origin xyz="0.012700 0.000000 0.069300" rpy="0 0.701707392 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0" upper="0.8" effort="60" velocity="2"/>
    <mimic joint="finger_joint" multiplier="1" offset="0"/>
  </joint>
  <joint name="left_inner_finger_joint" type="revolute">
    <parent link="left_outer_knuckle"/><child link="left_inner_finger"/>
    <origin xyz="0.000000 0.000000 0.057150" rpy="0 -0.701707392 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.8" upper="0" effort="60" velocity="2"/>
    <mimic joint="finger_joint" multiplier="-1" offset="0"/>
  </joint>
  <link name="right_outer_knuckle">
    <inertial><mass value="0.05"/><inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial>
    <collision><origin xyz="0.000000 0.000000 0.028575"/><geometry><box size="0.010000 0.022000 0.057150"/></geometry></collision>
  </link>
  <link name="right_inner_knuckle">
    <inertial><mass value="0.05"/><inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial>
    <collision><origin xyz="0.000000 0.000000 0.028575"/><geometry><box size="0.010000 0.022000 0.057150"/></geometry></collision>
  </link>
  <link name="right_inner_finger">
    <inertial><mass value="0.05"/><inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial>
    <collision><origin xyz="0.021492 0.000000 0.023000"/><geometry><box size="0.007000 0.022000 0.038000"/></geometry></collision>
    <collision><origin xyz="0.008996 0.000000 0.000000"/><geometry><box size="0.017992 0.022000 0.012000"/></geometry></collision>
  </link>
  <joint name="right_outer_knuckle_joint" type="revolute">
    <parent link="gripper_base"/><child link="right_outer_knuckle"/>
    <origin xyz="-0.030600 0.000000 0.061000" rpy="0 -0.701707392 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="0.8" effort="60" velocity="2"/>
    <mimic joint="finger_joint" multiplier="1" offset="0"/>
  </joint>
  <joint name="right_inner_knuckle_joint" type="revolute">
    <parent link="gripper_base"/><child link="right_inner_knuckle"/>
    <origin xyz="-0.012700 0.000000 0.069300" rpy="0 -0.701707392 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="0.8" effort="60" velocity="2"/>
    <mimic joint="finger_joint" multiplier="1" offset="0"/>
  </joint>
  <joint name="right_inner_finger_joint" type="revolute">
    <parent link="right_outer_knuckle"/><child link="right_inner_finger"/>
    <origin xyz="0.000000 0.000000 0.057150" rpy="0 0.701707392 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.8" upper="0" effort="60" velocity="2"/>
    <mimic joint="finger_joint" multiplier="-1" offset="0"/>
  </joint>
</robot>
