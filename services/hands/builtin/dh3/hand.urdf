<?xml version="1.0"?>
<!-- dh3: simplified model written by adavlg from the numbers in reference/hands.md; capsules along local z, boxes. -->
<robot name="dh3">
  <link name="base">
    <inertial><origin xyz="0 0 0.0415" rpy="0 0 0"/><mass value="0.3"/><inertia ixx="0.00074545" ixy="0" ixz="0" iyy="0.00072245" iyz="0" izz="0.00066145"/></inertial>
    <collision><origin xyz="0 0 0.0415" rpy="0 0 0"/><geometry><box size="0.113 0.117 0.127"/></geometry></collision>
    <visual><origin xyz="0 0 0.0415" rpy="0 0 0"/><geometry><box size="0.113 0.117 0.127"/></geometry></visual>
  </link>
  <link name="f1_knuckle">
    <inertial><origin xyz="0 0 0.00875" rpy="0 0 0"/><mass value="0.02"/><inertia ixx="1.31708e-06" ixy="0" ixz="0" iyy="1.31708e-06" iyz="0" izz="1.61333e-06"/></inertial>
    <collision><origin xyz="0 0 0.00875" rpy="0 0 0"/><geometry><box size="0.022 0.022 0.0175"/></geometry></collision>
    <visual><origin xyz="0 0 0.00875" rpy="0 0 0"/><geometry><box size="0.022 0.022 0.0175"/></geometry></visual>
  </link>
  <joint name="f1_base" type="revolute"><parent link="base"/><child link="f1_knuckle"/><origin xyz="-0.01615 0.0279726 0.105" rpy="0 0 2.0944"/><axis xyz="0 0 -1"/><limit lower="-1.08" upper="0.54" effort="10" velocity="2"/></joint>
  <link name="f1_prox">
    <inertial><origin xyz="0.022015 0 0.01648" rpy="0 0 0"/><mass value="0.03"/><inertia ixx="6.6327e-06" ixy="0" ixz="0" iyy="1.50017e-05" iyz="0" izz="9.649e-06"/></inertial>
    <collision><origin xyz="0.022015 0 0.01648" rpy="0 0.928204 0"/><geometry><capsule radius="0.008" length="0.055"/></geometry></collision>
    <visual><origin xyz="0.022015 0 0.01648" rpy="0 0.928204 0"/><geometry><capsule radius="0.008" length="0.055"/></geometry></visual>
  </link>
  <joint name="f1_joint" type="revolute"><parent link="f1_knuckle"/><child link="f1_prox"/><origin xyz="0 0 0.0175" rpy="0 0 0"/><axis xyz="0 -1 0"/><limit lower="0" upper="1.16" effort="10" velocity="2"/></joint>
  <link name="f1_tip">
    <inertial><origin xyz="-0.006 0 0.0265" rpy="0 0 0"/><mass value="0.02"/><inertia ixx="5.34833e-06" ixy="0" ixz="0" iyy="5.34833e-06" iyz="0" izz="1.33333e-06"/></inertial>
    <collision><origin xyz="-0.006 0 0.0265" rpy="0 -0 0"/><geometry><capsule radius="0.01" length="0.033"/></geometry></collision>
    <visual><origin xyz="-0.006 0 0.0265" rpy="0 -0 0"/><geometry><capsule radius="0.01" length="0.033"/></geometry></visual>
  </link>
  <joint name="f1_tip_joint" type="revolute"><parent link="f1_prox"/><child link="f1_tip"/><origin xyz="0.04403 0 0.03296" rpy="0 0 0"/><axis xyz="0 -1 0"/><limit lower="-1.16" upper="0" effort="10" velocity="2"/><mimic joint="f1_joint" multiplier="-1" offset="0"/></joint>
  <link name="f2_knuckle">
    <inertial><origin xyz="0 0 0.00875" rpy="0 0 0"/><mass value="0.02"/><inertia ixx="1.31708e-06" ixy="0" ixz="0" iyy="1.31708e-06" iyz="0" izz="1.61333e-06"/></inertial>
    <collision><origin xyz="0 0 0.00875" rpy="0 0 0"/><geometry><box size="0.022 0.022 0.0175"/></geometry></collision>
    <visual><origin xyz="0 0 0.00875" rpy="0 0 0"/><geometry><box size="0.022 0.022 0.0175"/></geometry></visual>
  </link>
  <joint name="f2_base" type="fixed"><parent link="base"/><child link="f2_knuckle"/><origin xyz="0.0323 0 0.105" rpy="0 0 0"/></joint>
  <link name="f2_prox">
    <inertial><origin xyz="0.022015 0 0.01648" rpy="0 0 0"/><mass value="0.03"/><inertia ixx="6.6327e-06" ixy="0" ixz="0" iyy="1.50017e-05" iyz="0" izz="9.649e-06"/></inertial>
    <collision><origin xyz="0.022015 0 0.01648" rpy="0 0.928204 0"/><geometry><capsule radius="0.008" length="0.055"/></geometry></collision>
    <visual><origin xyz="0.022015 0 0.01648" rpy="0 0.928204 0"/><geometry><capsule radius="0.008" length="0.055"/></geometry></visual>
  </link>
  <joint name="f2_joint" type="revolute"><parent link="f2_knuckle"/><child link="f2_prox"/><origin xyz="0 0 0.0175" rpy="0 0 0"/><axis xyz="0 -1 0"/><limit lower="0" upper="1.16" effort="10" velocity="2"/><mimic joint="f1_joint" multiplier="1" offset="0"/></joint>
  <link name="f2_tip">
    <inertial><origin xyz="-0.006 0 0.0265" rpy="0 0 0"/><mass value="0.02"/><inertia ixx="5.34833e-06" ixy="0" ixz="0" iyy="5.34833e-06" iyz="0" izz="1.33333e-06"/></inertial>
    <collision><origin xyz="-0.006 0 0.0265" rpy="0 -0 0"/><geometry><capsule radius="0.01" length="0.033"/></geometry></collision>
    <visual><origin xyz="-0.006 0 0.0265" rpy="0 -0 0"/><geometry><capsule radius="0.01" length="0.033"/></geometry></visual>
  </link>
  <joint name="f2_tip_joint" type="revolute"><parent link="f2_prox"/><child link="f2_tip"/><origin xyz="0.04403 0 0.03296" rpy="0 0 0"/><axis xyz="0 -1 0"/><limit lower="-1.16" upper="0" effort="10" velocity="2"/><mimic joint="f2_joint" multiplier="-1" offset="0"/></joint>
  <link name="f3_knuckle">
    <inertial><origin xyz="0 0 0.00875" rpy="0 0 0"/><mass value="0.02"/><inertia ixx="1.31708e-06" ixy="0" ixz="0" iyy="1.31708e-06" iyz="0" izz="1.61333e-06"/></inertial>
    <collision><origin xyz="0 0 0.00875" rpy="0 0 0"/><geometry><box size="0.022 0.022 0.0175"/></geometry></collision>
    <visual><origin xyz="0 0 0.00875" rpy="0 0 0"/><geometry><box size="0.022 0.022 0.0175"/></geometry></visual>
  </link>
  <joint name="f3_base" type="revolute"><parent link="base"/><child link="f3_knuckle"/><origin xyz="-0.01615 -0.0279726 0.105" rpy="0 0 4.18879"/><axis xyz="0 0 -1"/><limit lower="-0.54" upper="1.08" effort="10" velocity="2"/><mimic joint="f1_base" multiplier="-1" offset="0"/></joint>
  <link name="f3_prox">
    <inertial><origin xyz="0.022015 0 0.01648" rpy="0 0 0"/><mass value="0.03"/><inertia ixx="6.6327e-06" ixy="0" ixz="0" iyy="1.50017e-05" iyz="0" izz="9.649e-06"/></inertial>
    <collision><origin xyz="0.022015 0 0.01648" rpy="0 0.928204 0"/><geometry><capsule radius="0.008" length="0.055"/></geometry></collision>
    <visual><origin xyz="0.022015 0 0.01648" rpy="0 0.928204 0"/><geometry><capsule radius="0.008" length="0.055"/></geometry></visual>
  </link>
  <joint name="f3_joint" type="revolute"><parent link="f3_knuckle"/><child link="f3_prox"/><origin xyz="0 0 0.0175" rpy="0 0 0"/><axis xyz="0 -1 0"/><limit lower="0" upper="1.16" effort="10" velocity="2"/><mimic joint="f1_joint" multiplier="1" offset="0"/></joint>
  <link name="f3_tip">
    <inertial><origin xyz="-0.006 0 0.0265" rpy="0 0 0"/><mass value="0.02"/><inertia ixx="5.34833e-06" ixy="0" ixz="0" iyy="5.34833e-06" iyz="0" izz="1.33333e-06"/></inertial>
    <collision><origin xyz="-0.006 0 0.0265" rpy="0 -0 0"/><geometry><capsule radius="0.01" length="0.033"/></geometry></collision>
    <visual><origin xyz="-0.006 0 0.0265" rpy="0 -0 0"/><geometry><capsule radius="0.01" length="0.033"/></geometry></visual>
  </link>
  <joint name="f3_tip_joint" type="revolute"><parent link="f3_prox"/><child link="f3_tip"/><origin xyz="0.04403 0 0.03296" rpy="0 0 0"/><axis xyz="0 -1 0"/><limit lower="-1.16" upper="0" effort="10" velocity="2"/><mimic joint="f3_joint" multiplier="-1" offset="0"/></joint>
</robot>
