<?xml version="1.0"?>
<!-- within-reach panda body: the built-in robot's torso and head (common tilt + two pans, one
     camera each), and beside them the Franka Emika Panda arm and gripper of pybullet_data
     (franka_panda/, unchanged, its licence there), mounted on the torso.
     World frame: z up, the robot faces +y, base at the origin, table top at z = 0. -->
<robot name="within_reach_panda">
  <material name="body"><color rgba="0.55 0.57 0.62 1"/></material>
  <material name="dark"><color rgba="0.20 0.21 0.24 1"/></material>
  <link name="base_link"/>
  <link name="torso">
    <visual><origin xyz="0 0 0.05" rpy="0 0 0"/><geometry><box size="0.30 0.20 0.70"/></geometry><material name="body"/></visual>
    <visual><origin xyz="0 0 0.45" rpy="0 0 0"/><geometry><cylinder radius="0.04" length="0.12"/></geometry><material name="body"/></visual>
    <collision><origin xyz="0 0 0.05" rpy="0 0 0"/><geometry><box size="0.30 0.20 0.70"/></geometry></collision>
    <collision><origin xyz="0 0 0.45" rpy="0 0 0"/><geometry><cylinder radius="0.04" length="0.12"/></geometry></collision>
  </link>
  <joint name="torso_fixed" type="fixed">
    <parent link="base_link"/><child link="torso"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="head">
    <visual><origin xyz="0 -0.065 0.0" rpy="0 0 0"/><geometry><box size="0.20 0.10 0.12"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0 -0.065 0.0" rpy="0 0 0"/><geometry><box size="0.20 0.10 0.12"/></geometry></collision>
  </link>
  <joint name="head_tilt" type="revolute">
    <parent link="torso"/><child link="head"/>
    <origin xyz="0 0.02 0.56" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.3" upper="0.35" effort="10" velocity="2"/>
  </joint>
  <link name="eye_left">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.02"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.02"/></geometry></collision>
  </link>
  <joint name="eye_pan_left" type="revolute">
    <parent link="head"/><child link="eye_left"/>
    <origin xyz="-0.05 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.2" upper="1.2" effort="10" velocity="2"/>
  </joint>
  <link name="eye_right">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.02"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.02"/></geometry></collision>
  </link>
  <joint name="eye_pan_right" type="revolute">
    <parent link="head"/><child link="eye_right"/>
    <origin xyz="0.05 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.2" upper="1.2" effort="10" velocity="2"/>
  </joint>
  <!-- the Panda's base to the left of the torso and a little behind it, its first joint's axis
       vertical: there its shoulder stays out of the cameras' view while they look at the table
       (`within-reach check`: the arm at rest covers at most 3.1% of an image, against 34% with
       the base where the built-in robot's shoulder is) -->
  <mount urdf="franka_panda/panda.urdf" parent="torso" name="panda_mount">
    <origin xyz="-0.60 0.05 -0.03" rpy="0 0 0"/>
  </mount>
</robot>
