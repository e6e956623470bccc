<?xml version="1.0"?>
<!-- Shadow Dexterous Hand E3M5, right, 22 DoF without the wrist; base link = palm (kinflow-grippers, Apache-2.0).
     Primitive collision geometry only (URDF cylinder = capsule of the same radius and length).
     Frames: palm z toward the fingers, -y out of the palm (palmar side), J1..J3 flex about +x. -->
<robot name="shadow_hand_right">
  <link name="palm">
    <inertial>
      <origin xyz="0 0 0.035"/>
      <mass value="0.3"/>
      <inertia ixx="3.5810e-04" iyy="5.2870e-04" izz="1.9100e-04" ixy="0.0000e+00" ixz="0.0000e+00" iyz="0.0000e+00"/>
    </inertial>
    <collision name="palm_back">
      <origin xyz="0.011 0.0085 0.038"/>
      <geometry><box size="0.062 0.007 0.098"/></geometry>
    </collision>
    <collision name="palm_core">
      <origin xyz="-0.002 -0.0035 0.038"/>
      <geometry><box size="0.036 0.017 0.098"/></geometry>
    </collision>
    <collision name="palm_ff_base">
      <origin xyz="0.029 -0.0035 0.082"/>
      <geometry><box size="0.026 0.017 0.01"/></geometry>
    </collision>
    <collision name="palm_ff_slope">
      <origin xyz="0.0265 -0.001 0.07" rpy="0.2 0 0.25"/>
      <geometry><box size="0.026 0.014 0.018"/></geometry>
    </collision>
    <collision name="palm_thumb_root">
      <origin xyz="0.0315 -0.0085 0.001"/>
      <geometry><box size="0.021 0.027 0.024"/></geometry>
    </collision>
    <collision name="palm_thenar">
      <origin xyz="0.0125 -0.015 0.004" rpy="0 0 -0.480001"/>
      <geometry><box size="0.022 0.005 0.03"/></geometry>
    </collision>
    <collision name="palm_top">
      <origin xyz="0.011 0 0.089"/>
      <geometry><box size="0.018 0.024 0.004"/></geometry>
    </collision>
    <collision name="palm_lf_side">
      <origin xyz="-0.03 0 0.009"/>
      <geometry><box size="0.02 0.024 0.04"/></geometry>
    </collision>
  </link>
  <link name="ffknuckle">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="0.008"/>
      <inertia ixx="2.6000e-07" iyy="2.6000e-07" izz="3.2000e-07" ixy="0.0000e+00" ixz="0.0000e+00" iyz="0.0000e+00"/>
    </inertial>
    <collision name="ffknuckle">
      <origin xyz="0 0 0"/>
      <geometry><sphere radius="0.009"/></geometry>
    </collision>
  </link>
  <link name="ffproximal">
    <inertial>
      <origin xyz="0 0 0.0225"/>
      <mass value="0.03"/>
      <inertia ixx="9.8000e-06" iyy="1.0000e-05" izz="1.8000e-06" ixy="0.0000e+00" ixz="0.0000e+00" iyz="0.0000e+00"/>
    </inertial>
    <collision name="ffproximal">
      <origin xyz="0 0 0.025"/>
      <geometry><cylinder radius="0.009" length="0.058"/></geometry>
    </collision>
  </link>
  <link name="ffmiddle">
    <inertial>
      <origin xyz="0 0 0.0125"/>
      <mass value="0.017"/>
      <inertia ixx="2.6000e-06" iyy="2.7000e-06" izz="8.7000e-07" ixy="0.0000e+00" ixz="0.0000e+00" iyz="0.0000e+00"/>
    </inertial>
    <collision name="ffmiddle">
      <origin xyz="0 0 0.0125"/>
      <geometry><cylinder radius="0.009" length="0.043"/></geometry>
    </collision>
  </link>
  <link name="ffdistal">
    <inertial>
      <origin xyz="0 0 0.013077"/>
      <mass value="0.013"/>
      <inertia ixx="1.1209e-06" iyy="1.2809e-06" izz="5.3000e-07" ixy="0.0000e+00" ixz="0.0000e+00" iyz="0.0000e+00"/>
    </inertial>
    <collision name="ffdistal">
      <origin xyz="0 0 0.01825"/>
      <geometry><cylinder radius="0.0075" length="0.0275"/></geometry>
    </collision>
  </link>
  <link name="mfknuckle">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="0.008"/>
      <inertia ixx="2.6000e-07" iyy="2.6000e-07" izz="3.2000e-07" ixy="0.0000e+00" ixz="0.0000e+00" iyz="0.0000e+00"/>
    </inertial>
    <collision name="mfknuckle">
      <origin xyz="0 0 0"/>
      <geometry><sphere radius="0.009"/></geometry>
    </collision>
  </link>
  <link name="mfproximal">
    <inertial>
      <origin xyz="0 0 0.0225"/>
      <mass value="0.03"/>
      <inertia ixx="9.8000e-06" iyy="1.0000e-05" izz="1.8000e-06" ixy="0.0000e+00" ixz="0.0000e+00" iyz="0.0000e+00"/>
    </inertial>
    <collision name="mfproximal">
      <origin xyz="0 0 0.025"/>
      <geometry><cylinder radius="0.009" length="0.058"/></geometry>
    </collision>
  </link>
  <link name="mfmiddle">
    <inertial>
      <origin xyz="0 0 0.0125"/>
      <mass value="0.017"/>
      <inertia ixx="2.6000e-06" iyy="2.7000e-06" izz="8.7000e-07" ixy="0.0000e+00" ixz="0.0000e+00" iyz="0.0000e+00"/>
    </inertial>
    <collision name="mfmiddle">
      <origin xyz="0 0 0.0125"/>
      <geometry><cylinder radius="0.009" length="0.043"/></geometry>
    </collision>
  </link>
  <link name="mfdistal">
    <inertial>
      <origin xyz="0 0 0.013077"/>
      <mass value="0.013"/>
      <inertia ixx="1.1209e-06" iyy="1.2809e-06" izz="5.3000e-07" ixy="0.0000e+00" ixz="0.0000e+00" iyz="0.0000e+00"/>
    </inertial>
    <collision name="mfdistal">
      <origin xyz="0 0 0.01825"/>
      <geometry><cylinder radius="0.0075" length="0.0275"/></geometry>
    </collision>
  </link>
  <link name="rfknuckle">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="0.008"/>
      <inertia ixx="2.6000e-07" iyy="2.6000e-07" izz="3.2000e-07" ixy="0.0000e+00" ixz="0.0000e+00" iyz="0.0000e+00"/>
    </inertial>
    <collision name="rfknuckle">
      <origin xyz="0 0 0"/>
      <geometry><sphere radius="0.009"/></geometry>
    </collision>
  </link>
  <link name="rfproximal">
    <inertial>
      <origin xyz="0 0 0.0225"/>
      <mass value="0.03"/>
      <inertia ixx="9.8000e-06" iyy="1.0000e-05" izz="1.8000e-06" ixy="0.0000e+00" ixz="0.0000e+00" iyz="0.0000e+00"/>
    </inertial>
    <collision name="rfproximal">
      <origin xyz="0 0 0.025"/>
      <geometry><cylinder radius="0.009" length="0.058"/></geometry>
    </collision>
  </link>
  <link name="rfmiddle">
    <inertial>
      <origin xyz="0 0 0.0125"/>
      <mass value="0.017"/>
      <inertia ixx="2.6000e-06" iyy="2.7000e-06" izz="8.7000e-07" ixy="0.0000e+00" ixz="0.0000e+00" iyz="0.0000e+00"/>
    </inertial>
    <collision name="rfmiddle">
      <origin xyz="0 0 0.0125"/>
      <geometry><cylinder radius="0.009" length="0.043"/></geometry>
    </collision>
  </link>
  <link name="rfdistal">
    <inertial>
      <origin xyz="0 0 0.013077"/>
      <mass value="0.013"/>
      <inertia ixx="1.1209e-06" iyy="1.2809e-06" izz="5.3000e-07" ixy="0.0000e+00" ixz="0.0000e+00" iyz="0.0000e+00"/>
    </inertial>
    <collision name="rfdistal">
      <origin xyz="0 0 0.01825"/>
      <geometry><cylinder radius="0.0075" length="0.0275"/></geometry>
    </collision>
  </link>
  <link name="lfmetacarpal">
    <inertial>
      <origin xyz="0 0 0.04"/>
      <mass value="0.03"/>
      <inertia ixx="1.4500e-05" iyy="1.6380e-05" izz="4.2720e-06" ixy="0.0000e+00" ixz="0.0000e+00" iyz="0.0000e+00"/>
    </inertial>
    <collision name="lfmetacarpal">
      <origin xyz="0.002 0 0.033"/>
      <geometry><box size="0.022 0.024 0.05"/></geometry>
    </collision>
  </link>
  <link name="lfknuckle">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="0.008"/>
      <inertia ixx="2.6000e-07" iyy="2.6000e-07" izz="3.2000e-07" ixy="0.0000e+00" ixz="0.0000e+00" iyz="0.0000e+00"/>
    </inertial>
    <collision name="lfknuckle">
      <origin xyz="0 0 0"/>
      <geometry><sphere radius="0.009"/></geometry>
    </collision>
  </link>
  <link name="lfproximal">
    <inertial>
      <origin xyz="0 0 0.0225"/>
      <mass value="0.03"/>
      <inertia ixx="9.8000e-06" iyy="1.0000e-05" izz="1.8000e-06" ixy="0.0000e+00" ixz="0.0000e+00" iyz="0.0000e+00"/>
    </inertial>
    <collision name="lfproximal">
      <origin xyz="0 0 0.025"/>
      <geometry><cylinder radius="0.009" length="0.058"/></geometry>
    </collision>
  </link>
  <link name="lfmiddle">
    <inertial>
      <origin xyz="0 0 0.0125"/>
      <mass value="0.017"/>
      <inertia ixx="2.6000e-06" iyy="2.7000e-06" izz="8.7000e-07" ixy="0.0000e+00" ixz="0.0000e+00" iyz="0.0000e+00"/>
    </inertial>
    <collision name="lfmiddle">
      <origin xyz="0 0 0.0125"/>
      <geometry><cylinder radius="0.009" length="0.043"/></geometry>
    </collision>
  </link>
  <link name="lfdistal">
    <inertial>
      <origin xyz="0 0 0.013077"/>
      <mass value="0.013"/>
      <inertia ixx="1.1209e-06" iyy="1.2809e-06" izz="5.3000e-07" ixy="0.0000e+00" ixz="0.0000e+00" iyz="0.0000e+00"/>
    </inertial>
    <collision name="lfdistal">
      <origin xyz="0 0 0.01825"/>
      <geometry><cylinder radius="0.0075" length="0.0275"/></geometry>
    </collision>
  </link>
  <link name="thbase">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="0.01"/>
      <inertia ixx="1.6000e-07" iyy="1.6000e-07" izz="1.6000e-07" ixy="0.0000e+00" ixz="0.0000e+00" iyz="0.0000e+00"/>
    </inertial>
    <collision name="thbase">
      <origin xyz="0 0 0"/>
      <geometry><sphere radius="0.013"/></geometry>
    </collision>
  </link>
  <link name="thproximal">
    <inertial>
      <origin xyz="0 0 0.019"/>
      <mass value="0.04"/>
      <inertia ixx="1.3600e-05" iyy="1.3600e-05" izz="3.1300e-06" ixy="0.0000e+00" ixz="0.0000e+00" iyz="0.0000e+00"/>
    </inertial>
    <collision name="thproximal">
      <origin xyz="0 0 0.02"/>
      <geometry><cylinder radius="0.0105" length="0.039"/></geometry>
    </collision>
  </link>
  <link name="thhub">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="0.005"/>
      <inertia ixx="1.0000e-06" iyy="1.0000e-06" izz="3.0000e-07" ixy="0.0000e+00" ixz="0.0000e+00" iyz="0.0000e+00"/>
    </inertial>
    <collision name="thhub">
      <origin xyz="0 0 0"/>
      <geometry><sphere radius="0.011"/></geometry>
    </collision>
  </link>
  <link name="thmiddle">
    <inertial>
      <origin xyz="0 0 0.016"/>
      <mass value="0.02"/>
      <inertia ixx="5.1000e-06" iyy="5.1000e-06" izz="1.2100e-06" ixy="0.0000e+00" ixz="0.0000e+00" iyz="0.0000e+00"/>
    </inertial>
    <collision name="thmiddle">
      <origin xyz="0 0 0.012"/>
      <geometry><cylinder radius="0.009" length="0.036"/></geometry>
    </collision>
    <collision name="thmiddle_tip">
      <origin xyz="0 0 0.03"/>
      <geometry><sphere radius="0.01"/></geometry>
    </collision>
  </link>
  <link name="thdistal">
    <inertial>
      <origin xyz="0 0 0.014559"/>
      <mass value="0.017"/>
      <inertia ixx="2.2779e-06" iyy="2.3779e-06" izz="1.0000e-06" ixy="0.0000e+00" ixz="0.0000e+00" iyz="0.0000e+00"/>
    </inertial>
    <collision name="thdistal">
      <origin xyz="0 0 0.01925"/>
      <geometry><cylinder radius="0.0095" length="0.0315"/></geometry>
    </collision>
  </link>
  <joint name="FFJ4" type="revolute">
    <parent link="palm"/>
    <child link="ffknuckle"/>
    <origin xyz="0.033 0 0.095"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.349066" upper="0.349066" effort="1" velocity="2"/>
  </joint>
  <joint name="FFJ3" type="revolute">
    <parent link="ffknuckle"/>
    <child link="ffproximal"/>
    <origin xyz="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.261799" upper="1.5708" effort="1" velocity="2"/>
  </joint>
  <joint name="FFJ2" type="revolute">
    <parent link="ffproximal"/>
    <child link="ffmiddle"/>
    <origin xyz="0 0 0.045"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.5708" effort="1" velocity="2"/>
  </joint>
  <joint name="FFJ1" type="revolute">
    <parent link="ffmiddle"/>
    <child link="ffdistal"/>
    <origin xyz="0 0 0.025"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.5708" effort="1" velocity="2"/>
  </joint>
  <joint name="MFJ4" type="revolute">
    <parent link="palm"/>
    <child link="mfknuckle"/>
    <origin xyz="0.011 0 0.099"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.349066" upper="0.349066" effort="1" velocity="2"/>
  </joint>
  <joint name="MFJ3" type="revolute">
    <parent link="mfknuckle"/>
    <child link="mfproximal"/>
    <origin xyz="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.261799" upper="1.5708" effort="1" velocity="2"/>
  </joint>
  <joint name="MFJ2" type="revolute">
    <parent link="mfproximal"/>
    <child link="mfmiddle"/>
    <origin xyz="0 0 0.045"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.5708" effort="1" velocity="2"/>
  </joint>
  <joint name="MFJ1" type="revolute">
    <parent link="mfmiddle"/>
    <child link="mfdistal"/>
    <origin xyz="0 0 0.025"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.5708" effort="1" velocity="2"/>
  </joint>
  <joint name="RFJ4" type="revolute">
    <parent link="palm"/>
    <child link="rfknuckle"/>
    <origin xyz="-0.011 0 0.095"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.349066" upper="0.349066" effort="1" velocity="2"/>
  </joint>
  <joint name="RFJ3" type="revolute">
    <parent link="rfknuckle"/>
    <child link="rfproximal"/>
    <origin xyz="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.261799" upper="1.5708" effort="1" velocity="2"/>
  </joint>
  <joint name="RFJ2" type="revolute">
    <parent link="rfproximal"/>
    <child link="rfmiddle"/>
    <origin xyz="0 0 0.045"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.5708" effort="1" velocity="2"/>
  </joint>
  <joint name="RFJ1" type="revolute">
    <parent link="rfmiddle"/>
    <child link="rfdistal"/>
    <origin xyz="0 0 0.025"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.5708" effort="1" velocity="2"/>
  </joint>
  <joint name="LFJ5" type="revolute">
    <parent link="palm"/>
    <child link="lfmetacarpal"/>
    <origin xyz="-0.033 0 0.02071"/>
    <axis xyz="0.573576 0 0.819152"/>
    <limit lower="0" upper="0.785398" effort="1" velocity="2"/>
  </joint>
  <joint name="LFJ4" type="revolute">
    <parent link="lfmetacarpal"/>
    <child link="lfknuckle"/>
    <origin xyz="0 0 0.06579"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.349066" upper="0.349066" effort="1" velocity="2"/>
  </joint>
  <joint name="LFJ3" type="revolute">
    <parent link="lfknuckle"/>
    <child link="lfproximal"/>
    <origin xyz="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.261799" upper="1.5708" effort="1" velocity="2"/>
  </joint>
  <joint name="LFJ2" type="revolute">
    <parent link="lfproximal"/>
    <child link="lfmiddle"/>
    <origin xyz="0 0 0.045"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.5708" effort="1" velocity="2"/>
  </joint>
  <joint name="LFJ1" type="revolute">
    <parent link="lfmiddle"/>
    <child link="lfdistal"/>
    <origin xyz="0 0 0.025"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.5708" effort="1" velocity="2"/>
  </joint>
  <joint name="THJ5" type="revolute">
    <parent link="palm"/>
    <child link="thbase"/>
    <origin xyz="0.034 -0.00858 0.029" rpy="0 0.785397 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-1.0472" upper="1.0472" effort="3" velocity="2"/>
  </joint>
  <joint name="THJ4" type="revolute">
    <parent link="thbase"/>
    <child link="thproximal"/>
    <origin xyz="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.22173" effort="2" velocity="2"/>
  </joint>
  <joint name="THJ3" type="revolute">
    <parent link="thproximal"/>
    <child link="thhub"/>
    <origin xyz="0 0 0.038"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.20944" upper="0.20944" effort="1" velocity="2"/>
  </joint>
  <joint name="THJ2" type="revolute">
    <parent link="thhub"/>
    <child link="thmiddle"/>
    <origin xyz="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.698132" upper="0.698132" effort="1" velocity="2"/>
  </joint>
  <joint name="THJ1" type="revolute">
    <parent link="thmiddle"/>
    <child link="thdistal"/>
    <origin xyz="0 0 0.032" rpy="0 0 -1.570796"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.261799" upper="1.5708" effort="1" velocity="2"/>
  </joint>
</robot>
