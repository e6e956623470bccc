<?xml version="1.0"?>
<!-- Trossen ViperX 300s gripper (no arm); base link = gripper_link, the wrist-rotate frame
     (kinflow-grippers, Apache-2.0). x is the approach direction, the fingers slide along +-y;
     right_finger mirrors left_finger (q_right = -q_left). Primitive boxes only. -->
<robot name="viperx_300s_gripper">
  <link name="gripper_link">
    <inertial>
      <origin xyz="0.039566 0 0.004006"/>
      <mass value="0.251652"/>
      <inertia ixx="6.6168e-04" iyy="4.6814e-04" izz="6.7818e-04" ixy="1.8361e-09" ixz="1.7795e-05" iyz="1.3366e-07"/>
    </inertial>
    <collision name="housing">
      <origin xyz="0.0214 0 0.00765"/>
      <geometry><box size="0.0428 0.04 0.0553"/></geometry>
    </collision>
    <collision name="bar">
      <origin xyz="0.03825 0 0"/>
      <geometry><box size="0.0221 0.15 0.066"/></geometry>
    </collision>
    <collision name="rail_end_left">
      <origin xyz="0.0629 0.06975 0"/>
      <geometry><box size="0.0272 0.0105 0.046"/></geometry>
    </collision>
    <collision name="rail_end_right">
      <origin xyz="0.0629 -0.06975 0"/>
      <geometry><box size="0.0272 0.0105 0.046"/></geometry>
    </collision>
  </link>
  <link name="gripper_prop_link">
    <inertial>
      <origin xyz="0.002378 0 0"/>
      <mass value="0.008009"/>
      <inertia ixx="4.2979e-06" iyy="2.0386e-06" izz="2.3796e-06" ixy="0.0000e+00" ixz="0.0000e+00" iyz="6.5590e-07"/>
    </inertial>
    <collision name="prop">
      <origin xyz="0 0 0"/>
      <geometry><box size="0.005 0.0194 0.054"/></geometry>
    </collision>
  </link>
  <link name="left_finger_link">
    <inertial>
      <origin xyz="0.017344 -0.006069 0"/>
      <mass value="0.034796"/>
      <inertia ixx="1.2550e-05" iyy="2.4330e-05" izz="1.4170e-05" ixy="2.4004e-06" ixz="0.0000e+00" iyz="0.0000e+00"/>
    </inertial>
    <collision name="left_carriage">
      <origin xyz="-0.0005 -0.00225 0"/>
      <geometry><box size="0.0246 0.0185 0.061"/></geometry>
    </collision>
    <collision name="left_plate">
      <origin xyz="0.0298 -0.00825 0"/>
      <geometry><box size="0.036 0.0065 0.061"/></geometry>
    </collision>
    <collision name="left_tip">
      <origin xyz="0.0578 -0.0085 0"/>
      <geometry><box size="0.02 0.006 0.041"/></geometry>
    </collision>
    <collision name="left_pad">
      <origin xyz="0.0229 -0.0125 0"/>
      <geometry><box size="0.0498 0.002 0.061"/></geometry>
    </collision>
    <collision name="left_tip_pad">
      <origin xyz="0.0578 -0.0125 0"/>
      <geometry><box size="0.02 0.002 0.041"/></geometry>
    </collision>
  </link>
  <link name="right_finger_link">
    <inertial>
      <origin xyz="0.017344 0.006069 0"/>
      <mass value="0.034796"/>
      <inertia ixx="1.2550e-05" iyy="2.4330e-05" izz="1.4170e-05" ixy="2.4001e-06" ixz="0.0000e+00" iyz="0.0000e+00"/>
    </inertial>
    <collision name="right_carriage">
      <origin xyz="-0.0005 0.00225 0"/>
      <geometry><box size="0.0246 0.0185 0.061"/></geometry>
    </collision>
    <collision name="right_plate">
      <origin xyz="0.0298 0.00825 0"/>
      <geometry><box size="0.036 0.0065 0.061"/></geometry>
    </collision>
    <collision name="right_tip">
      <origin xyz="0.0578 0.0085 0"/>
      <geometry><box size="0.02 0.006 0.041"/></geometry>
    </collision>
    <collision name="right_pad">
      <origin xyz="0.0229 0.0125 0"/>
      <geometry><box size="0.0498 0.002 0.061"/></geometry>
    </collision>
    <collision name="right_tip_pad">
      <origin xyz="0.0578 0.0125 0"/>
      <geometry><box size="0.02 0.002 0.041"/></geometry>
    </collision>
  </link>
  <joint name="gripper_prop" type="fixed">
    <parent link="gripper_link"/>
    <child link="gripper_prop_link"/>
    <origin xyz="0.0485 0 0"/>
  </joint>
  <joint name="left_finger" type="prismatic">
    <parent link="gripper_link"/>
    <child link="left_finger_link"/>
    <origin xyz="0.0687 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0.021" upper="0.057" effort="35" velocity="1"/>
  </joint>
  <joint name="right_finger" type="prismatic">
    <parent link="gripper_link"/>
    <child link="right_finger_link"/>
    <origin xyz="0.0687 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.057" upper="-0.021" effort="35" velocity="1"/>
    <mimic joint="left_finger" multiplier="-1" offset="0"/>
  </joint>
</robot>
