<?xml version="1.0"?>
<!-- Franka Emika hand, primitive geometry sized to the real links (kinflow-grippers, Apache-2.0).
     Frames: 'hand' is the flange frame, z along the approach direction, fingers slide along +-y. -->
<robot name="franka_hand">
  <link name="hand">
    <inertial>
      <origin xyz="-0.01 0 0.03"/>
      <mass value="0.73"/>
      <inertia ixx="0.001" iyy="0.0025" izz="0.0017" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <!-- the hand's housing in two boxes: full width at the flange, narrower towards the fingers -->
    <collision name="palm_base">
      <origin xyz="0 -0.0018 -0.0030"/>
      <geometry><box size="0.0632 0.2044 0.0459"/></geometry>
    </collision>
    <collision name="palm">
      <origin xyz="0 -0.0018 0.0430"/>
      <geometry><box size="0.0420 0.2044 0.0460"/></geometry>
    </collision>
  </link>
  <link name="left_finger">
    <inertial>
      <mass value="0.015"/>
      <inertia ixx="2.375e-6" iyy="2.375e-6" izz="7.5e-7" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <collision name="left_finger_body">
      <origin xyz="0 0.0144 0.0270"/>
      <geometry><box size="0.021 0.0238 0.054"/></geometry>
    </collision>
    <collision name="left_pad">
      <origin xyz="0 0.0055 0.0445"/>
      <geometry><box size="0.017 0.008 0.017"/></geometry>
    </collision>
  </link>
  <link name="right_finger">
    <inertial>
      <mass value="0.015"/>
      <inertia ixx="2.375e-6" iyy="2.375e-6" izz="7.5e-7" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <collision name="right_finger_body">
      <origin xyz="0 0.0144 0.0270"/>
      <geometry><box size="0.021 0.0238 0.054"/></geometry>
    </collision>
    <collision name="right_pad">
      <origin xyz="0 0.0055 0.0445"/>
      <geometry><box size="0.017 0.008 0.017"/></geometry>
    </collision>
  </link>
  <joint name="finger_joint1" type="prismatic">
    <parent link="hand"/>
    <child link="left_finger"/>
    <origin xyz="0 0 0.0584" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="0.04" effort="100" velocity="0.2"/>
  </joint>
  <joint name="finger_joint2" type="prismatic">
    <parent link="hand"/>
    <child link="right_finger"/>
    <origin xyz="0 0 0.0584" rpy="0 0 3.141592653589793"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="0.04" effort="100" velocity="0.2"/>
    <mimic joint="finger_joint1" multiplier="1" offset="0"/>
  </joint>
</robot>
