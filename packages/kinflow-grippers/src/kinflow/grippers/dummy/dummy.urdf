<?xml version="1.0"?>
<!-- The 0-DoF dummy gripper: a bare frame, used as the unconditional class for classifier-free guidance. -->
<robot name="dummy">
  <link name="base">
    <inertial>
      <mass value="0.1"/>
      <inertia ixx="1e-5" iyy="1e-5" izz="1e-5" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <collision name="base">
      <geometry><sphere radius="0.01"/></geometry>
    </collision>
  </link>
</robot>
