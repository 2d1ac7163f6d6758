<?xml version="1.0"?>
<!-- expect: joint `j1` (Revolute) has no <limit> -->
<robot name="bad">
  <link name="a"/><link name="b"/>
  <joint name="j1" type="revolute">
    <parent link="a"/><child link="b"/>
    <axis xyz="0 0 1"/>
  </joint>
</robot>
