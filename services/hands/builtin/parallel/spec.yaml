# Panda-like parallel jaw (reference/hands.md §1.7): two prismatic fingers along +-y, each
# [0, 0.04] m, finger_joint2 mimics finger_joint1 x1. Model written by adavlg.
name: parallel
description: Panda-like parallel-jaw gripper, 2 prismatic fingers, 0-80 mm aperture.
base_link: hand
frame_convention: >-
  Base frame 'hand': +z = approach (fingers extend along +z from the flange), fingers close
  along y (finger_right at +y); the jaw plane is y-z. TCP at z = 0.1034 m.
  bT_pcf maps the PCF (x = closing direction left->right finger, z = approach) into 'hand'.
approach_axis: [0, 0, 1]
actuated_joints: [finger_joint1]
couplings:
  - {follower: finger_joint2, leader: finger_joint1, ratio: 1.0, offset: 0.0}
surface_spacing_m: 0.006
grasp_types:
  - name: Prismatic_2_Finger
    feix_id: 8
    description: Two flat pads close on opposite faces (Feix 8, 'parallel').
    width_range_m: [0.0, 0.08]
    open_config: {finger_joint1: 0.04}
    init_config: {finger_joint1: 0.0}
    contact_points:
      side_a:
        - {link: finger_left, xyz_m: [0.0, 0.0, 0.045], normal: [0, 1, 0]}
      side_b:
        - {link: finger_right, xyz_m: [0.0, 0.0, 0.045], normal: [0, -1, 0]}
    contact_links: [finger_left, finger_right]
