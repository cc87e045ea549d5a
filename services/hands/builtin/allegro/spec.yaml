# Allegro-like hand (reference/hands.md §1.2, §2.2). Grasp types follow AnyDexGrasp with Feix
# names. Generated once from a small script; edit freely - it is plain data.
name: allegro
description: Allegro-v4-like 4-finger hand, 16 DoF (all actuated), 10 AnyDexGrasp types.
base_link: palm
frame_convention: 'Base frame ''palm'' (as the Allegro URDF): fingers extend along +z, spread along y
  (index at +y), palm normal +x (fingers flex toward +x). approach_axis = +x (palm normal) unless a type
  overrides it. bT_pcf maps the PCF (x = closing direction side A -> side B, z = approach) into ''palm''.'
approach_axis: [1, 0, 0]
actuated_joints: [joint_0, joint_1, joint_2, joint_3, joint_4, joint_5, joint_6, joint_7, joint_8, joint_9,
  joint_10, joint_11, joint_12, joint_13, joint_14, joint_15]
couplings: []
surface_spacing_m: 0.006
grasp_types:
- name: Large_Diameter
  feix_id: 1
  description: Thumb pad against index, middle and ring distal pads, fingers share one flexion.
  width_range_m: [0.05, 0.11]
  open_config: {}
  init_config: {joint_0: 0.0, joint_1: 0.6, joint_2: 0.5, joint_3: 0.5, joint_4: 0.0, joint_5: 0.6, joint_6: 0.5,
    joint_7: 0.5, joint_8: 0.0, joint_9: 0.6, joint_10: 0.5, joint_11: 0.5, joint_12: 1.396, joint_13: 0.4,
    joint_14: 0.6, joint_15: 0.5}
  constraints:
    fixed: [joint_0, joint_4, joint_8]
    equal:
    - joints: [joint_1, joint_5]
      coeffs: [1.0, -1.0]
      value: 0.0
    - joints: [joint_2, joint_6]
      coeffs: [1.0, -1.0]
      value: 0.0
    - joints: [joint_3, joint_7]
      coeffs: [1.0, -1.0]
      value: 0.0
    - joints: [joint_1, joint_9]
      coeffs: [1.0, -1.0]
      value: 0.0
    - joints: [joint_2, joint_10]
      coeffs: [1.0, -1.0]
      value: 0.0
    - joints: [joint_3, joint_11]
      coeffs: [1.0, -1.0]
      value: 0.0
  contact_points:
    side_a: &id003
    - link: th_link_3
      xyz_m: [0.0, 0.0, 0.0423]
      radius_m: 0.012
      normal: [1, 0, 0]
    side_b:
    - link: ff_link_3
      xyz_m: &id001 [0.0, 0.0, 0.0267]
      radius_m: 0.012
      normal: &id002 [1, 0, 0]
    - link: mf_link_3
      xyz_m: *id001
      radius_m: 0.012
      normal: *id002
    - link: rf_link_3
      xyz_m: *id001
      radius_m: 0.012
      normal: *id002
  contact_links: [ff_link_1, ff_link_2, ff_link_3, mf_link_1, mf_link_2, mf_link_3, rf_link_1, rf_link_2,
    rf_link_3, th_link_2, th_link_3]
- name: Small_Diameter
  feix_id: 2
  description: 'Tighter wrap: index, middle and ring distal pads with PIP/DIP held flexed, thumb opposing.'
  width_range_m: [0.04, 0.1]
  open_config: {}
  init_config: {joint_0: 0.0, joint_1: 0.3, joint_2: 0.9, joint_3: 0.6, joint_4: 0.0, joint_5: 0.3, joint_6: 0.9,
    joint_7: 0.6, joint_8: 0.0, joint_9: 0.3, joint_10: 0.9, joint_11: 0.6, joint_12: 1.396, joint_13: 0.4,
    joint_14: 0.6, joint_15: 0.5}
  constraints:
    fixed: [joint_0, joint_2, joint_3, joint_4, joint_6, joint_7, joint_8, joint_10, joint_11]
    equal:
    - joints: [joint_1, joint_5]
      coeffs: [1.0, -1.0]
      value: 0.0
    - joints: [joint_1, joint_9]
      coeffs: [1.0, -1.0]
      value: 0.0
  contact_points:
    side_a: *id003
    side_b:
    - link: ff_link_3
      xyz_m: *id001
      radius_m: 0.012
      normal: &id004 [1, 0, 0]
    - link: mf_link_3
      xyz_m: *id001
      radius_m: 0.012
      normal: *id004
    - link: rf_link_3
      xyz_m: *id001
      radius_m: 0.012
      normal: *id004
  contact_links: [ff_link_1, ff_link_2, ff_link_3, mf_link_1, mf_link_2, mf_link_3, rf_link_1, rf_link_2,
    rf_link_3, th_link_2, th_link_3]
