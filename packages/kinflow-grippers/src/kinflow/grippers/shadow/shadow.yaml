# Shadow Dexterous Hand (right, E3M5) without the wrist: 22 DoF, 18 actuators. The J1 and J2 joints
# of the first, middle, ring and little fingers are separate DoFs driven by one tendon (J0 = J1 + J2).
name: shadow
version: 1.0.0
description: Shadow Dexterous Hand, right (22 DoF, wrist removed; J1+J2 of FF/MF/RF/LF on one tendon actuator)
urdf: shadow.urdf
base_link: palm
dofs:
  - name: FFJ4    # first finger: abduction, then flexion of proximal, middle, distal
  - name: FFJ3
  - name: FFJ2
  - name: FFJ1
  - name: MFJ4
  - name: MFJ3
  - name: MFJ2
  - name: MFJ1
  - name: RFJ4
  - name: RFJ3
  - name: RFJ2
  - name: RFJ1
  - name: LFJ5    # little finger metacarpal (palm cupping)
  - name: LFJ4
  - name: LFJ3
  - name: LFJ2
  - name: LFJ1
  - name: THJ5    # thumb: base rotation, abduction, hub, middle, distal
  - name: THJ4
  - name: THJ3
  - name: THJ2
  - name: THJ1
contacts:
  - {link: ffdistal, point: [0.0, -0.0075, 0.021], normal: [0, -1, 0]}
  - {link: mfdistal, point: [0.0, -0.0075, 0.021], normal: [0, -1, 0]}
  - {link: rfdistal, point: [0.0, -0.0075, 0.021], normal: [0, -1, 0]}
  - {link: lfdistal, point: [0.0, -0.0075, 0.021], normal: [0, -1, 0]}
  - {link: thdistal, point: [0.0, -0.0095, 0.022], normal: [0, -1, 0]}
motion:
  open: {FFJ4: 0.0, FFJ3: 0.0, FFJ2: 0.0, FFJ1: 0.0, MFJ4: 0.0, MFJ3: 0.0, MFJ2: 0.0, MFJ1: 0.0,
         RFJ4: 0.0, RFJ3: 0.0, RFJ2: 0.0, RFJ1: 0.0, LFJ5: 0.0, LFJ4: 0.0, LFJ3: 0.0, LFJ2: 0.0, LFJ1: 0.0,
         THJ5: 0.0, THJ4: 0.8, THJ3: 0.0, THJ2: 0.0, THJ1: 0.0}
  closed: {FFJ4: 0.0, FFJ3: 1.4, FFJ2: 1.3, FFJ1: 1.3, MFJ4: 0.0, MFJ3: 1.4, MFJ2: 1.3, MFJ1: 1.3,
           RFJ4: 0.0, RFJ3: 1.4, RFJ2: 1.3, RFJ1: 1.3, LFJ5: 0.0, LFJ4: 0.0, LFJ3: 1.4, LFJ2: 1.3, LFJ1: 1.3,
           THJ5: 0.17, THJ4: 1.2, THJ3: 0.0, THJ2: 0.5, THJ1: 0.52}
  close_steps: 300
contact_guidance:  # as the DEX-EE's: the default (3 points within 1 cm of the five tips' segments) leaves
  # samples short of the object; the first Shadow model's held-out success 19.8 -> 38.5 % with these
  min_points: 10
  radius: 0.005
  step: 0.01
collision_guidance:  # its samples' fingers sink 1-2 cm into the object, which the default joint steps (3 of 0.02)
  # cannot undo: 10 of 0.1 on the joints (hand moved as by default) lift-test 225 grasps of 5,000 samples on
  # 10 held-out scenes, not 52; held 20 -> 98, success 38.5 -> 43.6 % (docs/results.md)
  step: 0.0005
  rot_step: 0.005
  joint_step: 0.1
  iters: 10
sim:
  kp: 1.0
  kv: 0.0
  force_limit: 1.0
  friction: [1.0, 0.005, 0.0001]
  joint_damping: 0.05
  armature: 0.0002
  frictionloss: 0.01  # Menagerie's finger joints
  links:  # the reference simulator's finger friction on every finger and thumb link (the palm keeps 1.0)
    "ff*": {friction: [2.5, 0.005, 0.0001]}
    "mf*": {friction: [2.5, 0.005, 0.0001]}
    "rf*": {friction: [2.5, 0.005, 0.0001]}
    "lf*": {friction: [2.5, 0.005, 0.0001]}
    "th*": {friction: [2.5, 0.005, 0.0001]}
