<?xml version="1.0"?>
<!-- expect: is the child of two joints -->
<robot name="bad">
  <link name="a"/><link name="b"/><link name="c"/>
  <joint name="j1" type="continuous"><parent link="a"/><child link="b"/></joint>
  <joint name="j2" type="continuous"><parent link="c"/><child link="b"/></joint>
</robot>
