<?xml version="1.0"?>
<!-- Dual planar 3R arm of Kallu, Jie, Lee (SMCSPO reaction-force estimation), Table 1.
     Every link: m = 0.343085 kg, l = 0.2 m, uniform rod (centre of mass at l/2, m l^2/12 about it).
     Both arms move in the world x-z plane (gravity -z is in the plane); all joint axes are
     parallel to y. The bases stand 0.9636 m apart (x = -/+0.4818 m) at height 0.4 m, facing each other (the right
     arm is the left one turned by pi about z). Joint angles are relative; 0 points a link
     along its base's x axis (horizontal, towards the other arm). See docs/geometry.md. -->
<robot name="dual_arm">
  <material name="grey"><color rgba="0.5 0.5 0.5 1"/></material>
  <material name="blue"><color rgba="0.2 0.4 0.9 1"/></material>
  <material name="orange"><color rgba="0.95 0.55 0.1 1"/></material>
  <material name="red"><color rgba="0.9 0.1 0.1 1"/></material>
  <link name="world"/>
  <!-- left arm: base at x = -0.4818 m, z = 0.4 m, facing the other arm -->
  <link name="left_base_link">
    <visual><origin xyz="0 0 -0.2"/><geometry><box size="0.06 0.06 0.4"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 -0.2"/><geometry><box size="0.06 0.06 0.4"/></geometry></collision>
  </link>
  <joint name="left_base_joint" type="fixed">
    <parent link="world"/><child link="left_base_link"/>
    <origin xyz="-0.4818 0 0.4" rpy="0 0 0"/>
  </joint>
  <joint name="left_joint_1" type="revolute">
    <parent link="left_base_link"/><child link="left_link_1"/>
    <origin xyz="0.0 0 0" rpy="0 0 0"/>
    <!-- about -y: a positive angle raises the link (counter-clockwise seen from +y looking back) -->
    <axis xyz="0 -1 0"/>
    <limit lower="-3.14159" upper="3.14159" effort="10.0" velocity="6.0"/>
  </joint>
  <link name="left_link_1">
    <inertial>
      <origin xyz="0.1 0 0" rpy="0 0 0"/>
      <mass value="0.343085"/>
      <!-- uniform rod of length 0.2 m: I = m l^2/12 about the centre on the two transverse axes,
           a thin 1 cm radius along the rod so that the tensor is positive-definite -->
      <inertia ixx="1.715425e-05" ixy="0" ixz="0" iyy="0.0011436166666666668" iyz="0" izz="0.0011436166666666668"/>
    </inertial>
    <visual><origin xyz="0.1 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.01" length="0.2"/></geometry><material name="blue"/></visual>
    <collision><origin xyz="0.1 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.01" length="0.2"/></geometry></collision>
  </link>
  <joint name="left_joint_2" type="revolute">
    <parent link="left_link_1"/><child link="left_link_2"/>
    <origin xyz="0.2 0 0" rpy="0 0 0"/>
    <!-- about -y: a positive angle raises the link (counter-clockwise seen from +y looking back) -->
    <axis xyz="0 -1 0"/>
    <limit lower="-3.14159" upper="3.14159" effort="10.0" velocity="6.0"/>
  </joint>
  <link name="left_link_2">
    <inertial>
      <origin xyz="0.1 0 0" rpy="0 0 0"/>
      <mass value="0.343085"/>
      <!-- uniform rod of length 0.2 m: I = m l^2/12 about the centre on the two transverse axes,
           a thin 1 cm radius along the rod so that the tensor is positive-definite -->
      <inertia ixx="1.715425e-05" ixy="0" ixz="0" iyy="0.0011436166666666668" iyz="0" izz="0.0011436166666666668"/>
    </inertial>
    <visual><origin xyz="0.1 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.01" length="0.2"/></geometry><material name="blue"/></visual>
    <collision><origin xyz="0.1 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.01" length="0.2"/></geometry></collision>
  </link>
  <joint name="left_joint_3" type="revolute">
    <parent link="left_link_2"/><child link="left_link_3"/>
    <origin xyz="0.2 0 0" rpy="0 0 0"/>
    <!-- about -y: a positive angle raises the link (counter-clockwise seen from +y looking back) -->
    <axis xyz="0 -1 0"/>
    <limit lower="-3.14159" upper="3.14159" effort="10.0" velocity="6.0"/>
  </joint>
  <link name="left_link_3">
    <inertial>
      <origin xyz="0.1 0 0" rpy="0 0 0"/>
      <mass value="0.343085"/>
      <!-- uniform rod of length 0.2 m: I = m l^2/12 about the centre on the two transverse axes,
           a thin 1 cm radius along the rod so that the tensor is positive-definite -->
      <inertia ixx="1.715425e-05" ixy="0" ixz="0" iyy="0.0011436166666666668" iyz="0" izz="0.0011436166666666668"/>
    </inertial>
    <visual><origin xyz="0.1 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.01" length="0.2"/></geometry><material name="blue"/></visual>
    <collision><origin xyz="0.1 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.01" length="0.2"/></geometry></collision>
  </link>
  <joint name="left_ee_joint" type="fixed">
    <parent link="left_link_3"/><child link="left_ee"/>
    <origin xyz="0.2 0 0" rpy="0 0 0"/>
  </joint>
  <!-- end-effector frame at the tip of link 3; the contact pad is a 2 cm radius sphere centred on it: with the bases 0.9636 m apart the pads touch when the reference reaches 37 degrees (tip x = -0.1404 + 0.2 sin r = -0.02 m: r = 37.0 deg, docs/geometry.md) -->
  <link name="left_ee">
    <visual><geometry><sphere radius="0.02"/></geometry><material name="red"/></visual>
    <collision><geometry><sphere radius="0.02"/></geometry></collision>
  </link>
  <!-- right arm: base at x = +0.4818 m, z = 0.4 m, facing the other arm -->
  <link name="right_base_link">
    <visual><origin xyz="0 0 -0.2"/><geometry><box size="0.06 0.06 0.4"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 -0.2"/><geometry><box size="0.06 0.06 0.4"/></geometry></collision>
  </link>
  <joint name="right_base_joint" type="fixed">
    <parent link="world"/><child link="right_base_link"/>
    <origin xyz="0.4818 0 0.4" rpy="0 0 3.141592653589793"/>
  </joint>
  <joint name="right_joint_1" type="revolute">
    <parent link="right_base_link"/><child link="right_link_1"/>
    <origin xyz="0.0 0 0" rpy="0 0 0"/>
    <!-- about -y: a positive angle raises the link (counter-clockwise seen from +y looking back) -->
    <axis xyz="0 -1 0"/>
    <limit lower="-3.14159" upper="3.14159" effort="10.0" velocity="6.0"/>
  </joint>
  <link name="right_link_1">
    <inertial>
      <origin xyz="0.1 0 0" rpy="0 0 0"/>
      <mass value="0.343085"/>
      <!-- uniform rod of length 0.2 m: I = m l^2/12 about the centre on the two transverse axes,
           a thin 1 cm radius along the rod so that the tensor is positive-definite -->
      <inertia ixx="1.715425e-05" ixy="0" ixz="0" iyy="0.0011436166666666668" iyz="0" izz="0.0011436166666666668"/>
    </inertial>
    <visual><origin xyz="0.1 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.01" length="0.2"/></geometry><material name="orange"/></visual>
    <collision><origin xyz="0.1 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.01" length="0.2"/></geometry></collision>
  </link>
  <joint name="right_joint_2" type="revolute">
    <parent link="right_link_1"/><child link="right_link_2"/>
    <origin xyz="0.2 0 0" rpy="0 0 0"/>
    <!-- about -y: a positive angle raises the link (counter-clockwise seen from +y looking back) -->
    <axis xyz="0 -1 0"/>
    <limit lower="-3.14159" upper="3.14159" effort="10.0" velocity="6.0"/>
  </joint>
  <link name="right_link_2">
    <inertial>
      <origin xyz="0.1 0 0" rpy="0 0 0"/>
      <mass value="0.343085"/>
      <!-- uniform rod of length 0.2 m: I = m l^2/12 about the centre on the two transverse axes,
           a thin 1 cm radius along the rod so that the tensor is positive-definite -->
      <inertia ixx="1.715425e-05" ixy="0" ixz="0" iyy="0.0011436166666666668" iyz="0" izz="0.0011436166666666668"/>
    </inertial>
    <visual><origin xyz="0.1 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.01" length="0.2"/></geometry><material name="orange"/></visual>
    <collision><origin xyz="0.1 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.01" length="0.2"/></geometry></collision>
  </link>
  <joint name="right_joint_3" type="revolute">
    <parent link="right_link_2"/><child link="right_link_3"/>
    <origin xyz="0.2 0 0" rpy="0 0 0"/>
    <!-- about -y: a positive angle raises the link (counter-clockwise seen from +y looking back) -->
    <axis xyz="0 -1 0"/>
    <limit lower="-3.14159" upper="3.14159" effort="10.0" velocity="6.0"/>
  </joint>
  <link name="right_link_3">
    <inertial>
      <origin xyz="0.1 0 0" rpy="0 0 0"/>
      <mass value="0.343085"/>
      <!-- uniform rod of length 0.2 m: I = m l^2/12 about the centre on the two transverse axes,
           a thin 1 cm radius along the rod so that the tensor is positive-definite -->
      <inertia ixx="1.715425e-05" ixy="0" ixz="0" iyy="0.0011436166666666668" iyz="0" izz="0.0011436166666666668"/>
    </inertial>
    <visual><origin xyz="0.1 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.01" length="0.2"/></geometry><material name="orange"/></visual>
    <collision><origin xyz="0.1 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.01" length="0.2"/></geometry></collision>
  </link>
  <joint name="right_ee_joint" type="fixed">
    <parent link="right_link_3"/><child link="right_ee"/>
    <origin xyz="0.2 0 0" rpy="0 0 0"/>
  </joint>
  <!-- end-effector frame at the tip of link 3; the contact pad is a 2 cm radius sphere centred on it: with the bases 0.9636 m apart the pads touch when the reference reaches 37 degrees (tip x = -0.1404 + 0.2 sin r = -0.02 m: r = 37.0 deg, docs/geometry.md) -->
  <link name="right_ee">
    <visual><geometry><sphere radius="0.02"/></geometry><material name="red"/></visual>
    <collision><geometry><sphere radius="0.02"/></geometry></collision>
  </link>
</robot>
