<?xml version="1.0"?>
<!-- expect: 2 root links -->
<robot name="bad">
  <link name="a"/><link name="b"/><link name="c"/><link name="d"/>
  <joint name="j1" type="continuous"><parent link="a"/><child link="b"/></joint>
  <joint name="j2" type="continuous"><parent link="c"/><child link="d"/></joint>
</robot>
