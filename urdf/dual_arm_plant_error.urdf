<?xml version="1.0"?>
<!-- The PLANT of the paper's dual planar 3R arm with model errors: urdf/dual_arm.urdf (Kallu, Jie,
     Lee, Table 1; read its header for the geometry), except, on both arms (marked PLANT ERROR):
     - link 3: mass 10 % higher, 0.3773935 kg instead of 0.343085 kg, its inertia tensor scaled
       by the same 1.1 (centre of mass unchanged, at l/2);
     - a 0.1 kg payload (a solid 1 cm sphere, I = 2/5 m r^2) on a fixed joint 5 mm beyond the
       end-effector origin, inside the 2 cm contact pad (the contact geometry is unchanged).
     Why: the controller keeps urdf/dual_arm.urdf as its model while the simulator integrates
     this file (sim.plant_urdf; params/plants/plant_error.yaml), so the estimator sees the
     mass error and the payload as an external torque: gravity of the extra 0.134 kg per arm,
     and inertia during motion, that no environment applies (docs/plants.md). Links, joints,
     names and order are the model's: the simulator refuses a plant whose joints differ. -->
<robot name="dual_arm_plant_error">
  <material name="grey"><color rgba="0.5 0.5 0.5 1"/></material>
  <material name="blue"><color rgba="0.2 0.4 0.9 1"/></material>
  <material name="orange"><color rgba="0.95 0.55 0.1 1"/></material>
  <material name="red"><color rgba="0.9 0.1 0.1 1"/></material>
  <link name="world"/>
  <!-- left arm: base at x = -0.540 m, z = 0.4 m, facing the other arm -->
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
      <mass value="0.3773935"/>
      <!-- PLANT ERROR: mass 10 % above the model's 0.343085 kg, inertia scaled with it
           (the same uniform rod, 1.1 times denser) -->
      <inertia ixx="1.8869675e-05" ixy="0" ixz="0" iyy="0.0012579783333333335" iyz="0" izz="0.0012579783333333335"/>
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
  <!-- PLANT ERROR: a 0.1 kg payload fixed 5 mm beyond the end-effector origin along link 3,
       inside the contact pad: a solid sphere of radius 1 cm, I = 2/5 m r^2 = 4e-6 kg m^2 -->
  <joint name="left_payload_joint" type="fixed">
    <parent link="left_ee"/><child link="left_payload"/>
    <origin xyz="0.005 0 0" rpy="0 0 0"/>
  </joint>
  <link name="left_payload">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="4e-06" ixy="0" ixz="0" iyy="4e-06" iyz="0" izz="4e-06"/>
    </inertial>
  </link>
  <!-- right arm: base at x = +0.540 m, z = 0.4 m, facing the other arm -->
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
      <mass value="0.3773935"/>
      <!-- PLANT ERROR: mass 10 % above the model's 0.343085 kg, inertia scaled with it
           (the same uniform rod, 1.1 times denser) -->
      <inertia ixx="1.8869675e-05" ixy="0" ixz="0" iyy="0.0012579783333333335" iyz="0" izz="0.0012579783333333335"/>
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
  <!-- PLANT ERROR: a 0.1 kg payload fixed 5 mm beyond the end-effector origin along link 3,
       inside the contact pad: a solid sphere of radius 1 cm, I = 2/5 m r^2 = 4e-6 kg m^2 -->
  <joint name="right_payload_joint" type="fixed">
    <parent link="right_ee"/><child link="right_payload"/>
    <origin xyz="0.005 0 0" rpy="0 0 0"/>
  </joint>
  <link name="right_payload">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="4e-06" ixy="0" ixz="0" iyy="4e-06" iyz="0" izz="4e-06"/>
    </inertial>
  </link>
</robot>
