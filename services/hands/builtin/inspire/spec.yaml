# Inspire-RH56-like hand (reference/hands.md §1.4, §2.2). Actuators follow the real hand's order
# [little, ring, middle, index, thumb_bend, thumb_rot]. Generated once from a small script; plain data.
name: inspire
description: Inspire-RH56-like 5-finger hand, 12 joints (6 actuated, mimic couplings), 8 AnyDexGrasp types.
base_link: hand_base_link
frame_convention: 'Base frame ''hand_base_link'' (as the Inspire URDF): fingers extend along -y, spread
  along z (index at -z), palm face toward -x (fingers flex toward -x). approach_axis = -x (palm normal).
  bT_pcf maps the PCF (x = closing direction thumb -> fingers, z = approach) into the base frame.'
approach_axis: [-1, 0, 0]
actuated_joints: [little_proximal_joint, ring_proximal_joint, middle_proximal_joint, index_proximal_joint,
  thumb_proximal_pitch_joint, thumb_proximal_yaw_joint]
couplings:
- {follower: index_intermediate_joint, leader: index_proximal_joint, ratio: 1.06399, offset: -0.04545}
- {follower: middle_intermediate_joint, leader: middle_proximal_joint, ratio: 1.06399, offset: -0.04545}
- {follower: ring_intermediate_joint, leader: ring_proximal_joint, ratio: 1.06399, offset: -0.04545}
- {follower: little_intermediate_joint, leader: little_proximal_joint, ratio: 1.06399, offset: -0.04545}
- {follower: thumb_intermediate_joint, leader: thumb_proximal_pitch_joint, ratio: 1.334, offset: 0.0}
- {follower: thumb_distal_joint, leader: thumb_proximal_pitch_joint, ratio: 0.667, offset: 0.0}
surface_spacing_m: 0.006
grasp_types:
- name: Ring
  feix_id: 31
  description: Thumb against the index tip; other fingers open (ADG thumb_rot 87).
  width_range_m: [0.005, 0.065]
  open_config: {index_proximal_joint: 0.0, thumb_proximal_pitch_joint: 0.0}
  init_config: {index_proximal_joint: 0.5, middle_proximal_joint: 0.0, ring_proximal_joint: 0.0, little_proximal_joint: 0.0,
    thumb_proximal_yaw_joint: 1.1942, thumb_proximal_pitch_joint: 0.3}
  constraints:
    fixed: [middle_proximal_joint, ring_proximal_joint, little_proximal_joint, thumb_proximal_yaw_joint]
    equal: []
  contact_points:
    side_a: &id001
    - link: thumb_distal
      xyz_m: [0.0, 0.0, 0.0163]
      radius_m: 0.009
      normal: [1, 0, 0]
    side_b:
    - link: index_intermediate
      xyz_m: &id002 [0.0, -0.0373, 0.0]
      radius_m: 0.008
      normal: [-1, 0, 0]
  contact_links: [index_intermediate, index_proximal, thumb_distal, thumb_intermediate]
- name: Prismatic_2_Finger
  feix_id: 8
  description: 'Thumb against index and middle tips (ADG: middle+index active).'
  width_range_m: [0.005, 0.075]
  open_config: {index_proximal_joint: 0.0, middle_proximal_joint: 0.0, thumb_proximal_pitch_joint: 0.0}
  init_config: {index_proximal_joint: 0.5, middle_proximal_joint: 0.5, ring_proximal_joint: 0.0, little_proximal_joint: 0.0,
    thumb_proximal_yaw_joint: 1.308, thumb_proximal_pitch_joint: 0.3}
  constraints:
    fixed: [ring_proximal_joint, little_proximal_joint, thumb_proximal_yaw_joint]
    equal: []
  contact_points:
    side_a: *id001
    side_b:
    - link: index_intermediate
      xyz_m: *id002
      radius_m: 0.008
      normal: [-1, 0, 0]
    - link: middle_intermediate
      xyz_m: &id003 [0.0, -0.040299999999999996, 0.0]
      radius_m: 0.008
      normal: [-1, 0, 0]
  contact_links: [index_intermediate, index_proximal, middle_intermediate, middle_proximal, thumb_distal,
    thumb_intermediate]