- name: Ring
  feix_id: 31
  description: Thumb against the index distal pad, index PIP/DIP held flexed (hook); middle and ring straight.
  width_range_m: [0.02, 0.1]
  open_config: {}
  init_config: {joint_4: 0, joint_5: 0, joint_6: 0, joint_7: 0, joint_8: 0, joint_9: 0, joint_10: 0, joint_11: 0,
    joint_0: 0.0, joint_1: 0.3, joint_2: 0.9, joint_3: 0.6, joint_12: 1.396, joint_13: 0.4, joint_14: 0.6,
    joint_15: 0.5}
  constraints:
    fixed: [joint_4, joint_5, joint_6, joint_7, joint_8, joint_9, joint_10, joint_11, joint_0, joint_2,
      joint_3]
    equal: []
  contact_points:
    side_a: *id003
    side_b:
    - link: ff_link_3
      xyz_m: *id001
      radius_m: 0.012
      normal: [1, 0, 0]
  contact_links: [ff_link_1, ff_link_2, ff_link_3, th_link_2, th_link_3]
- name: Sphere_3_Finger
  feix_id: 28
  description: Thumb against index and middle distal pads; ring straight.
  width_range_m: [0.03, 0.1]
  open_config: {}
  init_config: {joint_8: 0, joint_9: 0, joint_10: 0, joint_11: 0, joint_0: 0.0, joint_1: 0.6, joint_2: 0.5,
    joint_3: 0.5, joint_4: 0.0, joint_5: 0.6, joint_6: 0.5, joint_7: 0.5, joint_12: 1.396, joint_13: 0.4,
    joint_14: 0.6, joint_15: 0.5}
  constraints:
    fixed: [joint_8, joint_9, joint_10, joint_11, joint_0, joint_4]
    equal:
    - joints: [joint_1, joint_5]
      coeffs: [1.0, -1.0]
      value: 0.0
    - joints: [joint_2, joint_6]
      coeffs: [1.0, -1.0]
      value: 0.0
    - joints: [joint_3, joint_7]
      coeffs: [1.0, -1.0]
      value: 0.0
  contact_points:
    side_a: *id003
    side_b:
    - link: ff_link_3
      xyz_m: *id001
      radius_m: 0.012
      normal: &id005 [1, 0, 0]
    - link: mf_link_3
      xyz_m: *id001
      radius_m: 0.012
      normal: *id005
  contact_links: [ff_link_1, ff_link_2, ff_link_3, mf_link_1, mf_link_2, mf_link_3, th_link_2, th_link_3]
- name: Distal_Type
  feix_id: 19
  description: Thumb against middle and ring distal pads; index straight (scissors-like).
  width_range_m: [0.025, 0.095]
  open_config: {}
  init_config: {joint_0: 0, joint_1: 0, joint_2: 0, joint_3: 0, joint_4: 0.0, joint_5: 0.6, joint_6: 0.5,
    joint_7: 0.5, joint_8: 0.0, joint_9: 0.6, joint_10: 0.5, joint_11: 0.5, joint_12: 1.396, joint_13: 0.4,
    joint_14: 0.6, joint_15: 0.5}
  constraints:
    fixed: [joint_0, joint_1, joint_2, joint_3, joint_4, joint_8]
    equal:
    - joints: [joint_5, joint_9]
      coeffs: [1.0, -1.0]
      value: 0.0
    - joints: [joint_6, joint_10]
      coeffs: [1.0, -1.0]
      value: 0.0
    - joints: [joint_7, joint_11]
      coeffs: [1.0, -1.0]
      value: 0.0
  contact_points:
    side_a: *id003
    side_b:
    - link: mf_link_3
      xyz_m: *id001
      radius_m: 0.012
      normal: &id006 [1, 0, 0]
    - link: rf_link_3
      xyz_m: *id001
      radius_m: 0.012
      normal: *id006
  contact_links: [mf_link_1, mf_link_2, mf_link_3, rf_link_1, rf_link_2, rf_link_3, th_link_2, th_link_3]
- name: Adduction_Grip
  feix_id: 23
  description: Object held between the sides of index and middle (abduction).
  width_range_m: [0.008, 0.06]
  open_config: {}
  init_config: {joint_8: 0, joint_9: 0, joint_10: 0, joint_11: 0, joint_0: 0.2, joint_1: 0.2, joint_2: 0.2,
    joint_3: 0.2, joint_4: -0.2, joint_5: 0.2, joint_6: 0.2, joint_7: 0.2, joint_12: 0.263, joint_13: 0.0,
    joint_14: 0.0, joint_15: 0.0}
  constraints:
    fixed: [joint_8, joint_9, joint_10, joint_11, joint_12, joint_13, joint_14, joint_15, joint_1, joint_2,
      joint_3, joint_5, joint_6, joint_7]
    equal:
    - joints: [joint_0, joint_4]
      coeffs: [1.0, 1.0]
      value: 0.0
  contact_points:
    side_a:
    - link: mf_link_3
      xyz_m: *id001
      radius_m: 0.012
      normal: [0, 1, 0]
    side_b:
    - link: ff_link_3
      xyz_m: *id001
      radius_m: 0.012
      normal: [0, -1, 0]
  contact_links: [ff_link_2, ff_link_3, mf_link_2, mf_link_3]
  approach_axis: [0, 0, 1]
