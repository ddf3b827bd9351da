<?xml version="1.0"?>
<!--
  Kinova MICO 6-DoF arm with a 2-finger hand ("ADA"), for sasgen.

  Kinematics (joint origins, axes, position and velocity limits, finger joints, the fixed
  end-effector frame) follow `docs/domains.md` §2.2 (the ada_description mico.urdf used by the paper).
  Continuous joints 1, 4, 5, 6 carry no position limits; joints 2 and 3 use the URDF limits.

  Geometry: the original .dae meshes are replaced by simple primitives (capsules, cylinders,
  boxes) of plausible sizes, identical for visual and collision. Each primitive spans its link
  from the link frame towards the next joint; the only collision query ever made on it is robot
  self collision between non-adjacent links (collaboration domain, `docs/domains.md` §4.7). This is a
  deliberate approximation: OpenRAVE's mesh-level self-collision cannot be reproduced exactly
  (`docs/domains.md` §7, §9).
-->
<robot name="mico">
  <material name="carbon"><color rgba="0.25 0.25 0.28 1"/></material>
  <material name="ring"><color rgba="0.70 0.72 0.80 1"/></material>
  <material name="finger"><color rgba="0.55 0.57 0.65 1"/></material>

  <link name="mico_link_base">
    <inertial><origin xyz="0 0 0.075"/><mass value="1.0"/>
      <inertia ixx="2.5e-3" ixy="0" ixz="0" iyy="2.5e-3" iyz="0" izz="1.25e-3"/></inertial>
    <visual><origin xyz="0 0 0.075"/><geometry><cylinder radius="0.045" length="0.15"/></geometry>
      <material name="carbon"/></visual>
    <collision><origin xyz="0 0 0.075"/><geometry><cylinder radius="0.045" length="0.15"/></geometry></collision>
  </link>

  <joint name="mico_joint_1" type="continuous">
    <parent link="mico_link_base"/><child link="mico_link_1"/>
    <origin xyz="0 0 0.1535" rpy="3.14159265359 0 3.14159265359"/>
    <axis xyz="0 0 -1"/>
    <limit effort="30" velocity="0.84"/>
  </joint>

  <!-- Shoulder: from joint 1 (top of the base) up to joint 2. -->
  <link name="mico_link_1">
    <inertial><origin xyz="0 0 -0.06"/><mass value="0.8"/>
      <inertia ixx="6e-4" ixy="0" ixz="0" iyy="6e-4" iyz="0" izz="3e-4"/></inertial>
    <visual><origin xyz="0 0 -0.0593"/><geometry><cylinder radius="0.04" length="0.1185"/></geometry>
      <material name="ring"/></visual>
    <collision><origin xyz="0 0 -0.0593"/><geometry><cylinder radius="0.04" length="0.1185"/></geometry></collision>
  </link>

  <joint name="mico_joint_2" type="revolute">
    <parent link="mico_link_1"/><child link="mico_link_2"/>
    <origin xyz="0 0 -0.1185" rpy="-1.57079632679 -1.57079632679 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="30" lower="-3.8451785" upper="0.7035858" velocity="0.8425"/>
  </joint>

  <!-- Upper arm: 0.41 m along -y of its frame. -->
  <link name="mico_link_2">
    <inertial><origin xyz="0 -0.205 0"/><mass value="1.2"/>
      <inertia ixx="7e-3" ixy="0" ixz="0" iyy="4e-4" iyz="0" izz="7e-3"/></inertial>
    <visual><origin xyz="0 -0.205 0" rpy="1.57079632679 0 0"/>
      <geometry><capsule radius="0.035" length="0.34"/></geometry><material name="carbon"/></visual>
    <collision><origin xyz="0 -0.205 0" rpy="1.57079632679 0 0"/>
      <geometry><capsule radius="0.035" length="0.34"/></geometry></collision>
  </link>

  <joint name="mico_joint_3" type="revolute">
    <parent link="mico_link_2"/><child link="mico_link_3"/>
    <origin xyz="0 -0.410 0" rpy="3.14159265359 0 1.57079632679"/>
    <axis xyz="0 0 -1"/>
    <limit effort="30" lower="-4.104090" upper="0.95768524" velocity="0.83"/>
  </joint>

  <!-- Forearm: 0.2073 m along +y of its frame. -->
  <link name="mico_link_3">
    <inertial><origin xyz="0 0.1 0"/><mass value="0.8"/>
      <inertia ixx="3e-3" ixy="0" ixz="0" iyy="3e-4" iyz="0" izz="3e-3"/></inertial>
    <visual><origin xyz="0 0.1036 -0.0042" rpy="1.57079632679 0 0"/>
      <geometry><capsule radius="0.03" length="0.15"/></geometry><material name="carbon"/></visual>
    <collision><origin xyz="0 0.1036 -0.0042" rpy="1.57079632679 0 0"/>
      <geometry><capsule radius="0.03" length="0.15"/></geometry></collision>
  </link>

  <joint name="mico_joint_4" type="continuous">
    <parent link="mico_link_3"/><child link="mico_link_4"/>
    <origin xyz="0 0.2073 -0.00845" rpy="1.57079632679 1.57079632679 0"/>
    <axis xyz="0 0 -1"/>
    <limit effort="30" velocity="0.84"/>
  </joint>

  <!-- Wrist segments 4 and 5: 0.074 m, tilted 30 degrees (towards the next joint). -->
  <link name="mico_link_4">
    <inertial><origin xyz="0.0185 0 -0.032"/><mass value="0.4"/>
      <inertia ixx="5e-5" ixy="0" ixz="0" iyy="5e-5" iyz="0" izz="5e-5"/></inertial>
    <visual><origin xyz="0.0185 0 -0.03204" rpy="0 2.61799387799 0"/>
      <geometry><capsule radius="0.025" length="0.03"/></geometry><material name="ring"/></visual>
    <collision><origin xyz="0.0185 0 -0.03204" rpy="0 2.61799387799 0"/>
      <geometry><capsule radius="0.025" length="0.03"/></geometry></collision>
  </link>

  <joint name="mico_joint_5" type="continuous">
    <parent link="mico_link_4"/><child link="mico_link_5"/>
    <origin xyz="0.037 0 -0.06408" rpy="0 -1.0471975512 0"/>
    <axis xyz="0 0 -1"/>
    <limit effort="30" velocity="0.84"/>
  </joint>

  <link name="mico_link_5">
    <inertial><origin xyz="0.0185 0 -0.032"/><mass value="0.4"/>
      <inertia ixx="5e-5" ixy="0" ixz="0" iyy="5e-5" iyz="0" izz="5e-5"/></inertial>
    <visual><origin xyz="0.0185 0 -0.03204" rpy="0 2.61799387799 0"/>
      <geometry><capsule radius="0.025" length="0.03"/></geometry><material name="ring"/></visual>
    <collision><origin xyz="0.0185 0 -0.03204" rpy="0 2.61799387799 0"/>
      <geometry><capsule radius="0.025" length="0.03"/></geometry></collision>
  </link>

  <joint name="mico_joint_6" type="continuous">
    <parent link="mico_link_5"/><child link="mico_link_hand"/>
    <origin xyz="0.037 0 -0.06408" rpy="-1.0471975512 0 1.57079632679"/>
    <axis xyz="0 0 -1"/>
    <limit effort="30" velocity="0.84"/>
  </joint>

  <!-- Hand: a short cylinder along -z of its frame; the fingers start at z = -0.116. -->
  <link name="mico_link_hand">
    <inertial><origin xyz="0 0 -0.07"/><mass value="0.55"/>
      <inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>
    <visual><origin xyz="0 0 -0.07"/><geometry><cylinder radius="0.035" length="0.09"/></geometry>
      <material name="carbon"/></visual>
    <collision><origin xyz="0 0 -0.07"/><geometry><cylinder radius="0.035" length="0.09"/></geometry></collision>
  </link>

  <!-- Fingers: proximal + distal limb boxes on one link each (the distal joint is fixed in
       the original model). Finger x points along the hand's -z (towards the EE frame). -->
  <joint name="mico_joint_finger_1" type="revolute">
    <parent link="mico_link_hand"/><child link="mico_link_finger_1"/>
    <origin xyz="-0.03095 -0.0025 -0.116" rpy="1.57079632679 1.57079632679 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="30" lower="0" upper="1.35" velocity="0.785398163"/>
  </joint>

  <link name="mico_link_finger_1">
    <inertial><origin xyz="0.03 -0.02 0"/><mass value="0.02"/>
      <inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/></inertial>
    <visual><origin xyz="0.0175 -0.01475 0" rpy="0 0 -0.70066"/><geometry><box size="0.046 0.012 0.02"/></geometry>
      <material name="finger"/></visual>
    <visual><origin xyz="0.055 -0.0295 -0.0025"/><geometry><box size="0.04 0.01 0.018"/></geometry>
      <material name="finger"/></visual>
    <collision><origin xyz="0.0175 -0.01475 0" rpy="0 0 -0.70066"/><geometry><box size="0.046 0.012 0.02"/></geometry></collision>
    <collision><origin xyz="0.055 -0.0295 -0.0025"/><geometry><box size="0.04 0.01 0.018"/></geometry></collision>
  </link>

  <joint name="mico_joint_finger_2" type="revolute">
    <parent link="mico_link_hand"/><child link="mico_link_finger_2"/>
    <origin xyz="0.03095 -0.0025 -0.116" rpy="-1.57079632679 1.57079632679 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="30" lower="0" upper="1.35" velocity="0.785398163"/>
  </joint>

  <link name="mico_link_finger_2">
    <inertial><origin xyz="0.03 -0.02 0"/><mass value="0.02"/>
      <inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/></inertial>
    <visual><origin xyz="0.0175 -0.01475 0" rpy="0 0 -0.70066"/><geometry><box size="0.046 0.012 0.02"/></geometry>
      <material name="finger"/></visual>
    <visual><origin xyz="0.055 -0.0295 -0.0025"/><geometry><box size="0.04 0.01 0.018"/></geometry>
      <material name="finger"/></visual>
    <collision><origin xyz="0.0175 -0.01475 0" rpy="0 0 -0.70066"/><geometry><box size="0.046 0.012 0.02"/></geometry></collision>
    <collision><origin xyz="0.055 -0.0295 -0.0025"/><geometry><box size="0.04 0.01 0.018"/></geometry></collision>
  </link>

  <!-- End-effector frame (no geometry; zero inertial offset so PyBullet's COM = link frame). -->
  <joint name="mico_link_hand_to_end_effector" type="fixed">
    <parent link="mico_link_hand"/><child link="mico_end_effector"/>
    <origin xyz="0 0 -0.1687" rpy="0 3.14159265359 0"/>
  </joint>

  <link name="mico_end_effector">
    <inertial><origin xyz="0 0 0"/><mass value="0.001"/>
      <inertia ixx="1e-9" ixy="0" ixz="0" iyy="1e-9" iyz="0" izz="1e-9"/></inertial>
  </link>
</robot>
