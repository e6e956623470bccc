# LEAP hand, right: three fingers (index, middle, ring) of 4 DoF each and a 4-DoF thumb.
# Palm frame: +x towards the fingertips, +y from the ring to the index finger, -z is the palm side.
# Each finger: mcp flexes the whole finger towards -z, abd swings it sideways (LEAP's abduction axis
# sits after the flexion joint), pip and dip curl the two outer phalanges. Thumb: cmc swings the thumb
# out of the palm plane (opposition), axl turns it about its own long axis, mcp and ip curl it
# towards the fingers. Fingertip pads face -x of each *_distal link.
name: leap
version: 1.0.0
description: LEAP hand, right (3 fingers + thumb, 16 revolute DoF, 0.75 kg)
urdf: leap.urdf
base_link: palm
dofs:
  - name: index_mcp           # [-0.314, 2.23] rad
  - name: index_abd           # [-1.047, 1.047], + swings the finger towards -y (the ring side)
  - name: index_pip           # [-0.506, 1.885]
  - name: index_dip           # [-0.366, 2.042]
  - name: middle_mcp
  - name: middle_abd
  - name: middle_pip
  - name: middle_dip
  - name: ring_mcp
  - name: ring_abd
  - name: ring_pip
  - name: ring_dip
  - name: thumb_cmc           # [-0.349, 2.094]
  - name: thumb_axl           # [-0.349, 2.094]
  - name: thumb_mcp           # [-0.47, 2.443]
  - name: thumb_ip            # [-1.34, 1.88]
# Three points per fingertip on the pad capsule (radius 11 mm): the proximal and middle of its
# straight part (normal -x) and one on the rounded end, 40 degrees towards the tip.
contacts:
  - {link: index_distal, point: [-0.01125, -0.03060, 0.01451], normal: [-1, 0, 0]}
  - {link: index_distal, point: [-0.01125, -0.03480, 0.01451], normal: [-1, 0, 0]}
  - {link: index_distal, point: [-0.00868, -0.04607, 0.01451], normal: [-0.7660, -0.6428, 0]}
  - {link: middle_distal, point: [-0.01125, -0.03060, 0.01451], normal: [-1, 0, 0]}
  - {link: middle_distal, point: [-0.01125, -0.03480, 0.01451], normal: [-1, 0, 0]}
  - {link: middle_distal, point: [-0.00868, -0.04607, 0.01451], normal: [-0.7660, -0.6428, 0]}
  - {link: ring_distal, point: [-0.01125, -0.03060, 0.01451], normal: [-1, 0, 0]}
  - {link: ring_distal, point: [-0.01125, -0.03480, 0.01451], normal: [-1, 0, 0]}
  - {link: ring_distal, point: [-0.00868, -0.04607, 0.01451], normal: [-0.7660, -0.6428, 0]}
  - {link: thumb_distal, point: [-0.01127, -0.04253, -0.01449], normal: [-1, 0, 0]}
  - {link: thumb_distal, point: [-0.01127, -0.04681, -0.01449], normal: [-1, 0, 0]}
  - {link: thumb_distal, point: [-0.00869, -0.05817, -0.01449], normal: [-0.7660, -0.6428, 0]}
# Open: fingers nearly straight, thumb swung out below the palm facing them (a wide C).
# Closed: a power-grasp fist. With the hand empty, the thumb ends up about 1 cm inside the index and
# middle fingers; the simulator never collides a gripper with itself, so the target is reached.
# With an object in the hand, the servos stop at contact and squeeze.
motion:
  open:
    {index_mcp: 0.2, index_abd: 0.0, index_pip: 0.1, index_dip: 0.1,
     middle_mcp: 0.2, middle_abd: 0.0, middle_pip: 0.1, middle_dip: 0.1,
     ring_mcp: 0.2, ring_abd: 0.0, ring_pip: 0.1, ring_dip: 0.1,
     thumb_cmc: 1.3, thumb_axl: 0.0, thumb_mcp: 0.0, thumb_ip: 0.0}
  closed:
    {index_mcp: 1.3, index_abd: 0.0, index_pip: 1.1, index_dip: 0.9,
     middle_mcp: 1.3, middle_abd: 0.0, middle_pip: 1.1, middle_dip: 0.9,
     ring_mcp: 1.3, ring_abd: 0.0, ring_pip: 1.1, ring_dip: 0.9,
     thumb_cmc: 1.5, thumb_axl: 0.3, thumb_mcp: 0.9, thumb_ip: 0.8}
  close_steps: 1000
# Position servos as in the Menagerie model (kp 3 N m/rad, kv 0.01 N m s/rad, joint damping 0.03,
# no armature). Menagerie does not limit the torque; 0.95 N m is the Dynamixel XC330-M288-T stall
# torque. Friction: Menagerie's fingertip value.
sim:
  kp: 3.0
  kv: 0.01
  force_limit: 0.95
  friction: [0.5, 0.005, 0.0001]
  joint_damping: 0.03
  armature: 0.0
# Cross-check against MuJoCo Menagerie: every link frame here is the Menagerie body frame of the
# same link, so T_ref_base is the identity and each point has the same coordinates in both.
reference:
  model: leap_hand/right_hand.xml
  base_body: palm
  joints:
    index_mcp: if_mcp
    index_abd: if_rot
    index_pip: if_pip
    index_dip: if_dip
    middle_mcp: mf_mcp
    middle_abd: mf_rot
    middle_pip: mf_pip
    middle_dip: mf_dip
    ring_mcp: rf_mcp
    ring_abd: rf_rot
    ring_pip: rf_pip
    ring_dip: rf_dip
    thumb_cmc: th_cmc
    thumb_axl: th_axl
    thumb_mcp: th_mcp
    thumb_ip: th_ipl
  points:
    - {link: index_distal, body: if_ds, point: [-0.01125, -0.0348, 0.01451], body_point: [-0.01125, -0.0348, 0.01451]}
    - {link: middle_distal, body: mf_ds, point: [-0.01125, -0.0348, 0.01451], body_point: [-0.01125, -0.0348, 0.01451]}
    - {link: ring_distal, body: rf_ds, point: [-0.01125, -0.0348, 0.01451], body_point: [-0.01125, -0.0348, 0.01451]}
    - {link: thumb_distal, body: th_ds, point: [-0.01127, -0.04681, -0.01449], body_point: [-0.01127, -0.04681, -0.01449]}
    - {link: index_medial, body: if_md, point: [0.0075, -0.035, 0.015], body_point: [0.0075, -0.035, 0.015]}
    - {link: middle_medial, body: mf_md, point: [0.0075, -0.035, 0.015], body_point: [0.0075, -0.035, 0.015]}
    - {link: ring_medial, body: rf_md, point: [0.0075, -0.035, 0.015], body_point: [0.0075, -0.035, 0.015]}
    - {link: thumb_proximal, body: th_px, point: [-0.00425, 0.0105, -0.014], body_point: [-0.00425, 0.0105, -0.014]}
  tolerance: 0.002