- name: Prismatic_3_Finger
  feix_id: 7
  description: Thumb against index, middle and ring tips.
  width_range_m: [0.005, 0.075]
  open_config: {index_proximal_joint: 0.0, middle_proximal_joint: 0.0, ring_proximal_joint: 0.0, thumb_proximal_pitch_joint: 0.0}
  init_config: {index_proximal_joint: 0.5, middle_proximal_joint: 0.5, ring_proximal_joint: 0.5, little_proximal_joint: 0.0,
    thumb_proximal_yaw_joint: 1.308, thumb_proximal_pitch_joint: 0.3}
  constraints:
    fixed: [little_proximal_joint, thumb_proximal_yaw_joint]
    equal: []
  contact_points:
    side_a: *id001
    side_b:
    - link: index_intermediate
      xyz_m: *id002
      radius_m: 0.008
      normal: [-1, 0, 0]
    - link: middle_intermediate
      xyz_m: *id003
      radius_m: 0.008
      normal: [-1, 0, 0]
    - link: ring_intermediate
      xyz_m: &id004 [0.0, -0.0373, 0.0]
      radius_m: 0.008
      normal: [-1, 0, 0]
  contact_links: [index_intermediate, index_proximal, middle_intermediate, middle_proximal, ring_intermediate,
    ring_proximal, thumb_distal, thumb_intermediate]
- name: Large_Diameter
  feix_id: 1
  description: Thumb against all four fingers.
  width_range_m: [0.005, 0.065]
  open_config: {index_proximal_joint: 0.0, middle_proximal_joint: 0.0, ring_proximal_joint: 0.0, little_proximal_joint: 0.0,
    thumb_proximal_pitch_joint: 0.0}
  init_config: {index_proximal_joint: 0.5, middle_proximal_joint: 0.5, ring_proximal_joint: 0.5, little_proximal_joint: 0.5,
    thumb_proximal_yaw_joint: 1.308, thumb_proximal_pitch_joint: 0.3}
  constraints:
    fixed: [thumb_proximal_yaw_joint]
    equal: []
  contact_points:
    side_a: *id001
    side_b:
    - link: index_intermediate
      xyz_m: *id002
      radius_m: 0.008
      normal: [-1, 0, 0]
    - link: middle_intermediate
      xyz_m: *id003
      radius_m: 0.008
      normal: [-1, 0, 0]
    - link: ring_intermediate
      xyz_m: *id004
      radius_m: 0.008
      normal: [-1, 0, 0]
    - link: little_intermediate
      xyz_m: &id005 [0.0, -0.029299999999999996, 0.0]
      radius_m: 0.008
      normal: [-1, 0, 0]
  contact_links: [index_intermediate, index_proximal, little_intermediate, little_proximal, middle_intermediate,
    middle_proximal, ring_intermediate, ring_proximal, thumb_distal, thumb_intermediate]
- name: Medium_Wrap
  feix_id: 3
  description: All four fingers, thumb less rotated (ADG thumb_rot 450).
  width_range_m: [0.012, 0.035]
  open_config: {index_proximal_joint: 0.0, middle_proximal_joint: 0.0, ring_proximal_joint: 0.0, little_proximal_joint: 0.0,
    thumb_proximal_pitch_joint: 0.0}
  init_config: {index_proximal_joint: 0.5, middle_proximal_joint: 0.5, ring_proximal_joint: 0.5, little_proximal_joint: 0.5,
    thumb_proximal_yaw_joint: 0.7194, thumb_proximal_pitch_joint: 0.3}
  constraints:
    fixed: [thumb_proximal_yaw_joint]
    equal: []
  contact_points:
    side_a: *id001
    side_b:
    - link: index_intermediate
      xyz_m: *id002
      radius_m: 0.008
      normal: [-1, 0, 0]
    - link: middle_intermediate
      xyz_m: *id003
      radius_m: 0.008
      normal: [-1, 0, 0]
    - link: ring_intermediate
      xyz_m: *id004
      radius_m: 0.008
      normal: [-1, 0, 0]
    - link: little_intermediate
      xyz_m: *id005
      radius_m: 0.008
      normal: [-1, 0, 0]
  contact_links: [index_intermediate, index_proximal, little_intermediate, little_proximal, middle_intermediate,
    middle_proximal, ring_intermediate, ring_proximal, thumb_distal, thumb_intermediate]
