# The 0-DoF dummy: no joints, no contacts. The model learns the unconditional grasp-pose flow with it.
name: dummy
version: 1.0.0
description: 0-DoF dummy gripper for classifier-free guidance (pose only)
urdf: dummy.urdf
base_link: base
dofs: []
motion:
  open: {}
  closed: {}
  close_steps: 0
