<?xml version="1.0"?>
<!-- within-reach robot: torso, head (common tilt + two pans, one camera each), a 7-joint left arm,
     a hand with a palm and 3 fingers of 3 segments. Primitive collision shapes only.
     World frame: z up, robot faces +y, base at the origin, table top at z = 0.
     Hand-tuned numbers (README.md beside it); edit freely; `within-reach check` on the folder validates. -->
<robot name="within_reach_arm">
  <material name="body"><color rgba="0.55 0.57 0.62 1"/></material>
  <material name="dark"><color rgba="0.20 0.21 0.24 1"/></material>
  <material name="arm"><color rgba="0.80 0.80 0.82 1"/></material>
  <material name="skin"><color rgba="0.93 0.78 0.66 1"/></material>
  <material name="pad"><color rgba="0.85 0.45 0.35 1"/></material>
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
  <link name="arm_mount">
    <visual><origin xyz="-0.30 0 0.30" rpy="0 1.570796 0"/><geometry><cylinder radius="0.045" length="0.32"/></geometry><material name="body"/></visual>
    <visual><origin xyz="-0.46 0.11 0.30" rpy="1.570796 0 0"/><geometry><cylinder radius="0.045" length="0.22"/></geometry><material name="body"/></visual>
    <collision><origin xyz="-0.30 0 0.30" rpy="0 1.570796 0"/><geometry><cylinder radius="0.045" length="0.32"/></geometry></collision>
    <collision><origin xyz="-0.46 0.11 0.30" rpy="1.570796 0 0"/><geometry><cylinder radius="0.045" length="0.22"/></geometry></collision>
  </link>
  <joint name="arm_mount_fixed" type="fixed">
    <parent link="torso"/><child link="arm_mount"/>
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
  <link name="shoulder_yaw_link"/>
  <joint name="shoulder_yaw" type="revolute">
    <parent link="arm_mount"/><child link="shoulder_yaw_link"/>
    <origin xyz="-0.46 0.22 0.30" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.25" upper="1.4" effort="10" velocity="2"/>
  </joint>
  <link name="shoulder_pitch_link"/>
  <joint name="shoulder_pitch" type="revolute">
    <parent link="shoulder_yaw_link"/><child link="shoulder_pitch_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.4" upper="0.6" effort="10" velocity="2"/>
  </joint>
  <link name="upper_arm">
    <visual><origin xyz="0 0.1600 0" rpy="-1.570796 0 0"/><geometry><capsule radius="0.04" length="0.2400"/></geometry><material name="arm"/></visual>
    <collision><origin xyz="0 0.1600 0" rpy="-1.570796 0 0"/><geometry><capsule radius="0.04" length="0.2400"/></geometry></collision>
  </link>
  <joint name="upper_arm_roll" type="revolute">
    <parent link="shoulder_pitch_link"/><child link="upper_arm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.5" upper="1.5" effort="10" velocity="2"/>
  </joint>
  <link name="forearm">
    <visual><origin xyz="0 0.1500 0" rpy="-1.570796 0 0"/><geometry><capsule radius="0.035" length="0.2300"/></geometry><material name="arm"/></visual>
    <collision><origin xyz="0 0.1500 0" rpy="-1.570796 0 0"/><geometry><capsule radius="0.035" length="0.2300"/></geometry></collision>
  </link>
  <joint name="elbow" type="revolute">
    <parent link="upper_arm"/><child link="forearm"/>
    <origin xyz="0 0.32 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-2.2" upper="0.05" effort="10" velocity="2"/>
  </joint>
  <link name="wrist_roll_link"/>
  <joint name="wrist_roll" type="revolute">
    <parent link="forearm"/><child link="wrist_roll_link"/>
    <origin xyz="0 0.30 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.6" upper="1.6" effort="10" velocity="2"/>
  </joint>
  <link name="wrist_pitch_link"/>
  <joint name="wrist_pitch" type="revolute">
    <parent link="wrist_roll_link"/><child link="wrist_pitch_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.0" upper="1.0" effort="10" velocity="2"/>
  </joint>
  <link name="hand">
    <visual><origin xyz="0 0.055 0.0" rpy="0 0 0"/><geometry><box size="0.075 0.09 0.026"/></geometry><material name="skin"/></visual>
    <collision><origin xyz="0 0.055 0.0" rpy="0 0 0"/><geometry><box size="0.075 0.09 0.026"/></geometry></collision>
  </link>
  <joint name="wrist_yaw" type="revolute">
    <parent link="wrist_pitch_link"/><child link="hand"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.6" upper="0.6" effort="10" velocity="2"/>
  </joint>
  <link name="palm">
    <visual><origin xyz="0 0.055 -0.017" rpy="0 0 0"/><geometry><box size="0.065 0.075 0.008"/></geometry><material name="pad"/></visual>
    <collision><origin xyz="0 0.055 -0.017" rpy="0 0 0"/><geometry><box size="0.065 0.075 0.008"/></geometry></collision>
  </link>
  <joint name="palm_fixed" type="fixed">
    <parent link="hand"/><child link="palm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="index_proximal">
    <visual><origin xyz="0 0.0255 0" rpy="-1.570796 0 0"/><geometry><capsule radius="0.009" length="0.0330"/></geometry><material name="skin"/></visual>
    <collision><origin xyz="0 0.0255 0" rpy="-1.570796 0 0"/><geometry><capsule radius="0.009" length="0.0330"/></geometry></collision>
  </link>
  <joint name="index_proximal_joint" type="revolute">
    <parent link="hand"/><child link="index_proximal"/>
    <origin xyz="-0.022 0.105 -0.006" rpy="-0.2 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.2" upper="0.4" effort="10" velocity="2"/>
  </joint>
  <link name="index_medial">
    <visual><origin xyz="0 0.0205 0" rpy="-1.570796 0 0"/><geometry><capsule radius="0.009" length="0.0230"/></geometry><material name="skin"/></visual>
    <collision><origin xyz="0 0.0205 0" rpy="-1.570796 0 0"/><geometry><capsule radius="0.009" length="0.0230"/></geometry></collision>
  </link>
  <joint name="index_medial_joint" type="fixed">
    <parent link="index_proximal"/><child link="index_medial"/>
    <origin xyz="0 0.042 0" rpy="-0.25 0 0"/>
  </joint>
  <link name="index_distal">
    <visual><origin xyz="0 0.0175 0" rpy="-1.570796 0 0"/><geometry><capsule radius="0.009" length="0.0170"/></geometry><material name="skin"/></visual>
    <collision><origin xyz="0 0.0175 0" rpy="-1.570796 0 0"/><geometry><capsule radius="0.009" length="0.0170"/></geometry></collision>
  </link>
  <joint name="index_distal_joint" type="fixed">
    <parent link="index_medial"/><child link="index_distal"/>
    <origin xyz="0 0.032 0" rpy="-0.25 0 0"/>
  </joint>
  <link name="middle_proximal">
    <visual><origin xyz="0 0.0255 0" rpy="-1.570796 0 0"/><geometry><capsule radius="0.009" length="0.0330"/></geometry><material name="skin"/></visual>
    <collision><origin xyz="0 0.0255 0" rpy="-1.570796 0 0"/><geometry><capsule radius="0.009" length="0.0330"/></geometry></collision>
  </link>
  <joint name="middle_proximal_joint" type="fixed">
    <parent link="hand"/><child link="middle_proximal"/>
    <origin xyz="0.022 0.105 -0.006" rpy="-0.2 0 0"/>
  </joint>
  <link name="middle_medial">
    <visual><origin xyz="0 0.0205 0" rpy="-1.570796 0 0"/><geometry><capsule radius="0.009" length="0.0230"/></geometry><material name="skin"/></visual>
    <collision><origin xyz="0 0.0205 0" rpy="-1.570796 0 0"/><geometry><capsule radius="0.009" length="0.0230"/></geometry></collision>
  </link>
  <joint name="middle_medial_joint" type="fixed">
    <parent link="middle_proximal"/><child link="middle_medial"/>
    <origin xyz="0 0.042 0" rpy="-0.25 0 0"/>
  </joint>
  <link name="middle_distal">
    <visual><origin xyz="0 0.0175 0" rpy="-1.570796 0 0"/><geometry><capsule radius="0.009" length="0.0170"/></geometry><material name="skin"/></visual>
    <collision><origin xyz="0 0.0175 0" rpy="-1.570796 0 0"/><geometry><capsule radius="0.009" length="0.0170"/></geometry></collision>
  </link>
  <joint name="middle_distal_joint" type="fixed">
    <parent link="middle_medial"/><child link="middle_distal"/>
    <origin xyz="0 0.032 0" rpy="-0.25 0 0"/>
  </joint>
  <link name="thumb_proximal">
    <visual><origin xyz="0 0.0255 0" rpy="-1.570796 0 0"/><geometry><capsule radius="0.009" length="0.0330"/></geometry><material name="skin"/></visual>
    <collision><origin xyz="0 0.0255 0" rpy="-1.570796 0 0"/><geometry><capsule radius="0.009" length="0.0330"/></geometry></collision>
  </link>
  <joint name="thumb_proximal_joint" type="fixed">
    <parent link="hand"/><child link="thumb_proximal"/>
    <origin xyz="0.040 0.030 -0.010" rpy="-0.3 0 -1.000"/>
  </joint>
  <link name="thumb_medial">
    <visual><origin xyz="0 0.0205 0" rpy="-1.570796 0 0"/><geometry><capsule radius="0.009" length="0.0230"/></geometry><material name="skin"/></visual>
    <collision><origin xyz="0 0.0205 0" rpy="-1.570796 0 0"/><geometry><capsule radius="0.009" length="0.0230"/></geometry></collision>
  </link>
  <joint name="thumb_medial_joint" type="fixed">
    <parent link="thumb_proximal"/><child link="thumb_medial"/>
    <origin xyz="0 0.042 0" rpy="-0.25 0 0"/>
  </joint>
  <link name="thumb_distal">
    <visual><origin xyz="0 0.0175 0" rpy="-1.570796 0 0"/><geometry><capsule radius="0.009" length="0.0170"/></geometry><material name="skin"/></visual>
    <collision><origin xyz="0 0.0175 0" rpy="-1.570796 0 0"/><geometry><capsule radius="0.009" length="0.0170"/></geometry></collision>
  </link>
  <joint name="thumb_distal_joint" type="fixed">
    <parent link="thumb_medial"/><child link="thumb_distal"/>
    <origin xyz="0 0.032 0" rpy="-0.25 0 0"/>
  </joint>
</robot>
