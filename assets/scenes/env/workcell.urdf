<?xml version="1.0"?>
<!-- postgrasp example environment: a bench, a bin (cylinder) and the bookshelf mesh -->
<robot name="workcell">
  <link name="world"/>
  <link name="bench">
    <collision><origin xyz="0 0 0.2"/><geometry><box size="0.5 1.2 0.4"/></geometry></collision>
  </link>
  <link name="bin">
    <collision><origin xyz="0 0 0.15"/><geometry><cylinder radius="0.12" length="0.3"/></geometry></collision>
  </link>
  <link name="shelf">
    <collision><geometry><mesh filename="shelf.obj"/></geometry></collision>
  </link>
  <joint name="bench_joint" type="fixed"><parent link="world"/><child link="bench"/><origin xyz="0 -0.9 0"/></joint>
  <joint name="bin_joint" type="fixed"><parent link="world"/><child link="bin"/><origin xyz="-0.4 0.7 0"/></joint>
  <joint name="shelf_joint" type="fixed"><parent link="world"/><child link="shelf"/><origin xyz="0.85 0 0" rpy="0 0 0"/></joint>
</robot>
