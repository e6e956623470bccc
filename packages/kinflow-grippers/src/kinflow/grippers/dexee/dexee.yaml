# Shadow Robot DEX-EE: three identical 4-joint fingers on a column-shaped hand base, every joint driven
# by its own motor (no coupling). J0 abducts the finger sideways, J1..J3 flex it towards the hand axis.
# Frames, joint axes and limits follow MuJoCo Menagerie shadow_dexee (reference below, checked to < 2 mm).
name: dexee
version: 1.0.0
description: Shadow Robot DEX-EE (3 fingers x 4 revolute joints, fully actuated)
urdf: dexee.urdf
base_link: hand_base
dofs:  # finger by finger: F0 (alone, on +y), F1 (+x side), F2 (-x side); J0 abduct, J1..J3 flex
  - name: f0_j0
  - name: f0_j1
  - name: f0_j2
  - name: f0_j3
  - name: f1_j0
  - name: f1_j1
  - name: f1_j2
  - name: f1_j3
  - name: f2_j0
  - name: f2_j1
  - name: f2_j2
  - name: f2_j3
contacts:  # 6 per fingertip, on the tactile dome (capsule r 13.5 mm) facing +y of the distal link
  - {link: f0_distal, point: [0, 0.013, 0.012], normal: [0, 1, 0]}
  - {link: f0_distal, point: [0, 0.013, 0.021], normal: [0, 1, 0]}
  - {link: f0_distal, point: [0.00868, 0.00984, 0.021], normal: [0.64279, 0.76604, 0]}
  - {link: f0_distal, point: [-0.00868, 0.00984, 0.021], normal: [-0.64279, 0.76604, 0]}
  - {link: f0_distal, point: [0, 0.01056, 0.03424], normal: [0, 0.81915, 0.57358]}
  - {link: f0_distal, point: [0, 0.00521, 0.03874], normal: [0, 0.42262, 0.90631]}
  - {link: f1_distal, point: [0, 0.013, 0.012], normal: [0, 1, 0]}
  - {link: f1_distal, point: [0, 0.013, 0.021], normal: [0, 1, 0]}
  - {link: f1_distal, point: [0.00868, 0.00984, 0.021], normal: [0.64279, 0.76604, 0]}
  - {link: f1_distal, point: [-0.00868, 0.00984, 0.021], normal: [-0.64279, 0.76604, 0]}
  - {link: f1_distal, point: [0, 0.01056, 0.03424], normal: [0, 0.81915, 0.57358]}
  - {link: f1_distal, point: [0, 0.00521, 0.03874], normal: [0, 0.42262, 0.90631]}
  - {link: f2_distal, point: [0, 0.013, 0.012], normal: [0, 1, 0]}
  - {link: f2_distal, point: [0, 0.013, 0.021], normal: [0, 1, 0]}
  - {link: f2_distal, point: [0.00868, 0.00984, 0.021], normal: [0.64279, 0.76604, 0]}
  - {link: f2_distal, point: [-0.00868, 0.00984, 0.021], normal: [-0.64279, 0.76604, 0]}
  - {link: f2_distal, point: [0, 0.01056, 0.03424], normal: [0, 0.81915, 0.57358]}
  - {link: f2_distal, point: [0, 0.00521, 0.03874], normal: [0, 0.42262, 0.90631]}
motion:
  # open: fingers leaning out (about 33 deg past vertical), slightly curled; pads 9-14 cm apart
  open:   {f0_j0: 0.0, f0_j1: -1.1, f0_j2: 0.3, f0_j3: 0.2, f1_j0: 0.0, f1_j1: -1.1, f1_j2: 0.3, f1_j3: 0.2, f2_j0: 0.0, f2_j1: -1.1, f2_j2: 0.3, f2_j3: 0.2}
  # closed: a cage over the palm; proximal near vertical, middle and distal curled in until the
  # three tips meet near the hand axis (< 1 mm primitive overlap, none along the straight-line path)
  closed: {f0_j0: 0.0, f0_j1: -0.8, f0_j2: 1.2, f0_j3: 0.6, f1_j0: 0.0, f1_j1: -0.8, f1_j2: 1.2, f1_j3: 0.6, f2_j0: 0.0, f2_j1: -0.8, f2_j2: 1.2, f2_j3: 0.6}
  close_steps: 500
contact_guidance:  # 18 contact points around the object: the default 3 points within 1 cm almost always hold, so
  # ask for 10 within 5 mm and move faster (held-out scenes of the seed-11 recipe: 11.7 -> 32.2 % held)
  min_points: 10
  radius: 0.005
  step: 0.01
