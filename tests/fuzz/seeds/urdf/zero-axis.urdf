<?xml version="1.0"?>
<!-- expect: has no direction -->
<robot name="bad">
  <link name="a"/><link name="b"/>
  <joint name="j1" type="continuous"><parent link="a"/><child link="b"/><axis xyz="0 0 0"/></joint>
</robot>
