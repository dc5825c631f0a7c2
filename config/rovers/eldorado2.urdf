<?xml version="1.0"?>
<!-- El-Dorado II (Tohoku SRL), the paper's rover: the one source of its model (config/rovers/eldorado2.yaml; docs/rovers.md). SI units. Body 24 kg, rockers 2 x 2 kg, steering brackets 4 x 1 kg, wheels 4 x 2 kg (40 kg); l 0.25, d 0.22, h 0.20 m; wheel r 92 mm, b 110 mm, 30 lugs of 10 mm; wheel torque 15 N m, speed 3 rad/s; steering +-1.2 rad; rockers +-0.5 rad. Dimensions and masses other than the wheel are assumptions. Written by the former sim_bridge/urdf.py from the deleted rover preset; edit this file. -->
<robot name="ElDoradoII">
  <material name="grey"><color rgba="0.6 0.6 0.6 1"/></material>
  <material name="dark"><color rgba="0.2 0.2 0.2 1"/></material>
  <material name="gold"><color rgba="0.85 0.65 0.2 1"/></material>
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <mass value="24"/>
      <inertia ixx="0.2088" ixy="0" ixz="0" iyy="0.5288" iyz="0" izz="0.68"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <geometry><box size="0.5 0.3 0.12"/></geometry>
      <material name="gold"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <geometry><box size="0.5 0.3 0.12"/></geometry>
    </collision>
  </link>
  <link name="rocker_left">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="2"/>
      <inertia ixx="0.000416667" ixy="0" ixz="0" iyy="0.0418167" iyz="0" izz="0.0419333"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.5 0.04 0.03"/></geometry>
      <material name="dark"/>
    </visual>
  </link>
  <joint name="rocker_left_joint" type="revolute">
    <parent link="base_link"/>
    <child link="rocker_left"/>
    <origin xyz="0 0.22 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.5" upper="0.5" effort="1000" velocity="10"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <link name="steering_1">
    <inertial>
      <origin xyz="0 0 -0.1" rpy="0 0 0"/>
      <mass value="1"/>
      <inertia ixx="0.00354167" ixy="0" ixz="0" iyy="0.00354167" iyz="0" izz="0.000416667"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.1" rpy="0 0 0"/>
      <geometry><box size="0.05 0.05 0.2"/></geometry>
      <material name="dark"/>
    </visual>
  </link>
  <joint name="steering_1_joint" type="revolute">
    <parent link="rocker_left"/>
    <child link="steering_1"/>
    <origin xyz="0.25 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.2" upper="1.2" effort="1000" velocity="5"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <link name="wheel_1">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="2"/>
      <inertia ixx="0.00624867" ixy="0" ixz="0" iyy="0.008464" iyz="0" izz="0.00624867"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5708 0 0"/>
      <geometry><cylinder radius="0.092" length="0.11"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="1.5708 0 0"/>
      <geometry><cylinder radius="0.092" length="0.11"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 0 0.097" rpy="0 0 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0.0201674 0 0.0948803" rpy="0 0.20944 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0.0394535 0 0.0886139" rpy="0 0.418879 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0.0570152 0 0.0784746" rpy="0 0.628319 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0.072085 0 0.0649057" rpy="0 0.837758 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0.0840045 0 0.0485" rpy="0 1.0472 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0.0922525 0 0.0299746" rpy="0 1.25664 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0.0964686 0 0.0101393" rpy="0 1.46608 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0.0964686 0 -0.0101393" rpy="0 1.67552 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0.0922525 0 -0.0299746" rpy="0 1.88496 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0.0840045 0 -0.0485" rpy="0 2.0944 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0.072085 0 -0.0649057" rpy="0 2.30383 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0.0570152 0 -0.0784746" rpy="0 2.51327 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0.0394535 0 -0.0886139" rpy="0 2.72271 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0.0201674 0 -0.0948803" rpy="0 2.93215 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="5.49557e-17 0 -0.097" rpy="0 3.14159 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="-0.0201674 0 -0.0948803" rpy="0 3.35103 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="-0.0394535 0 -0.0886139" rpy="0 3.56047 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="-0.0570152 0 -0.0784746" rpy="0 3.76991 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="-0.072085 0 -0.0649057" rpy="0 3.97935 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="-0.0840045 0 -0.0485" rpy="0 4.18879 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="-0.0922525 0 -0.0299746" rpy="0 4.39823 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="-0.0964686 0 -0.0101393" rpy="0 4.60767 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="-0.0964686 0 0.0101393" rpy="0 4.81711 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="-0.0922525 0 0.0299746" rpy="0 5.02655 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="-0.0840045 0 0.0485" rpy="0 5.23599 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="-0.072085 0 0.0649057" rpy="0 5.44543 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="-0.0570152 0 0.0784746" rpy="0 5.65487 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="-0.0394535 0 0.0886139" rpy="0 5.86431 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="-0.0201674 0 0.0948803" rpy="0 6.07375 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
  </link>
  <joint name="wheel_1_joint" type="continuous">
    <parent link="steering_1"/>
    <child link="wheel_1"/>
    <origin xyz="0 0 -0.2" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="15" velocity="3"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <link name="steering_2">
    <inertial>
      <origin xyz="0 0 -0.1" rpy="0 0 0"/>
      <mass value="1"/>
      <inertia ixx="0.00354167" ixy="0" ixz="0" iyy="0.00354167" iyz="0" izz="0.000416667"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.1" rpy="0 0 0"/>
      <geometry><box size="0.05 0.05 0.2"/></geometry>
      <material name="dark"/>
    </visual>
  </link>
  <joint name="steering_2_joint" type="revolute">
    <parent link="rocker_left"/>
    <child link="steering_2"/>
    <origin xyz="-0.25 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.2" upper="1.2" effort="1000" velocity="5"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <link name="wheel_2">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="2"/>
      <inertia ixx="0.00624867" ixy="0" ixz="0" iyy="0.008464" iyz="0" izz="0.00624867"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5708 0 0"/>
      <geometry><cylinder radius="0.092" length="0.11"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="1.5708 0 0"/>
      <geometry><cylinder radius="0.092" length="0.11"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 0 0.097" rpy="0 0 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0.0201674 0 0.0948803" rpy="0 0.20944 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0.0394535 0 0.0886139" rpy="0 0.418879 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0.0570152 0 0.0784746" rpy="0 0.628319 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0.072085 0 0.0649057" rpy="0 0.837758 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0.0840045 0 0.0485" rpy="0 1.0472 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0.0922525 0 0.0299746" rpy="0 1.25664 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0.0964686 0 0.0101393" rpy="0 1.46608 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0.0964686 0 -0.0101393" rpy="0 1.67552 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0.0922525 0 -0.0299746" rpy="0 1.88496 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0.0840045 0 -0.0485" rpy="0 2.0944 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0.072085 0 -0.0649057" rpy="0 2.30383 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0.0570152 0 -0.0784746" rpy="0 2.51327 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0.0394535 0 -0.0886139" rpy="0 2.72271 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0.0201674 0 -0.0948803" rpy="0 2.93215 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="5.49557e-17 0 -0.097" rpy="0 3.14159 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="-0.0201674 0 -0.0948803" rpy="0 3.35103 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="-0.0394535 0 -0.0886139" rpy="0 3.56047 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="-0.0570152 0 -0.0784746" rpy="0 3.76991 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="-0.072085 0 -0.0649057" rpy="0 3.97935 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="-0.0840045 0 -0.0485" rpy="0 4.18879 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="-0.0922525 0 -0.0299746" rpy="0 4.39823 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="-0.0964686 0 -0.0101393" rpy="0 4.60767 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="-0.0964686 0 0.0101393" rpy="0 4.81711 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="-0.0922525 0 0.0299746" rpy="0 5.02655 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="-0.0840045 0 0.0485" rpy="0 5.23599 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="-0.072085 0 0.0649057" rpy="0 5.44543 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="-0.0570152 0 0.0784746" rpy="0 5.65487 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="-0.0394535 0 0.0886139" rpy="0 5.86431 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="-0.0201674 0 0.0948803" rpy="0 6.07375 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
  </link>
  <joint name="wheel_2_joint" type="continuous">
    <parent link="steering_2"/>
    <child link="wheel_2"/>
    <origin xyz="0 0 -0.2" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="15" velocity="3"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <link name="rocker_right">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="2"/>
      <inertia ixx="0.000416667" ixy="0" ixz="0" iyy="0.0418167" iyz="0" izz="0.0419333"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.5 0.04 0.03"/></geometry>
      <material name="dark"/>
    </visual>
  </link>
  <joint name="rocker_right_joint" type="revolute">
    <parent link="base_link"/>
    <child link="rocker_right"/>
    <origin xyz="0 -0.22 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.5" upper="0.5" effort="1000" velocity="10"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <link name="steering_3">
    <inertial>
      <origin xyz="0 0 -0.1" rpy="0 0 0"/>
      <mass value="1"/>
      <inertia ixx="0.00354167" ixy="0" ixz="0" iyy="0.00354167" iyz="0" izz="0.000416667"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.1" rpy="0 0 0"/>
      <geometry><box size="0.05 0.05 0.2"/></geometry>
      <material name="dark"/>
    </visual>
  </link>
  <joint name="steering_3_joint" type="revolute">
    <parent link="rocker_right"/>
    <child link="steering_3"/>
    <origin xyz="-0.25 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.2" upper="1.2" effort="1000" velocity="5"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <link name="wheel_3">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="2"/>
      <inertia ixx="0.00624867" ixy="0" ixz="0" iyy="0.008464" iyz="0" izz="0.00624867"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5708 0 0"/>
      <geometry><cylinder radius="0.092" length="0.11"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="1.5708 0 0"/>
      <geometry><cylinder radius="0.092" length="0.11"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 0 0.097" rpy="0 0 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0.0201674 0 0.0948803" rpy="0 0.20944 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0.0394535 0 0.0886139" rpy="0 0.418879 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0.0570152 0 0.0784746" rpy="0 0.628319 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0.072085 0 0.0649057" rpy="0 0.837758 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0.0840045 0 0.0485" rpy="0 1.0472 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0.0922525 0 0.0299746" rpy="0 1.25664 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0.0964686 0 0.0101393" rpy="0 1.46608 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0.0964686 0 -0.0101393" rpy="0 1.67552 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0.0922525 0 -0.0299746" rpy="0 1.88496 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0.0840045 0 -0.0485" rpy="0 2.0944 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0.072085 0 -0.0649057" rpy="0 2.30383 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0.0570152 0 -0.0784746" rpy="0 2.51327 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0.0394535 0 -0.0886139" rpy="0 2.72271 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0.0201674 0 -0.0948803" rpy="0 2.93215 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="5.49557e-17 0 -0.097" rpy="0 3.14159 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="-0.0201674 0 -0.0948803" rpy="0 3.35103 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="-0.0394535 0 -0.0886139" rpy="0 3.56047 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="-0.0570152 0 -0.0784746" rpy="0 3.76991 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="-0.072085 0 -0.0649057" rpy="0 3.97935 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="-0.0840045 0 -0.0485" rpy="0 4.18879 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="-0.0922525 0 -0.0299746" rpy="0 4.39823 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="-0.0964686 0 -0.0101393" rpy="0 4.60767 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="-0.0964686 0 0.0101393" rpy="0 4.81711 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="-0.0922525 0 0.0299746" rpy="0 5.02655 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="-0.0840045 0 0.0485" rpy="0 5.23599 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="-0.072085 0 0.0649057" rpy="0 5.44543 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="-0.0570152 0 0.0784746" rpy="0 5.65487 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="-0.0394535 0 0.0886139" rpy="0 5.86431 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="-0.0201674 0 0.0948803" rpy="0 6.07375 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
  </link>
  <joint name="wheel_3_joint" type="continuous">
    <parent link="steering_3"/>
    <child link="wheel_3"/>
    <origin xyz="0 0 -0.2" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="15" velocity="3"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <link name="steering_4">
    <inertial>
      <origin xyz="0 0 -0.1" rpy="0 0 0"/>
      <mass value="1"/>
      <inertia ixx="0.00354167" ixy="0" ixz="0" iyy="0.00354167" iyz="0" izz="0.000416667"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.1" rpy="0 0 0"/>
      <geometry><box size="0.05 0.05 0.2"/></geometry>
      <material name="dark"/>
    </visual>
  </link>
  <joint name="steering_4_joint" type="revolute">
    <parent link="rocker_right"/>
    <child link="steering_4"/>
    <origin xyz="0.25 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.2" upper="1.2" effort="1000" velocity="5"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <link name="wheel_4">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="2"/>
      <inertia ixx="0.00624867" ixy="0" ixz="0" iyy="0.008464" iyz="0" izz="0.00624867"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5708 0 0"/>
      <geometry><cylinder radius="0.092" length="0.11"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="1.5708 0 0"/>
      <geometry><cylinder radius="0.092" length="0.11"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 0 0.097" rpy="0 0 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0.0201674 0 0.0948803" rpy="0 0.20944 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0.0394535 0 0.0886139" rpy="0 0.418879 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0.0570152 0 0.0784746" rpy="0 0.628319 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0.072085 0 0.0649057" rpy="0 0.837758 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0.0840045 0 0.0485" rpy="0 1.0472 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0.0922525 0 0.0299746" rpy="0 1.25664 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0.0964686 0 0.0101393" rpy="0 1.46608 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0.0964686 0 -0.0101393" rpy="0 1.67552 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0.0922525 0 -0.0299746" rpy="0 1.88496 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0.0840045 0 -0.0485" rpy="0 2.0944 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0.072085 0 -0.0649057" rpy="0 2.30383 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0.0570152 0 -0.0784746" rpy="0 2.51327 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0.0394535 0 -0.0886139" rpy="0 2.72271 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0.0201674 0 -0.0948803" rpy="0 2.93215 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="5.49557e-17 0 -0.097" rpy="0 3.14159 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="-0.0201674 0 -0.0948803" rpy="0 3.35103 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="-0.0394535 0 -0.0886139" rpy="0 3.56047 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="-0.0570152 0 -0.0784746" rpy="0 3.76991 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="-0.072085 0 -0.0649057" rpy="0 3.97935 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="-0.0840045 0 -0.0485" rpy="0 4.18879 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="-0.0922525 0 -0.0299746" rpy="0 4.39823 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="-0.0964686 0 -0.0101393" rpy="0 4.60767 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="-0.0964686 0 0.0101393" rpy="0 4.81711 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="-0.0922525 0 0.0299746" rpy="0 5.02655 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="-0.0840045 0 0.0485" rpy="0 5.23599 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="-0.072085 0 0.0649057" rpy="0 5.44543 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="-0.0570152 0 0.0784746" rpy="0 5.65487 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="-0.0394535 0 0.0886139" rpy="0 5.86431 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="-0.0201674 0 0.0948803" rpy="0 6.07375 0"/>
      <geometry><box size="0.004 0.11 0.01"/></geometry>
      <material name="grey"/>
    </visual>
  </link>
  <joint name="wheel_4_joint" type="continuous">
    <parent link="steering_4"/>
    <child link="wheel_4"/>
    <origin xyz="0 0 -0.2" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="15" velocity="3"/>
    <dynamics damping="0" friction="0"/>
  </joint>
</robot>
