<?xml version="1.0"?>
<!-- A small serial chain for cross-checking the dynamics against an independent implementation
     (tests/python/test_pinocchio_crosscheck.py). Not a real robot: every feature that the
     dual planar arm does not exercise is here.
       - a fixed joint with a rotated, offset origin before the first moving joint (the base),
       - a prismatic joint on a non-axis-aligned axis,
       - a continuous joint (unbounded; Pinocchio stores it as cos/sin),
       - a fixed joint in the middle of the chain with a rotated, offset origin whose child link
         has its own mass (merged into the moving body that carries it),
       - a revolute joint on a general 3-D axis,
       - a massive tip link behind a rotated fixed joint (the end-effector frame "tool"),
       - inertias with off-diagonal terms and inertial origins that are offset and rotated.
     Axes are unit vectors (0.6 0 0.8, 0 0.28 0.96 and 2/3 -1/3 2/3 to double precision), so no
     implementation-specific normalisation is tested. Inertia tensors are positive-definite and
     satisfy the triangle inequality on their principal moments. The arm is
     the chain from world to the tip link "tool" (smcspo model's arms option arm:tool). -->
<robot name="prismatic_arm">
  <link name="world"/>
  <joint name="base_mount" type="fixed">
    <parent link="world"/><child link="base"/>
    <origin xyz="0.1 -0.2 0.3" rpy="0.1 -0.2 0.3"/>
  </joint>
  <link name="base">
    <!-- attached to the world: its inertia never moves and plays no part in the dynamics -->
    <inertial>
      <origin xyz="0 0 0.05"/>
      <mass value="2.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
    </inertial>
  </link>

  <joint name="slide" type="prismatic">
    <parent link="base"/><child link="carriage"/>
    <origin xyz="0.05 0.02 0.1" rpy="0.2 0.1 -0.3"/>
    <axis xyz="0.6 0 0.8"/>
    <limit lower="-0.5" upper="0.5" effort="100" velocity="1"/>
  </joint>
  <link name="carriage">
    <inertial>
      <origin xyz="0.03 -0.01 0.02" rpy="0.4 -0.3 0.2"/>
      <mass value="1.3"/>
      <inertia ixx="0.021" ixy="0.0012" ixz="-0.0008" iyy="0.034" iyz="0.0015" izz="0.027"/>
    </inertial>
  </link>

  <joint name="spin" type="continuous">
    <parent link="carriage"/><child link="upper"/>
    <origin xyz="0.1 0.05 -0.02" rpy="-0.5 0.25 0.7"/>
    <axis xyz="0 0.28 0.96"/>
  </joint>
  <link name="upper">
    <inertial>
      <origin xyz="0.12 0.01 -0.03" rpy="0.1 0.6 -0.4"/>
      <mass value="0.8"/>
      <inertia ixx="0.0042" ixy="-0.0003" ixz="0.0002" iyy="0.0051" iyz="-0.0004" izz="0.0038"/>
    </inertial>
  </link>

  <!-- fixed joint in the middle of the chain: an offset, rotated bracket with its own mass -->
  <joint name="bracket_mount" type="fixed">
    <parent link="upper"/><child link="bracket"/>
    <origin xyz="0.25 -0.03 0.04" rpy="0.3 -0.6 1.1"/>
  </joint>
  <link name="bracket">
    <inertial>
      <origin xyz="0.02 0.015 -0.01" rpy="-0.2 0.35 0.15"/>
      <mass value="0.35"/>
      <inertia ixx="0.0009" ixy="0.0001" ixz="-0.00005" iyy="0.0007" iyz="0.00008" izz="0.0011"/>
    </inertial>
  </link>

  <joint name="wrist" type="revolute">
    <parent link="bracket"/><child link="forearm"/>
    <origin xyz="0.04 0.0 0.06" rpy="0.15 0.45 -0.25"/>
    <axis xyz="0.6666666666666666 -0.3333333333333333 0.6666666666666666"/>
    <limit lower="-2.5" upper="2.5" effort="20" velocity="4"/>
  </joint>
  <link name="forearm">
    <inertial>
      <origin xyz="0.08 -0.02 0.01" rpy="0.7 -0.1 0.3"/>
      <mass value="0.45"/>
      <inertia ixx="0.0016" ixy="0.0002" ixz="0.0001" iyy="0.0021" iyz="-0.00015" izz="0.0019"/>
    </inertial>
  </link>

  <!-- the end-effector frame: a rotated, offset fixed joint to a tool link with its own mass -->
  <joint name="tool_mount" type="fixed">
    <parent link="forearm"/><child link="tool"/>
    <origin xyz="0.16 0.01 -0.02" rpy="-0.4 0.2 0.9"/>
  </joint>
  <link name="tool">
    <inertial>
      <origin xyz="0.01 0.0 0.03" rpy="0.2 0.1 -0.3"/>
      <mass value="0.12"/>
      <inertia ixx="0.00011" ixy="0.00001" ixz="0.0" iyy="0.00013" iyz="-0.00002" izz="0.00009"/>
    </inertial>
  </link>
</robot>
