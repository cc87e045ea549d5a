# DH3-like 3-finger gripper (reference/hands.md §1.6). Finger bases on an r = 32.3 mm circle
# at z = 105 mm: f2 fixed at 0 deg, f1 at 120 deg and f3 at 240 deg rotate about z
# (f3_base = -f1_base). One 'position' actuator drives all finger_joints; the tip joints
# follow -finger_joint (parallelogram: tips stay vertical). Model written by adavlg.
name: dh3
description: DH3-like 3-finger adaptive gripper (2 actuators), 4 AnyDexGrasp poses.
base_link: base
frame_convention: >-
  Base frame 'base': +z = approach (fingers point up along +z), f2 at +x, f1 at 120 deg and
  f3 at 240 deg about z. bT_pcf maps the PCF (x = closing direction side A -> side B,
  z = approach) into 'base'.
approach_axis: [0, 0, 1]
actuated_joints: [f1_base, f1_joint]
couplings:
  - {follower: f3_base, leader: f1_base, ratio: -1.0}
  - {follower: f2_joint, leader: f1_joint, ratio: 1.0}
  - {follower: f3_joint, leader: f1_joint, ratio: 1.0}
  - {follower: f1_tip_joint, leader: f1_joint, ratio: -1.0}
  - {follower: f2_tip_joint, leader: f1_joint, ratio: -1.0}
  - {follower: f3_tip_joint, leader: f1_joint, ratio: -1.0}
surface_spacing_m: 0.006
grasp_types:
  - name: pose1
    feix_id: 7
    description: >-
      Rotation 0 (f1_base = -1.047): f1 and f3 close parallel toward f2, 2-vs-1
      (Prismatic 3 Finger, Feix 7).
    width_range_m: [0.0, 0.102]
    open_config: {f1_base: -1.047, f1_joint: 0.0}
    init_config: {f1_base: -1.047, f1_joint: 1.1}
    constraints: {fixed: [f1_base]}
    contact_points:
      side_a:
        - {link: f1_tip, xyz_m: [-0.006, 0.0, 0.030], radius_m: 0.010, normal: [-1, 0, 0]}
        - {link: f3_tip, xyz_m: [-0.006, 0.0, 0.030], radius_m: 0.010, normal: [-1, 0, 0]}
      side_b:
        - {link: f2_tip, xyz_m: [-0.006, 0.0, 0.030], radius_m: 0.010, normal: [-1, 0, 0]}
    contact_links: [f1_tip, f2_tip, f3_tip]
  - name: pose2
    feix_id: 14
    description: "Rotation 67 (f1_base = 0): 120 deg centric three-finger grasp (Tripod, Feix 14)."
    width_range_m: [0.021, 0.084]
    open_config: {f1_base: 0.0, f1_joint: 0.0}
    init_config: {f1_base: 0.0, f1_joint: 0.9}
    constraints: {fixed: [f1_base]}
    contact_points:
      side_a:
        - {link: f1_tip, xyz_m: [-0.006, 0.0, 0.030], radius_m: 0.010, normal: [-1, 0, 0]}
        - {link: f3_tip, xyz_m: [-0.006, 0.0, 0.030], radius_m: 0.010, normal: [-1, 0, 0]}
      side_b:
        - {link: f2_tip, xyz_m: [-0.006, 0.0, 0.030], radius_m: 0.010, normal: [-1, 0, 0]}
    contact_links: [f1_tip, f2_tip, f3_tip]
  - name: pose3
    feix_id: 8
    description: >-
      Rotation 100 (f1_base = +0.5236): f1 and f3 face each other (f3 -> f1 closing), f2
      closes perpendicular and stays clear (Prismatic 2 Finger, Feix 8).
    width_range_m: [0.002, 0.104]
    open_config: {f1_base: 0.5236, f1_joint: 0.0}
    init_config: {f1_base: 0.5236, f1_joint: 1.1}
    constraints: {fixed: [f1_base]}
    contact_points:
      side_a:
        - {link: f3_tip, xyz_m: [-0.006, 0.0, 0.030], radius_m: 0.010, normal: [-1, 0, 0]}
      side_b:
        - {link: f1_tip, xyz_m: [-0.006, 0.0, 0.030], radius_m: 0.010, normal: [-1, 0, 0]}
    contact_links: [f1_tip, f3_tip]
  - name: pose4
    feix_id: 27
    description: >-
      Rotation 100 with other contact facets: the sides of f1 and f3 (which face each other)
      against f2's pad (Quadpod-like small-object grasp, Feix 27).
    width_range_m: [0.016, 0.054]
    open_config: {f1_base: 0.5236, f1_joint: 0.0}
    init_config: {f1_base: 0.5236, f1_joint: 1.0}
    constraints: {fixed: [f1_base]}
    contact_points:
      side_a:
        - {link: f1_tip, xyz_m: [-0.006, 0.0, 0.030], radius_m: 0.010, normal: [0, -1, 0]}
        - {link: f3_tip, xyz_m: [-0.006, 0.0, 0.030], radius_m: 0.010, normal: [0, 1, 0]}
      side_b:
        - {link: f2_tip, xyz_m: [-0.006, 0.0, 0.030], radius_m: 0.010, normal: [-1, 0, 0]}
    contact_links: [f1_tip, f2_tip, f3_tip]
