# Franka Emika hand: a parallel jaw with two mirrored fingers driven by one DoF (the finger offset).
name: franka
version: 1.1.0
description: Franka Emika hand (parallel jaw, 1 DoF, second finger coupled by mimic)
urdf: franka.urdf
base_link: hand
dofs:
  - name: finger_joint1        # offset of each finger from the centre, 0 (closed) .. 0.04 m
contacts:
  - {link: left_finger, point: [0.0, 0.0015, 0.0445], normal: [0, -1, 0]}
  - {link: right_finger, point: [0.0, 0.0015, 0.0445], normal: [0, -1, 0]}
motion:
  open: {finger_joint1: 0.04}
  closed: {finger_joint1: 0.0}
  close_steps: 1000
sim:                         # the reference simulator's hand: a motor per finger, heavily damped slides
  kp: 1000.0
  force_limit: 15.0
  friction: [1.5, 0.3, 0.1]  # fingertip pads
  joint_damping: 100.0
  armature: 1.0
  frictionloss: 1.0
  independent: [finger_joint2]   # the mimic is kinematics; each finger has its own actuator
actuators:                   # position servos, kp 1000, +-15 N per finger
  - {name: left, joints: {finger_joint1: 1.0}, kp: 1000.0, force_limit: 15.0}
  - {name: right, joints: {finger_joint2: 1.0}, kp: 1000.0, force_limit: 15.0}
reference:
  model: franka_emika_panda/hand.xml
  base_body: hand
  joints: {finger_joint1: finger_joint1, finger_joint2: finger_joint2}
  points:
    - {link: left_finger, body: left_finger, point: [0, 0.0055, 0.0445], body_point: [0, 0.0055, 0.0445]}
    - {link: right_finger, body: right_finger, point: [0, 0.0055, 0.0445], body_point: [0, 0.0055, 0.0445]}
    - {link: left_finger, body: left_finger, point: [0, 0.02, 0.054], body_point: [0, 0.02, 0.054]}
