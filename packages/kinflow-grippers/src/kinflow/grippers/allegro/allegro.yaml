# Wonik Robotics Allegro hand, right: four 4-joint fingers (index ff, middle mf, ring rf, thumb th), one
# motor per joint (no coupling). Frames, joint axes and limits follow MuJoCo Menagerie wonik_allegro
# right_hand (reference below, checked to < 2 mm); palm x points out of the palm face.
name: allegro
version: 1.0.0
description: Wonik Allegro hand, right (4 fingers x 4 revolute joints, fully actuated)
urdf: allegro.urdf
base_link: palm
dofs:  # finger by finger: index, middle, ring, thumb; j0 abduct (thumb: opposition), j1..j3 flex
  - name: ffj0
  - name: ffj1
  - name: ffj2
  - name: ffj3
  - name: mfj0
  - name: mfj1
  - name: mfj2
  - name: mfj3
  - name: rfj0
  - name: rfj1
  - name: rfj2
  - name: rfj3
  - name: thj0
  - name: thj1
  - name: thj2
  - name: thj3
contacts:  # 3 per fingertip on the rubber tip (capsule r 12 mm), pad facing +x of the tip link
  - {link: ff_tip, point: [0.012, 0, 0.0177], normal: [1, 0, 0]}
  - {link: ff_tip, point: [0.012, 0, 0.0252], normal: [1, 0, 0]}
  - {link: ff_tip, point: [0.00849, 0, 0.03519], normal: [0.70711, 0, 0.70711]}
  - {link: mf_tip, point: [0.012, 0, 0.0177], normal: [1, 0, 0]}
  - {link: mf_tip, point: [0.012, 0, 0.0252], normal: [1, 0, 0]}
  - {link: mf_tip, point: [0.00849, 0, 0.03519], normal: [0.70711, 0, 0.70711]}
  - {link: rf_tip, point: [0.012, 0, 0.0177], normal: [1, 0, 0]}
  - {link: rf_tip, point: [0.012, 0, 0.0252], normal: [1, 0, 0]}
  - {link: rf_tip, point: [0.00849, 0, 0.03519], normal: [0.70711, 0, 0.70711]}
  - {link: th_tip, point: [0.012, 0, 0.0333], normal: [1, 0, 0]}
  - {link: th_tip, point: [0.012, 0, 0.0408], normal: [1, 0, 0]}
  - {link: th_tip, point: [0.00849, 0, 0.05079], normal: [0.70711, 0, 0.70711]}
motion:
  # open: fingers almost straight, thumb rotated into opposition and pointing out of the palm face
  open:   {ffj0: 0, ffj1: 0.1, ffj2: 0.1, ffj3: 0.1, mfj0: 0, mfj1: 0.1, mfj2: 0.1, mfj3: 0.1, rfj0: 0, rfj1: 0.1, rfj2: 0.1, rfj3: 0.1, thj0: 1.3, thj1: 0.2, thj2: 0.1, thj3: 0.1}
  # closed: fingers hooked over and thumb curled up under them, all pads facing the palm (a power
  # wrap); fingertips just meet the thumb tip (< 0.5 mm primitive overlap, none along the path)
  closed: {ffj0: 0, ffj1: 1.0, ffj2: 1.1, ffj3: 0.9, mfj0: 0, mfj1: 1.0, mfj2: 1.1, mfj3: 0.9, rfj0: 0, rfj1: 1.0, rfj2: 1.1, rfj3: 0.9, thj0: 1.35, thj1: 0.8, thj2: 0.8, thj3: 0.8}
  close_steps: 3000
sim:
  kp: 1.5
  kv: 0.0           # Menagerie position servos have no kv; the joints are damped instead
  force_limit: null  # N m: unlimited, as Menagerie and the reference simulator
  friction: [1.0, 0.005, 0.0001]
  links:
    "??_*": {friction: [3.0, 0.005, 0.0001]}  # every finger link (the reference's finger friction)
  joint_damping: 0.1
  armature: 0.0     # Menagerie sets none
