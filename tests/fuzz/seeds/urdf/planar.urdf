<?xml version="1.0"?>
<!-- expect: has type Planar -->
<robot name="bad">
  <link name="a"/><link name="b"/>
  <joint name="j1" type="planar"><parent link="a"/><child link="b"/></joint>
</robot>
