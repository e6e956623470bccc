# Trossen ViperX 300s gripper (no arm): a parallel jaw with two mirrored slide fingers on one DoF.
# right_finger is a URDF mimic of left_finger with multiplier -1 (as the Menagerie equality: q_r = -q_l).
name: viperx
version: 1.0.0
description: Trossen ViperX 300s gripper (parallel jaw, 1 DoF, second finger coupled by mimic)
urdf: viperx.urdf
base_link: gripper_link
dofs:
  - name: left_finger        # offset of each finger carriage from the centre, 0.021 (closed) .. 0.057 m
contacts:                    # centre of each pad's inner face, normal out of the pad (toward the other finger)
  - {link: left_finger_link, point: [0.033, -0.0135, 0.0], normal: [0, -1, 0]}
  - {link: right_finger_link, point: [0.033, 0.0135, 0.0], normal: [0, 1, 0]}
motion:
  open: {left_finger: 0.057}
  closed: {left_finger: 0.021}
  close_steps: 1000
sim:                         # Menagerie finger joints; the reference simulator's motor per finger and finger contacts
  kp: 300.0
  kv: 0.0
  force_limit: 35.0
  friction: [1.0, 0.005, 0.0001]
  joint_damping: 10.0
  armature: 0.251
  links:
    "*_finger_link": {friction: [1.5, 0.005, 0.0001], condim: 4, solref: [0.01, 1.0]}
  independent: [right_finger]  # the mimic is kinematics; each finger has its own actuator
actuators:
  - {name: left, joints: {left_finger: 1.0}, kp: 300.0, force_limit: 35.0}
  - {name: right, joints: {right_finger: 1.0}, kp: 300.0, force_limit: 35.0}
reference:
  model: trossen_vx300s/vx300s.xml
  base_body: gripper_link
  joints: {left_finger: left_finger, right_finger: right_finger}
  points:                    # pad centres, fingertips and carriages; our link frames coincide with the bodies
    - {link: left_finger_link, body: left_finger_link, point: [0.033, -0.0135, 0.0], body_point: [0.033, -0.0135, 0.0]}
    - {link: right_finger_link, body: right_finger_link, point: [0.033, 0.0135, 0.0], body_point: [0.033, 0.0135, 0.0]}
    - {link: left_finger_link, body: left_finger_link, point: [0.0678, -0.0125, 0.0], body_point: [0.0678, -0.0125, 0.0]}
    - {link: right_finger_link, body: right_finger_link, point: [0.0678, 0.0125, 0.0], body_point: [0.0678, 0.0125, 0.0]}
    - {link: left_finger_link, body: left_finger_link, point: [0.0, 0.0, 0.0305], body_point: [0.0, 0.0, 0.0305]}
    - {link: gripper_prop_link, body: gripper_prop_link, point: [0.0, 0.0, 0.027], body_point: [0.0, 0.0, 0.027]}
