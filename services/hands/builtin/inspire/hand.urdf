<?xml version="1.0"?>
<!-- inspire: simplified model written by adavlg from the numbers in reference/hands.md; capsules along local z, boxes. -->
<robot name="inspire">
  <link name="hand_base_link">
    <inertial><origin xyz="0 -0.0535 0" rpy="0 0 0"/><mass value="0.35"/><inertia ixx="0.000874125" ixy="0" ixz="0" iyy="0.000282829" iyz="0" izz="0.000774229"/></inertial>
    <collision><origin xyz="0 -0.0125 0" rpy="-1.5708 -0 0"/><geometry><capsule radius="0.028" length="0.015"/></geometry></collision>
    <collision><origin xyz="0 -0.0775 0" rpy="0 0 0"/><geometry><box size="0.039 0.105 0.081"/></geometry></collision>
    <visual><origin xyz="0 -0.0125 0" rpy="-1.5708 -0 0"/><geometry><capsule radius="0.028" length="0.015"/></geometry></visual><visual><origin xyz="0 -0.0775 0" rpy="0 0 0"/><geometry><box size="0.039 0.105 0.081"/></geometry></visual>
  </link>
  <link name="index_proximal">
    <inertial><origin xyz="0 -0.01605 0" rpy="0 0 0"/><mass value="0.02"/><inertia ixx="3.10668e-06" ixy="0" ixz="0" iyy="8.53333e-07" iyz="0" izz="3.10668e-06"/></inertial>
    <collision><origin xyz="0 -0.01605 0" rpy="1.5708 -0 0"/><geometry><capsule radius="0.008" length="0.0241"/></geometry></collision>
    <visual><origin xyz="0 -0.01605 0" rpy="1.5708 -0 0"/><geometry><capsule radius="0.008" length="0.0241"/></geometry></visual>
  </link>
  <joint name="index_proximal_joint" type="revolute"><parent link="hand_base_link"/><child link="index_proximal"/><origin xyz="0 -0.137 -0.0323" rpy="0 0 0"/><axis xyz="0 0 -1"/><limit lower="0" upper="1.47" effort="10" velocity="2"/></joint>
  <link name="index_intermediate">
    <inertial><origin xyz="0 -0.01965 0" rpy="0 0 0"/><mass value="0.02"/><inertia ixx="4.81282e-06" ixy="0" ixz="0" iyy="8.53333e-07" iyz="0" izz="4.81282e-06"/></inertial>
    <collision><origin xyz="0 -0.01965 0" rpy="1.5708 -0 0"/><geometry><capsule radius="0.008" length="0.0353"/></geometry></collision>
    <visual><origin xyz="0 -0.01965 0" rpy="1.5708 -0 0"/><geometry><capsule radius="0.008" length="0.0353"/></geometry></visual>
  </link>
  <joint name="index_intermediate_joint" type="revolute"><parent link="index_proximal"/><child link="index_intermediate"/><origin xyz="0 -0.0321 0" rpy="0 0 0"/><axis xyz="0 0 -1"/><limit lower="-0.04545" upper="1.56" effort="10" velocity="2"/><mimic joint="index_proximal_joint" multiplier="1.06399" offset="-0.04545"/></joint>
  <link name="middle_proximal">
    <inertial><origin xyz="0 -0.01605 0" rpy="0 0 0"/><mass value="0.02"/><inertia ixx="3.10668e-06" ixy="0" ixz="0" iyy="8.53333e-07" iyz="0" izz="3.10668e-06"/></inertial>
    <collision><origin xyz="0 -0.01605 0" rpy="1.5708 -0 0"/><geometry><capsule radius="0.008" length="0.0241"/></geometry></collision>
    <visual><origin xyz="0 -0.01605 0" rpy="1.5708 -0 0"/><geometry><capsule radius="0.008" length="0.0241"/></geometry></visual>
  </link>
  <joint name="middle_proximal_joint" type="revolute"><parent link="hand_base_link"/><child link="middle_proximal"/><origin xyz="0 -0.137 -0.013" rpy="0 0 0"/><axis xyz="0 0 -1"/><limit lower="0" upper="1.47" effort="10" velocity="2"/></joint>
  <link name="middle_intermediate">
    <inertial><origin xyz="0 -0.02115 0" rpy="0 0 0"/><mass value="0.02"/><inertia ixx="5.34082e-06" ixy="0" ixz="0" iyy="8.53333e-07" iyz="0" izz="5.34082e-06"/></inertial>
    <collision><origin xyz="0 -0.02115 0" rpy="1.5708 -0 0"/><geometry><capsule radius="0.008" length="0.0383"/></geometry></collision>
    <visual><origin xyz="0 -0.02115 0" rpy="1.5708 -0 0"/><geometry><capsule radius="0.008" length="0.0383"/></geometry></visual>
  </link>
  <joint name="middle_intermediate_joint" type="revolute"><parent link="middle_proximal"/><child link="middle_intermediate"/><origin xyz="0 -0.0321 0" rpy="0 0 0"/><axis xyz="0 0 -1"/><limit lower="-0.04545" upper="1.56" effort="10" velocity="2"/><mimic joint="middle_proximal_joint" multiplier="1.06399" offset="-0.04545"/></joint>
  <link name="ring_proximal">
    <inertial><origin xyz="0 -0.01605 0" rpy="0 0 0"/><mass value="0.02"/><inertia ixx="3.10668e-06" ixy="0" ixz="0" iyy="8.53333e-07" iyz="0" izz="3.10668e-06"/></inertial>
    <collision><origin xyz="0 -0.01605 0" rpy="1.5708 -0 0"/><geometry><capsule radius="0.008" length="0.0241"/></geometry></collision>
    <visual><origin xyz="0 -0.01605 0" rpy="1.5708 -0 0"/><geometry><capsule radius="0.008" length="0.0241"/></geometry></visual>
  </link>
  <joint name="ring_proximal_joint" type="revolute"><parent link="hand_base_link"/><child link="ring_proximal"/><origin xyz="0 -0.137 0.0063" rpy="0 0 0"/><axis xyz="0 0 -1"/><limit lower="0" upper="1.47" effort="10" velocity="2"/></joint>
  <link name="ring_intermediate">
    <inertial><origin xyz="0 -0.01965 0" rpy="0 0 0"/><mass value="0.02"/><inertia ixx="4.81282e-06" ixy="0" ixz="0" iyy="8.53333e-07" iyz="0" izz="4.81282e-06"/></inertial>
    <collision><origin xyz="0 -0.01965 0" rpy="1.5708 -0 0"/><geometry><capsule radius="0.008" length="0.0353"/></geometry></collision>
    <visual><origin xyz="0 -0.01965 0" rpy="1.5708 -0 0"/><geometry><capsule radius="0.008" length="0.0353"/></geometry></visual>
  </link>
  <joint name="ring_intermediate_joint" type="revolute"><parent link="ring_proximal"/><child link="ring_intermediate"/><origin xyz="0 -0.0321 0" rpy="0 0 0"/><axis xyz="0 0 -1"/><limit lower="-0.04545" upper="1.56" effort="10" velocity="2"/><mimic joint="ring_proximal_joint" multiplier="1.06399" offset="-0.04545"/></joint>
  <link name="little_proximal">
    <inertial><origin xyz="0 -0.01605 0" rpy="0 0 0"/><mass value="0.02"/><inertia ixx="3.10668e-06" ixy="0" ixz="0" iyy="8.53333e-07" iyz="0" izz="3.10668e-06"/></inertial>
    <collision><origin xyz="0 -0.01605 0" rpy="1.5708 -0 0"/><geometry><capsule radius="0.008" length="0.0241"/></geometry></collision>
    <visual><origin xyz="0 -0.01605 0" rpy="1.5708 -0 0"/><geometry><capsule radius="0.008" length="0.0241"/></geometry></visual>
  </link>
  <joint name="little_proximal_joint" type="revolute"><parent link="hand_base_link"/><child link="little_proximal"/><origin xyz="0 -0.137 0.0255" rpy="0 0 0"/><axis xyz="0 0 -1"/><limit lower="0" upper="1.47" effort="10" velocity="2"/></joint>
  <link name="little_intermediate">
    <inertial><origin xyz="0 -0.01565 0" rpy="0 0 0"/><mass value="0.02"/><inertia ixx="3.55148e-06" ixy="0" ixz="0" iyy="8.53333e-07" iyz="0" izz="3.55148e-06"/></inertial>
    <collision><origin xyz="0 -0.01565 0" rpy="1.5708 -0 0"/><geometry><capsule radius="0.008" length="0.0273"/></geometry></collision>
    <visual><origin xyz="0 -0.01565 0" rpy="1.5708 -0 0"/><geometry><capsule radius="0.008" length="0.0273"/></geometry></visual>
  </link>
  <joint name="little_intermediate_joint" type="revolute"><parent link="little_proximal"/><child link="little_intermediate"/><origin xyz="0 -0.0321 0" rpy="0 0 0"/><axis xyz="0 0 -1"/><limit lower="-0.04545" upper="1.56" effort="10" velocity="2"/><mimic joint="little_proximal_joint" multiplier="1.06399" offset="-0.04545"/></joint>
  <link name="thumb_yaw_link">
    <inertial><origin xyz="0 -0.0042 -0.00727461" rpy="0 0 0"/><mass value="0.01"/><inertia ixx="1.46368e-06" ixy="0" ixz="0" iyy="1.15288e-06" iyz="0" izz="8.508e-07"/></inertial>
    <collision><origin xyz="0 -0.0042 -0.00727461" rpy="2.61799 -0 0"/><geometry><capsule radius="0.009" length="0.0168"/></geometry></collision>
    <visual><origin xyz="0 -0.0042 -0.00727461" rpy="2.61799 -0 0"/><geometry><capsule radius="0.009" length="0.0168"/></geometry></visual>
  </link>
  <joint name="thumb_proximal_yaw_joint" type="revolute"><parent link="hand_base_link"/><child link="thumb_yaw_link"/><origin xyz="-0.017 -0.0691 -0.0205" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="0" upper="1.308" effort="10" velocity="2"/></joint>
  <link name="thumb_proximal">
    <inertial><origin xyz="0 0 0.0255" rpy="0 0 0"/><mass value="0.02"/><inertia ixx="6.74167e-06" ixy="0" ixz="0" iyy="6.74167e-06" iyz="0" izz="1.08e-06"/></inertial>
    <collision><origin xyz="0 0 0.0255" rpy="0 -0 0"/><geometry><capsule radius="0.009" length="0.043"/></geometry></collision>
    <visual><origin xyz="0 0 0.0255" rpy="0 -0 0"/><geometry><capsule radius="0.009" length="0.043"/></geometry></visual>
  </link>
  <joint name="thumb_proximal_pitch_joint" type="revolute"><parent link="thumb_yaw_link"/><child link="thumb_proximal"/><origin xyz="0 -0.0084 -0.0145492" rpy="3.06634 -0.518662 -1.41987"/><axis xyz="0 1 0"/><limit lower="0" upper="0.6" effort="10" velocity="2"/></joint>
  <link name="thumb_intermediate">
    <inertial><origin xyz="0 0 0.011" rpy="0 0 0"/><mass value="0.01"/><inertia ixx="1.35e-06" ixy="0" ixz="0" iyy="1.35e-06" iyz="0" izz="5.4e-07"/></inertial>
    <collision><origin xyz="0 0 0.011" rpy="0 -0 0"/><geometry><capsule radius="0.009" length="0.018"/></geometry></collision>
    <visual><origin xyz="0 0 0.011" rpy="0 -0 0"/><geometry><capsule radius="0.009" length="0.018"/></geometry></visual>
  </link>
  <joint name="thumb_intermediate_joint" type="revolute"><parent link="thumb_proximal"/><child link="thumb_intermediate"/><origin xyz="0 0 0.056" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="0" upper="0.8" effort="10" velocity="2"/><mimic joint="thumb_proximal_pitch_joint" multiplier="1.334" offset="0"/></joint>
  <link name="thumb_distal">
    <inertial><origin xyz="0 0 0.00915" rpy="0 0 0"/><mass value="0.01"/><inertia ixx="1.13941e-06" ixy="0" ixz="0" iyy="1.13941e-06" iyz="0" izz="5.4e-07"/></inertial>
    <collision><origin xyz="0 0 0.00915" rpy="0 -0 0"/><geometry><capsule radius="0.009" length="0.0143"/></geometry></collision>
    <visual><origin xyz="0 0 0.00915" rpy="0 -0 0"/><geometry><capsule radius="0.009" length="0.0143"/></geometry></visual>
  </link>
  <joint name="thumb_distal_joint" type="revolute"><parent link="thumb_intermediate"/><child link="thumb_distal"/><origin xyz="0 0 0.0227" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="0" upper="0.4" effort="10" velocity="2"/><mimic joint="thumb_proximal_pitch_joint" multiplier="0.667" offset="0"/></joint>
</robot>
