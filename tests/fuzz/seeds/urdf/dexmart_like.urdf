<?xml version="1.0"?>
<!-- A DEXMART-like hand for synhand (issue 6; Ficuciello et al. 2013, §2.1), written for synhand:
     not the DEXMART project's model. 15 actuated joints with the ranges of the paper's Eq. 1-2;
     each finger's distal joint follows its medial joint 1:1 (the passive tendon). Link lengths are
     human-like estimates (the paper gives none). Frames: base x distal, y radial (toward the thumb),
     z out of the palm's front. Flexion is positive toward the palm. CC0: see ../README.md. -->
<robot name="dexmart_like">
  <link name="palm">
    <collision>
      <origin xyz="0.0425 0 -0.012" rpy="0 0 0"/>
      <geometry><box size="0.085 0.075 0.024"/></geometry>
    </collision>
  </link>
  <!-- Thumb: the root frame points radially (+y); thumb_base swings the thumb out of the palm
       plane toward its front, thumb_abd (at the same root) tilts it toward the fingers, and
       thumb_medial / thumb_distal curl it in the same plane toward the index. -->
  <joint name="thumb_base" type="revolute">
    <parent link="palm"/>
    <child link="thumb_base_link"/>
    <origin xyz="0.030 0.035 0" rpy="0 0 1.570796"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0.000000" upper="1.570796" effort="1" velocity="3"/>
  </joint>
  <link name="thumb_base_link"/>
  <joint name="thumb_abd" type="revolute">
    <parent link="thumb_base_link"/>
    <child link="thumb_proximal_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="0.000000" upper="1.047198" effort="1" velocity="3"/>
  </joint>
  <link name="thumb_proximal_link">
    <collision>
      <origin xyz="0.0225 0 0" rpy="0 1.5707963 0"/>
      <geometry><cylinder radius="0.009" length="0.0450"/></geometry>
    </collision>
  </link>
  <joint name="thumb_medial" type="revolute">
    <parent link="thumb_proximal_link"/>
    <child link="thumb_medial_link"/>
    <origin xyz="0.045 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="0.000000" upper="1.570796" effort="1" velocity="3"/>
  </joint>
  <link name="thumb_medial_link">
    <collision>
      <origin xyz="0.0160 0 0" rpy="0 1.5707963 0"/>
      <geometry><cylinder radius="0.009" length="0.0320"/></geometry>
    </collision>
  </link>
  <joint name="thumb_distal" type="revolute">
    <parent link="thumb_medial_link"/>
    <child link="thumb_distal_link"/>
    <origin xyz="0.032 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="0.000000" upper="1.570796" effort="1" velocity="3"/>
    <mimic joint="thumb_medial" multiplier="1" offset="0"/>
  </joint>
  <link name="thumb_distal_link">
    <collision>
      <origin xyz="0.0130 0 0" rpy="0 1.5707963 0"/>
      <geometry><cylinder radius="0.009" length="0.0260"/></geometry>
    </collision>
  </link>
  <joint name="thumb_tip_joint" type="fixed">
    <parent link="thumb_distal_link"/>
    <child link="thumb_tip"/>
    <origin xyz="0.026 0 0" rpy="0 0 0"/>
  </joint>
  <link name="thumb_tip"/>
  <joint name="index_abd" type="revolute">
    <parent link="palm"/>
    <child link="index_abd_link"/>
    <origin xyz="0.085 0.027 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.261799" upper="0.261799" effort="1" velocity="3"/>
  </joint>
  <link name="index_abd_link">
  </link>
  <joint name="index_proximal" type="revolute">
    <parent link="index_abd_link"/>
    <child link="index_proximal_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0.000000" upper="1.570796" effort="1" velocity="3"/>
  </joint>
  <link name="index_proximal_link">
    <collision>
      <origin xyz="0.0225 0 0" rpy="0 1.5707963 0"/>
      <geometry><cylinder radius="0.009" length="0.0450"/></geometry>
    </collision>
  </link>
  <joint name="index_medial" type="revolute">
    <parent link="index_proximal_link"/>
    <child link="index_medial_link"/>
    <origin xyz="0.045 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0.000000" upper="1.919862" effort="1" velocity="3"/>
  </joint>
  <link name="index_medial_link">
    <collision>
      <origin xyz="0.0135 0 0" rpy="0 1.5707963 0"/>
      <geometry><cylinder radius="0.009" length="0.0270"/></geometry>
    </collision>
  </link>
  <joint name="index_distal" type="revolute">
    <parent link="index_medial_link"/>
    <child link="index_distal_link"/>
    <origin xyz="0.027 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0.000000" upper="1.919862" effort="1" velocity="3"/>
    <mimic joint="index_medial" multiplier="1" offset="0"/>
  </joint>
  <link name="index_distal_link">
    <collision>
      <origin xyz="0.0110 0 0" rpy="0 1.5707963 0"/>
      <geometry><cylinder radius="0.009" length="0.0220"/></geometry>
    </collision>
  </link>
  <joint name="index_tip_joint" type="fixed">
    <parent link="index_distal_link"/>
    <child link="index_tip"/>
    <origin xyz="0.022 0 0" rpy="0 0 0"/>
  </joint>
  <link name="index_tip">
  </link>
  <joint name="middle_abd" type="revolute">
    <parent link="palm"/>
    <child link="middle_abd_link"/>
    <origin xyz="0.085 0.009 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.261799" upper="0.261799" effort="1" velocity="3"/>
  </joint>
  <link name="middle_abd_link">
  </link>
  <joint name="middle_proximal" type="revolute">
    <parent link="middle_abd_link"/>
    <child link="middle_proximal_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0.000000" upper="1.570796" effort="1" velocity="3"/>
  </joint>
  <link name="middle_proximal_link">
    <collision>
      <origin xyz="0.0240 0 0" rpy="0 1.5707963 0"/>
      <geometry><cylinder radius="0.009" length="0.0480"/></geometry>
    </collision>
  </link>
  <joint name="middle_medial" type="revolute">
    <parent link="middle_proximal_link"/>
    <child link="middle_medial_link"/>
    <origin xyz="0.048 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0.000000" upper="1.919862" effort="1" velocity="3"/>
  </joint>
  <link name="middle_medial_link">
    <collision>
      <origin xyz="0.0150 0 0" rpy="0 1.5707963 0"/>
      <geometry><cylinder radius="0.009" length="0.0300"/></geometry>
    </collision>
  </link>
  <joint name="middle_distal" type="revolute">
    <parent link="middle_medial_link"/>
    <child link="middle_distal_link"/>
    <origin xyz="0.03 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0.000000" upper="1.919862" effort="1" velocity="3"/>
    <mimic joint="middle_medial" multiplier="1" offset="0"/>
  </joint>
  <link name="middle_distal_link">
    <collision>
      <origin xyz="0.0115 0 0" rpy="0 1.5707963 0"/>
      <geometry><cylinder radius="0.009" length="0.0230"/></geometry>
    </collision>
  </link>
  <joint name="middle_tip_joint" type="fixed">
    <parent link="middle_distal_link"/>
    <child link="middle_tip"/>
    <origin xyz="0.023 0 0" rpy="0 0 0"/>
  </joint>
  <link name="middle_tip">
  </link>
  <joint name="ring_abd" type="revolute">
    <parent link="palm"/>
    <child link="ring_abd_link"/>
    <origin xyz="0.085 -0.009 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.261799" upper="0.261799" effort="1" velocity="3"/>
  </joint>
  <link name="ring_abd_link">
  </link>
  <joint name="ring_proximal" type="revolute">
    <parent link="ring_abd_link"/>
    <child link="ring_proximal_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0.000000" upper="1.570796" effort="1" velocity="3"/>
  </joint>
  <link name="ring_proximal_link">
    <collision>
      <origin xyz="0.0225 0 0" rpy="0 1.5707963 0"/>
      <geometry><cylinder radius="0.009" length="0.0450"/></geometry>
    </collision>
  </link>
  <joint name="ring_medial" type="revolute">
    <parent link="ring_proximal_link"/>
    <child link="ring_medial_link"/>
    <origin xyz="0.045 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0.000000" upper="1.919862" effort="1" velocity="3"/>
  </joint>
  <link name="ring_medial_link">
    <collision>
      <origin xyz="0.0140 0 0" rpy="0 1.5707963 0"/>
      <geometry><cylinder radius="0.009" length="0.0280"/></geometry>
    </collision>
  </link>
  <joint name="ring_distal" type="revolute">
    <parent link="ring_medial_link"/>
    <child link="ring_distal_link"/>
    <origin xyz="0.028 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0.000000" upper="1.919862" effort="1" velocity="3"/>
    <mimic joint="ring_medial" multiplier="1" offset="0"/>
  </joint>
  <link name="ring_distal_link">
    <collision>
      <origin xyz="0.0110 0 0" rpy="0 1.5707963 0"/>
      <geometry><cylinder radius="0.009" length="0.0220"/></geometry>
    </collision>
  </link>
  <joint name="ring_tip_joint" type="fixed">
    <parent link="ring_distal_link"/>
    <child link="ring_tip"/>
    <origin xyz="0.022 0 0" rpy="0 0 0"/>
  </joint>
  <link name="ring_tip">
  </link>
  <joint name="little_abd" type="revolute">
    <parent link="palm"/>
    <child link="little_abd_link"/>
    <origin xyz="0.085 -0.027 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.261799" upper="0.261799" effort="1" velocity="3"/>
  </joint>
  <link name="little_abd_link">
  </link>
  <joint name="little_proximal" type="revolute">
    <parent link="little_abd_link"/>
    <child link="little_proximal_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0.000000" upper="1.570796" effort="1" velocity="3"/>
  </joint>
  <link name="little_proximal_link">
    <collision>
      <origin xyz="0.0185 0 0" rpy="0 1.5707963 0"/>
      <geometry><cylinder radius="0.009" length="0.0370"/></geometry>
    </collision>
  </link>
  <joint name="little_medial" type="revolute">
    <parent link="little_proximal_link"/>
    <child link="little_medial_link"/>
    <origin xyz="0.037 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0.000000" upper="1.919862" effort="1" velocity="3"/>
  </joint>
  <link name="little_medial_link">
    <collision>
      <origin xyz="0.0110 0 0" rpy="0 1.5707963 0"/>
      <geometry><cylinder radius="0.009" length="0.0220"/></geometry>
    </collision>
  </link>
  <joint name="little_distal" type="revolute">
    <parent link="little_medial_link"/>
    <child link="little_distal_link"/>
    <origin xyz="0.022 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0.000000" upper="1.919862" effort="1" velocity="3"/>
    <mimic joint="little_medial" multiplier="1" offset="0"/>
  </joint>
  <link name="little_distal_link">
    <collision>
      <origin xyz="0.0100 0 0" rpy="0 1.5707963 0"/>
      <geometry><cylinder radius="0.009" length="0.0200"/></geometry>
    </collision>
  </link>
  <joint name="little_tip_joint" type="fixed">
    <parent link="little_distal_link"/>
    <child link="little_tip"/>
    <origin xyz="0.02 0 0" rpy="0 0 0"/>
  </joint>
  <link name="little_tip">
  </link>
</robot>
