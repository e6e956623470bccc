<?xml version="1.0"?>
<!-- Shadow Robot DEX-EE, primitive geometry sized to the real links (kinflow-grippers, Apache-2.0).
     3 fingers x 4 revolute joints. Link frames coincide with the MuJoCo Menagerie bodies: hand_base is
     the palm (z up the hand axis, F0 on +y), each finger module is fixed to it; J0 abducts, J1..J3 flex
     towards the hand axis (positive = close). The tactile fingertip pad faces +y of each distal link. -->
<robot name="shadow_dexee">
  <link name="hand_base">
    <!-- palm housing: core, side walls, raised top and shoulders between the knuckles -->
    <inertial>
      <origin xyz="0 0.006909 0.075286"/>
      <mass value="0.51"/>
      <inertia ixx="0.001697" iyy="0.001857" izz="0.001178" ixy="0" ixz="0" iyz="-2.293e-06"/>
    </inertial>
    <collision name="palm_core">
      <origin xyz="0 0.004 0.0715" rpy="0 0 0"/>
      <geometry><box size="0.1 0.118 0.157"/></geometry>
    </collision>
    <collision name="palm_side_right">
      <origin xyz="0.047037 0.012708 0.0715" rpy="0 0 0.255576"/>
      <geometry><box size="0.03 0.096122 0.157"/></geometry>
    </collision>
    <collision name="palm_side_left">
      <origin xyz="-0.047037 0.012708 0.0715" rpy="0 0 2.886016"/>
      <geometry><box size="0.03 0.096122 0.157"/></geometry>
    </collision>
    <collision name="palm_top">
      <origin xyz="0 0.0075 0.17" rpy="0 0 0"/>
      <geometry><box size="0.06 0.035 0.04"/></geometry>
    </collision>
    <collision name="palm_shoulder_right">
      <origin xyz="0.0545 0.01 0.1625" rpy="0 0 0"/>
      <geometry><box size="0.019 0.03 0.025"/></geometry>
    </collision>
    <collision name="palm_shoulder_left">
      <origin xyz="-0.0545 0.01 0.1625" rpy="0 0 0"/>
      <geometry><box size="0.019 0.03 0.025"/></geometry>
    </collision>
  </link>
  <link name="f0_base">
    <!-- finger module housing (motors) -->
    <inertial>
      <origin xyz="0 -0.0015 0.0805"/>
      <mass value="0.89938"/>
      <inertia ixx="0.002812" iyy="0.002565" izz="0.0007861" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <collision name="f0_base">
      <origin xyz="0 -0.0015 0.0805" rpy="0 0 0"/>
      <geometry><box size="0.06 0.083 0.175"/></geometry>
    </collision>
  </link>
  <link name="f0_knuckle">
    <inertial>
      <origin xyz="0 -0.0117 -0.0143"/>
      <mass value="0.13078"/>
      <inertia ixx="6.234e-05" iyy="4.444e-05" izz="4.951e-05" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <collision name="f0_knuckle_turret">
      <origin xyz="0 0 -0.0143" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0236" length="0.0634"/></geometry>
    </collision>
    <collision name="f0_knuckle_j1_housing">
      <origin xyz="0 -0.0234 -0.0143" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0236" length="0.0634"/></geometry>
    </collision>
  </link>
  <link name="f0_proximal">
    <inertial>
      <origin xyz="-0.001963 -0.023178 0.001183"/>
      <mass value="0.09614"/>
      <inertia ixx="5.618e-05" iyy="2.234e-05" izz="5.59e-05" ixy="3.008e-08" ixz="-2.369e-10" iyz="1.504e-07"/>
    </inertial>
    <collision name="f0_proximal">
      <origin xyz="-0.00195 -0.03175 0.00125" rpy="0 0 0"/>
      <geometry><box size="0.0389 0.0635 0.0395"/></geometry>
    </collision>
    <collision name="f0_proximal_j1_housing">
      <origin xyz="-0.002 0 0.001" rpy="0 0 0"/>
      <geometry><sphere radius="0.0205"/></geometry>
    </collision>
  </link>
  <link name="f0_middle">
    <inertial>
      <origin xyz="0 -0.01675 0.0002"/>
      <mass value="0.05586"/>
      <inertia ixx="2.229e-05" iyy="1.122e-05" izz="2.3e-05" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <collision name="f0_middle">
      <origin xyz="0 -0.01675 0.0002" rpy="0 0 0"/>
      <geometry><box size="0.0358 0.0605 0.0336"/></geometry>
    </collision>
  </link>
  <link name="f0_distal">
    <inertial>
      <origin xyz="0 -0.0005 0.014"/>
      <mass value="0.02766"/>
      <inertia ixx="5.69e-06" iyy="5.69e-06" izz="2.31e-06" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <collision name="f0_fingertip">
      <origin xyz="0 -0.0005 0.014" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0135" length="0.052"/></geometry>
    </collision>
  </link>
  <link name="f1_base">
    <!-- finger module housing (motors) -->
    <inertial>
      <origin xyz="0 -0.0015 0.0805"/>
      <mass value="0.89938"/>
      <inertia ixx="0.002812" iyy="0.002565" izz="0.0007861" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <collision name="f1_base">
      <origin xyz="0 -0.0015 0.0805" rpy="0 0 0"/>
      <geometry><box size="0.06 0.083 0.175"/></geometry>
    </collision>
  </link>
  <link name="f1_knuckle">
    <inertial>
      <origin xyz="0 -0.0117 -0.0143"/>
      <mass value="0.13078"/>
      <inertia ixx="6.234e-05" iyy="4.444e-05" izz="4.951e-05" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <collision name="f1_knuckle_turret">
      <origin xyz="0 0 -0.0143" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0236" length="0.0634"/></geometry>
    </collision>
    <collision name="f1_knuckle_j1_housing">
      <origin xyz="0 -0.0234 -0.0143" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0236" length="0.0634"/></geometry>
    </collision>
  </link>
  <link name="f1_proximal">
    <inertial>
      <origin xyz="-0.001963 -0.023178 0.001183"/>
      <mass value="0.09614"/>
      <inertia ixx="5.618e-05" iyy="2.234e-05" izz="5.59e-05" ixy="3.008e-08" ixz="-2.369e-10" iyz="1.504e-07"/>
    </inertial>
    <collision name="f1_proximal">
      <origin xyz="-0.00195 -0.03175 0.00125" rpy="0 0 0"/>
      <geometry><box size="0.0389 0.0635 0.0395"/></geometry>
    </collision>
    <collision name="f1_proximal_j1_housing">
      <origin xyz="-0.002 0 0.001" rpy="0 0 0"/>
      <geometry><sphere radius="0.0205"/></geometry>
    </collision>
  </link>
  <link name="f1_middle">
    <inertial>
      <origin xyz="0 -0.01675 0.0002"/>
      <mass value="0.05586"/>
      <inertia ixx="2.229e-05" iyy="1.122e-05" izz="2.3e-05" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <collision name="f1_middle">
      <origin xyz="0 -0.01675 0.0002" rpy="0 0 0"/>
      <geometry><box size="0.0358 0.0605 0.0336"/></geometry>
    </collision>
  </link>
  <link name="f1_distal">
    <inertial>
      <origin xyz="0 -0.0005 0.014"/>
      <mass value="0.02766"/>
      <inertia ixx="5.69e-06" iyy="5.69e-06" izz="2.31e-06" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <collision name="f1_fingertip">
      <origin xyz="0 -0.0005 0.014" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0135" length="0.052"/></geometry>
    </collision>
  </link>
  <link name="f2_base">
    <!-- finger module housing (motors) -->
    <inertial>
      <origin xyz="0 -0.0015 0.0805"/>
      <mass value="0.89938"/>
      <inertia ixx="0.002812" iyy="0.002565" izz="0.0007861" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <collision name="f2_base">
      <origin xyz="0 -0.0015 0.0805" rpy="0 0 0"/>
      <geometry><box size="0.06 0.083 0.175"/></geometry>
    </collision>
  </link>
  <link name="f2_knuckle">
    <inertial>
      <origin xyz="0 -0.0117 -0.0143"/>
      <mass value="0.13078"/>
      <inertia ixx="6.234e-05" iyy="4.444e-05" izz="4.951e-05" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <collision name="f2_knuckle_turret">
      <origin xyz="0 0 -0.0143" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0236" length="0.0634"/></geometry>
    </collision>
    <collision name="f2_knuckle_j1_housing">
      <origin xyz="0 -0.0234 -0.0143" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0236" length="0.0634"/></geometry>
    </collision>
  </link>
  <link name="f2_proximal">
    <inertial>
      <origin xyz="-0.001963 -0.023178 0.001183"/>
      <mass value="0.09614"/>
      <inertia ixx="5.618e-05" iyy="2.234e-05" izz="5.59e-05" ixy="3.008e-08" ixz="-2.369e-10" iyz="1.504e-07"/>
    </inertial>
    <collision name="f2_proximal">
      <origin xyz="-0.00195 -0.03175 0.00125" rpy="0 0 0"/>
      <geometry><box size="0.0389 0.0635 0.0395"/></geometry>
    </collision>
    <collision name="f2_proximal_j1_housing">
      <origin xyz="-0.002 0 0.001" rpy="0 0 0"/>
      <geometry><sphere radius="0.0205"/></geometry>
    </collision>
  </link>
  <link name="f2_middle">
    <inertial>
      <origin xyz="0 -0.01675 0.0002"/>
      <mass value="0.05586"/>
      <inertia ixx="2.229e-05" iyy="1.122e-05" izz="2.3e-05" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <collision name="f2_middle">
      <origin xyz="0 -0.01675 0.0002" rpy="0 0 0"/>
      <geometry><box size="0.0358 0.0605 0.0336"/></geometry>
    </collision>
  </link>
  <link name="f2_distal">
    <inertial>
      <origin xyz="0 -0.0005 0.014"/>
      <mass value="0.02766"/>
      <inertia ixx="5.69e-06" iyy="5.69e-06" izz="2.31e-06" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <collision name="f2_fingertip">
      <origin xyz="0 -0.0005 0.014" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0135" length="0.052"/></geometry>
    </collision>
  </link>
  <joint name="f0_mount" type="fixed">
    <parent link="hand_base"/>
    <child link="f0_base"/>
    <origin xyz="0 0.05 0.017" rpy="0 0 0"/>
  </joint>
  <joint name="f0_j0" type="revolute">
    <parent link="f0_base"/>
    <child link="f0_knuckle"/>
    <origin xyz="0 0.015 0.17902" rpy="-1.0472 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-0.8727" upper="0.8727" effort="0.9" velocity="3.14159"/>
  </joint>
  <joint name="f0_j1" type="revolute">
    <parent link="f0_knuckle"/>
    <child link="f0_proximal"/>
    <origin xyz="0 -0.03 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.3963" upper="0.7854" effort="1.2" velocity="3.14159"/>
  </joint>
  <joint name="f0_j2" type="revolute">
    <parent link="f0_proximal"/>
    <child link="f0_middle"/>
    <origin xyz="0 -0.05 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.3963" effort="0.7" velocity="3.14159"/>
  </joint>
  <joint name="f0_j3" type="revolute">
    <parent link="f0_middle"/>
    <child link="f0_distal"/>
    <origin xyz="0 -0.035 0" rpy="-1.570796327 0 -3.141592654"/>
    <axis xyz="-1 0 0"/>
    <limit lower="-0.5236" upper="1.4835" effort="0.3" velocity="3.14159"/>
  </joint>
  <joint name="f1_mount" type="fixed">
    <parent link="hand_base"/>
    <child link="f1_base"/>
    <origin xyz="0.039 -0.029 0.017" rpy="0 0 -2.8159"/>
  </joint>
  <joint name="f1_j0" type="revolute">
    <parent link="f1_base"/>
    <child link="f1_knuckle"/>
    <origin xyz="0 0.015 0.17902" rpy="-1.0472 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-0.8727" upper="0.8727" effort="0.9" velocity="3.14159"/>
  </joint>
  <joint name="f1_j1" type="revolute">
    <parent link="f1_knuckle"/>
    <child link="f1_proximal"/>
    <origin xyz="0 -0.03 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.3963" upper="0.7854" effort="1.2" velocity="3.14159"/>
  </joint>
  <joint name="f1_j2" type="revolute">
    <parent link="f1_proximal"/>
    <child link="f1_middle"/>
    <origin xyz="0 -0.05 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.3963" effort="0.7" velocity="3.14159"/>
  </joint>
  <joint name="f1_j3" type="revolute">
    <parent link="f1_middle"/>
    <child link="f1_distal"/>
    <origin xyz="0 -0.035 0" rpy="-1.570796327 0 -3.141592654"/>
    <axis xyz="-1 0 0"/>
    <limit lower="-0.5236" upper="1.4835" effort="0.3" velocity="3.14159"/>
  </joint>
  <joint name="f2_mount" type="fixed">
    <parent link="hand_base"/>
    <child link="f2_base"/>
    <origin xyz="-0.039 -0.029 0.017" rpy="0 0 2.8159"/>
  </joint>
  <joint name="f2_j0" type="revolute">
    <parent link="f2_base"/>
    <child link="f2_knuckle"/>
    <origin xyz="0 0.015 0.17902" rpy="-1.0472 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-0.8727" upper="0.8727" effort="0.9" velocity="3.14159"/>
  </joint>
  <joint name="f2_j1" type="revolute">
    <parent link="f2_knuckle"/>
    <child link="f2_proximal"/>
    <origin xyz="0 -0.03 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.3963" upper="0.7854" effort="1.2" velocity="3.14159"/>
  </joint>
  <joint name="f2_j2" type="revolute">
    <parent link="f2_proximal"/>
    <child link="f2_middle"/>
    <origin xyz="0 -0.05 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.3963" effort="0.7" velocity="3.14159"/>
  </joint>
  <joint name="f2_j3" type="revolute">
    <parent link="f2_middle"/>
    <child link="f2_distal"/>
    <origin xyz="0 -0.035 0" rpy="-1.570796327 0 -3.141592654"/>
    <axis xyz="-1 0 0"/>
    <limit lower="-0.5236" upper="1.4835" effort="0.3" velocity="3.14159"/>
  </joint>
</robot>