sim:  # per-joint gains are in actuators; these are the shared contact / joint parameters
  kp: 2.5
  kv: 0.02
  force_limit: 1.2
  friction: [1.0, 0.005, 0.0001]  # Menagerie fingertip pad (collision_soft)
  joint_damping: 0.009
  armature: 0.00008
actuators:  # one per joint: Menagerie PID kp / kd; force limit = the larger side of its asymmetric forcerange
  - {name: f0_a0, joints: {f0_j0: 1.0}, kp: 2.8, kv: 0.03, force_limit: 0.9}
  - {name: f0_a1, joints: {f0_j1: 1.0}, kp: 2.5, kv: 0.02, force_limit: 1.2}
  - {name: f0_a2, joints: {f0_j2: 1.0}, kp: 1.1, kv: 0.01, force_limit: 0.7}
  - {name: f0_a3, joints: {f0_j3: 1.0}, kp: 0.6, kv: 0.008, force_limit: 0.3}
  - {name: f1_a0, joints: {f1_j0: 1.0}, kp: 2.8, kv: 0.03, force_limit: 0.9}
  - {name: f1_a1, joints: {f1_j1: 1.0}, kp: 2.5, kv: 0.02, force_limit: 1.2}
  - {name: f1_a2, joints: {f1_j2: 1.0}, kp: 1.1, kv: 0.01, force_limit: 0.7}
  - {name: f1_a3, joints: {f1_j3: 1.0}, kp: 0.6, kv: 0.008, force_limit: 0.3}
  - {name: f2_a0, joints: {f2_j0: 1.0}, kp: 2.8, kv: 0.03, force_limit: 0.9}
  - {name: f2_a1, joints: {f2_j1: 1.0}, kp: 2.5, kv: 0.02, force_limit: 1.2}
  - {name: f2_a2, joints: {f2_j2: 1.0}, kp: 1.1, kv: 0.01, force_limit: 0.7}
  - {name: f2_a3, joints: {f2_j3: 1.0}, kp: 0.6, kv: 0.008, force_limit: 0.3}
reference:
  model: shadow_dexee/shadow_dexee.xml
  base_body: hand_base
  joints: {f0_j0: F0/J0, f0_j1: F0/J1, f0_j2: F0/J2, f0_j3: F0/J3, f1_j0: F1/J0, f1_j1: F1/J1, f1_j2: F1/J2, f1_j3: F1/J3, f2_j0: F2/J0, f2_j1: F2/J1, f2_j2: F2/J2, f2_j3: F2/J3}
  points:  # fingertip top, pad centre, mid-middle, mid-proximal, knuckle per finger
    - {link: f0_distal, body: F0/finger_distal, point: [0, -0.00625, 0.04], body_point: [0, -0.00625, 0.04]}
    - {link: f0_distal, body: F0/finger_distal, point: [0, 0.013, 0.021], body_point: [0, 0.013, 0.021]}
    - {link: f0_middle, body: F0/finger_middle, point: [0.01, -0.02, -0.015], body_point: [0.01, -0.02, -0.015]}
    - {link: f0_proximal, body: F0/finger_proximal, point: [0.01, -0.025, -0.018], body_point: [0.01, -0.025, -0.018]}
    - {link: f0_knuckle, body: F0/finger_knuckle, point: [0.02, -0.03, 0.01], body_point: [0.02, -0.03, 0.01]}
    - {link: f1_distal, body: F1/finger_distal, point: [0, -0.00625, 0.04], body_point: [0, -0.00625, 0.04]}
    - {link: f1_distal, body: F1/finger_distal, point: [0, 0.013, 0.021], body_point: [0, 0.013, 0.021]}
    - {link: f1_middle, body: F1/finger_middle, point: [0.01, -0.02, -0.015], body_point: [0.01, -0.02, -0.015]}
    - {link: f1_proximal, body: F1/finger_proximal, point: [0.01, -0.025, -0.018], body_point: [0.01, -0.025, -0.018]}
    - {link: f1_knuckle, body: F1/finger_knuckle, point: [0.02, -0.03, 0.01], body_point: [0.02, -0.03, 0.01]}
    - {link: f2_distal, body: F2/finger_distal, point: [0, -0.00625, 0.04], body_point: [0, -0.00625, 0.04]}
    - {link: f2_distal, body: F2/finger_distal, point: [0, 0.013, 0.021], body_point: [0, 0.013, 0.021]}
    - {link: f2_middle, body: F2/finger_middle, point: [0.01, -0.02, -0.015], body_point: [0.01, -0.02, -0.015]}
    - {link: f2_proximal, body: F2/finger_proximal, point: [0.01, -0.025, -0.018], body_point: [0.01, -0.025, -0.018]}
    - {link: f2_knuckle, body: F2/finger_knuckle, point: [0.02, -0.03, 0.01], body_point: [0.02, -0.03, 0.01]}
