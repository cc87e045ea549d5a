<?xml version="1.0"?>
<!-- leap: simplified model written by adavlg from the numbers in reference/hands.md; capsules along local z, boxes. -->
<robot name="leap">
  <link name="palm_lower">
    <inertial><origin xyz="-0.044 -0.0224 -0.02" rpy="0 0 0"/><mass value="0.237"/><inertia ixx="0.000327104" ixy="0" ixz="0" iyy="0.000248183" iyz="0" izz="0.000489879"/></inertial>
    <collision><origin xyz="-0.044 -0.0224 -0.02" rpy="0 0 0"/><geometry><box size="0.102 0.12 0.0465"/></geometry></collision>
    <visual><origin xyz="-0.044 -0.0224 -0.02" rpy="0 0 0"/><geometry><box size="0.102 0.12 0.0465"/></geometry></visual>
  </link>
  <link name="index_mcp">
    <inertial><origin xyz="0 0 5e-05" rpy="0 0 0"/><mass value="0.044"/><inertia ixx="3.5655e-06" ixy="0" ixz="0" iyy="3.5655e-06" iyz="0" izz="3.54933e-06"/></inertial>
    <collision><origin xyz="0 0 5e-05" rpy="0 -0 0"/><geometry><capsule radius="0.011" length="0.0001"/></geometry></collision>
    <visual><origin xyz="0 0 5e-05" rpy="0 -0 0"/><geometry><capsule radius="0.011" length="0.0001"/></geometry></visual>
  </link>
  <joint name="1" type="revolute"><parent link="palm_lower"/><child link="index_mcp"/><origin xyz="-0.007 0.023 -0.0187" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-0.314" upper="2.23" effort="10" velocity="2"/></joint>
  <link name="index_proximal">
    <inertial><origin xyz="0.0265 0 0" rpy="0 0 0"/><mass value="0.032"/><inertia ixx="2.13333e-06" ixy="0" ixz="0" iyy="9.73067e-06" iyz="0" izz="9.73067e-06"/></inertial>
    <collision><origin xyz="0.0265 0 0" rpy="0 1.5708 -0"/><geometry><capsule radius="0.01" length="0.037"/></geometry></collision>
    <visual><origin xyz="0.0265 0 0" rpy="0 1.5708 -0"/><geometry><capsule radius="0.01" length="0.037"/></geometry></visual>
  </link>
  <joint name="0" type="revolute"><parent link="index_mcp"/><child link="index_proximal"/><origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 -1"/><limit lower="-1.047" upper="1.047" effort="10" velocity="2"/></joint>
  <link name="index_middle">
    <inertial><origin xyz="0.018 0 0" rpy="0 0 0"/><mass value="0.037"/><inertia ixx="2.46667e-06" ixy="0" ixz="0" iyy="7.75767e-06" iyz="0" izz="7.75767e-06"/></inertial>
    <collision><origin xyz="0.018 0 0" rpy="0 1.5708 -0"/><geometry><capsule radius="0.01" length="0.026"/></geometry></collision>
    <visual><origin xyz="0.018 0 0" rpy="0 1.5708 -0"/><geometry><capsule radius="0.01" length="0.026"/></geometry></visual>
  </link>
  <joint name="2" type="revolute"><parent link="index_proximal"/><child link="index_middle"/><origin xyz="0.0531 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-0.506" upper="1.885" effort="10" velocity="2"/></joint>
  <link name="index_tip">
    <inertial><origin xyz="0.0215 0 0" rpy="0 0 0"/><mass value="0.016"/><inertia ixx="1.06667e-06" ixy="0" ixz="0" iyy="4.27867e-06" iyz="0" izz="4.27867e-06"/></inertial>
    <collision><origin xyz="0.0215 0 0" rpy="0 1.5708 -0"/><geometry><capsule radius="0.01" length="0.033"/></geometry></collision>
    <visual><origin xyz="0.0215 0 0" rpy="0 1.5708 -0"/><geometry><capsule radius="0.01" length="0.033"/></geometry></visual>
  </link>
  <joint name="3" type="revolute"><parent link="index_middle"/><child link="index_tip"/><origin xyz="0.0361 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-0.366" upper="2.042" effort="10" velocity="2"/></joint>
  <link name="middle_mcp">
    <inertial><origin xyz="0 0 5e-05" rpy="0 0 0"/><mass value="0.044"/><inertia ixx="3.5655e-06" ixy="0" ixz="0" iyy="3.5655e-06" iyz="0" izz="3.54933e-06"/></inertial>
    <collision><origin xyz="0 0 5e-05" rpy="0 -0 0"/><geometry><capsule radius="0.011" length="0.0001"/></geometry></collision>
    <visual><origin xyz="0 0 5e-05" rpy="0 -0 0"/><geometry><capsule radius="0.011" length="0.0001"/></geometry></visual>
  </link>
  <joint name="5" type="revolute"><parent link="palm_lower"/><child link="middle_mcp"/><origin xyz="-0.007 -0.0224 -0.0187" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-0.314" upper="2.23" effort="10" velocity="2"/></joint>
  <link name="middle_proximal">
    <inertial><origin xyz="0.0265 0 0" rpy="0 0 0"/><mass value="0.032"/><inertia ixx="2.13333e-06" ixy="0" ixz="0" iyy="9.73067e-06" iyz="0" izz="9.73067e-06"/></inertial>
    <collision><origin xyz="0.0265 0 0" rpy="0 1.5708 -0"/><geometry><capsule radius="0.01" length="0.037"/></geometry></collision>
    <visual><origin xyz="0.0265 0 0" rpy="0 1.5708 -0"/><geometry><capsule radius="0.01" length="0.037"/></geometry></visual>
  </link>
  <joint name="4" type="revolute"><parent link="middle_mcp"/><child link="middle_proximal"/><origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 -1"/><limit lower="-1.047" upper="1.047" effort="10" velocity="2"/></joint>
  <link name="middle_middle">
    <inertial><origin xyz="0.018 0 0" rpy="0 0 0"/><mass value="0.037"/><inertia ixx="2.46667e-06" ixy="0" ixz="0" iyy="7.75767e-06" iyz="0" izz="7.75767e-06"/></inertial>
    <collision><origin xyz="0.018 0 0" rpy="0 1.5708 -0"/><geometry><capsule radius="0.01" length="0.026"/></geometry></collision>
    <visual><origin xyz="0.018 0 0" rpy="0 1.5708 -0"/><geometry><capsule radius="0.01" length="0.026"/></geometry></visual>
  </link>
  <joint name="6" type="revolute"><parent link="middle_proximal"/><child link="middle_middle"/><origin xyz="0.0531 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-0.506" upper="1.885" effort="10" velocity="2"/></joint>
  <link name="middle_tip">
    <inertial><origin xyz="0.0215 0 0" rpy="0 0 0"/><mass value="0.016"/><inertia ixx="1.06667e-06" ixy="0" ixz="0" iyy="4.27867e-06" iyz="0" izz="4.27867e-06"/></inertial>
    <collision><origin xyz="0.0215 0 0" rpy="0 1.5708 -0"/><geometry><capsule radius="0.01" length="0.033"/></geometry></collision>
    <visual><origin xyz="0.0215 0 0" rpy="0 1.5708 -0"/><geometry><capsule radius="0.01" length="0.033"/></geometry></visual>
  </link>
  <joint name="7" type="revolute"><parent link="middle_middle"/><child link="middle_tip"/><origin xyz="0.0361 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-0.366" upper="2.042" effort="10" velocity="2"/></joint>
  <link name="ring_mcp">
    <inertial><origin xyz="0 0 5e-05" rpy="0 0 0"/><mass value="0.044"/><inertia ixx="3.5655e-06" ixy="0" ixz="0" iyy="3.5655e-06" iyz="0" izz="3.54933e-06"/></inertial>
    <collision><origin xyz="0 0 5e-05" rpy="0 -0 0"/><geometry><capsule radius="0.011" length="0.0001"/></geometry></collision>
    <visual><origin xyz="0 0 5e-05" rpy="0 -0 0"/><geometry><capsule radius="0.011" length="0.0001"/></geometry></visual>
  </link>
  <joint name="9" type="revolute"><parent link="palm_lower"/><child link="ring_mcp"/><origin xyz="-0.007 -0.0678 -0.0187" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-0.314" upper="2.23" effort="10" velocity="2"/></joint>
  <link name="ring_proximal">
    <inertial><origin xyz="0.0265 0 0" rpy="0 0 0"/><mass value="0.032"/><inertia ixx="2.13333e-06" ixy="0" ixz="0" iyy="9.73067e-06" iyz="0" izz="9.73067e-06"/></inertial>
    <collision><origin xyz="0.0265 0 0" rpy="0 1.5708 -0"/><geometry><capsule radius="0.01" length="0.037"/></geometry></collision>
    <visual><origin xyz="0.0265 0 0" rpy="0 1.5708 -0"/><geometry><capsule radius="0.01" length="0.037"/></geometry></visual>
  </link>
  <joint name="8" type="revolute"><parent link="ring_mcp"/><child link="ring_proximal"/><origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 -1"/><limit lower="-1.047" upper="1.047" effort="10" velocity="2"/></joint>
  <link name="ring_middle">
    <inertial><origin xyz="0.018 0 0" rpy="0 0 0"/><mass value="0.037"/><inertia ixx="2.46667e-06" ixy="0" ixz="0" iyy="7.75767e-06" iyz="0" izz="7.75767e-06"/></inertial>
    <collision><origin xyz="0.018 0 0" rpy="0 1.5708 -0"/><geometry><capsule radius="0.01" length="0.026"/></geometry></collision>
    <visual><origin xyz="0.018 0 0" rpy="0 1.5708 -0"/><geometry><capsule radius="0.01" length="0.026"/></geometry></visual>
  </link>
  <joint name="10" type="revolute"><parent link="ring_proximal"/><child link="ring_middle"/><origin xyz="0.0531 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-0.506" upper="1.885" effort="10" velocity="2"/></joint>
  <link name="ring_tip">
    <inertial><origin xyz="0.0215 0 0" rpy="0 0 0"/><mass value="0.016"/><inertia ixx="1.06667e-06" ixy="0" ixz="0" iyy="4.27867e-06" iyz="0" izz="4.27867e-06"/></inertial>
    <collision><origin xyz="0.0215 0 0" rpy="0 1.5708 -0"/><geometry><capsule radius="0.01" length="0.033"/></geometry></collision>
    <visual><origin xyz="0.0215 0 0" rpy="0 1.5708 -0"/><geometry><capsule radius="0.01" length="0.033"/></geometry></visual>
  </link>
  <joint name="11" type="revolute"><parent link="ring_middle"/><child link="ring_tip"/><origin xyz="0.0361 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-0.366" upper="2.042" effort="10" velocity="2"/></joint>
  <link name="thumb_base">
    <inertial><origin xyz="0 0 5e-05" rpy="0 0 0"/><mass value="0.014"/><inertia ixx="9.38012e-07" ixy="0" ixz="0" iyy="9.38012e-07" iyz="0" izz="9.33333e-07"/></inertial>
    <collision><origin xyz="0 0 5e-05" rpy="0 -0 0"/><geometry><capsule radius="0.01" length="0.0001"/></geometry></collision>
    <visual><origin xyz="0 0 5e-05" rpy="0 -0 0"/><geometry><capsule radius="0.01" length="0.0001"/></geometry></visual>
  </link>
  <joint name="12" type="revolute"><parent link="palm_lower"/><child link="thumb_base"/><origin xyz="-0.0693 -0.0012 -0.0216" rpy="3.14159 -0.523599 0"/><axis xyz="0 0 1"/><limit lower="-0.349" upper="2.094" effort="10" velocity="2"/></joint>
  <link name="thumb_pip">
    <inertial><origin xyz="0 0 0.00965" rpy="0 0 0"/><mass value="0.003"/><inertia ixx="4.86123e-07" ixy="0" ixz="0" iyy="4.86123e-07" iyz="0" izz="2e-07"/></inertial>
    <collision><origin xyz="0 0 0.00965" rpy="0 -0 0"/><geometry><capsule radius="0.01" length="0.0193"/></geometry></collision>
    <visual><origin xyz="0 0 0.00965" rpy="0 -0 0"/><geometry><capsule radius="0.01" length="0.0193"/></geometry></visual>
  </link>
  <joint name="13" type="revolute"><parent link="thumb_base"/><child link="thumb_pip"/><origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/><limit lower="-0.47" upper="2.443" effort="10" velocity="2"/></joint>
  <link name="thumb_dip">
    <inertial><origin xyz="0 0 0.01315" rpy="0 0 0"/><mass value="0.038"/><inertia ixx="5.91182e-06" ixy="0" ixz="0" iyy="5.91182e-06" iyz="0" izz="2.53333e-06"/></inertial>
    <collision><origin xyz="0 0 0.01315" rpy="0 -0 0"/><geometry><capsule radius="0.01" length="0.0183"/></geometry></collision>
    <visual><origin xyz="0 0 0.01315" rpy="0 -0 0"/><geometry><capsule radius="0.01" length="0.0183"/></geometry></visual>
  </link>
  <joint name="14" type="revolute"><parent link="thumb_pip"/><child link="thumb_dip"/><origin xyz="0 0 0.0193" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-1.2" upper="1.9" effort="10" velocity="2"/></joint>
  <link name="thumb_proximal">
    <inertial><origin xyz="0 0 0.0253" rpy="0 0 0"/><mass value="0.038"/><inertia ixx="1.36761e-05" ixy="0" ixz="0" iyy="1.36761e-05" iyz="0" izz="2.53333e-06"/></inertial>
    <collision><origin xyz="0 0 0.0253" rpy="0 -0 0"/><geometry><capsule radius="0.01" length="0.0426"/></geometry></collision>
    <visual><origin xyz="0 0 0.0253" rpy="0 -0 0"/><geometry><capsule radius="0.01" length="0.0426"/></geometry></visual>
  </link>
  <joint name="15" type="revolute"><parent link="thumb_dip"/><child link="thumb_proximal"/><origin xyz="0 0 0.0223" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-1.34" upper="1.88" effort="10" velocity="2"/></joint>
  <link name="thumb_tip">
    <inertial><origin xyz="0 0 0.0279" rpy="0 0 0"/><mass value="0.05"/><inertia ixx="2.08202e-05" ixy="0" ixz="0" iyy="2.08202e-05" iyz="0" izz="3.33333e-06"/></inertial>
    <collision><origin xyz="0 0 0.0279" rpy="0 -0 0"/><geometry><capsule radius="0.01" length="0.0478"/></geometry></collision>
    <visual><origin xyz="0 0 0.0279" rpy="0 -0 0"/><geometry><capsule radius="0.01" length="0.0478"/></geometry></visual>
  </link>
  <joint name="thumb_tip_fixed" type="fixed"><parent link="thumb_proximal"/><child link="thumb_tip"/><origin xyz="0 0 0.0466" rpy="0 0 0"/></joint>
</robot>
