# LEAP-like hand (reference/hands.md §1.3): a data-only example; add it with
#   python -m services.hands add services/hands/examples/leap/hand.urdf services/hands/examples/leap/spec.yaml
name: leap
description: LEAP-like 4-finger hand (16 DoF), data-only example for `adavlg hands add`.
base_link: palm_lower
frame_convention: 'Base frame ''palm_lower'' (as the LEAP URDF): fingers extend along +x, spread along
  y, palm face toward -z (fingers flex toward -z). approach_axis = -z.'
approach_axis: [0, 0, -1]
actuated_joints: ['0', '1', '2', '3', '4', '5', '6', '7', '8', '9', '10', '11', '12', '13', '14', '15']
couplings: []
surface_spacing_m: 0.008
grasp_types:
- name: Prismatic_2_Finger
  feix_id: 8
  description: Thumb tip against index tip.
  width_range_m: [0.02, 0.08]
  init_config: {'0': 0.0, '1': 0.6, '2': 0.4, '3': 0.4, '4': 0.0, '5': 0.0, '6': 0.0, '7': 0.0, '8': 0.0,
    '9': 0.0, '10': 0.0, '11': 0.0, '12': 0.3, '13': 0.0, '14': 0.3, '15': 0.3}
  constraints:
    fixed: ['0', '4', '5', '6', '7', '8', '9', '10', '11']
  contact_points:
    side_a: &id001
    - link: thumb_tip
      xyz_m: [0.0, 0.0, 0.0518]
      radius_m: 0.01
      normal: [1, 0, 0]
    side_b:
    - link: index_tip
      xyz_m: [0.038, 0.0, 0.0]
      radius_m: 0.01
      normal: [0.7, 0, -0.7]
  contact_links: [thumb_tip, thumb_proximal, index_middle, index_tip]
- name: Tripod
  feix_id: 14
  description: Thumb tip against index and middle tips.
  width_range_m: [0.02, 0.08]
  init_config: {'0': 0.0, '1': 0.6, '2': 0.4, '3': 0.4, '4': 0.0, '5': 0.6, '6': 0.4, '7': 0.4, '8': 0.0,
    '9': 0.0, '10': 0.0, '11': 0.0, '12': 0.3, '13': 0.0, '14': 0.3, '15': 0.3}
  constraints:
    fixed: ['0', '4', '8', '9', '10', '11']
  contact_points:
    side_a: *id001
    side_b:
    - link: index_tip
      xyz_m: [0.038, 0.0, 0.0]
      radius_m: 0.01
      normal: [0.7, 0, -0.7]
    - link: middle_tip
      xyz_m: [0.038, 0.0, 0.0]
      radius_m: 0.01
      normal: [0.7, 0, -0.7]
  contact_links: [thumb_tip, thumb_proximal, index_middle, index_tip, middle_middle, middle_tip]
