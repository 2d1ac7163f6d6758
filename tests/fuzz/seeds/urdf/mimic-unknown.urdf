<?xml version="1.0"?>
<!-- expect: mimics `nothere`, which does not exist -->
<robot name="bad">
  <link name="a"/><link name="b"/><link name="c"/>
  <joint name="j1" type="continuous"><parent link="a"/><child link="b"/></joint>
  <joint name="j2" type="continuous"><parent link="b"/><child link="c"/><mimic joint="nothere"/></joint>
</robot>