- name: Tripod
  feix_id: 14
  description: Thumb, index and middle tips; ring and little curled; thumb rotation free (ADG 172-920).
  width_range_m: [0.025, 0.09]
  open_config: {index_proximal_joint: 0.0, middle_proximal_joint: 0.0, thumb_proximal_pitch_joint: 0.0}
  init_config: {index_proximal_joint: 0.5, middle_proximal_joint: 0.5, ring_proximal_joint: 1.47, little_proximal_joint: 1.47,
    thumb_proximal_yaw_joint: 1.083, thumb_proximal_pitch_joint: 0.3}
  constraints:
    fixed: [ring_proximal_joint, little_proximal_joint]
    equal: []
  contact_points:
    side_a: *id001
    side_b:
    - link: index_intermediate
      xyz_m: *id002
      radius_m: 0.008
      normal: [-1, 0, 0]
    - link: middle_intermediate
      xyz_m: *id003
      radius_m: 0.008
      normal: [-1, 0, 0]
  contact_links: [index_intermediate, index_proximal, middle_intermediate, middle_proximal, thumb_distal,
    thumb_intermediate]
- name: Sphere_3_Finger
  feix_id: 28
  description: Thumb against index and middle, ring half flexed (ADG 358), little curled.
  width_range_m: [0.025, 0.09]
  open_config: {index_proximal_joint: 0.0, middle_proximal_joint: 0.0, thumb_proximal_pitch_joint: 0.0}
  init_config: {index_proximal_joint: 0.5, middle_proximal_joint: 0.5, ring_proximal_joint: 0.94, little_proximal_joint: 1.47,
    thumb_proximal_yaw_joint: 1.308, thumb_proximal_pitch_joint: 0.3}
  constraints:
    fixed: [ring_proximal_joint, little_proximal_joint]
    equal: []
  contact_points:
    side_a: *id001
    side_b:
    - link: index_intermediate
      xyz_m: *id002
      radius_m: 0.008
      normal: [-1, 0, 0]
    - link: middle_intermediate
      xyz_m: *id003
      radius_m: 0.008
      normal: [-1, 0, 0]
  contact_links: [index_intermediate, index_proximal, middle_intermediate, middle_proximal, thumb_distal,
    thumb_intermediate]
- name: Distal_Type
  feix_id: 19
  description: Thumb against middle and ring; index and little open.
  width_range_m: [0.025, 0.09]
  open_config: {middle_proximal_joint: 0.0, ring_proximal_joint: 0.0, thumb_proximal_pitch_joint: 0.0}
  init_config: {index_proximal_joint: 0.0, middle_proximal_joint: 0.5, ring_proximal_joint: 0.5, little_proximal_joint: 0.0,
    thumb_proximal_yaw_joint: 1.308, thumb_proximal_pitch_joint: 0.3}
  constraints:
    fixed: [index_proximal_joint, little_proximal_joint, thumb_proximal_yaw_joint]
    equal: []
  contact_points:
    side_a: *id001
    side_b:
    - link: middle_intermediate
      xyz_m: *id003
      radius_m: 0.008
      normal: [-1, 0, 0]
    - link: ring_intermediate
      xyz_m: *id004
      radius_m: 0.008
      normal: [-1, 0, 0]
  contact_links: [middle_intermediate, middle_proximal, ring_intermediate, ring_proximal, thumb_distal,
    thumb_intermediate]
