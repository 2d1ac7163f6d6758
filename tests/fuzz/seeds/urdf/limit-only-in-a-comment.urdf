<?xml version="1.0"?>
<!-- expect: joint `j1` (Revolute) has no <limit> -->
<!-- issue 20's reproducer: a text search found this commented-out limit and the joint got a
     frozen [0, 0] range -->
<robot name="comment">
  <link name="base"/>
  <link name="l1"/>
  <joint name="j1" type="revolute">
    <parent link="base"/>
    <child link="l1"/>
    <axis xyz="0 0 1"/>
    <!-- <limit lower="-1" upper="1" effort="1" velocity="1"/> -->
  </joint>
</robot>
