<?xml version="1.0"?>
<!-- allegro: simplified model written by adavlg from the numbers in reference/hands.md; capsules along local z, boxes. -->
<robot name="allegro">
  <link name="palm">
    <inertial><origin xyz="-0.0093 0 -0.0475" rpy="0 0 0"/><mass value="0.4154"/><inertia ixx="0.000754436" ixy="0" ixz="0" iyy="0.00037004" iyz="0" izz="0.000499645"/></inertial>
    <collision><origin xyz="-0.0093 0 -0.0475" rpy="0 0 0"/><geometry><box size="0.0408 0.113 0.095"/></geometry></collision>
    <visual><origin xyz="-0.0093 0 -0.0475" rpy="0 0 0"/><geometry><box size="0.0408 0.113 0.095"/></geometry></visual>
  </link>
  <link name="ff_link_0">
    <inertial><origin xyz="0 0 0.0082" rpy="0 0 0"/><mass value="0.0119"/><inertia ixx="1.01667e-06" ixy="0" ixz="0" iyy="6.47677e-07" iyz="0" izz="1.13091e-06"/></inertial>
    <collision><origin xyz="0 0 0.0082" rpy="0 0 0"/><geometry><box size="0.0196 0.0275 0.0164"/></geometry></collision>
    <visual><origin xyz="0 0 0.0082" rpy="0 0 0"/><geometry><box size="0.0196 0.0275 0.0164"/></geometry></visual>
  </link>
  <joint name="joint_0" type="revolute"><parent link="palm"/><child link="ff_link_0"/><origin xyz="0 0.0435 -0.00154" rpy="-0.0872665 0 0"/><axis xyz="0 0 1"/><limit lower="-0.47" upper="0.47" effort="10" velocity="2"/></joint>
  <link name="ff_link_1">
    <inertial><origin xyz="0 0 0.027" rpy="0 0 0"/><mass value="0.065"/><inertia ixx="2.29883e-05" ixy="0" ixz="0" iyy="2.29883e-05" iyz="0" izz="4.33333e-06"/></inertial>
    <collision><origin xyz="0 0 0.027" rpy="0 -0 0"/><geometry><capsule radius="0.01" length="0.042"/></geometry></collision>
    <visual><origin xyz="0 0 0.027" rpy="0 -0 0"/><geometry><capsule radius="0.01" length="0.042"/></geometry></visual>
  </link>
  <joint name="joint_1" type="revolute"><parent link="ff_link_0"/><child link="ff_link_1"/><origin xyz="0 0 0.0164" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-0.196" upper="1.61" effort="10" velocity="2"/></joint>
  <link name="ff_link_2">
    <inertial><origin xyz="0 0 0.0192" rpy="0 0 0"/><mass value="0.0355"/><inertia ixx="7.55251e-06" ixy="0" ixz="0" iyy="7.55251e-06" iyz="0" izz="2.36667e-06"/></inertial>
    <collision><origin xyz="0 0 0.0192" rpy="0 -0 0"/><geometry><capsule radius="0.01" length="0.0264"/></geometry></collision>
    <visual><origin xyz="0 0 0.0192" rpy="0 -0 0"/><geometry><capsule radius="0.01" length="0.0264"/></geometry></visual>
  </link>
  <joint name="joint_2" type="revolute"><parent link="ff_link_1"/><child link="ff_link_2"/><origin xyz="0 0 0.054" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-0.174" upper="1.709" effort="10" velocity="2"/></joint>
  <link name="ff_link_3">
    <inertial><origin xyz="0 0 0.01735" rpy="0 0 0"/><mass value="0.0264"/><inertia ixx="5.27844e-06" ixy="0" ixz="0" iyy="5.27844e-06" iyz="0" izz="2.5344e-06"/></inertial>
    <collision><origin xyz="0 0 0.01735" rpy="0 -0 0"/><geometry><capsule radius="0.012" length="0.0187"/></geometry></collision>
    <visual><origin xyz="0 0 0.01735" rpy="0 -0 0"/><geometry><capsule radius="0.012" length="0.0187"/></geometry></visual>
  </link>
  <joint name="joint_3" type="revolute"><parent link="ff_link_2"/><child link="ff_link_3"/><origin xyz="0 0 0.0384" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-0.227" upper="1.618" effort="10" velocity="2"/></joint>
  <link name="mf_link_0">
    <inertial><origin xyz="0 0 0.0082" rpy="0 0 0"/><mass value="0.0119"/><inertia ixx="1.01667e-06" ixy="0" ixz="0" iyy="6.47677e-07" iyz="0" izz="1.13091e-06"/></inertial>
    <collision><origin xyz="0 0 0.0082" rpy="0 0 0"/><geometry><box size="0.0196 0.0275 0.0164"/></geometry></collision>
    <visual><origin xyz="0 0 0.0082" rpy="0 0 0"/><geometry><box size="0.0196 0.0275 0.0164"/></geometry></visual>
  </link>
  <joint name="joint_4" type="revolute"><parent link="palm"/><child link="mf_link_0"/><origin xyz="0 0 0.0007" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-0.47" upper="0.47" effort="10" velocity="2"/></joint>
  <link name="mf_link_1">
    <inertial><origin xyz="0 0 0.027" rpy="0 0 0"/><mass value="0.065"/><inertia ixx="2.29883e-05" ixy="0" ixz="0" iyy="2.29883e-05" iyz="0" izz="4.33333e-06"/></inertial>
    <collision><origin xyz="0 0 0.027" rpy="0 -0 0"/><geometry><capsule radius="0.01" length="0.042"/></geometry></collision>
    <visual><origin xyz="0 0 0.027" rpy="0 -0 0"/><geometry><capsule radius="0.01" length="0.042"/></geometry></visual>
  </link>
  <joint name="joint_5" type="revolute"><parent link="mf_link_0"/><child link="mf_link_1"/><origin xyz="0 0 0.0164" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-0.196" upper="1.61" effort="10" velocity="2"/></joint>
  <link name="mf_link_2">
    <inertial><origin xyz="0 0 0.0192" rpy="0 0 0"/><mass value="0.0355"/><inertia ixx="7.55251e-06" ixy="0" ixz="0" iyy="7.55251e-06" iyz="0" izz="2.36667e-06"/></inertial>
    <collision><origin xyz="0 0 0.0192" rpy="0 -0 0"/><geometry><capsule radius="0.01" length="0.0264"/></geometry></collision>
    <visual><origin xyz="0 0 0.0192" rpy="0 -0 0"/><geometry><capsule radius="0.01" length="0.0264"/></geometry></visual>
  </link>
  <joint name="joint_6" type="revolute"><parent link="mf_link_1"/><child link="mf_link_2"/><origin xyz="0 0 0.054" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-0.174" upper="1.709" effort="10" velocity="2"/></joint>
  <link name="mf_link_3">
    <inertial><origin xyz="0 0 0.01735" rpy="0 0 0"/><mass value="0.0264"/><inertia ixx="5.27844e-06" ixy="0" ixz="0" iyy="5.27844e-06" iyz="0" izz="2.5344e-06"/></inertial>
    <collision><origin xyz="0 0 0.01735" rpy="0 -0 0"/><geometry><capsule radius="0.012" length="0.0187"/></geometry></collision>
    <visual><origin xyz="0 0 0.01735" rpy="0 -0 0"/><geometry><capsule radius="0.012" length="0.0187"/></geometry></visual>
  </link>
  <joint name="joint_7" type="revolute"><parent link="mf_link_2"/><child link="mf_link_3"/><origin xyz="0 0 0.0384" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-0.227" upper="1.618" effort="10" velocity="2"/></joint>
  <link name="rf_link_0">
    <inertial><origin xyz="0 0 0.0082" rpy="0 0 0"/><mass value="0.0119"/><inertia ixx="1.01667e-06" ixy="0" ixz="0" iyy="6.47677e-07" iyz="0" izz="1.13091e-06"/></inertial>
    <collision><origin xyz="0 0 0.0082" rpy="0 0 0"/><geometry><box size="0.0196 0.0275 0.0164"/></geometry></collision>
    <visual><origin xyz="0 0 0.0082" rpy="0 0 0"/><geometry><box size="0.0196 0.0275 0.0164"/></geometry></visual>
  </link>
  <joint name="joint_8" type="revolute"><parent link="palm"/><child link="rf_link_0"/><origin xyz="0 -0.0435 -0.00154" rpy="0.0872665 0 0"/><axis xyz="0 0 1"/><limit lower="-0.47" upper="0.47" effort="10" velocity="2"/></joint>
  <link name="rf_link_1">
    <inertial><origin xyz="0 0 0.027" rpy="0 0 0"/><mass value="0.065"/><inertia ixx="2.29883e-05" ixy="0" ixz="0" iyy="2.29883e-05" iyz="0" izz="4.33333e-06"/></inertial>
    <collision><origin xyz="0 0 0.027" rpy="0 -0 0"/><geometry><capsule radius="0.01" length="0.042"/></geometry></collision>
    <visual><origin xyz="0 0 0.027" rpy="0 -0 0"/><geometry><capsule radius="0.01" length="0.042"/></geometry></visual>
  </link>
  <joint name="joint_9" type="revolute"><parent link="rf_link_0"/><child link="rf_link_1"/><origin xyz="0 0 0.0164" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-0.196" upper="1.61" effort="10" velocity="2"/></joint>
  <link name="rf_link_2">
    <inertial><origin xyz="0 0 0.0192" rpy="0 0 0"/><mass value="0.0355"/><inertia ixx="7.55251e-06" ixy="0" ixz="0" iyy="7.55251e-06" iyz="0" izz="2.36667e-06"/></inertial>
    <collision><origin xyz="0 0 0.0192" rpy="0 -0 0"/><geometry><capsule radius="0.01" length="0.0264"/></geometry></collision>
    <visual><origin xyz="0 0 0.0192" rpy="0 -0 0"/><geometry><capsule radius="0.01" length="0.0264"/></geometry></visual>
  </link>
  <joint name="joint_10" type="revolute"><parent link="rf_link_1"/><child link="rf_link_2"/><origin xyz="0 0 0.054" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-0.174" upper="1.709" effort="10" velocity="2"/></joint>
  <link name="rf_link_3">
    <inertial><origin xyz="0 0 0.01735" rpy="0 0 0"/><mass value="0.0264"/><inertia ixx="5.27844e-06" ixy="0" ixz="0" iyy="5.27844e-06" iyz="0" izz="2.5344e-06"/></inertial>
    <collision><origin xyz="0 0 0.01735" rpy="0 -0 0"/><geometry><capsule radius="0.012" length="0.0187"/></geometry></collision>
    <visual><origin xyz="0 0 0.01735" rpy="0 -0 0"/><geometry><capsule radius="0.012" length="0.0187"/></geometry></visual>
  </link>
  <joint name="joint_11" type="revolute"><parent link="rf_link_2"/><child link="rf_link_3"/><origin xyz="0 0 0.0384" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-0.227" upper="1.618" effort="10" velocity="2"/></joint>
  <link name="th_link_0">
    <inertial><origin xyz="-0.01 0.003 0.014" rpy="0 0 0"/><mass value="0.0176"/><inertia ixx="2.1648e-06" ixy="0" ixz="0" iyy="2.1648e-06" iyz="0" izz="1.6896e-06"/></inertial>
    <collision><origin xyz="-0.01 0.003 0.014" rpy="0 0 0"/><geometry><box size="0.024 0.024 0.03"/></geometry></collision>
    <visual><origin xyz="-0.01 0.003 0.014" rpy="0 0 0"/><geometry><box size="0.024 0.024 0.03"/></geometry></visual>
  </link>
  <joint name="joint_12" type="revolute"><parent link="palm"/><child link="th_link_0"/><origin xyz="-0.0182 0.01933 -0.04599" rpy="0 -1.658 -1.571"/><axis xyz="-1 0 0"/><limit lower="0.263" upper="1.396" effort="10" velocity="2"/></joint>
  <link name="th_link_1">
    <inertial><origin xyz="0 0 0.00885" rpy="0 0 0"/><mass value="0.0119"/><inertia ixx="1.06063e-06" ixy="0" ixz="0" iyy="6.91638e-07" iyz="0" izz="1.13091e-06"/></inertial>
    <collision><origin xyz="0 0 0.00885" rpy="0 0 0"/><geometry><box size="0.0196 0.0275 0.0177"/></geometry></collision>
    <visual><origin xyz="0 0 0.00885" rpy="0 0 0"/><geometry><box size="0.0196 0.0275 0.0177"/></geometry></visual>
  </link>
  <joint name="joint_13" type="revolute"><parent link="th_link_0"/><child link="th_link_1"/><origin xyz="-0.027 0.005 0.0399" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-0.105" upper="1.163" effort="10" velocity="2"/></joint>
  <link name="th_link_2">
    <inertial><origin xyz="0 0 0.0257" rpy="0 0 0"/><mass value="0.038"/><inertia ixx="1.24398e-05" ixy="0" ixz="0" iyy="1.24398e-05" iyz="0" izz="2.53333e-06"/></inertial>
    <collision><origin xyz="0 0 0.0257" rpy="0 -0 0"/><geometry><capsule radius="0.01" length="0.0394"/></geometry></collision>
    <visual><origin xyz="0 0 0.0257" rpy="0 -0 0"/><geometry><capsule radius="0.01" length="0.0394"/></geometry></visual>
  </link>
  <joint name="joint_14" type="revolute"><parent link="th_link_1"/><child link="th_link_2"/><origin xyz="0 0 0.0177" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-0.189" upper="1.644" effort="10" velocity="2"/></joint>
  <link name="th_link_3">
    <inertial><origin xyz="0 0 0.02515" rpy="0 0 0"/><mass value="0.0388"/><inertia ixx="1.28521e-05" ixy="0" ixz="0" iyy="1.28521e-05" iyz="0" izz="3.7248e-06"/></inertial>
    <collision><origin xyz="0 0 0.02515" rpy="0 -0 0"/><geometry><capsule radius="0.012" length="0.0343"/></geometry></collision>
    <visual><origin xyz="0 0 0.02515" rpy="0 -0 0"/><geometry><capsule radius="0.012" length="0.0343"/></geometry></visual>
  </link>
  <joint name="joint_15" type="revolute"><parent link="th_link_2"/><child link="th_link_3"/><origin xyz="0 0 0.0514" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-0.162" upper="1.719" effort="10" velocity="2"/></joint>
</robot>