- name: Writing_Tripod
  feix_id: 20
  description: Thumb tip against index and middle fingertips (tip normals); ring straight.
  width_range_m: [0.01, 0.12]
  open_config: {}
  init_config: {joint_8: 0, joint_9: 0, joint_10: 0, joint_11: 0, joint_0: 0.0, joint_1: 0.5, joint_2: 0.5,
    joint_3: 0.8, joint_4: 0.0, joint_5: 0.5, joint_6: 0.5, joint_7: 0.8, joint_12: 1.396, joint_13: 0.4,
    joint_14: 0.6, joint_15: 0.5}
  constraints:
    fixed: [joint_8, joint_9, joint_10, joint_11, joint_0, joint_4]
    equal:
    - joints: [joint_1, joint_5]
      coeffs: [1.0, -1.0]
      value: 0.0
    - joints: [joint_2, joint_6]
      coeffs: [1.0, -1.0]
      value: 0.0
    - joints: [joint_3, joint_7]
      coeffs: [1.0, -1.0]
      value: 0.0
  contact_points:
    side_a: *id003
    side_b:
    - link: ff_link_3
      xyz_m: *id001
      radius_m: 0.012
      normal: &id007 [0.7, 0, 0.7]
    - link: mf_link_3
      xyz_m: *id001
      radius_m: 0.012
      normal: *id007
  contact_links: [ff_link_1, ff_link_2, ff_link_3, mf_link_1, mf_link_2, mf_link_3, th_link_2, th_link_3]
- name: Tripod
  feix_id: 14
  description: 'Fingertip tripod: thumb, index and middle tips; ring straight.'
  width_range_m: [0.03, 0.12]
  open_config: {}
  init_config: {joint_8: 0, joint_9: 0, joint_10: 0, joint_11: 0, joint_0: 0.0, joint_1: 0.8, joint_2: 0.6,
    joint_3: 0.6, joint_4: 0.0, joint_5: 0.8, joint_6: 0.6, joint_7: 0.6, joint_12: 1.396, joint_13: 0.4,
    joint_14: 0.6, joint_15: 0.5}
  constraints:
    fixed: [joint_8, joint_9, joint_10, joint_11, joint_0, joint_4]
    equal:
    - joints: [joint_1, joint_5]
      coeffs: [1.0, -1.0]
      value: 0.0
    - joints: [joint_2, joint_6]
      coeffs: [1.0, -1.0]
      value: 0.0
    - joints: [joint_3, joint_7]
      coeffs: [1.0, -1.0]
      value: 0.0
  contact_points:
    side_a: *id003
    side_b:
    - link: ff_link_3
      xyz_m: *id001
      radius_m: 0.012
      normal: &id008 [0.7, 0, 0.7]
    - link: mf_link_3
      xyz_m: *id001
      radius_m: 0.012
      normal: *id008
  contact_links: [ff_link_1, ff_link_2, ff_link_3, mf_link_1, mf_link_2, mf_link_3, th_link_2, th_link_3]
- name: Lateral
  feix_id: 16
  description: Thumb pad pressing on the index middle phalanx (key grip), index DIP straight; others straight.
  width_range_m: [0.015, 0.1]
  open_config: {}
  init_config: {joint_4: 0, joint_5: 0, joint_6: 0, joint_7: 0, joint_8: 0, joint_9: 0, joint_10: 0, joint_11: 0,
    joint_0: 0.0, joint_1: 0.9, joint_2: 0.6, joint_3: 0.0, joint_12: 1.396, joint_13: 0.4, joint_14: 0.6,
    joint_15: 0.5}
  constraints:
    fixed: [joint_4, joint_5, joint_6, joint_7, joint_8, joint_9, joint_10, joint_11, joint_0, joint_3]
    equal: []
  contact_points:
    side_a: *id003
    side_b:
    - link: ff_link_2
      xyz_m: [0.0, 0.0, 0.022]
      radius_m: 0.01
      normal: [1, 0, 0]
  contact_links: [ff_link_1, ff_link_2, ff_link_3, th_link_2, th_link_3]
- name: Prismatic_2_Finger
  feix_id: 8
  description: Thumb tip against index tip; middle and ring straight.
  width_range_m: [0.002, 0.12]
  open_config: {}
  init_config: {joint_4: 0, joint_5: 0, joint_6: 0, joint_7: 0, joint_8: 0, joint_9: 0, joint_10: 0, joint_11: 0,
    joint_0: 0.0, joint_1: 0.6, joint_2: 0.5, joint_3: 0.5, joint_12: 1.396, joint_13: 0.4, joint_14: 0.6,
    joint_15: 0.5}
  constraints:
    fixed: [joint_4, joint_5, joint_6, joint_7, joint_8, joint_9, joint_10, joint_11, joint_0]
    equal: []
  contact_points:
    side_a: *id003
    side_b:
    - link: ff_link_3
      xyz_m: *id001
      radius_m: 0.012
      normal: [0.7, 0, 0.7]
  contact_links: [ff_link_1, ff_link_2, ff_link_3, th_link_2, th_link_3]
