<?xml version="1.0"?>
<!-- Wonik Robotics Allegro hand (right), primitive geometry sized to the real links
     (kinflow-grippers, Apache-2.0). 4 fingers x 4 revolute joints. Link frames coincide with the MuJoCo
     Menagerie bodies: palm z along the fingers, x out of the palm face (palmar side), y towards the index
     finger; j0 abducts (thumb: rotates into opposition), j1..j3 flex (positive = close) towards +x.
     The rubber fingertip pads face +x of each *_tip link. -->
<robot name="allegro_right">
  <link name="palm">
    <!-- palm (base link) -->
    <inertial>
      <origin xyz="-0.0093 0 -0.0475"/>
      <mass value="0.35136"/>
      <inertia ixx="0.0006381" iyy="0.000313" izz="0.0004226" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <collision name="palm">
      <origin xyz="-0.0093 0 -0.0475" rpy="0 0 0"/>
      <geometry><box size="0.0408 0.113 0.095"/></geometry>
    </collision>
  </link>
  <link name="ff_base">
    <inertial>
      <origin xyz="0 0 0.0082"/>
      <mass value="0.00723"/>
      <inertia ixx="6.179e-07" iyy="3.936e-07" izz="6.873e-07" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <collision name="ff_base">
      <origin xyz="0 0 0.0082" rpy="0 0 0"/>
      <geometry><box size="0.0196 0.0275 0.0164"/></geometry>
    </collision>
  </link>
  <link name="ff_proximal">
    <inertial>
      <origin xyz="0 0 0.022179"/>
      <mass value="0.02728"/>
      <inertia ixx="1.008e-05" iyy="9.283e-06" izz="2.435e-06" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <collision name="ff_proximal">
      <origin xyz="0 0 0.027" rpy="0 0 0"/>
      <geometry><box size="0.0196 0.0275 0.054"/></geometry>
    </collision>
    <collision name="ff_proximal_hinge">
      <origin xyz="0 0 0" rpy="-1.570796 0 0"/>
      <geometry><cylinder radius="0.0098" length="0.0275"/></geometry>
    </collision>
  </link>
  <link name="ff_medial">
    <inertial>
      <origin xyz="0 0 0.014705"/>
      <mass value="0.01846"/>
      <inertia ixx="4.121e-06" iyy="3.592e-06" izz="1.615e-06" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <collision name="ff_medial">
      <origin xyz="0 0 0.0192" rpy="0 0 0"/>
      <geometry><box size="0.0196 0.0275 0.0384"/></geometry>
    </collision>
    <collision name="ff_medial_hinge">
      <origin xyz="0 0 0" rpy="-1.570796 0 0"/>
      <geometry><cylinder radius="0.0098" length="0.0275"/></geometry>
    </collision>
  </link>
  <link name="ff_distal">
    <inertial>
      <origin xyz="0 0 0.004615"/>
      <mass value="0.00751"/>
      <inertia ixx="6.824e-07" iyy="4.822e-07" izz="6.113e-07" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <collision name="ff_distal">
      <origin xyz="0 0 0.008" rpy="0 0 0"/>
      <geometry><box size="0.0196 0.0275 0.016"/></geometry>
    </collision>
    <collision name="ff_distal_hinge">
      <origin xyz="0 0 0" rpy="-1.570796 0 0"/>
      <geometry><cylinder radius="0.0098" length="0.0275"/></geometry>
    </collision>
  </link>
  <link name="ff_tip">
    <!-- rubber fingertip -->
    <inertial>
      <origin xyz="0 0 0.0212"/>
      <mass value="0.00684"/>
      <inertia ixx="6.856e-07" iyy="6.856e-07" izz="4.344e-07" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <collision name="ff_tip">
      <origin xyz="0 0 0.0212" rpy="0 0 0"/>
      <geometry><cylinder radius="0.012" length="0.035"/></geometry>
    </collision>
  </link>
  <link name="mf_base">
    <inertial>
      <origin xyz="0 0 0.0082"/>
      <mass value="0.00723"/>
      <inertia ixx="6.179e-07" iyy="3.936e-07" izz="6.873e-07" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <collision name="mf_base">
      <origin xyz="0 0 0.0082" rpy="0 0 0"/>
      <geometry><box size="0.0196 0.0275 0.0164"/></geometry>
    </collision>
  </link>
  <link name="mf_proximal">
    <inertial>
      <origin xyz="0 0 0.022179"/>
      <mass value="0.02728"/>
      <inertia ixx="1.008e-05" iyy="9.283e-06" izz="2.435e-06" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <collision name="mf_proximal">
      <origin xyz="0 0 0.027" rpy="0 0 0"/>
      <geometry><box size="0.0196 0.0275 0.054"/></geometry>
    </collision>
    <collision name="mf_proximal_hinge">
      <origin xyz="0 0 0" rpy="-1.570796 0 0"/>
      <geometry><cylinder radius="0.0098" length="0.0275"/></geometry>
    </collision>
  </link>
  <link name="mf_medial">
    <inertial>
      <origin xyz="0 0 0.014705"/>
      <mass value="0.01846"/>
      <inertia ixx="4.121e-06" iyy="3.592e-06" izz="1.615e-06" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <collision name="mf_medial">
      <origin xyz="0 0 0.0192" rpy="0 0 0"/>
      <geometry><box size="0.0196 0.0275 0.0384"/></geometry>
    </collision>
    <collision name="mf_medial_hinge">
      <origin xyz="0 0 0" rpy="-1.570796 0 0"/>
      <geometry><cylinder radius="0.0098" length="0.0275"/></geometry>
    </collision>
  </link>
  <link name="mf_distal">
    <inertial>
      <origin xyz="0 0 0.004615"/>
      <mass value="0.00751"/>
      <inertia ixx="6.824e-07" iyy="4.822e-07" izz="6.113e-07" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <collision name="mf_distal">
      <origin xyz="0 0 0.008" rpy="0 0 0"/>
      <geometry><box size="0.0196 0.0275 0.016"/></geometry>
    </collision>
    <collision name="mf_distal_hinge">
      <origin xyz="0 0 0" rpy="-1.570796 0 0"/>
      <geometry><cylinder radius="0.0098" length="0.0275"/></geometry>
    </collision>
  </link>
  <link name="mf_tip">
    <!-- rubber fingertip -->
    <inertial>
      <origin xyz="0 0 0.0212"/>
      <mass value="0.00684"/>
      <inertia ixx="6.856e-07" iyy="6.856e-07" izz="4.344e-07" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <collision name="mf_tip">
      <origin xyz="0 0 0.0212" rpy="0 0 0"/>
      <geometry><cylinder radius="0.012" length="0.035"/></geometry>
    </collision>
  </link>
  <link name="rf_base">
    <inertial>
      <origin xyz="0 0 0.0082"/>
      <mass value="0.00723"/>
      <inertia ixx="6.179e-07" iyy="3.936e-07" izz="6.873e-07" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <collision name="rf_base">
      <origin xyz="0 0 0.0082" rpy="0 0 0"/>
      <geometry><box size="0.0196 0.0275 0.0164"/></geometry>
    </collision>
  </link>
  <link name="rf_proximal">
    <inertial>
      <origin xyz="0 0 0.022179"/>
      <mass value="0.02728"/>
      <inertia ixx="1.008e-05" iyy="9.283e-06" izz="2.435e-06" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <collision name="rf_proximal">
      <origin xyz="0 0 0.027" rpy="0 0 0"/>
      <geometry><box size="0.0196 0.0275 0.054"/></geometry>
    </collision>
    <collision name="rf_proximal_hinge">
      <origin xyz="0 0 0" rpy="-1.570796 0 0"/>
      <geometry><cylinder radius="0.0098" length="0.0275"/></geometry>
    </collision>
  </link>
  <link name="rf_medial">
    <inertial>
      <origin xyz="0 0 0.014705"/>
      <mass value="0.01846"/>
      <inertia ixx="4.121e-06" iyy="3.592e-06" izz="1.615e-06" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <collision name="rf_medial">
      <origin xyz="0 0 0.0192" rpy="0 0 0"/>
      <geometry><box size="0.0196 0.0275 0.0384"/></geometry>
    </collision>
    <collision name="rf_medial_hinge">
      <origin xyz="0 0 0" rpy="-1.570796 0 0"/>
      <geometry><cylinder radius="0.0098" length="0.0275"/></geometry>
    </collision>
  </link>
  <link name="rf_distal">
    <inertial>
      <origin xyz="0 0 0.004615"/>
      <mass value="0.00751"/>
      <inertia ixx="6.824e-07" iyy="4.822e-07" izz="6.113e-07" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <collision name="rf_distal">
      <origin xyz="0 0 0.008" rpy="0 0 0"/>
      <geometry><box size="0.0196 0.0275 0.016"/></geometry>
    </collision>
    <collision name="rf_distal_hinge">
      <origin xyz="0 0 0" rpy="-1.570796 0 0"/>
      <geometry><cylinder radius="0.0098" length="0.0275"/></geometry>
    </collision>
  </link>
  <link name="rf_tip">
    <!-- rubber fingertip -->
    <inertial>
      <origin xyz="0 0 0.0212"/>
      <mass value="0.00684"/>
      <inertia ixx="6.856e-07" iyy="6.856e-07" izz="4.344e-07" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <collision name="rf_tip">
      <origin xyz="0 0 0.0212" rpy="0 0 0"/>
      <geometry><cylinder radius="0.012" length="0.035"/></geometry>
    </collision>
  </link>
  <link name="th_base">
    <inertial>
      <origin xyz="-0.0179 0.009 0.0145"/>
      <mass value="0.03826"/>
      <inertia ixx="1.029e-05" iyy="1.069e-05" izz="7.772e-06" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <collision name="th_base">
      <origin xyz="-0.0179 0.009 0.0145" rpy="0 0 0"/>
      <geometry><box size="0.0358 0.034 0.0455"/></geometry>
    </collision>
  </link>
  <link name="th_proximal">
    <inertial>
      <origin xyz="0 0 0.00885"/>
      <mass value="0.00722"/>
      <inertia ixx="6.434e-07" iyy="4.196e-07" izz="6.861e-07" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <collision name="th_proximal">
      <origin xyz="0 0 0.00885" rpy="0 0 0"/>
      <geometry><box size="0.0196 0.0275 0.0177"/></geometry>
    </collision>
  </link>
  <link name="th_medial">
    <inertial>
      <origin xyz="0 0 0.020923"/>
      <mass value="0.0225"/>
      <inertia ixx="7.698e-06" iyy="7.043e-06" izz="2.003e-06" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <collision name="th_medial">
      <origin xyz="0 0 0.0257" rpy="0 0 0"/>
      <geometry><box size="0.0196 0.0275 0.0514"/></geometry>
    </collision>
    <collision name="th_medial_hinge">
      <origin xyz="0 0 0" rpy="-1.570796 0 0"/>
      <geometry><cylinder radius="0.0098" length="0.0275"/></geometry>
    </collision>
  </link>
  <link name="th_distal">
    <inertial>
      <origin xyz="0 0 0.011428"/>
      <mass value="0.01633"/>
      <inertia ixx="2.803e-06" iyy="2.342e-06" izz="1.409e-06" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <collision name="th_distal">
      <origin xyz="0 0 0.0157" rpy="0 0 0"/>
      <geometry><box size="0.0196 0.0275 0.0314"/></geometry>
    </collision>
    <collision name="th_distal_hinge">
      <origin xyz="0 0 0" rpy="-1.570796 0 0"/>
      <geometry><cylinder radius="0.0098" length="0.0275"/></geometry>
    </collision>
  </link>
  <link name="th_tip">
    <!-- rubber fingertip -->
    <inertial>
      <origin xyz="0 0 0.0368"/>
      <mass value="0.00684"/>
      <inertia ixx="6.856e-07" iyy="6.856e-07" izz="4.344e-07" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <collision name="th_tip">
      <origin xyz="0 0 0.0368" rpy="0 0 0"/>
      <geometry><cylinder radius="0.012" length="0.035"/></geometry>
    </collision>
  </link>
  <joint name="ffj0" type="revolute">
    <parent link="palm"/>
    <child link="ff_base"/>
    <origin xyz="0 0.0435 -0.001542" rpy="-0.087266507 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.47" upper="0.47" effort="0.7" velocity="6"/>
  </joint>
  <joint name="ffj1" type="revolute">
    <parent link="ff_base"/>
    <child link="ff_proximal"/>
    <origin xyz="0 0 0.0164" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.196" upper="1.61" effort="0.7" velocity="6"/>
  </joint>
  <joint name="ffj2" type="revolute">
    <parent link="ff_proximal"/>
    <child link="ff_medial"/>
    <origin xyz="0 0 0.054" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.174" upper="1.709" effort="0.7" velocity="6"/>
  </joint>
  <joint name="ffj3" type="revolute">
    <parent link="ff_medial"/>
    <child link="ff_distal"/>
    <origin xyz="0 0 0.0384" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.227" upper="1.618" effort="0.7" velocity="6"/>
  </joint>
  <joint name="ff_tip_joint" type="fixed">
    <parent link="ff_distal"/>
    <child link="ff_tip"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <joint name="mfj0" type="revolute">
    <parent link="palm"/>
    <child link="mf_base"/>
    <origin xyz="0 0 0.0007" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.47" upper="0.47" effort="0.7" velocity="6"/>
  </joint>
  <joint name="mfj1" type="revolute">
    <parent link="mf_base"/>
    <child link="mf_proximal"/>
    <origin xyz="0 0 0.0164" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.196" upper="1.61" effort="0.7" velocity="6"/>
  </joint>
  <joint name="mfj2" type="revolute">
    <parent link="mf_proximal"/>
    <child link="mf_medial"/>
    <origin xyz="0 0 0.054" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.174" upper="1.709" effort="0.7" velocity="6"/>
  </joint>
  <joint name="mfj3" type="revolute">
    <parent link="mf_medial"/>
    <child link="mf_distal"/>
    <origin xyz="0 0 0.0384" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.227" upper="1.618" effort="0.7" velocity="6"/>
  </joint>
  <joint name="mf_tip_joint" type="fixed">
    <parent link="mf_distal"/>
    <child link="mf_tip"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <joint name="rfj0" type="revolute">
    <parent link="palm"/>
    <child link="rf_base"/>
    <origin xyz="0 -0.0435 -0.001542" rpy="0.087266507 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.47" upper="0.47" effort="0.7" velocity="6"/>
  </joint>
  <joint name="rfj1" type="revolute">
    <parent link="rf_base"/>
    <child link="rf_proximal"/>
    <origin xyz="0 0 0.0164" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.196" upper="1.61" effort="0.7" velocity="6"/>
  </joint>
  <joint name="rfj2" type="revolute">
    <parent link="rf_proximal"/>
    <child link="rf_medial"/>
    <origin xyz="0 0 0.054" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.174" upper="1.709" effort="0.7" velocity="6"/>
  </joint>
  <joint name="rfj3" type="revolute">
    <parent link="rf_medial"/>
    <child link="rf_distal"/>
    <origin xyz="0 0 0.0384" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.227" upper="1.618" effort="0.7" velocity="6"/>
  </joint>
  <joint name="rf_tip_joint" type="fixed">
    <parent link="rf_distal"/>
    <child link="rf_tip"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <joint name="thj0" type="revolute">
    <parent link="palm"/>
    <child link="th_base"/>
    <origin xyz="-0.0182 0.019333 -0.045987" rpy="3.141592654 -1.483528621 1.570796327"/>
    <axis xyz="-1 0 0"/>
    <limit lower="0.263" upper="1.396" effort="0.7" velocity="6"/>
  </joint>
  <joint name="thj1" type="revolute">
    <parent link="th_base"/>
    <child link="th_proximal"/>
    <origin xyz="-0.027 0.005 0.0399" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.105" upper="1.163" effort="0.7" velocity="6"/>
  </joint>
  <joint name="thj2" type="revolute">
    <parent link="th_proximal"/>
    <child link="th_medial"/>
    <origin xyz="0 0 0.0177" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.189" upper="1.644" effort="0.7" velocity="6"/>
  </joint>
  <joint name="thj3" type="revolute">
    <parent link="th_medial"/>
    <child link="th_distal"/>
    <origin xyz="0 0 0.0514" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.162" upper="1.719" effort="0.7" velocity="6"/>
  </joint>
  <joint name="th_tip_joint" type="fixed">
    <parent link="th_distal"/>
    <child link="th_tip"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
</robot>