actuators:    # gains and force ranges of the Menagerie model's position actuators
  - {name: FFJ4, joints: {FFJ4: 1}, kp: 1.0, force_limit: 1.0}
  - {name: FFJ3, joints: {FFJ3: 1}, kp: 1.0, force_limit: 1.0}
  - {name: FFJ0, joints: {FFJ1: 1, FFJ2: 1}, kp: 0.5, force_limit: 1.0}
  - {name: MFJ4, joints: {MFJ4: 1}, kp: 1.0, force_limit: 1.0}
  - {name: MFJ3, joints: {MFJ3: 1}, kp: 1.0, force_limit: 1.0}
  - {name: MFJ0, joints: {MFJ1: 1, MFJ2: 1}, kp: 0.5, force_limit: 1.0}
  - {name: RFJ4, joints: {RFJ4: 1}, kp: 1.0, force_limit: 1.0}
  - {name: RFJ3, joints: {RFJ3: 1}, kp: 1.0, force_limit: 1.0}
  - {name: RFJ0, joints: {RFJ1: 1, RFJ2: 1}, kp: 0.5, force_limit: 1.0}
  - {name: LFJ5, joints: {LFJ5: 1}, kp: 1.0, force_limit: 1.0}
  - {name: LFJ4, joints: {LFJ4: 1}, kp: 1.0, force_limit: 1.0}
  - {name: LFJ3, joints: {LFJ3: 1}, kp: 1.0, force_limit: 1.0}
  - {name: LFJ0, joints: {LFJ1: 1, LFJ2: 1}, kp: 0.5, force_limit: 1.0}
  - {name: THJ5, joints: {THJ5: 1}, kp: 0.4, force_limit: 3.0}
  - {name: THJ4, joints: {THJ4: 1}, kp: 1.0, force_limit: 2.0}
  - {name: THJ3, joints: {THJ3: 1}, kp: 0.5, force_limit: 1.0}
  - {name: THJ2, joints: {THJ2: 1}, kp: 1.5, force_limit: 1.0}
  - {name: THJ1, joints: {THJ1: 1}, kp: 1.0, force_limit: 1.0}
reference:
  model: shadow_hand/right_hand.xml
  base_body: rh_palm
  joints: {FFJ4: rh_FFJ4, FFJ3: rh_FFJ3, FFJ2: rh_FFJ2, FFJ1: rh_FFJ1,
           MFJ4: rh_MFJ4, MFJ3: rh_MFJ3, MFJ2: rh_MFJ2, MFJ1: rh_MFJ1,
           RFJ4: rh_RFJ4, RFJ3: rh_RFJ3, RFJ2: rh_RFJ2, RFJ1: rh_RFJ1,
           LFJ5: rh_LFJ5, LFJ4: rh_LFJ4, LFJ3: rh_LFJ3, LFJ2: rh_LFJ2, LFJ1: rh_LFJ1,
           THJ5: rh_THJ5, THJ4: rh_THJ4, THJ3: rh_THJ3, THJ2: rh_THJ2, THJ1: rh_THJ1}
  points:   # fingertip (distal tip) and mid-phalanx (middle) of every finger; frames coincide
    - {link: ffdistal, body: rh_ffdistal, point: [0, 0, 0.032], body_point: [0, 0, 0.032]}
    - {link: mfdistal, body: rh_mfdistal, point: [0, 0, 0.032], body_point: [0, 0, 0.032]}
    - {link: rfdistal, body: rh_rfdistal, point: [0, 0, 0.032], body_point: [0, 0, 0.032]}
    - {link: lfdistal, body: rh_lfdistal, point: [0, 0, 0.032], body_point: [0, 0, 0.032]}
    - {link: thdistal, body: rh_thdistal, point: [0, 0, 0.035], body_point: [0, 0, 0.035]}
    - {link: ffdistal, body: rh_ffdistal, point: [0, -0.0075, 0.021], body_point: [0, -0.0075, 0.021]}
    - {link: thdistal, body: rh_thdistal, point: [0, -0.0095, 0.022], body_point: [0, -0.0095, 0.022]}
    - {link: ffmiddle, body: rh_ffmiddle, point: [0, 0, 0.0125], body_point: [0, 0, 0.0125]}
    - {link: mfmiddle, body: rh_mfmiddle, point: [0, 0, 0.0125], body_point: [0, 0, 0.0125]}
    - {link: rfmiddle, body: rh_rfmiddle, point: [0, 0, 0.0125], body_point: [0, 0, 0.0125]}
    - {link: lfmiddle, body: rh_lfmiddle, point: [0, 0, 0.0125], body_point: [0, 0, 0.0125]}
    - {link: thmiddle, body: rh_thmiddle, point: [0, 0, 0.016], body_point: [0, 0, 0.016]}
    - {link: lfmetacarpal, body: rh_lfmetacarpal, point: [0, 0, 0.04], body_point: [0, 0, 0.04]}
