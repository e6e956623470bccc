<?xml version="1.0"?>
<!-- LEAP hand, right (16 revolute DoF), primitive geometry only (kinflow-gripper-leap, Apache-2.0).
     Kinematic facts (link frames, joint axes and ranges, link masses, collision box sizes, fingertip
     extents) follow the MuJoCo Menagerie model leap_hand/right_hand.xml (MIT); every link frame is the
     Menagerie body frame of the same link. Geometry: boxes for the printed brackets and motors, one
     capsule (a <cylinder>, read by kinflow as a capsule of the same overall length) per fingertip pad.
     Inertials: the Menagerie link masses spread uniformly over these primitives.
     Palm frame: +x towards the fingertips, +y from ring to index finger, -z is the palm side.
     Fingertip pads face -x of each *_distal link. -->
<robot name="leap_hand_right">
  <link name="palm">
    <inertial>
      <origin xyz="-0.049542 -0.042914 -0.010227"/>
      <mass value="0.237"/>
      <inertia ixx="2.9351e-04" iyy="1.9217e-04" izz="4.0716e-04" ixy="-3.5625e-05" ixz="-4.3929e-07" iyz="-6.2466e-06"/>
    </inertial>
    <collision name="palm_1">
      <origin xyz="-0.009 0.008 -0.011"/>
      <geometry><box size="0.022 0.026 0.034"/></geometry>
    </collision>
    <collision name="palm_2">
      <origin xyz="-0.009 -0.037 -0.011"/>
      <geometry><box size="0.022 0.026 0.034"/></geometry>
    </collision>
    <collision name="palm_3">
      <origin xyz="-0.009 -0.082 -0.011"/>
      <geometry><box size="0.022 0.026 0.034"/></geometry>
    </collision>
    <collision name="palm_4">
      <origin xyz="-0.066 -0.078 -0.0115" rpy="0 0 -0.296699185121"/>
      <geometry><box size="0.058 0.02 0.046"/></geometry>
    </collision>
    <collision name="palm_5">
      <origin xyz="-0.03 -0.035 -0.003"/>
      <geometry><box size="0.02 0.12 0.03"/></geometry>
    </collision>
    <collision name="palm_6">
      <origin xyz="-0.032 -0.035 -0.024" rpy="0 0.784998851173 0"/>
      <geometry><box size="0.01 0.12 0.02"/></geometry>
    </collision>
    <collision name="palm_7">
      <origin xyz="-0.048 -0.033 -0.0115"/>
      <geometry><box size="0.024 0.116 0.046"/></geometry>
    </collision>
    <collision name="palm_8">
      <origin xyz="-0.078 -0.053 -0.0115"/>
      <geometry><box size="0.044 0.052 0.046"/></geometry>
    </collision>
    <collision name="palm_9">
      <origin xyz="-0.098 -0.009 -0.006"/>
      <geometry><box size="0.004 0.036 0.034"/></geometry>
    </collision>
    <collision name="palm_10">
      <origin xyz="-0.078 -0.003 0.01"/>
      <geometry><box size="0.044 0.056 0.004"/></geometry>
    </collision>
  </link>
  <link name="index_base">
    <inertial>
      <origin xyz="-0.018466 0.030201 0.017531"/>
      <mass value="0.044"/>
      <inertia ixx="1.8628e-05" iyy="1.3284e-05" izz="2.4753e-05" ixy="7.5553e-06" ixz="1.0314e-06" iyz="-1.2400e-06"/>
    </inertial>
    <collision name="index_base_bracket">
      <origin xyz="0 0.008 0.0145"/>
      <geometry><box size="0.02 0.026 0.035"/></geometry>
    </collision>
    <collision name="index_base_motor">
      <origin xyz="-0.0262 0.0395 0.0188"/>
      <geometry><box size="0.034 0.045 0.0284"/></geometry>
    </collision>
  </link>
  <link name="index_proximal">
    <inertial>
      <origin xyz="0.0075 -0.0002 -0.011"/>
      <mass value="0.032"/>
      <inertia ixx="3.0933e-06" iyy="4.3733e-06" izz="4.8853e-06" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <collision name="index_proximal_motor">
      <origin xyz="0.0075 -0.0002 -0.011"/>
      <geometry><box size="0.034 0.026 0.022"/></geometry>
    </collision>
  </link>
  <link name="index_medial">
    <inertial>
      <origin xyz="0.003757 -0.021898 0.015"/>
      <mass value="0.037"/>
      <inertia ixx="1.1194e-05" iyy="5.7442e-06" izz="1.1292e-05" ixy="1.8211e-06" ixz="0" iyz="0"/>
    </inertial>
    <collision name="index_medial_bracket">
      <origin xyz="0 -0.00875 0.015"/>
      <geometry><box size="0.02 0.0285 0.034"/></geometry>
    </collision>
    <collision name="index_medial_motor">
      <origin xyz="0.0075 -0.035 0.015"/>
      <geometry><box size="0.034 0.022 0.026"/></geometry>
    </collision>
  </link>
  <link name="index_distal">
    <inertial>
      <origin xyz="-0.0001 -0.018358 0.014503"/>
      <mass value="0.016"/>
      <inertia ixx="5.0244e-06" iyy="1.6901e-06" izz="4.3622e-06" ixy="-2.6188e-08" ixz="8.2979e-12" iyz="9.0498e-10"/>
    </inertial>
    <collision name="index_distal_bracket">
      <origin xyz="0 -0.0075 0.0145"/>
      <geometry><box size="0.02 0.025 0.035"/></geometry>
    </collision>
    <collision name="index_distal_tip">
      <origin xyz="-0.00025 -0.034798 0.014509" rpy="1.570796326795 0 0"/>
      <geometry><cylinder radius="0.011" length="0.030404"/></geometry>
    </collision>
  </link>
  <link name="middle_base">
    <inertial>
      <origin xyz="-0.018466 0.030201 0.017531"/>
      <mass value="0.044"/>
      <inertia ixx="1.8628e-05" iyy="1.3284e-05" izz="2.4753e-05" ixy="7.5553e-06" ixz="1.0314e-06" iyz="-1.2400e-06"/>
    </inertial>
    <collision name="middle_base_bracket">
      <origin xyz="0 0.008 0.0145"/>
      <geometry><box size="0.02 0.026 0.035"/></geometry>
    </collision>
    <collision name="middle_base_motor">
      <origin xyz="-0.0262 0.0395 0.0188"/>
      <geometry><box size="0.034 0.045 0.0284"/></geometry>
    </collision>
  </link>
  <link name="middle_proximal">
    <inertial>
      <origin xyz="0.0075 -0.0002 -0.011"/>
      <mass value="0.032"/>
      <inertia ixx="3.0933e-06" iyy="4.3733e-06" izz="4.8853e-06" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <collision name="middle_proximal_motor">
      <origin xyz="0.0075 -0.0002 -0.011"/>
      <geometry><box size="0.034 0.026 0.022"/></geometry>
    </collision>
  </link>
  <link name="middle_medial">
    <inertial>
      <origin xyz="0.003757 -0.021898 0.015"/>
      <mass value="0.037"/>
      <inertia ixx="1.1194e-05" iyy="5.7442e-06" izz="1.1292e-05" ixy="1.8211e-06" ixz="0" iyz="0"/>
    </inertial>
    <collision name="middle_medial_bracket">
      <origin xyz="0 -0.00875 0.015"/>
      <geometry><box size="0.02 0.0285 0.034"/></geometry>
    </collision>
    <collision name="middle_medial_motor">
      <origin xyz="0.0075 -0.035 0.015"/>
      <geometry><box size="0.034 0.022 0.026"/></geometry>
    </collision>
  </link>
  <link name="middle_distal">
    <inertial>
      <origin xyz="-0.0001 -0.018358 0.014503"/>
      <mass value="0.016"/>
      <inertia ixx="5.0244e-06" iyy="1.6901e-06" izz="4.3622e-06" ixy="-2.6188e-08" ixz="8.2979e-12" iyz="9.0498e-10"/>
    </inertial>
    <collision name="middle_distal_bracket">
      <origin xyz="0 -0.0075 0.0145"/>
      <geometry><box size="0.02 0.025 0.035"/></geometry>
    </collision>
    <collision name="middle_distal_tip">
      <origin xyz="-0.00025 -0.034798 0.014509" rpy="1.570796326795 0 0"/>
      <geometry><cylinder radius="0.011" length="0.030404"/></geometry>
    </collision>
  </link>
  <link name="ring_base">
    <inertial>
      <origin xyz="-0.018466 0.030201 0.017531"/>
      <mass value="0.044"/>
      <inertia ixx="1.8628e-05" iyy="1.3284e-05" izz="2.4753e-05" ixy="7.5553e-06" ixz="1.0314e-06" iyz="-1.2400e-06"/>
    </inertial>
    <collision name="ring_base_bracket">
      <origin xyz="0 0.008 0.0145"/>
      <geometry><box size="0.02 0.026 0.035"/></geometry>
    </collision>
    <collision name="ring_base_motor">
      <origin xyz="-0.0262 0.0395 0.0188"/>
      <geometry><box size="0.034 0.045 0.0284"/></geometry>
    </collision>
  </link>
  <link name="ring_proximal">
    <inertial>
      <origin xyz="0.0075 -0.0002 -0.011"/>
      <mass value="0.032"/>
      <inertia ixx="3.0933e-06" iyy="4.3733e-06" izz="4.8853e-06" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <collision name="ring_proximal_motor">
      <origin xyz="0.0075 -0.0002 -0.011"/>
      <geometry><box size="0.034 0.026 0.022"/></geometry>
    </collision>
  </link>
  <link name="ring_medial">
    <inertial>
      <origin xyz="0.003757 -0.021898 0.015"/>
      <mass value="0.037"/>
      <inertia ixx="1.1194e-05" iyy="5.7442e-06" izz="1.1292e-05" ixy="1.8211e-06" ixz="0" iyz="0"/>
    </inertial>
    <collision name="ring_medial_bracket">
      <origin xyz="0 -0.00875 0.015"/>
      <geometry><box size="0.02 0.0285 0.034"/></geometry>
    </collision>
    <collision name="ring_medial_motor">
      <origin xyz="0.0075 -0.035 0.015"/>
      <geometry><box size="0.034 0.022 0.026"/></geometry>
    </collision>
  </link>
  <link name="ring_distal">
    <inertial>
      <origin xyz="-0.0001 -0.018358 0.014503"/>
      <mass value="0.016"/>
      <inertia ixx="5.0244e-06" iyy="1.6901e-06" izz="4.3622e-06" ixy="-2.6188e-08" ixz="8.2979e-12" iyz="9.0498e-10"/>
    </inertial>
    <collision name="ring_distal_bracket">
      <origin xyz="0 -0.0075 0.0145"/>
      <geometry><box size="0.02 0.025 0.035"/></geometry>
    </collision>
    <collision name="ring_distal_tip">
      <origin xyz="-0.00025 -0.034798 0.014509" rpy="1.570796326795 0 0"/>
      <geometry><cylinder radius="0.011" length="0.030404"/></geometry>
    </collision>
  </link>
  <link name="thumb_metacarpal">
    <inertial>
      <origin xyz="-0.0075 -0.0002 -0.011"/>
      <mass value="0.032"/>
      <inertia ixx="3.0933e-06" iyy="4.3733e-06" izz="4.8853e-06" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <collision name="thumb_metacarpal_motor">
      <origin xyz="-0.0075 -0.0002 -0.011"/>
      <geometry><box size="0.034 0.026 0.022"/></geometry>
    </collision>
  </link>
  <link name="thumb_base">
    <inertial>
      <origin xyz="0 0 -0.01125"/>
      <mass value="0.003"/>
      <inertia ixx="4.2706e-07" iyy="2.1906e-07" izz="3.7000e-07" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <collision name="thumb_base_bracket">
      <origin xyz="0 0 -0.01125"/>
      <geometry><box size="0.018 0.034 0.0235"/></geometry>
    </collision>
  </link>
  <link name="thumb_proximal">
    <inertial>
      <origin xyz="-0.002704 0.021412 -0.014"/>
      <mass value="0.038"/>
      <inertia ixx="1.4240e-05" iyy="4.7482e-06" izz="1.4004e-05" ixy="-1.1213e-06" ixz="0" iyz="0"/>
    </inertial>
    <collision name="thumb_proximal_motor">
      <origin xyz="-0.00425 0.0105 -0.014"/>
      <geometry><box size="0.0285 0.04 0.024"/></geometry>
    </collision>
    <collision name="thumb_proximal_bracket">
      <origin xyz="0 0.0405 -0.014"/>
      <geometry><box size="0.02 0.023 0.034"/></geometry>
    </collision>
  </link>
  <link name="thumb_distal">
    <inertial>
      <origin xyz="0.002914 -0.021343 -0.014636"/>
      <mass value="0.049"/>
      <inertia ixx="2.0646e-05" iyy="5.2842e-06" izz="2.1424e-05" ixy="-1.7530e-06" ixz="1.7227e-08" iyz="1.0484e-07"/>
    </inertial>
    <collision name="thumb_distal_motor">
      <origin xyz="0.0045 -0.01 -0.01475"/>
      <geometry><box size="0.029 0.039 0.0245"/></geometry>
    </collision>
    <collision name="thumb_distal_bracket">
      <origin xyz="0 -0.029 -0.014"/>
      <geometry><box size="0.02 0.004 0.03"/></geometry>
    </collision>
    <collision name="thumb_distal_tip">
      <origin xyz="-0.000265 -0.046813 -0.014495" rpy="1.570796326795 0 0"/>
      <geometry><cylinder radius="0.011" length="0.030565"/></geometry>
    </collision>
  </link>
  <joint name="index_mcp" type="revolute">
    <parent link="palm"/>
    <child link="index_base"/>
    <origin xyz="-0.007 0.023 -0.0187" rpy="1.570793326823 1.570790326795 0.000003000028"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-0.314" upper="2.23" effort="0.95" velocity="8.0"/>
  </joint>
  <joint name="index_abd" type="revolute">
    <parent link="index_base"/>
    <child link="index_proximal"/>
    <origin xyz="-0.0122 0.0381 0.0145" rpy="-1.570790326795 0.000000000018 1.570790326795"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-1.047" upper="1.047" effort="0.95" velocity="8.0"/>
  </joint>
  <joint name="index_pip" type="revolute">
    <parent link="index_proximal"/>
    <child link="index_medial"/>
    <origin xyz="0.015 0.0143 -0.013" rpy="1.570793326823 -1.570790326795 -0.000003000028"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-0.506" upper="1.885" effort="0.95" velocity="8.0"/>
  </joint>
  <joint name="index_dip" type="revolute">
    <parent link="index_medial"/>
    <child link="index_distal"/>
    <origin xyz="0 -0.0361 0.0002"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-0.366" upper="2.042" effort="0.95" velocity="8.0"/>
  </joint>
  <joint name="middle_mcp" type="revolute">
    <parent link="palm"/>
    <child link="middle_base"/>
    <origin xyz="-0.0071 -0.0224 -0.0187" rpy="1.570793326823 1.570790326795 0.000003000028"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-0.314" upper="2.23" effort="0.95" velocity="8.0"/>
  </joint>
  <joint name="middle_abd" type="revolute">
    <parent link="middle_base"/>
    <child link="middle_proximal"/>
    <origin xyz="-0.0122 0.0381 0.0145" rpy="-1.570790326795 0.000000000018 1.570790326795"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-1.047" upper="1.047" effort="0.95" velocity="8.0"/>
  </joint>
  <joint name="middle_pip" type="revolute">
    <parent link="middle_proximal"/>
    <child link="middle_medial"/>
    <origin xyz="0.015 0.0143 -0.013" rpy="1.570793326823 -1.570790326795 -0.000003000028"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-0.506" upper="1.885" effort="0.95" velocity="8.0"/>
  </joint>
  <joint name="middle_dip" type="revolute">
    <parent link="middle_medial"/>
    <child link="middle_distal"/>
    <origin xyz="0 -0.0361 0.0002"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-0.366" upper="2.042" effort="0.95" velocity="8.0"/>
  </joint>
  <joint name="ring_mcp" type="revolute">
    <parent link="palm"/>
    <child link="ring_base"/>
    <origin xyz="-0.00709 -0.0678 -0.0187" rpy="1.570793326823 1.570790326795 0.000003000028"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-0.314" upper="2.23" effort="0.95" velocity="8.0"/>
  </joint>
  <joint name="ring_abd" type="revolute">
    <parent link="ring_base"/>
    <child link="ring_proximal"/>
    <origin xyz="-0.0122 0.0381 0.0145" rpy="-1.570790326795 0.000000000018 1.570790326795"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-1.047" upper="1.047" effort="0.95" velocity="8.0"/>
  </joint>
  <joint name="ring_pip" type="revolute">
    <parent link="ring_proximal"/>
    <child link="ring_medial"/>
    <origin xyz="0.015 0.0143 -0.013" rpy="1.570793326823 -1.570790326795 -0.000003000028"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-0.506" upper="1.885" effort="0.95" velocity="8.0"/>
  </joint>
  <joint name="ring_dip" type="revolute">
    <parent link="ring_medial"/>
    <child link="ring_distal"/>
    <origin xyz="0 -0.03609 0.0002"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-0.366" upper="2.042" effort="0.95" velocity="8.0"/>
  </joint>
  <joint name="thumb_cmc" type="revolute">
    <parent link="palm"/>
    <child link="thumb_metacarpal"/>
    <origin xyz="-0.0693 -0.0012 -0.0216" rpy="0 1.570790669942 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-0.349" upper="2.094" effort="0.95" velocity="8.0"/>
  </joint>
  <joint name="thumb_axl" type="revolute">
    <parent link="thumb_metacarpal"/>
    <child link="thumb_base"/>
    <origin xyz="0 0.0143 -0.013" rpy="1.570793326823 -1.570790326795 -0.000003000028"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-0.349" upper="2.094" effort="0.95" velocity="8.0"/>
  </joint>
  <joint name="thumb_mcp" type="revolute">
    <parent link="thumb_base"/>
    <child link="thumb_proximal"/>
    <origin xyz="0 0.0145 -0.017" rpy="-1.570790669942 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-0.47" upper="2.443" effort="0.95" velocity="8.0"/>
  </joint>
  <joint name="thumb_ip" type="revolute">
    <parent link="thumb_proximal"/>
    <child link="thumb_distal"/>
    <origin xyz="0 0.0466 0.0002" rpy="0 0 3.14159000001"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-1.34" upper="1.88" effort="0.95" velocity="8.0"/>
  </joint>
</robot>