reference:
  model: wonik_allegro/right_hand.xml
  base_body: palm
  joints: {ffj0: ffj0, ffj1: ffj1, ffj2: ffj2, ffj3: ffj3, mfj0: mfj0, mfj1: mfj1, mfj2: mfj2, mfj3: mfj3, rfj0: rfj0, rfj1: rfj1, rfj2: rfj2, rfj3: rfj3, thj0: thj0, thj1: thj1, thj2: thj2, thj3: thj3}
  points:  # tip top, pad centre, distal, medial, proximal, base per finger
    - {link: ff_tip, body: ff_tip, point: [0, 0, 0.0387], body_point: [0, 0, 0.0387]}
    - {link: ff_tip, body: ff_tip, point: [0.012, 0, 0.021], body_point: [0.012, 0, 0.021]}
    - {link: ff_distal, body: ff_distal, point: [0.0098, 0.01, 0.01], body_point: [0.0098, 0.01, 0.01]}
    - {link: ff_medial, body: ff_medial, point: [0.0098, 0.01, 0.02], body_point: [0.0098, 0.01, 0.02]}
    - {link: ff_proximal, body: ff_proximal, point: [0.0098, -0.01, 0.03], body_point: [0.0098, -0.01, 0.03]}
    - {link: ff_base, body: ff_base, point: [0.005, 0.01, 0.01], body_point: [0.005, 0.01, 0.01]}
    - {link: mf_tip, body: mf_tip, point: [0, 0, 0.0387], body_point: [0, 0, 0.0387]}
    - {link: mf_tip, body: mf_tip, point: [0.012, 0, 0.021], body_point: [0.012, 0, 0.021]}
    - {link: mf_distal, body: mf_distal, point: [0.0098, 0.01, 0.01], body_point: [0.0098, 0.01, 0.01]}
    - {link: mf_medial, body: mf_medial, point: [0.0098, 0.01, 0.02], body_point: [0.0098, 0.01, 0.02]}
    - {link: mf_proximal, body: mf_proximal, point: [0.0098, -0.01, 0.03], body_point: [0.0098, -0.01, 0.03]}
    - {link: mf_base, body: mf_base, point: [0.005, 0.01, 0.01], body_point: [0.005, 0.01, 0.01]}
    - {link: rf_tip, body: rf_tip, point: [0, 0, 0.0387], body_point: [0, 0, 0.0387]}
    - {link: rf_tip, body: rf_tip, point: [0.012, 0, 0.021], body_point: [0.012, 0, 0.021]}
    - {link: rf_distal, body: rf_distal, point: [0.0098, 0.01, 0.01], body_point: [0.0098, 0.01, 0.01]}
    - {link: rf_medial, body: rf_medial, point: [0.0098, 0.01, 0.02], body_point: [0.0098, 0.01, 0.02]}
    - {link: rf_proximal, body: rf_proximal, point: [0.0098, -0.01, 0.03], body_point: [0.0098, -0.01, 0.03]}
    - {link: rf_base, body: rf_base, point: [0.005, 0.01, 0.01], body_point: [0.005, 0.01, 0.01]}
    - {link: th_tip, body: th_tip, point: [0, 0, 0.0543], body_point: [0, 0, 0.0543]}
    - {link: th_tip, body: th_tip, point: [0.012, 0, 0.037], body_point: [0.012, 0, 0.037]}
    - {link: th_distal, body: th_distal, point: [0.0098, 0.01, 0.01], body_point: [0.0098, 0.01, 0.01]}
    - {link: th_medial, body: th_medial, point: [0.0098, 0.01, 0.02], body_point: [0.0098, 0.01, 0.02]}
    - {link: th_proximal, body: th_proximal, point: [0.0098, -0.01, 0.01], body_point: [0.0098, -0.01, 0.01]}
    - {link: th_base, body: th_base, point: [0.005, 0.01, 0.01], body_point: [0.005, 0.01, 0.01]}
