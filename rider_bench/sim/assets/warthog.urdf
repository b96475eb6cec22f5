<?xml version="1.0"?>
<!-- A Warthog-like skid-steer UGV written for rider-bench (not Clearpath's model).
     Body 1.5 x 0.95 x 0.40 m, four 0.30 m wheels on a 1.0 m wheelbase and 1.16 m track,
     overall 1.5 x 1.38 m, 280 kg in total (240 kg body + 4 x 10 kg wheels).
     Wheels collide as spheres (ground only): sphere-vs-heightfield contact costs about half of
     cylinder-vs-heightfield per physics step. -->
<robot name="warthog">
  <link name="base">
    <inertial>
      <origin xyz="0 0 -0.05"/>
      <mass value="240"/>
      <!-- solid box 1.5 x 0.95 x 0.40: I = m/12 (b^2 + c^2) -->
      <inertia ixx="21.25" ixy="0" ixz="0" iyy="48.2" iyz="0" izz="63.05"/>
    </inertial>
    <visual><geometry><box size="1.5 0.95 0.40"/></geometry>
      <material name="yellow"><color rgba="0.9 0.75 0.1 1"/></material></visual>
    <!-- Collision box spans the wheels in plan (1.38 m), so obstacle contact matches the footprint. -->
    <collision><geometry><box size="1.5 1.38 0.40"/></geometry></collision>
  </link>
  <link name="front_left_wheel">
    <inertial><mass value="10"/><inertia ixx="0.27" ixy="0" ixz="0" iyy="0.45" iyz="0" izz="0.27"/></inertial>
    <visual><origin rpy="1.5708 0 0"/><geometry><cylinder radius="0.3" length="0.22"/></geometry>
      <material name="black"><color rgba="0.1 0.1 0.1 1"/></material></visual>
    <collision><geometry><sphere radius="0.3"/></geometry></collision>
  </link>
  <link name="front_right_wheel">
    <inertial><mass value="10"/><inertia ixx="0.27" ixy="0" ixz="0" iyy="0.45" iyz="0" izz="0.27"/></inertial>
    <visual><origin rpy="1.5708 0 0"/><geometry><cylinder radius="0.3" length="0.22"/></geometry>
      <material name="black"/></visual>
    <collision><geometry><sphere radius="0.3"/></geometry></collision>
  </link>
  <link name="rear_left_wheel">
    <inertial><mass value="10"/><inertia ixx="0.27" ixy="0" ixz="0" iyy="0.45" iyz="0" izz="0.27"/></inertial>
    <visual><origin rpy="1.5708 0 0"/><geometry><cylinder radius="0.3" length="0.22"/></geometry>
      <material name="black"/></visual>
    <collision><geometry><sphere radius="0.3"/></geometry></collision>
  </link>
  <link name="rear_right_wheel">
    <inertial><mass value="10"/><inertia ixx="0.27" ixy="0" ixz="0" iyy="0.45" iyz="0" izz="0.27"/></inertial>
    <visual><origin rpy="1.5708 0 0"/><geometry><cylinder radius="0.3" length="0.22"/></geometry>
      <material name="black"/></visual>
    <collision><geometry><sphere radius="0.3"/></geometry></collision>
  </link>
  <!-- Axles 0.10 m below the body centre: on flat ground the body centre is 0.40 m up, its bottom 0.20 m. -->
  <joint name="front_left_joint" type="continuous">
    <parent link="base"/><child link="front_left_wheel"/>
    <origin xyz="0.5 0.58 -0.1"/><axis xyz="0 1 0"/>
  </joint>
  <joint name="front_right_joint" type="continuous">
    <parent link="base"/><child link="front_right_wheel"/>
    <origin xyz="0.5 -0.58 -0.1"/><axis xyz="0 1 0"/>
  </joint>
  <joint name="rear_left_joint" type="continuous">
    <parent link="base"/><child link="rear_left_wheel"/>
    <origin xyz="-0.5 0.58 -0.1"/><axis xyz="0 1 0"/>
  </joint>
  <joint name="rear_right_joint" type="continuous">
    <parent link="base"/><child link="rear_right_wheel"/>
    <origin xyz="-0.5 -0.58 -0.1"/><axis xyz="0 1 0"/>
  </joint>
</robot>
