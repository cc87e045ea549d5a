<?xml version="1.0"?>
<!-- parallel: simplified model written by adavlg from the numbers in reference/hands.md; capsules along local z, boxes. -->
<robot name="parallel">
  <link name="hand">
    <inertial><origin xyz="0 0 -0.002" rpy="0 0 0"/><mass value="0.73"/><inertia ixx="0.00325191" ixy="0" ixz="0" iyy="0.00103757" iyz="0" izz="0.00265233"/></inertial>
    <collision><origin xyz="0 0 -0.0155" rpy="0 -0 0"/><geometry><capsule radius="0.03" length="0.029"/></geometry></collision>
    <collision><origin xyz="0 0 0.028" rpy="0 0 0"/><geometry><box size="0.036 0.2 0.056"/></geometry></collision>
    <visual><origin xyz="0 0 -0.0155" rpy="0 -0 0"/><geometry><capsule radius="0.03" length="0.029"/></geometry></visual><visual><origin xyz="0 0 0.028" rpy="0 0 0"/><geometry><box size="0.036 0.2 0.056"/></geometry></visual>
  </link>
  <link name="finger_right">
    <inertial><origin xyz="0 0.0075 0.027" rpy="0 0 0"/><mass value="0.015"/><inertia ixx="3.92625e-06" ixy="0" ixz="0" iyy="4.25e-06" iyz="0" izz="8.8625e-07"/></inertial>
    <collision><origin xyz="0 0.0075 0.027" rpy="0 0 0"/><geometry><box size="0.022 0.015 0.054"/></geometry></collision>
    <visual><origin xyz="0 0.0075 0.027" rpy="0 0 0"/><geometry><box size="0.022 0.015 0.054"/></geometry></visual>
  </link>
  <link name="finger_left">
    <inertial><origin xyz="0 -0.0075 0.027" rpy="0 0 0"/><mass value="0.015"/><inertia ixx="3.92625e-06" ixy="0" ixz="0" iyy="4.25e-06" iyz="0" izz="8.8625e-07"/></inertial>
    <collision><origin xyz="0 -0.0075 0.027" rpy="0 0 0"/><geometry><box size="0.022 0.015 0.054"/></geometry></collision>
    <visual><origin xyz="0 -0.0075 0.027" rpy="0 0 0"/><geometry><box size="0.022 0.015 0.054"/></geometry></visual>
  </link>
  <joint name="finger_joint1" type="prismatic"><parent link="hand"/><child link="finger_right"/><origin xyz="0 0 0.0584" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="0" upper="0.04" effort="10" velocity="2"/></joint>
  <joint name="finger_joint2" type="prismatic"><parent link="hand"/><child link="finger_left"/><origin xyz="0 0 0.0584" rpy="0 0 0"/><axis xyz="0 -1 0"/><limit lower="0" upper="0.04" effort="10" velocity="2"/><mimic joint="finger_joint1" multiplier="1" offset="0"/></joint>
</robot>
